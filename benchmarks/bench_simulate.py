"""Benchmark of the coupled simulator: real-time factor, compile time, memory, cost split.

    python benchmarks/bench_simulate.py [--runs 3] [--no-cold] [--no-rk4]

Figures: (1) cold first-call time in a fresh process with an empty numba cache (compile +
controller design), then warm (numba cache + disk design cache); (2) a 50 s scenario (6 m/s,
3 kg, severe turbulence, booms two-way): time loop alone for the Rosenbrock-W integrator with
the tableau integrators.ROSW_DEFAULT (ros34pw2, the functions' default) and with the other one
(ros3pw), and for the explicit RK4 with its automatic stability sub-steps (the previous method),
all at the reference numerics (sim/numerics=reference: 2 ms, 8 × 12 points; the default
numerics, ROS3Pw at 4 ms with 8 × 8, are timed by benchmarks/bench_profile.py),
median of --runs runs, as CPU time of this process (what an idle core gives) and wall time (what
this possibly shared machine gave); simulate() in total (packing, noise, DataFrame); peak RSS;
(3) the cost split per 2 ms step of each tableau: 6-rotor BET + Peters–He calls,
inflow-Jacobian refreshes, booms and the rest of the loop.
"""

from __future__ import annotations

import hexfdi  # noqa: F401  first: its numba/BLAS settings precede numpy, numba

# isort: split
import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from numba import njit

from hexfdi.sim import boom, dynamics, integrators, pack, rotor, state
from hexfdi.sim.airframe import mix

SNIPPET = ("import time; t=time.perf_counter(); from hexfdi.config import compose; "
           "from hexfdi.sim.simulate import simulate; simulate(compose(['sim.duration=0.2'])); "
           "print(time.perf_counter()-t)")
DURATION = 50.0


def first_call(env_extra: dict) -> float:
    env = dict(os.environ, **env_extra)
    out = subprocess.run([sys.executable, "-c", SNIPPET], env=env, capture_output=True,
                         text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def timed(f, runs: int):
    """(median CPU s, median wall s, last result) over ``runs`` calls."""
    cpu, wall, res = [], [], None
    for _ in range(runs):
        c, w = time.process_time(), time.perf_counter()
        res = f()
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - w)
    return statistics.median(cpu), statistics.median(wall), res


def per_call(f, n: int) -> float:
    """CPU seconds per call of an njit loop f(n) (after a warm-up call)."""
    f(1)
    best = np.inf
    for _ in range(3):
        c = time.process_time()
        f(n)
        best = min(best, (time.process_time() - c) / n)
    return best


@njit
def _mix_loop(n, c4, mixer, omin, omax, out):
    for _ in range(n):
        mix(c4, mixer, omin, omax, out)


@njit
def _rot_loop(n, om, spin, vh, xin, rp, tab, L, dx):
    for _ in range(n):
        rotor.rotors_step(om, spin, vh, xin, rp, tab, L, dx)


@njit
def _rot_jac_loop(n, om, spin, vh, xin, rp, tab, L, dx, J):
    for _ in range(n):
        rotor.rotors_step_jac(om, spin, vh, xin, rp, tab, L, dx, J)


@njit
def _rhs_loop(n, y, J, veh, rot, om, failed, turb_hub, turb_cg, gust, tip_vel, corr_F, corr_M,
              dy, L, fm, w_vhub, w_om):
    for _ in range(n):
        dynamics.vehicle_rhs(0.0, y, veh, rot, om, failed, turb_hub, turb_cg, gust, tip_vel, corr_F,
                          corr_M, dy, L, fm, w_vhub, w_om, False, J)


@njit
def _boom_loop(n, L, f, z3, geom, modal, Phi, Gam, xb, Q, Q2):
    """The boom kernels of one two-way step (loop.run_loop): forces twice, accelerations, hub
    reaction, tip kinematics, exact step, root strain and tip specific force."""
    F = np.zeros(3)
    M = np.zeros(3)
    d = np.zeros((6, 3))
    v = np.zeros((6, 3))
    tip = np.zeros((6, 3))
    eo = np.zeros(6)
    ei = np.zeros(6)
    z24 = np.zeros(24)
    for _ in range(n):
        boom.boom_generalised_forces(L, f, z3, z3, geom, modal, Q)
        boom.boom_accel(xb, Q, modal, Q2)
        boom.hub_reaction(xb, z24, L, f, z3, z3, geom, modal, F, M)
        boom.tip_kinematics(xb, geom, modal, d, v)
        boom.root_strain(xb, modal, eo, ei)
        boom.tip_specific_force(xb, Q2, f, z3, z3, geom, modal, tip)
        boom.boom_generalised_forces(L, f, z3, z3, geom, modal, Q)
        boom.boom_step(xb, Q, Phi, Gam, xb)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--no-cold", action="store_true", help="skip the fresh-process compile timing")
    ap.add_argument("--no-rk4", action="store_true", help="skip the explicit-RK4 comparison")
    args = ap.parse_args()

    if not args.no_cold:
        with tempfile.TemporaryDirectory() as numba_dir, tempfile.TemporaryDirectory() as cache:
            cold = first_call({"NUMBA_CACHE_DIR": numba_dir, "HEXFDI_CACHE": cache})
            warm = first_call({"NUMBA_CACHE_DIR": numba_dir, "HEXFDI_CACHE": cache})
        print(f"first call, cold (compile + controller design): {cold:6.1f} s")
        print(f"first call, warm (numba cache + design cache):  {warm:6.1f} s")

    from hexfdi.config import compose, sim_params
    from hexfdi.sim.simulate import simulate

    cfg = compose(["sim/numerics=reference", f"sim.duration={DURATION:g}", "sim/turbulence=severe"])
    sim = sim_params(cfg)
    # Rosenbrock-W with the default tableau first (peak RSS), then the other tableau, then RK4
    others = [t for t in ("ros34pw2", "ros3pw") if t != integrators.ROSW_DEFAULT]
    methods = [("rosw", integrators.ROSW_DEFAULT)] + [("rosw", t) for t in others]
    methods += [] if args.no_rk4 else [("rk4", integrators.ROSW_DEFAULT)]
    loop_cpu = {}
    for method, tableau in methods:
        key = tableau if method == "rosw" else "rk4"
        mp = pack.pack_model(sim, "bench", method=method, tableau=tableau)
        pack.run_pack(pack.pack_model(sim_params(compose(["sim/numerics=reference",
                                                          "sim.duration=0.1"])), "warm",
                                        method=method, tableau=tableau))
        cpu, wall, (_, _, status, n_jac) = timed(lambda mp=mp: pack.run_pack_stats(mp),
                                                  args.runs)
        assert status[0] == 0, status
        loop_cpu[key] = (cpu, mp, n_jac)
        if key == integrators.ROSW_DEFAULT:  # before anything else is compiled or run in this process
            rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        n_sub = int(mp.opts[state.LO_N_SUB])
        what = (f"Rosenbrock-W {tableau}, {n_sub} step(s) per dt, {n_jac} Jacobian "
                f"refreshes" if method == "rosw" else
                f"explicit RK4, {n_sub} sub-steps (inflow |λ|max = {mp.lam_max:.0f} 1/s)")
        print(f"{DURATION:g} s scenario (6 m/s, 3 kg, severe turbulence, booms "
              f"{sim.boom.coupling}), dt = {mp.dt * 1e3:g} ms, {what}:")
        print(f"  time loop alone, median of {args.runs}: CPU {cpu:6.2f} s -> RTF "
              f"{DURATION / cpu:6.1f}x | wall {wall:6.2f} s -> RTF {DURATION / wall:6.1f}x")
    print(f"peak RSS after packing and running the Rosenbrock-W scenario: {rss:.0f} MB")
    cpu_p, _, _ = timed(lambda: pack.pack_model(sim, "bench", method="rosw"), 1)
    cpu, wall, _ = timed(lambda: simulate(cfg, "bench"), 1)
    print(f"pack_model (trim, tables, noise, stiffness bound): CPU {cpu_p:5.2f} s per scenario")
    print(f"simulate() total (integrator from the config: {sim.integrator.method} "
          f"{sim.integrator.rosw_tableau}): CPU "
          f"{cpu:6.2f} s -> RTF {DURATION / cpu:5.1f}x | wall {wall:6.2f} s")

    # ---- cost split per 2 ms step (Rosenbrock-W, each tableau) -----------------------------
    mp = loop_cpu[integrators.ROSW_DEFAULT][1]
    y = mp.y0.copy()
    n_rk = state.inflow_offset(mp.n_rotors) + mp.n_rotors * mp.n_x
    om = y[12:18].copy()
    vh = np.tile([6.0, 0.0, -0.2], (6, 1))
    xin = y[18:n_rk].copy()
    L = np.zeros((6, rotor.N_LOADS))
    dx = np.zeros(6 * mp.n_x)
    J = np.zeros((6, mp.n_x, mp.n_x))
    rp, tab, spin = mp.rp, mp.tab, mp.spin
    dy = np.zeros(n_rk)
    fm = np.zeros(6)
    _, veh, rota, *_ = mp.groups()
    rhs_args = (veh, rota, om, np.zeros(6, np.bool_), np.zeros((6, 3)), np.zeros(6), mp.gust,
                np.zeros((6, 3)), np.zeros(3), np.zeros(3), dy, L, fm, np.zeros((6, 3)),
                np.zeros(6))
    xb = y[n_rk:].copy()
    boom_args = (L, np.array([0.0, 0.0, -9.81]), np.zeros(3), mp.boom_geom, mp.boom_modal,
                 mp.boom_Phi, mp.boom_Gam, xb, np.zeros(24), np.zeros(24))
    rot = lambda n: _rot_loop(n, om, spin, vh, xin, rp, tab, L, dx)  # noqa: E731
    rot_jac = lambda n: _rot_jac_loop(n, om, spin, vh, xin, rp, tab, L, dx, J)  # noqa: E731
    rhs = lambda n: _rhs_loop(n, y, J, *rhs_args)  # noqa: E731
    booms = lambda n: _boom_loop(n, *boom_args)  # noqa: E731
    t_rot = per_call(rot, 20000)
    t_jac = per_call(rot_jac, 5000) - t_rot
    t_rhs = per_call(rhs, 20000)
    t_boom = per_call(booms, 20000)
    for tableau in [integrators.ROSW_DEFAULT] + others:
        cpu_loop, mp, n_jac = loop_cpu[tableau]
        n_steps = int(mp.opts[state.LO_N_STEPS])
        n_rhs = pack.rhs_evaluations(mp)
        per_step = cpu_loop / n_steps
        parts = {
            "6-rotor BET + Peters–He calls": n_rhs * t_rot / n_steps,
            "rest of the vehicle RHS": n_rhs * (t_rhs - t_rot) / n_steps,
            "inflow Jacobian refreshes": n_jac * t_jac / n_steps,
            "boom kernels (two-way step, strain, tip accel.)": t_boom,
        }
        parts["rest (stages, (I/hγ − J)⁻¹ products, outputs, controller, Dryden)"] = (
            per_step - sum(parts.values()))
        print(f"cost per 2 ms step, {tableau} (CPU): {per_step * 1e6:6.1f} us = "
              f"{n_rhs / n_steps:.0f} RHS evaluations x {t_rhs * 1e6:.1f} us (6-rotor kernel "
              f"{t_rot * 1e6:.1f} us) + {n_jac / n_steps:.2f} Jacobian refreshes x "
              f"{t_jac * 1e6:.1f} us + ...")
        for k, v in parts.items():
            print(f"  {k:58s} {v * 1e6:6.1f} us  ({100 * v / per_step:4.1f} %)")
    # the mixer runs once per control step (500 Hz = every step); clipping is the rare case
    c_trim = mp.mixer_pinv @ y[12:18]
    out6 = np.empty(6)
    t_mix = per_call(lambda n: _mix_loop(n, c_trim, mp.mixer, 0.0, 940.0, out6), 200000)
    c_clip = c_trim + np.array([0.0, 0.0, -400.0, 0.0])  # a pitch demand that clips two rotors
    t_clip = per_call(lambda n: _mix_loop(n, c_clip, mp.mixer, 0.0, 940.0, out6), 200000)
    print(f"mixer per control step: {t_mix * 1e6:.2f} us (no rotor clipped), "
          f"{t_clip * 1e6:.2f} us (re-allocation after clipping)")
    cpu_loop = loop_cpu[integrators.ROSW_DEFAULT][0]
    if "rk4" in loop_cpu:
        print(f"speed-up of the time loop over explicit RK4: "
              f"{loop_cpu['rk4'][0] / cpu_loop:.2f}x (CPU)")


if __name__ == "__main__":
    main()
