"""The quasi-steady vehicle: every rotor at its steady inflow in still air, for the trim, the
controller's linearisation and the initial state.

Why apart: the controller design needs this model and nothing of the time loop; with it here
the former controller ↔ model import cycle (through ``QuasiSteadyVehicle``) is gone — the
controller imports this module, the loop imports the controller.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hexfdi.sim import rotor
from hexfdi.sim.airframe import fuselage_drag, pack_airframe
from hexfdi.sim.trim import QuasiSteadyLoads


@njit(cache=True)
def steady_rotor(omega, s, v_hub, x, rp, tab, loads, tgt, tol, max_iter):
    """Steady inflow by under-relaxed fixed point x ← x + ½(x_ss(x) − x) (physics-ref §2.2
    "Simplifications"); x is updated in place, loads are evaluated at the converged x.
    Returns the iteration count, or −1 if |x_ss − x| did not fall below tol (m/s)."""
    n = x.shape[0]
    for it in range(max_iter):
        rotor.rotor_steady_target(omega, s, v_hub, x, rp, tab, loads, tgt)
        err = 0.0
        for k in range(n):
            d = tgt[k] - x[k]
            err = max(err, abs(d))
            x[k] += 0.5 * d
        if err < tol:
            rotor.rotor_steady_target(omega, s, v_hub, x, rp, tab, loads, tgt)
            return it + 1
    return -1


@njit(cache=True)
def steady_vehicle(x12, omega6, hubs, spin, rp, tab, x_inflow6, loads6, tol, max_iter):
    """Every rotor at its steady inflow in still air (trim, linearisation, initial state)."""
    n_x = x_inflow6.shape[1]
    tgt = np.empty(n_x)
    vh = np.empty(3)
    worst = 0
    u, v, w, p, q, r = x12[6], x12[7], x12[8], x12[9], x12[10], x12[11]
    for i in range(hubs.shape[0]):
        rx, ry, rz = hubs[i, 0], hubs[i, 1], hubs[i, 2]
        vh[0] = u + q * rz - r * ry
        vh[1] = v + r * rx - p * rz
        vh[2] = w + p * ry - q * rx
        it = steady_rotor(omega6[i], spin[i], vh, x_inflow6[i], rp, tab, loads6[i], tgt, tol,
                          max_iter)
        if it < 0:
            return -1
        worst = max(worst, it)
    return worst


def rotor_tables(sim) -> tuple[np.ndarray, np.ndarray]:
    r = sim.rotor
    rp = rotor.pack_rotor_params(rotor.RotorParams.from_config(r, rho=sim.vehicle.rho))
    tab = rotor.build_rotor_tables(rp, inflow=r.inflow, n_radial=r.n_radial,
                                   n_azimuth=r.n_azimuth, n_harmonics=r.n_harmonics,
                                   max_power=r.max_power,
                                   inflow_form=r.inflow_form,
                                   vt_all_axisymmetric=bool(r.inflow_vt_axisymmetric))
    return rp, tab


def momentum_inflow_guess(sim, weight: float, n_x: int) -> np.ndarray:
    """Hover momentum inflow v_h = sqrt(T/2ρA) as the first state (v_m = √3·x_0, rotor.py),
    the weight shared by the vehicle's n_rotors."""
    n_r = int(sim.vehicle.n_rotors)
    T = weight * sim.vehicle.g / float(n_r)
    vh = math.sqrt(T / (2.0 * sim.vehicle.rho * math.pi * sim.rotor.radius**2))
    x = np.zeros((n_r, n_x))
    x[:, 0] = vh / math.sqrt(3.0)
    return x


class QuasiSteadyVehicle:
    """The BET/Peters–He vehicle with the inflow at its steady state and no wind (for trim and
    linearisation). ``loads`` warm-starts the inflow from the previous call."""

    def __init__(self, sim, weight: float, tol: float = 1e-12, max_iter: int = 400,
                 tables: tuple[np.ndarray, np.ndarray] | None = None):
        """``tables``: ``rotor_tables(sim)`` when the caller already has them (a batch builds
        them once per rotor configuration)."""
        self.sim = sim
        self.airframe = pack_airframe(sim.vehicle, sim.rotor, weight)
        self.rp, self.tab = rotor_tables(sim) if tables is None else tables
        self.n_x = int(rotor.n_inflow_states(self.tab))
        self.tol, self.max_iter = tol, max_iter
        self._x = momentum_inflow_guess(sim, weight, self.n_x)

    def loads(self, x12: np.ndarray, omega6: np.ndarray) -> QuasiSteadyLoads:
        af = self.airframe
        loads6 = np.zeros((af.n_rotors, rotor.N_LOADS))
        x_in = self._x.copy()
        it = steady_vehicle(np.asarray(x12, float), np.asarray(omega6, float), af.hubs, af.spin,
                            self.rp, self.tab, x_in, loads6, self.tol, self.max_iter)
        if it < 0:  # a poor warm start: retry from momentum theory
            x_in = momentum_inflow_guess(self.sim, af.mass, self.n_x)
            it = steady_vehicle(np.asarray(x12, float), np.asarray(omega6, float), af.hubs,
                                af.spin, self.rp, self.tab, x_in, loads6, self.tol,
                                10 * self.max_iter)
            if it < 0:
                raise RuntimeError(f"steady inflow did not converge at x12={np.round(x12, 4)}, "
                                   f"omega={np.round(omega6, 2)}")
        self._x = x_in
        return total_loads(x12, loads6, x_in.copy(), af)


def total_loads(x12, loads6, inflow, af) -> QuasiSteadyLoads:
    """Sum of the hub loads about the CG plus fuselage drag in still air."""
    drag = fuselage_drag(np.asarray(x12[6:9], float), af.params)
    F = loads6[:, :3].sum(axis=0) + drag
    M = (np.cross(af.hubs, loads6[:, :3]) + loads6[:, 3:6]).sum(axis=0)
    return QuasiSteadyLoads(F, M, loads6, inflow, drag)
