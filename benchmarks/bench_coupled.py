"""Real-time factor of the coupled simulator on a 50 s scenario: severe turbulence and a rotor fault.

Run: python benchmarks/bench_coupled.py [--duration 50] [--repeats 2]   (prints; never asserts)

Scenario: 6 m/s, 3 kg, severe Dryden turbulence, 50 % rotor 1 degradation at 2 s (a training-grid
row of mission.md §2). The booms cannot be removed from the model (their states are part of the
state vector), so the two variants are ``sim.boom.coupling = two_way`` (default: flexible hub
reaction fed back) and ``one_way`` (booms driven, no feedback). The time loop (``run_pack``) is
timed apart from the packing (trim, controller schedule from its cache, turbulence noise) and
the sensor post-processing, and after one warm-up run so numba compilation is excluded.
"""

from __future__ import annotations

import argparse
import resource
import time

from hexfdi.config import compose, sim_params
from hexfdi.sim import pack, state
from hexfdi.sim.simulate import simulate_detailed


def scenario(duration: float, coupling: str) -> list[str]:
    return ["sim.flight.speed=6", "sim.flight.weight=3", f"sim.duration={duration:g}",
            "sim/turbulence=severe", "sim/fault=rotor", "sim.fault.rotor=1",
            "sim.fault.degradation=0.5", "sim.fault.onset=2", f"sim.boom.coupling={coupling}"]


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: kB


def bench(duration: float, coupling: str, repeats: int) -> dict:
    cfg = compose(scenario(duration, coupling))
    sim = sim_params(cfg)
    simulate_detailed(compose(scenario(2.0, coupling)))  # warm-up: compile / load caches
    t0 = time.perf_counter()
    mp = pack.pack_model(sim, "bench")
    t_pack = time.perf_counter() - t0
    loop = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        _, _, status = pack.run_pack(mp)
        loop.append(time.perf_counter() - t0)
        if status[0] != 0:
            raise RuntimeError(f"{coupling}: diverged at step {status[1]}")
    t0 = time.perf_counter()
    simulate_detailed(cfg)
    t_total = time.perf_counter() - t0
    dt = float(sim.integrator.dt)
    n_sub = int(mp.opts[state.LO_N_SUB])
    return dict(coupling=coupling, dt=dt, n_sub=n_sub, h=dt / n_sub, lam=mp.lam_max,
                loop=min(loop), pack=t_pack, total=t_total, rtf_loop=duration / min(loop),
                rtf_total=duration / t_total, us_step=min(loop) / (duration / dt) * 1e6)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=50.0)
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    print(f"scenario: {' '.join(scenario(args.duration, '<coupling>'))}")
    for coupling in ("two_way", "one_way"):
        r = bench(args.duration, coupling, args.repeats)
        print(f"{r['coupling']:8s} dt = {r['dt'] * 1e3:.3g} ms, RK4 sub-steps {r['n_sub']} "
              f"(h = {r['h'] * 1e3:.3g} ms, inflow |λ|max = {r['lam']:.0f} 1/s) | loop "
              f"{r['loop']:.2f} s = {r['us_step']:.1f} µs/step, RTF {r['rtf_loop']:.1f} | pack "
              f"{r['pack']:.2f} s | simulate() {r['total']:.2f} s, RTF {r['rtf_total']:.1f}")
    print(f"peak RSS {peak_rss_mb():.0f} MB")


if __name__ == "__main__":
    main()
