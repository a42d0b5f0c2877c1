"""The ``scenarios`` stage: the study's scenario index ``paths.index`` (Parquet).

One row of record metadata per scenario of the grid (:func:`index_frame`), each scenario composed
exactly as its simulation job composes it; the grid logic itself (ids, seeds, overrides,
metadata) is :mod:`hexfdi.scenarios`.
"""

from __future__ import annotations

import json
import sys
import time

from omegaconf import DictConfig, OmegaConf

from hexfdi.config import compose
from hexfdi.io import write_table_atomic
from hexfdi.scenarios import (
    METADATA_KEYS,
    expand_grid,
    grid_summary,
    scenario_metadata,
    scenario_overrides,
)


def index_frame(cfg: DictConfig):
    """The scenario index of ``cfg``'s study: one row of record metadata per scenario.

    Each scenario is composed exactly as its simulation job composes it (its overrides, then
    ``grid.overrides``), so the rows equal the ``hexfdi.scenario`` metadata of the records.
    """
    import pandas as pd

    study = list(cfg.grid.overrides)
    rows = []
    for s in expand_grid(cfg.grid):
        ovs = scenario_overrides(s, study)
        meta = scenario_metadata(compose(ovs))
        meta["block"] = s.block
        meta["file"] = f"{cfg.paths.sim_dir}/{s.id}.parquet"
        # the scenario's own overrides: `hexfdi simulate <these> <study's> paths.output=...`
        meta["overrides"] = json.dumps(s.overrides())
        rows.append(meta)
    df = pd.DataFrame(rows, columns=[*METADATA_KEYS, "block", "file", "overrides"])
    df["rotor"] = df["rotor"].astype("Int64")
    df["onset"] = df["onset"].astype("float64")
    return df


def run(cfg: DictConfig) -> int:
    """Stage ``hexfdi scenarios``: write the study index ``paths.index`` (Parquet)."""
    t0 = time.perf_counter()
    df = index_frame(cfg)
    summary = grid_summary(expand_grid(cfg.grid))
    write_table_atomic(cfg.paths.index, df, metadata={
        "hexfdi.grid": OmegaConf.to_container(cfg.grid, resolve=True),
        "hexfdi.summary": summary, "hexfdi.study": cfg.study})
    print(f"hexfdi scenarios: {len(df)} scenarios ({summary['train_scenarios']} train, "
          f"{summary['test_scenarios']} test, {summary['seconds']:g} s simulated) -> "
          f"{cfg.paths.index} in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0
