"""Cost of one 6-rotor load + inflow-derivative evaluation (the simulator's hot path).

Run: python benchmarks/bench_rotor.py  → prints CPU µs per 6-rotor call (from an njit loop, as
the coupled model calls it, and from Python) of ``rotors_step`` and of ``rotors_step_jac`` (plus
the analytic inflow Jacobian the Rosenbrock-W integrator refreshes) for Peters–He 3×4 and
Pitt–Peters at the default quadrature and at others, with the error of the thrust, torque and
hub moment against a dense 24×48 quadrature at 8 m/s forward flight (steady inflow of each grid).
"""

from __future__ import annotations

import hexfdi  # noqa: F401  first: its numba/BLAS settings precede numpy, numba

# isort: split
import math
import time

import numpy as np
from numba import njit

from hexfdi.config import SimConfig
from hexfdi.sim.rotor import (
    N_LOADS,
    RotorParams,
    build_rotor_tables,
    n_inflow_states,
    pack_rotor_params,
    rotor_loads,
    rotors_step,
    rotors_step_jac,
    steady_inflow,
)


@njit
def _loop(n, omega, s, v, x, rp, tab, loads, dx):
    for _ in range(n):
        rotors_step(omega, s, v, x, rp, tab, loads, dx)


@njit
def _loop_jac(n, omega, s, v, x, rp, tab, loads, dx, J):
    for _ in range(n):
        rotors_step_jac(omega, s, v, x, rp, tab, loads, dx, J)


def _best(f, n, repeat=5):
    best = math.inf
    for _ in range(repeat):
        t0 = time.process_time()
        f(n)
        best = min(best, (time.process_time() - t0) / n)
    return best * 1e6


def bench(inflow: str, n_radial: int, n_azimuth: int, n_calls: int = 20000):
    rp = pack_rotor_params(RotorParams.from_config(SimConfig().rotor, SimConfig().vehicle.rho))
    tab = build_rotor_tables(rp, inflow=inflow, n_radial=n_radial, n_azimuth=n_azimuth)
    n_x = n_inflow_states(tab)
    omega = np.full(6, 5790.0 * 2 * math.pi / 60)
    s = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    beta = np.deg2rad(60.0 * np.arange(6))
    v = np.zeros((6, 3))
    v[:, 0] = 8.0 + 0.3 * np.sin(beta)  # forward flight, slightly different per hub
    v[:, 1] = 0.3 * np.cos(beta)
    v[:, 2] = -0.3
    x = np.concatenate([steady_inflow(omega[i], s[i], v[i], rp, tab) for i in range(6)])
    loads = np.zeros((6, N_LOADS))
    dx = np.zeros(6 * n_x)
    J = np.zeros((6, n_x, n_x))
    _loop(1, omega, s, v, x, rp, tab, loads, dx)
    _loop_jac(1, omega, s, v, x, rp, tab, loads, dx, J)
    us = _best(lambda n: _loop(n, omega, s, v, x, rp, tab, loads, dx), n_calls)
    us_jac = _best(lambda n: _loop_jac(n, omega, s, v, x, rp, tab, loads, dx, J), n_calls // 4)

    def py(n):
        for _ in range(n):
            rotors_step(omega, s, v, x, rp, tab, loads, dx)

    us_py = _best(py, n_calls // 10)
    return us, us_jac, us_py, rp, tab


def load_errors(rp, tab, tab_ref):
    om = 5790.0 * 2 * math.pi / 60
    v = np.array([8.0, 0.0, -0.3])
    ref, _ = rotor_loads(om, 1.0, v, steady_inflow(om, 1.0, v, rp, tab_ref), rp, tab_ref)
    got, _ = rotor_loads(om, 1.0, v, steady_inflow(om, 1.0, v, rp, tab), rp, tab)
    dT = abs(got[6] / ref[6] - 1.0)
    dQ = abs(got[7] / ref[7] - 1.0)
    dM = math.hypot(got[3] - ref[3], got[4] - ref[4]) / math.hypot(ref[3], ref[4])
    return dT, dQ, dM


def main() -> None:
    rp = pack_rotor_params(RotorParams.from_config(SimConfig().rotor, SimConfig().vehicle.rho))
    tab_ref = build_rotor_tables(rp, n_radial=24, n_azimuth=48)
    cases = [("peters_he", 8, 12), ("peters_he", 8, 8), ("peters_he", 6, 8), ("peters_he", 10, 16),
             ("pitt_peters", 8, 12)]
    for inflow, nr, npsi in cases:
        us, us_jac, us_py, rp, tab = bench(inflow, nr, npsi)
        line = (f"{inflow:12s} n_radial={nr:2d} n_azimuth={npsi:2d}: {us:6.2f} µs per 6-rotor "
                f"call from njit ({us_py:.2f} µs from Python), with the inflow Jacobian "
                f"{us_jac:6.2f} µs")
        if inflow == "peters_he":
            dT, dQ, dM = load_errors(rp, tab, tab_ref)
            line += f"; vs 24×48: T {100 * dT:.3f} %, Q {100 * dQ:.3f} %, hub moment {100 * dM:.2f} %"
        print(line)


if __name__ == "__main__":
    main()
