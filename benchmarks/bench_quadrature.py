"""What a cheaper blade-element quadrature costs in accuracy and saves in time.

    python benchmarks/bench_quadrature.py [--ids ID,ID,...] [--grid table1] [--runs 1]

Each rotor's BET loads are a quadrature over n_radial Gauss points × n_azimuth uniform stations
(today 8 × 12 = 96 per rotor, 6 rotors: the kernel that takes most of a step). For a few Table 1
scenarios (default: one healthy severe-turbulence, one gust and one fault scenario of the
*training* phase, never the test grid) this simulates every quadrature in QUADRATURES with the
same seed (so turbulence and sensor noise are the same draws and cancel in the difference) and
prints, against the 8 × 12 reference:

- the 10 Hz out-of-plane root strain: largest and rms difference over the 6 booms (µε);
- the 1 s window means every 0.1 s (what the diagnoser sees): largest difference (µε), beside
  the window-mean noise floor σ_n/√10 of the configured gauge noise σ_n;
- the CPU seconds of ``simulate()`` and the real-time factor per core (median of --runs after a
  warm-up of the same quadrature; numba kernels take the quadrature as array sizes, so no
  recompile).

A quadrature is "free" for the diagnoser where its window-mean difference stays below the
window-mean noise floor; the figures, not this script, say whether any one is.
"""

from __future__ import annotations

import hexfdi  # noqa: F401  first: its numba/BLAS settings precede numpy, numba

# isort: split
import argparse
import statistics
import time

import numpy as np

from hexfdi.config import compose
from hexfdi.scenarios import expand_grid, scenario_overrides
from hexfdi.sim.simulate import simulate

QUADRATURES = [(8, 12), (6, 12), (8, 8), (6, 8), (5, 8), (4, 8), (4, 6)]  # (n_radial, n_azimuth)
CHANNELS = [f"strain_out_{k}" for k in range(1, 7)]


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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", default="table1")
    ap.add_argument("--ids", default="", help="comma-separated scenario ids (default: 3 training)")
    ap.add_argument("--runs", type=int, default=1)
    args = ap.parse_args()
    grid = {s.id: s for s in expand_grid(compose([f"grid={args.grid}"]).grid)}
    ids = [i for i in args.ids.split(",") if i] or default_ids(args.grid)
    noise = None
    print(f"{'scenario':38s} {'quadrature':>10s} {'max|d eps|':>10s} {'rms':>7s} "
          f"{'max|d mean|':>11s} {'CPU s':>7s} {'RTF/core':>8s}")
    totals: dict[tuple[int, int], list[float]] = {q: [] for q in QUADRATURES}
    worst: dict[tuple[int, int], float] = {q: 0.0 for q in QUADRATURES}
    dur_total = 0.0
    for sid in ids:
        s = grid[sid]
        ref = None
        for q in QUADRATURES:
            cfg = compose(scenario_overrides(s) + [f"sim.rotor.n_radial={q[0]}",
                                                   f"sim.rotor.n_azimuth={q[1]}"])
            noise = float(cfg.sim.sensors.strain_noise)
            simulate(compose(["sim.duration=0.2", f"sim.rotor.n_radial={q[0]}",
                              f"sim.rotor.n_azimuth={q[1]}"]))  # warm-up
            cpu = []
            for _ in range(args.runs):
                c = time.process_time()
                rec = simulate(cfg, s.id)
                cpu.append(time.process_time() - c)
            x = rec[CHANNELS].to_numpy(float) * 1e6
            if ref is None:
                ref = x
                dur_total += float(cfg.sim.duration)
            d = x - ref
            dm = window_means(x) - window_means(ref)
            c_med = statistics.median(cpu)
            totals[q].append(c_med)
            worst[q] = max(worst[q], float(np.abs(dm).max()))
            print(f"{sid:38s} {q[0]:>4d} x {q[1]:<3d} {np.abs(d).max():10.3f} "
                  f"{np.sqrt((d ** 2).mean()):7.3f} {np.abs(dm).max():11.3f} {c_med:7.2f} "
                  f"{float(cfg.sim.duration) / c_med:8.1f}")
    floor = noise * 1e6 / np.sqrt(10) if noise else 0.0
    print(f"\nwindow-mean noise floor sigma_n/sqrt(10) = {floor:.3f} ue "
          f"(sigma_n = {noise * 1e6 if noise else 0:.2f} ue)")
    base = sum(totals[QUADRATURES[0]])
    for q in QUADRATURES:
        t = sum(totals[q])
        print(f"{q[0]} x {q[1]:<3d}: RTF/core {dur_total / t:6.1f} (x{base / t:4.2f} of 8 x 12), "
              f"largest window-mean difference {worst[q]:.3f} ue "
              f"({worst[q] / floor if floor else float('nan'):.2f} of the noise floor)")


if __name__ == "__main__":
    main()
