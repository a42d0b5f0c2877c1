"""The flat arrays the simulator kernels share: the state vector and output row layouts, the
loop options and command vectors, and the named groups of packed arrays the time loop takes.

Why a module of its own: every kernel module (dynamics, integrators, loop) and the packing
index the same vectors; here they are defined once, sized by the vehicle's rotor count n_r
(layout.py), not by a literal.

State (docs/architecture.md "Simulation state"): y = [x12 | Ω_1..n_r | inflow n_r·n_x |
booms 8·n_r] with x12 = X Y Z φ θ ψ u v w p q r; for the hexacopter and the 3×4 Peters–He wake
(n_x = 13) inflow 18:96, booms 96:144. The controller integrators (4) and the Dryden filter
states (8) are carried beside the state.

The groups (NamedTuples, which numba passes to the kernels as typed tuples, so a field reads by
its name, ``vehicle.hubs``, ``rotor.tables``, instead of a position among ~30 arguments):
``VehicleArrays``, ``RotorArrays``, ``ControlArrays``, ``BoomArrays``, ``Disturbances``,
``RunArrays``; ``pack.ModelPack`` builds them once per scenario.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from hexfdi.sim.airframe import STATE_NAMES_RB

N_RB = 12
I_OMEGA = 12  # rotor speeds follow the rigid body; the inflow follows the n_r rotor speeds
N_HUB_LOADS = 6  # Fx Fy Fz Mx My Mz: the columns of a rotor's loads that act on its hub/boom


@njit(cache=True, inline="always")
def inflow_offset(n_r):
    """Index of the first inflow state: after the rigid body (12) and the n_r rotor speeds."""
    return N_RB + n_r


# ---- output channels (one row per sample), n_r rotors/booms ----------------------------------
# strain_out (n_r) | strain_in (n_r) | acc 3 | gyro 3 | tip_acc (3·n_r, axis-major) | truth 12 |
# omega (n_r) | thrust (n_r) | wind 3 | fault_active 1;  hexacopter: 0, 6, 12, 15, 18, 36, 48,
# 54, 60, 63 and 64 columns
@njit(cache=True, inline="always")
def out_offsets(n_r):
    """(strain_out, strain_in, acc, gyro, tip, truth, omega, thrust, wind, fault, n_out)."""
    tip = 2 * n_r + 6
    truth = tip + 3 * n_r
    omega = truth + N_RB
    wind = omega + 2 * n_r
    return 0, n_r, 2 * n_r, 2 * n_r + 3, tip, truth, omega, omega + n_r, wind, wind + 3, wind + 4


def n_outputs(n_r: int) -> int:
    """Columns of an output row for n_r rotors (7·n_r + 22)."""
    return int(out_offsets(n_r)[-1])


def n_sensor_outputs(n_r: int) -> int:
    """The leading output columns that carry sensor errors: strains, IMU and tip accelerometers
    (everything before the truth block)."""
    return int(out_offsets(n_r)[5])


def output_columns(n_r: int) -> list[str]:
    """Record column names for n_r rotors, in output-row order (architecture.md)."""
    r = range(1, n_r + 1)
    cols = ([f"strain_out_{i}" for i in r] + [f"strain_in_{i}" for i in r]
            + ["acc_x", "acc_y", "acc_z", "gyro_p", "gyro_q", "gyro_r"]
            + [f"tip_acc_{a}_{i}" for a in "xyz" for i in r]
            + list(STATE_NAMES_RB) + [f"omega_{i}" for i in r]
            + [f"thrust_{i}" for i in r] + ["wind_u", "wind_v", "wind_w", "fault_active"])
    assert len(cols) == n_outputs(n_r)
    return cols

# ---- loop options (integer-valued float64 vector) --------------------------------------------
LO_N_STEPS, LO_N_CTRL, LO_N_BLOCK, LO_BLOCK_MEAN, LO_FULL, LO_TWO_WAY, LO_LIMIT = range(7)
LO_ALPHA = 7  # controller actuator-model update factor 1 − exp(−Δt_ctrl/τ_m)
LO_N_SUB = 8  # integrator sub-steps per step (``rk4_substeps`` / ``rosw_substeps``)
LO_METHOD = 9  # METHOD_RK4 (explicit reference) or METHOD_ROSW (Rosenbrock-W, the default)
LO_N_JAC = 10  # steps between refreshes of the inflow Jacobian (Rosenbrock-W)
# 1: the controller's u, v are air-relative (sim.controller.velocity_reference = air): the body
# velocity minus the wind at the CG (Dryden linear part + gust), as an air-data estimate would
# give; w, Z and the attitudes stay inertial. 0 (ground, the default): inertial u, v.
LO_VEL_AIR = 11
# 1: the booms carry the rotor thrust alone (sim.boom.tip_loads = thrust): the in-plane rotor
# forces and the hub moments still act on the rigid body but not in the boom generalised forces
# (the strain), the default (conf/fidelity/decisions.md H5); 0 (all): every rotor load bends
# the boom.
LO_BOOM_THRUST = 12
# The Dryden filters advance on their own grid (sim.turbulence.noise_dt), one unit-normal row per
# step of it, so the realisation does not follow the integrator dt: LO_N_TURB Dryden steps every
# LO_TURB_HOLD integrator steps (one of the two is 1; both 1: one per step, as before the field)
LO_N_TURB = 13
LO_TURB_HOLD = 14
N_LO = 15
METHOD_RK4, METHOD_ROSW = 0, 1
# ---- command vector ----------------------------------------------------------------------------
CMD_U0, CMD_U1, CMD_T_CHANGE, CMD_V, CMD_Z, CMD_PSI = range(6)


def state_names(n_x: int, n_r: int) -> list[str]:
    """Names of the flat state vector entries (for divergence messages), n_r rotors/booms."""
    r = range(1, n_r + 1)
    names = list(STATE_NAMES_RB) + [f"omega_{i}" for i in r]
    names += [f"inflow_{i}[{k}]" for i in r for k in range(n_x)]
    dm = ("eta_w1", "eta_w2", "eta_v1", "eta_v2")
    names += [f"boom_{i}.{n}" for i in r for n in dm + tuple(f"d{d}" for d in dm)]
    return names


# ---- named groups of packed arrays (the time loop's arguments) ------------------------------


class VehicleArrays(NamedTuple):
    """The airframe at the run's weight (airframe.pack_airframe) and its mixer."""

    params: np.ndarray  # (N_AP,) airframe.AP_* layout: mass, inertia, ρ, g, drag, motor
    hubs: np.ndarray  # (n_r, 3) hub positions, body axes, m
    spin: np.ndarray  # (n_r,) s_i = ±1
    mixer: np.ndarray  # (n_r, 4) Ω_i = M (Ω0, ΩR, ΩP, ΩY)
    mixer_pinv: np.ndarray  # (4, n_r) its pseudo-inverse (controller's actuator model)


class RotorArrays(NamedTuple):
    """One rotor type for every hub: BET parameters, precomputed tables, inflow state count."""

    params: np.ndarray  # rotor.pack_rotor_params
    tables: np.ndarray  # rotor.build_rotor_tables
    n_x: int  # inflow states per rotor


class ControlArrays(NamedTuple):
    """The speed-scheduled controller at the run's weight (controller.Schedule.at_weight)."""

    speeds: np.ndarray  # (ns,) m/s
    x_trim: np.ndarray  # (ns, 10) trim design states
    c_trim: np.ndarray  # (ns, 4) trim channel commands
    K: np.ndarray  # (ns, 4, 18) gains


class BoomArrays(NamedTuple):
    """The booms (boom.pack_boom): geometry, modal table and the exact ZOH step."""

    geom: np.ndarray  # (n_b, 4, 3)
    modal: np.ndarray  # (4, N_MC)
    Phi: np.ndarray  # (4, 2, 2)
    Gam: np.ndarray  # (4, 2)


class Disturbances(NamedTuple):
    """What the environment and the fault schedule do to the vehicle."""

    gust: np.ndarray  # atmosphere.pack_gust
    turb: np.ndarray  # atmosphere.pack_turbulence
    noise: np.ndarray  # (n_steps + 1, 8) Dryden white noise for the whole record
    fault: np.ndarray  # (n_faults, 4) fault.pack_fault_schedule


class RunArrays(NamedTuple):
    """Initial state, options, step, command and integrator tableau of one run."""

    y0: np.ndarray  # state vector (layout above)
    z0: np.ndarray  # (8,) controller: 4 integrators, 4 actuator-model channels
    x_turb0: np.ndarray  # Dryden filter state
    opts: np.ndarray  # (N_LO,) LO_* layout
    dt: float  # s
    cmd: np.ndarray  # (6,) CMD_* layout
    rw: np.ndarray  # Rosenbrock-W tableau (integrators.rosw_tableau)
