"""Cost of the 6-boom model per global step, and its step-size accuracy figures.

Run: python benchmarks/bench_boom.py   (prints; never asserts)
"""

from __future__ import annotations

import hexfdi  # noqa: F401  first: its numba/BLAS settings precede numpy, numba

# isort: split
import time

import numpy as np
from numba import njit

from hexfdi.config import SimConfig
from hexfdi.sim.boom import (
    BoomParams,
    boom_accel,
    boom_generalised_forces,
    boom_step,
    hub_reaction,
    initial_state,
    pack_boom,
    root_strain,
    tip_kinematics,
    tip_specific_force,
)

DT = 2e-3  # s, conf/sim/integrator/rk4.yaml


@njit(cache=True)
def _chain(n, x, loads, f_cg, om, omd, geom, modal, Phi, Gam):
    """One coupled-model step's boom work, n times: forces, step, strain, tip, hub reaction."""
    Q = np.zeros(24)
    a = np.zeros(24)
    eo = np.zeros(6)
    ei = np.zeros(6)
    disp = np.zeros((6, 3))
    vel = np.zeros((6, 3))
    tip = np.zeros((6, 3))
    F = np.zeros(3)
    M = np.zeros(3)
    acc = 0.0
    for j in range(n):
        loads[0, 2] = -5.0 - 1e-3 * (j % 7)  # keep the work data-dependent
        boom_generalised_forces(loads, f_cg, om, omd, geom, modal, Q)
        boom_step(x, Q, Phi, Gam, x)
        boom_accel(x, Q, modal, a)
        root_strain(x, modal, eo, ei)
        tip_kinematics(x, geom, modal, disp, vel)
        tip_specific_force(x, a, f_cg, om, omd, geom, modal, tip)
        hub_reaction(x, a, loads, f_cg, om, omd, geom, modal, F, M)
        acc += eo[0] + tip[0, 2] + M[1]
    return acc


@njit(cache=True)
def _step_only(n, x, Q, Phi, Gam):
    for _ in range(n):
        boom_step(x, Q, Phi, Gam, x)
    return x[0]


def _best(fn, repeat=5):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _loads_at(t, phases):
    """Turbulence-like loads: hover thrust 5 N ± 20 % with content 0.5–5 Hz, base motion."""
    beta = np.arange(6) * np.pi / 3
    fr = np.array([0.5, 1.3, 2.9, 5.0])
    s = np.sin(2 * np.pi * fr * t + phases[:4]).sum() / 4
    c = np.cos(2 * np.pi * fr * t + phases[4:]).sum() / 4
    loads = np.zeros((6, 8))
    loads[:, 2] = -5.0 * (1 + 0.2 * s * np.cos(beta + c))
    loads[:, 0] = 0.3 * c
    loads[:, 5] = 0.08 * np.array([1, -1, 1, -1, 1, -1]) * (1 + 0.2 * c)
    return (loads, np.array([s, c, -9.81 * (1 + 0.2 * s)]), np.array([0.5 * c, 0.5 * s, 0.3 * c]),
            np.array([15 * s, 15 * c, 5 * s]))


def _strain_run(dt, mode, T_end=2.0):
    pk = pack_boom(BoomParams.from_config(SimConfig().boom, SimConfig().vehicle), dt)
    phases = np.random.default_rng(3).uniform(0, 2 * np.pi, 8)
    n = round(T_end / dt)
    Qs = np.zeros((3, 24))
    Q = np.zeros(24)
    eps = np.zeros((n, 6))
    ei = np.zeros(6)
    x = None
    for j in range(n):
        t = j * dt
        ts = (t, t + dt / 2, t + dt) if mode == "mean" else (t,)
        for i, tt in enumerate(ts):
            boom_generalised_forces(*_loads_at(tt, phases), pk.geom, pk.modal, Qs[i])
        Q[:] = (Qs[0] + 4 * Qs[1] + Qs[2]) / 6 if mode == "mean" else Qs[0]
        if x is None:
            x = initial_state(Q, pk.modal)
        boom_step(x, Q, pk.Phi, pk.Gam, x)
        root_strain(x, pk.modal, eps[j], ei)
    return eps


def accuracy() -> None:
    for mode, label in (("start", "loads held from the step start"),
                        ("mean", "loads = Simpson/RK4-stage mean over the step")):
        e1 = _strain_run(DT, mode)
        e2 = _strain_run(DT / 2, mode)[1::2]
        d = np.max(np.abs(e1 - e2)) / np.max(np.abs(e2))
        print(f"dt = {DT * 1e3:g} ms vs {DT * 500:g} ms, {label}: max root-strain difference "
              f"{d * 100:.3f} % of the signal")


def main() -> None:
    pk = pack_boom(BoomParams.from_config(SimConfig().boom, SimConfig().vehicle), DT)
    loads = np.zeros((6, 8))
    loads[:, 2] = -5.0
    f_cg = np.array([0.1, -0.2, -9.81])
    om, omd = np.array([0.1, 0.2, 0.05]), np.array([1.0, -2.0, 0.5])
    Q = np.zeros(24)
    boom_generalised_forces(loads, f_cg, om, omd, pk.geom, pk.modal, Q)
    x = initial_state(Q, pk.modal)
    n = 200_000
    _chain(10, x.copy(), loads, f_cg, om, omd, pk.geom, pk.modal, pk.Phi, pk.Gam)  # compile
    _step_only(10, x.copy(), Q, pk.Phi, pk.Gam)
    t_chain = _best(lambda: _chain(n, x.copy(), loads, f_cg, om, omd, pk.geom, pk.modal,
                                   pk.Phi, pk.Gam)) / n
    t_step = _best(lambda: _step_only(n, x.copy(), Q, pk.Phi, pk.Gam)) / n
    # Python-level call overhead (if the coupled step were driven from Python)
    m = 20_000
    xs = x.copy()

    def py_loop():
        for _ in range(m):
            boom_generalised_forces(loads, f_cg, om, omd, pk.geom, pk.modal, Q)
            boom_step(xs, Q, pk.Phi, pk.Gam, xs)

    t_py = _best(py_loop, 3) / m
    print(f"boom_step, 6 booms (48 states), inside njit:      {t_step * 1e6:8.3f} µs/step")
    print("full boom chain per step (forces, step, strain,")
    print(f"  tip accelerometers, hub reaction), inside njit: {t_chain * 1e6:8.3f} µs/step")
    print(f"forces + step called from Python:                 {t_py * 1e6:8.3f} µs/step")
    print(f"boom share of the real-time budget at dt = {DT * 1e3:g} ms: "
          f"{t_chain / DT * 100:.3f} % (boom-only real-time factor {DT / t_chain:,.0f}×)")
    accuracy()


if __name__ == "__main__":
    main()
