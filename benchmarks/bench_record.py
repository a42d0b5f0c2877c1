"""Where one record of a study's simulate job goes: compose, controller and trim, pack, the time
loop, and everything after it (issue 19).

    python benchmarks/bench_record.py [--phase test] [--n 40] [--grid table1] [OVERRIDE ...]

Runs the simulate stage (``hexfdi.stages.batch.stage_function("simulate")``, what a Snakemake
simulate job runs for each of its records) on the first ``--n`` scenarios of a phase of the
grid, in this one process, the first one untimed (it loads the kernels and fills the caches
a job fills with its first record). Extra Hydra overrides are appended to every scenario's
(e.g. ``sim/numerics=reference``). Records are written under results/tmp/bench_record/ and
removed at the end.

Printed, per record (wall ms, median over the records and their sum):

- compose: ``hexfdi.config.compose`` of the scenario's overrides (validation included);
- stage: the whole stage function, of which
  - pack: ``pack.pack_model`` (the trim and the rotor tables come from the job's caches);
  - loop: ``pack.run_pack``, the numba time loop, with its real-time factor;
  - the rest: the controller and trim lookups, the sensor errors, the record frame, the
    Parquet file and its metadata.
"""

from __future__ import annotations

import hexfdi  # noqa: F401  first: its numba/BLAS settings precede numpy, numba

# isort: split
import argparse
import contextlib
import io
import shutil
import statistics
import time
from pathlib import Path

from hexfdi.config import compose
from hexfdi.scenarios import expand_grid
from hexfdi.sim import pack
from hexfdi.stages.batch import stage_function

OUT = Path("results/tmp/bench_record")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--phase", default="test", choices=("train", "test", "figure"))
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--grid", default="table1")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    scen = [s for s in expand_grid(compose([f"grid={args.grid}"]).grid)
            if s.phase == args.phase][:args.n + 1]
    timed: dict[str, float] = {}
    originals = {name: getattr(pack, name) for name in ("pack_model", "run_pack")}

    def timer(name):
        def wrapped(*a, **k):
            t0 = time.perf_counter()
            try:
                return originals[name](*a, **k)
            finally:
                timed[name] = timed.get(name, 0.0) + time.perf_counter() - t0
        return wrapped

    for name in originals:
        setattr(pack, name, timer(name))
    fn = stage_function("simulate")
    rows = []
    sim_s = 0.0
    try:
        for i, s in enumerate(scen):
            timed.clear()
            t0 = time.perf_counter()
            cfg = compose([*s.overrides(), f"grid={args.grid}", "sim.on_divergence=truncate",
                           f"paths.output={OUT}/{s.id}.parquet", *args.overrides])
            t1 = time.perf_counter()
            with contextlib.redirect_stdout(io.StringIO()):
                fn(cfg)
            t2 = time.perf_counter()
            if i == 0:
                continue
            sim_s += float(cfg.sim.duration)
            stage = t2 - t1
            rows.append({"compose": t1 - t0, "stage": stage, "pack": timed["pack_model"],
                         "loop": timed["run_pack"],
                         "rest": stage - timed["pack_model"] - timed["run_pack"]})
    finally:
        for name, f in originals.items():
            setattr(pack, name, f)
        shutil.rmtree(OUT, ignore_errors=True)
    n = len(rows)
    print(f"{n} {args.phase} records of grid {args.grid} ({sim_s:g} simulated s), "
          f"overrides {args.overrides or 'none'}; wall ms per record:")
    for k in ("compose", "stage", "pack", "loop", "rest"):
        vals = [r[k] for r in rows]
        print(f"  {k:8s} median {statistics.median(vals) * 1e3:8.1f}   sum {sum(vals):7.2f} s")
    loop = sum(r["loop"] for r in rows)
    over = sum(r["compose"] + r["stage"] - r["loop"] for r in rows)
    print(f"  time loop {sim_s / loop:.1f}x real time; per-record overhead around it "
          f"{over / n * 1e3:.1f} ms ({over / (over + loop) * 100:.0f} % of the records' time)")


if __name__ == "__main__":
    main()
