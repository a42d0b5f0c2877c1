"""Packing a scenario's ``SimConfig`` into the flat arrays of the time loop (``ModelPack``) and
running it.

Why a separate step: everything configurable — trim, controller schedule at the run's weight,
turbulence noise for the whole record, gust, faults, booms, integrator choice and sub-steps —
is resolved here once, in Python, so the njit loop (loop.py) sees only numbers; the sizes come
from the vehicle layout (layout.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hexfdi.config import ConfigError
from hexfdi.sim import atmosphere, boom, fault
from hexfdi.sim.controller import design_schedule
from hexfdi.sim.integrators import (
    N_JAC_DEFAULT,
    RW_S,
    inflow_stiffness,
    rk4_substeps,
    rosw_substeps,
    rosw_tableau,
    slow_stiffness,
)
from hexfdi.sim.loop import run_loop
from hexfdi.sim.quasi_steady import QuasiSteadyVehicle
from hexfdi.sim.state import (
    I_OMEGA,
    LO_ALPHA,
    LO_BLOCK_MEAN,
    LO_BOOM_THRUST,
    LO_FULL,
    LO_LIMIT,
    LO_METHOD,
    LO_N_BLOCK,
    LO_N_CTRL,
    LO_N_JAC,
    LO_N_STEPS,
    LO_N_SUB,
    LO_N_TURB,
    LO_TURB_HOLD,
    LO_TWO_WAY,
    LO_VEL_AIR,
    METHOD_RK4,
    METHOD_ROSW,
    N_LO,
    N_RB,
    BoomArrays,
    ControlArrays,
    Disturbances,
    RotorArrays,
    RunArrays,
    VehicleArrays,
    inflow_offset,
    n_outputs,
    output_columns,
    state_names,
)
from hexfdi.sim.trim import solve_trim


@dataclass(frozen=True)
class ModelPack:
    """Everything ``run_loop`` needs, as plain arrays (built once per scenario); ``groups()``
    hands them to the loop as the named groups of state.py."""

    y0: np.ndarray
    z0: np.ndarray
    x_turb0: np.ndarray
    noise: np.ndarray
    opts: np.ndarray
    dt: float
    cmd: np.ndarray
    ap: np.ndarray
    hubs: np.ndarray
    spin: np.ndarray
    mixer: np.ndarray
    mixer_pinv: np.ndarray
    rp: np.ndarray
    tab: np.ndarray
    n_x: int
    sched_speeds: np.ndarray
    sched_x: np.ndarray
    sched_c: np.ndarray
    sched_K: np.ndarray
    gust: np.ndarray
    turb: np.ndarray
    fault: np.ndarray
    boom_geom: np.ndarray
    boom_modal: np.ndarray
    boom_Phi: np.ndarray
    boom_Gam: np.ndarray
    n_records: int
    names: tuple
    lam_max: float  # 1/s, stiffness bound that set the sub-steps (inflow for rk4, slow for rosw)
    rw: np.ndarray  # Rosenbrock-W tableau (rosw_tableau), also passed (unused) for rk4
    method: str  # "rosw" (Rosenbrock-W, tableau sim.integrator.rosw_tableau) or "rk4"

    def groups(self) -> tuple:
        """(RunArrays, VehicleArrays, RotorArrays, ControlArrays, BoomArrays, Disturbances)."""
        return (RunArrays(self.y0, self.z0, self.x_turb0, self.opts, self.dt, self.cmd, self.rw),
                VehicleArrays(self.ap, self.hubs, self.spin, self.mixer, self.mixer_pinv),
                RotorArrays(self.rp, self.tab, self.n_x),
                ControlArrays(self.sched_speeds, self.sched_x, self.sched_c, self.sched_K),
                BoomArrays(self.boom_geom, self.boom_modal, self.boom_Phi, self.boom_Gam),
                Disturbances(self.gust, self.turb, self.noise, self.fault))

    @property
    def n_rotors(self) -> int:
        return int(self.hubs.shape[0])

    @property
    def output_columns(self) -> list[str]:
        return output_columns(self.n_rotors)


def _steps(key: str, ratio: float) -> int:
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ConfigError(f"{key} gives {ratio:.6g} integrator steps per period; it must be a "
                          "whole number ≥ 1 (choose it so that it divides 1/sim.integrator.dt)")
    return int(n)


METHODS = ("rosw", "rk4")


def _noise_grid(noise_dt, dt: float) -> tuple[int, int]:
    """(Dryden steps per hold, integrator steps per hold) of the turbulence grid: noise_dt
    divides dt (several Dryden steps per integrator step) or dt divides noise_dt (the turbulence
    held over several integrator steps); None: one Dryden step per integrator step."""
    if noise_dt is None:
        return 1, 1
    if float(noise_dt) <= dt:
        return _steps("sim.integrator.dt / sim.turbulence.noise_dt", dt / float(noise_dt)), 1
    return 1, _steps("sim.turbulence.noise_dt / sim.integrator.dt", float(noise_dt) / dt)


def pack_model(sim, scenario_id: str = "adhoc", schedule=None, trim=None, method=None,
               n_sub=None, n_jac: int = N_JAC_DEFAULT, tableau=None,
               tables=None, booms=None) -> ModelPack:
    """Pack a ``SimConfig`` into arrays: initial trim state, controller schedule at the run's
    weight, turbulence noise for the whole record, gust, faults and booms.

    method: "rosw" (Rosenbrock-W ``tableau``, inflow linearly implicit) or "rk4" (explicit, the
    reference); None reads sim.integrator.method. n_sub: sub-steps per dt (None: the automatic
    stability bound, ``rk4_substeps`` / ``rosw_substeps``). n_jac: steps between inflow-Jacobian
    refreshes (rosw). tableau: the Rosenbrock-W method (``ROSW_METHODS``); None reads
    sim.integrator.rosw_tableau. tables: ``quasi_steady.rotor_tables(sim)`` when the caller
    already has them (the batch reuses them across scenarios); booms: ``boom.pack_boom`` of
    sim's booms at this step, likewise (its Ritz modes and exact discretisation are about
    18 ms a record)."""
    dt = float(sim.integrator.dt)
    n_steps = _steps("sim.duration / sim.integrator.dt", sim.duration / dt)
    n_ctrl = _steps("sim.controller.rate", 1.0 / (sim.controller.rate * dt))
    n_block = _steps("sim.sensors.fs", 1.0 / (sim.sensors.fs * dt))
    if n_steps % n_block:
        raise ConfigError(f"sim.duration = {sim.duration:g} s is not a whole number of output "
                          f"samples at sim.sensors.fs = {sim.sensors.fs:g} Hz")
    weight = float(sim.flight.weight)
    qs = QuasiSteadyVehicle(sim, weight, tables=tables)
    af = qs.airframe
    if schedule is None:
        schedule = design_schedule(sim)
    arrays = schedule.at_weight(weight)
    if trim is None:
        trim = solve_trim(qs, float(sim.flight.speed), float(sim.flight.heading))
    n_x = qs.n_x
    layout = af.layout
    n_r = layout.n_rotors
    i_in = inflow_offset(n_r)
    n_rk = i_in + n_r * n_x
    y0 = np.zeros(n_rk + boom.n_boom_states(layout.n_booms))
    y0[:N_RB] = trim.x12
    y0[2] = -float(sim.flight.altitude)
    y0[I_OMEGA:i_in] = trim.omega
    y0[i_in:n_rk] = trim.loads.inflow.ravel()
    if booms is None:
        booms = boom.pack_boom(boom.BoomParams.from_config(sim.boom, sim.vehicle), dt, layout)
    elif booms.dt != dt or booms.geom.shape[0] != layout.n_booms:
        raise ValueError(f"booms: packed for dt = {booms.dt:g} s and {booms.geom.shape[0]} "
                         f"booms, the run has dt = {dt:g} s and {layout.n_booms}")
    bpk = booms
    # booms at their static deflection under the trim loads (no start-up transient)
    f_cg = trim.loads.force_b / af.mass
    Q0 = np.zeros(boom.N_DM * layout.n_booms)
    loads0 = np.ascontiguousarray(trim.loads.rotor_loads)
    thrust_only = sim.boom.tip_loads == "thrust"  # the config always carries it (H5: default)
    if thrust_only:
        loads0 = np.ascontiguousarray(np.where(np.arange(loads0.shape[1]) == 2, loads0, 0.0))
    boom.boom_generalised_forces(loads0, f_cg, np.zeros(3),
                                 np.zeros(3), bpk.geom, bpk.modal, Q0)
    y0[n_rk:] = boom.initial_state(Q0, bpk.modal)

    tp_params = atmosphere.TurbulenceParams.from_config(sim.turbulence)
    turb = atmosphere.pack_turbulence(tp_params)
    n_turb, n_hold = _noise_grid(sim.turbulence.noise_dt, dt)
    noise = atmosphere.turbulence_noise(int(sim.seed), scenario_id,
                                        n_steps // n_hold * n_turb)
    x_turb0 = np.zeros(atmosphere.N_TURB_STATES)
    atmosphere.dryden_init(turb, noise[0], x_turb0)
    gust = atmosphere.pack_gust(atmosphere.GustParams.from_config(sim.gust))
    faults = fault.pack_fault_schedule(fault.FaultSchedule.from_config(sim.fault), n_r)

    fl = sim.flight
    u1 = fl.speed if fl.speed_final is None else fl.speed_final
    t_change = fl.speed_change_time if fl.speed_final is not None else math.inf
    cmd = np.array([fl.speed, u1, t_change, 0.0, -fl.altitude, fl.heading], float)
    opts = np.zeros(N_LO)
    opts[LO_N_STEPS] = n_steps
    opts[LO_N_CTRL] = n_ctrl
    opts[LO_N_TURB] = n_turb
    opts[LO_TURB_HOLD] = n_hold
    opts[LO_N_BLOCK] = n_block
    opts[LO_BLOCK_MEAN] = 1.0 if sim.sensors.anti_alias == "block_mean" else 0.0
    opts[LO_FULL] = 1.0 if sim.sensors.full_rate else 0.0
    opts[LO_TWO_WAY] = 1.0 if sim.boom.coupling == "two_way" else 0.0
    opts[LO_LIMIT] = sim.integrator.divergence_limit
    opts[LO_ALPHA] = 1.0 - math.exp(-n_ctrl * dt / sim.rotor.tau_motor)
    method = str(sim.integrator.method if method is None else method)
    if method not in METHODS:
        raise ConfigError(f"sim.integrator.method = {method!r}: allowed values are {METHODS}")
    if int(n_jac) < 1:
        raise ConfigError(f"n_jac = {n_jac}: the inflow Jacobian refresh period must be ≥ 1 step")
    if tableau is None:
        tableau = str(sim.integrator.rosw_tableau)
    rw = rosw_tableau(tableau)
    if method == "rk4":
        lam_max = max(inflow_stiffness(qs, trim, sim.rotor.omega_max), 1.0 / sim.rotor.tau_motor)
        auto_sub = rk4_substeps(dt, lam_max)
    else:
        lam_max = slow_stiffness(qs, trim, sim.rotor.tau_motor)
        auto_sub = rosw_substeps(dt, lam_max, tableau)
    opts[LO_N_SUB] = auto_sub if n_sub is None else int(n_sub)
    opts[LO_METHOD] = METHOD_RK4 if method == "rk4" else METHOD_ROSW
    opts[LO_N_JAC] = int(n_jac)
    opts[LO_BOOM_THRUST] = 1.0 if thrust_only else 0.0
    opts[LO_VEL_AIR] = 1.0 if sim.controller.velocity_reference == "air" else 0.0
    # the controller's actuator model starts at the trim channel speeds (no start-up transient)
    z0 = np.concatenate([np.zeros(4), trim.controls])
    return ModelPack(
        y0=y0, z0=z0, x_turb0=x_turb0, noise=noise, opts=opts, dt=dt, cmd=cmd,
        ap=af.params, hubs=np.ascontiguousarray(af.hubs), spin=af.spin,
        mixer=np.ascontiguousarray(af.mixer),
        mixer_pinv=np.ascontiguousarray(np.linalg.pinv(af.mixer)), rp=qs.rp, tab=qs.tab, n_x=n_x,
        sched_speeds=arrays.speeds, sched_x=arrays.x_trim, sched_c=arrays.c_trim,
        sched_K=arrays.K, gust=gust, turb=turb, fault=np.ascontiguousarray(faults),
        boom_geom=bpk.geom, boom_modal=bpk.modal, boom_Phi=bpk.Phi, boom_Gam=bpk.Gam,
        n_records=n_steps // n_block, names=tuple(state_names(n_x, n_r)), lam_max=lam_max,
        rw=rw, method=method,
    )


def run_pack(mp: ModelPack):
    """Run ``loop.run_loop`` on a pack: (record (n_records, n_out), full (n+1, n_out) or None,
    (code, step, index, value)); n_out = ``n_outputs(mp.n_rotors)``."""
    rec, full, status, _ = run_pack_stats(mp)
    return rec, full, status


def rhs_evaluations(mp: ModelPack) -> int:
    """Vehicle RHS (all-rotor BET) evaluations of one run: per step n_sub·s for Rosenbrock-W
    (s stages), 4·n_sub for RK4, plus the output sample at the final time."""
    n_steps = int(mp.opts[LO_N_STEPS])
    n_sub = int(mp.opts[LO_N_SUB])
    per = n_sub * (int(mp.rw[RW_S]) if mp.method == "rosw" else 4)
    return n_steps * per + 1


def run_pack_stats(mp: ModelPack):
    """``run_pack`` plus the number of inflow-Jacobian refreshes (Rosenbrock-W)."""
    n_steps = int(mp.opts[LO_N_STEPS])
    n_out = n_outputs(mp.n_rotors)
    rec = np.zeros((mp.n_records, n_out))
    full = np.zeros((n_steps + 1, n_out) if mp.opts[LO_FULL] > 0.5 else (1, n_out))
    stats = np.zeros(2)
    status = run_loop(*mp.groups(), rec, full, stats)
    return rec, (full if mp.opts[LO_FULL] > 0.5 else None), status, int(stats[0])
