"""Time loop of this checkout against another commit, measured in the same run.

    python benchmarks/bench_compare.py [--base HEAD~1] [--runs 5] [--duration 20]

The base commit is checked out into a temporary git worktree (removed at the end); each round
runs one fresh process per side, alternating, so both see the same load on a shared machine.
Each process packs the benchmark scenario (6 m/s, 3 kg, severe turbulence, booms two-way), warms
the kernels on a 0.1 s scenario (numba cache: compiled once per side if cold, not timed) and
times ``pack.run_pack`` alone as CPU time of that process. Printed: the median CPU s and
real-time factor of each side and the ratio base/this (> 1: this checkout is faster).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SNIPPET = """
import sys, time
import hexfdi
from hexfdi.config import compose, sim_params
from hexfdi.sim import pack
d = float(sys.argv[1])
mp = pack.pack_model(sim_params(compose([f"sim.duration={d:g}", "sim/turbulence=severe"])), "b")
pack.run_pack(pack.pack_model(sim_params(compose(["sim.duration=0.1"])), "warm"))
c = time.process_time()
pack.run_pack(mp)
print(time.process_time() - c)
"""


def loop_cpu(checkout: Path, duration: float) -> float:
    """CPU seconds of the time loop in a fresh process importing hexfdi from ``checkout``."""
    env = dict(os.environ, PYTHONPATH=str(checkout))
    out = subprocess.run([sys.executable, "-c", SNIPPET, str(duration)], env=env, cwd=checkout,
                         capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"bench_compare: the run in {checkout} failed:\n{out.stderr[-2000:]}")
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="HEAD~1", help="git revision to compare with")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run")
    args = ap.parse_args()
    rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", args.base],
                         capture_output=True, text=True, check=True).stdout.strip()
    with tempfile.TemporaryDirectory(prefix="hexfdi-base-") as tmp:
        base = Path(tmp) / "base"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(base),
                        rev], check=True)
        try:
            times: dict[str, list[float]] = {"this": [], "base": []}
            for _ in range(args.runs):
                times["base"].append(loop_cpu(base, args.duration))
                times["this"].append(loop_cpu(ROOT, args.duration))
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)],
                           check=True)
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"time loop, {args.duration:g} s scenario (6 m/s, 3 kg, severe turbulence), CPU s, "
          f"median of {args.runs} alternating fresh processes:")
    for k, label in (("base", f"base {rev}"), ("this", "this checkout")):
        print(f"  {label:16s} {med[k]:6.2f} s -> RTF {args.duration / med[k]:5.1f}x   "
              f"(runs: {', '.join(f'{t:.2f}' for t in times[k])})")
    print(f"  ratio base/this: {med['base'] / med['this']:.2f} (> 1: this checkout is faster)")


if __name__ == "__main__":
    main()
