"""What each cheaper numerical setting costs in accuracy and saves in time, against the reference
integrator.

    python benchmarks/bench_numerics.py [--ids ID,ID,...] [--grid table1] [--runs 1]
                                        [--variants NAME,NAME,...]

The reference is the explicit RK4 of conf/sim/integrator/rk4.yaml at dt = 2 ms with its automatic
stability sub-steps, 8 × 12 blade-element points, the controller at 500 Hz. Each variant in
VARIANTS changes the integrator (Rosenbrock-W tableau, step dt), the blade-element quadrature
(n_radial Gauss points × n_azimuth uniform stations per rotor) and, where dt changes, the
controller rate (a whole number of steps per control period: 1/dt). Every run uses the same seed
and the same ``sim.turbulence.noise_dt`` (--noise-dt, 1 ms: it divides every dt here), so the
Dryden realisation and the sensor-noise draws are the same in every variant and cancel in the
difference: what is left is the numerical error (and, for the rate variants, the controller's
sampling).

For a few Table 1 scenarios (default: one healthy severe-turbulence, one gust and one fault
scenario of the *training* phase, never the test grid) it prints per variant, against the
reference:

- the 10 Hz out-of-plane root strain: largest and rms difference over the 6 booms (µε), beside
  the gauge noise σ_n;
- the 1 s window means every 0.1 s (what the diagnoser sees): largest and rms difference (µε),
  beside the window-mean noise floor σ_n/√10;
- the record means per boom (the fault signature the quantifier reads): largest difference;
- the CPU seconds of ``simulate()`` and the real-time factor per core (median of --runs after a
  warm-up of the same variant; the kernels take the quadrature as array sizes, so no recompile).

A setting is "free" for the diagnoser where its window-mean difference stays below the
window-mean noise floor; the figures, not this script, say whether one is.
"""

from __future__ import annotations

import hexfdi  # noqa: F401  first: its numba/BLAS settings precede numpy, numba

# isort: split
import argparse
import statistics
import time
from types import SimpleNamespace

import numpy as np

from hexfdi.config import compose
from hexfdi.scenarios import expand_grid, scenario_overrides
from hexfdi.sim.simulate import simulate

NOISE: list[str] = []  # set by main(): --noise-dt
REFERENCE = ("rk4 2ms 8x12", ["sim.integrator.method=rk4", "sim.integrator.dt=0.002",
                              "sim.controller.rate=500", "sim.rotor.n_radial=8",
                              "sim.rotor.n_azimuth=12"])


def _v(tableau: str, dt_ms: int, nr: int, na: int, rate: float | None = None) -> tuple:
    rate = 1000.0 / dt_ms if rate is None else rate
    name = f"{tableau} {dt_ms}ms {nr}x{na}" + ("" if rate == 1000.0 / dt_ms else f" {rate:g}Hz")
    return name, ["sim.integrator.method=rosw", f"sim.integrator.rosw_tableau={tableau}",
                  f"sim.integrator.dt={dt_ms / 1000:g}", f"sim.controller.rate={rate:g}",
                  f"sim.rotor.n_radial={nr}", f"sim.rotor.n_azimuth={na}"]


VARIANTS = [
    _v("ros34pw2", 2, 8, 12),  # the default until this benchmark's decision
    _v("ros34pw2", 2, 8, 12, rate=250.0),  # the controller's rate alone
    _v("ros34pw2", 2, 8, 8),
    _v("ros34pw2", 2, 6, 8),
    _v("ros34pw2", 4, 8, 12),
    _v("ros34pw2", 4, 8, 8),
    _v("ros34pw2", 4, 6, 8),
    _v("ros34pw2", 4, 4, 8),
    _v("ros3pw", 4, 8, 12),
    _v("ros3pw", 4, 8, 8),
    _v("ros3pw", 4, 6, 8),
    _v("ros34pw2", 5, 8, 12),
    _v("ros34pw2", 5, 8, 8),
    _v("ros3pw", 5, 8, 8),
]
CHANNELS = [f"strain_out_{k}" for k in range(1, 7)]
# --adhoc: a complete loss of rotor 1 at a flight state of neither grid (the largest transient,
# the rotor stopped; Table 1 trains up to 90 % and tests 100 % only at its own states)
ADHOC = SimpleNamespace(id="adhoc-loss-r1-v7.25-m3.75", overrides=lambda: [
    "sim.flight.speed=7.25", "sim.flight.weight=3.75", "sim.duration=20", "sim.seed=11",
    "sim/turbulence=severe", "sim/fault=rotor", "sim.fault.rotor=1", "sim.fault.degradation=1.0",
    "sim/gust=none"])


def default_ids(grid: str) -> list[str]:
    """One training scenario of each kind: healthy severe, gust, fault (first of each)."""
    want = {"healthy": None, "gust": None, "fault": None}
    for s in expand_grid(compose([f"grid={grid}"]).grid):
        if s.phase == "train" and s.kind in want and want[s.kind] is None:
            want[s.kind] = s.id
    return [v for v in want.values() if v]


def window_means(x: np.ndarray, n: int = 10) -> np.ndarray:
    """Means of every n consecutive samples (1 s at 10 Hz), one per sample step."""
    c = np.cumsum(np.vstack([np.zeros((1, x.shape[1])), x]), axis=0)
    return (c[n:] - c[:-n]) / n


def run(s, overrides: list[str], runs: int):
    """(strain in µε, median CPU s, sigma_n) of scenario s under the overrides."""
    cfg = compose(scenario_overrides(s) + NOISE + overrides)
    simulate(compose(NOISE + overrides + ["sim.duration=0.2"]))  # warm-up
    cpu = []
    rec = None
    for _ in range(runs):
        c = time.process_time()
        rec = simulate(cfg, s.id)
        cpu.append(time.process_time() - c)
    return (rec[CHANNELS].to_numpy(float) * 1e6, statistics.median(cpu),
            float(cfg.sim.sensors.strain_noise), float(cfg.sim.duration))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", default="table1")
    ap.add_argument("--ids", default="", help="comma-separated scenario ids (default: 3 training)")
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--variants", default="", help="comma-separated variant names (default: all)")
    ap.add_argument("--adhoc", action="store_true",
                    help="also the ad hoc complete rotor-1 loss (ADHOC), in neither grid")
    ap.add_argument("--noise-dt", type=float, default=0.001,
                    help="sim.turbulence.noise_dt of every run (s; must divide every dt)")
    args = ap.parse_args()
    NOISE[:] = [f"sim.turbulence.noise_dt={args.noise_dt:g}"]
    grid = {s.id: s for s in expand_grid(compose([f"grid={args.grid}"]).grid)}
    ids = [i for i in args.ids.split(",") if i] or default_ids(args.grid)
    if args.adhoc:
        grid[ADHOC.id] = ADHOC
        ids.append(ADHOC.id)
    keep = {v for v in args.variants.split(",") if v}
    variants = [v for v in VARIANTS if not keep or v[0] in keep]
    print(f"{'scenario':34s} {'variant':28s} {'max|d eps|':>10s} {'rms':>6s} "
          f"{'max|d win|':>10s} {'rms':>6s} {'max|d rec|':>10s} {'CPU s':>6s} {'RTF/core':>8s}")
    tot: dict[str, float] = {REFERENCE[0]: 0.0, **{v[0]: 0.0 for v in variants}}
    # per variant, the largest over the scenarios of: max |Δε|, max |Δ window|, max |Δ record
    # mean|, rms Δε and rms Δ window (each rms over the record, the largest of the 6 booms)
    worst: dict[str, list[float]] = {v[0]: [0.0] * 5 for v in variants}
    dur, noise = 0.0, 0.0
    for sid in ids:
        s = grid[sid]
        ref, c_ref, noise, d_s = run(s, REFERENCE[1], args.runs)
        dur += d_s
        tot[REFERENCE[0]] += c_ref
        print(f"{sid:34s} {REFERENCE[0]:28s} {'':>10s} {'':>6s} {'':>10s} {'':>6s} {'':>10s} "
              f"{c_ref:6.2f} {d_s / c_ref:8.1f}")
        for name, ov in variants:
            x, c, _, _ = run(s, ov, args.runs)
            d = x - ref
            dwin = window_means(x) - window_means(ref)
            dw = np.abs(dwin).max()
            dr = np.abs(x.mean(axis=0) - ref.mean(axis=0)).max()
            rms = np.sqrt((d ** 2).mean(axis=0)).max()
            rms_w = np.sqrt((dwin ** 2).mean(axis=0)).max()
            tot[name] += c
            w = worst[name]
            w[:] = [max(a, b) for a, b in zip(w, (np.abs(d).max(), dw, dr, rms, rms_w), strict=True)]
            print(f"{sid:34s} {name:28s} {np.abs(d).max():10.3f} {rms:6.3f} "
                  f"{dw:10.3f} {rms_w:6.3f} {dr:10.3f} {c:6.2f} {d_s / c:8.1f}", flush=True)
    sn = noise * 1e6
    floor = sn / np.sqrt(10)
    print(f"\ngauge noise sigma_n = {sn:.2f} ue; window-mean noise floor sigma_n/sqrt(10) = "
          f"{floor:.3f} ue; {dur:g} simulated s per variant")
    print(f"{'variant':28s} {'RTF/core':>8s} {'x today':>7s} {'max|d eps|/sn':>13s} "
          f"{'rms/sn':>6s} {'max|d win|/floor':>16s} {'rms/floor':>9s} {'max|d rec| ue':>13s}")
    base = tot[VARIANTS[0][0]] if VARIANTS[0][0] in tot else float("nan")
    print(f"{REFERENCE[0]:28s} {dur / tot[REFERENCE[0]]:8.1f} {base / tot[REFERENCE[0]]:7.2f}")
    for name, _ in variants:
        w = worst[name]
        print(f"{name:28s} {dur / tot[name]:8.1f} {base / tot[name]:7.2f} {w[0] / sn:13.2f} "
              f"{w[3] / sn:6.2f} {w[1] / floor:16.2f} {w[4] / floor:9.2f} {w[2]:13.3f}")


if __name__ == "__main__":
    main()
