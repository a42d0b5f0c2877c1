"""Re-simulate scenarios of a study with this checkout and compare every record column, byte for
byte, with another checkout's stored records (issue 19: kernel changes must not move a bit).

    python benchmarks/compare_records.py --checkout /work/main --study default ID [ID ...]
    python benchmarks/compare_records.py --checkout /work/main --sample 3   # per grid block

Each scenario is composed as the workflow composes it (its own overrides from the other
checkout's ``results/<study>/scenarios.parquet``, then ``study=<study> grid=<grid>
sim.on_divergence=truncate``) and simulated by the simulate stage in one process
(``hexfdi.stages.batch.run_batch``), into ``results/compare-records/`` of this checkout. Then
every column but ``scenario_id`` is compared as bytes with the reference record the study links
to, and the key-value metadata key by key (``hexfdi.config`` differs by ``paths.output`` alone).
Exit status 1 if any column differs. Run it with the environment the reference was made in
(the workflow's jobs: ``OPENBLAS_NUM_THREADS=1``) and a private ``HEXFDI_CACHE`` if the
controller design key of this checkout differs.
"""

from __future__ import annotations

import hexfdi  # noqa: F401  first: its numba/BLAS settings precede numpy, numba

# isort: split
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from hexfdi.stages.batch import run_batch

OUT = Path("results/compare-records")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkout", type=Path, required=True, help="checkout with the records")
    ap.add_argument("--study", default="default")
    ap.add_argument("--grid", default="table1")
    ap.add_argument("--sample", type=int, default=0,
                    help="compare this many scenarios of every grid block (seeded)")
    ap.add_argument("ids", nargs="*")
    args = ap.parse_args()
    index = pd.read_parquet(args.checkout / "results" / args.study / "scenarios.parquet")
    ids = list(args.ids)
    if args.sample:
        ids += index.groupby("block", group_keys=False).apply(
            lambda g: g.sample(min(len(g), args.sample), random_state=19)).id.tolist()
    if not ids:
        sys.exit("compare_records: name scenario ids or --sample N")
    index = index.set_index("id")
    unknown = sorted(set(ids) - set(index.index))
    if unknown:
        sys.exit(f"compare_records: not in the {args.study} index: {unknown}")
    OUT.mkdir(parents=True, exist_ok=True)
    study = [f"study={args.study}", f"grid={args.grid}", "sim.on_divergence=truncate"]
    items = [[*json.loads(index.loc[i, "overrides"]), *study, f"paths.output={OUT}/{i}.parquet"]
             for i in ids]
    t0 = time.perf_counter()
    run_batch("simulate", items)
    print(f"simulated {len(ids)} scenarios in {time.perf_counter() - t0:.1f} s wall")
    n_diff = 0
    for i in ids:
        ref = (args.checkout / index.loc[i, "file"]).resolve()
        a, b = pq.read_table(ref), pq.read_table(OUT / f"{i}.parquet")
        cols = [c for c in a.column_names if c != "scenario_id"]
        diff = [c for c in cols if c not in b.column_names
                or np.asarray(a[c].to_numpy()).tobytes() != np.asarray(b[c].to_numpy()).tobytes()]
        meta = [k.decode() for k in a.schema.metadata
                if a.schema.metadata[k] != (b.schema.metadata or {}).get(k)]
        print(f"{i}: {a.num_rows} rows vs {ref.name}: "
              f"{'identical' if not diff else 'DIFFERENT ' + ', '.join(diff[:6])}"
              f"{'; metadata differs: ' + ', '.join(meta) if meta else ''}")
        n_diff += bool(diff)
    print(f"{len(ids) - n_diff} of {len(ids)} records byte-identical")
    return 1 if n_diff else 0


if __name__ == "__main__":
    sys.exit(main())
