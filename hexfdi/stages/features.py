"""The ``features`` stage: the study's training records (listed in ``paths.index``) read and
windowed into the training feature table ``paths.features`` (Parquet, atomic).

Why here: reading records and writing the table are I/O (hexfdi.io), which the edge rule keeps
out of the domain module hexfdi/features.py (tests/test_edge_rules.py); the windowing, labels
and balancing stay there (:func:`hexfdi.features.training_table`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from hexfdi.config import ConfigError
from hexfdi.features import DEFAULT_CHANNELS, class_counts, features_setting, training_table
from hexfdi.io import read_record, write_table_atomic


def build_training_table(paths: Sequence[str | os.PathLike], features_cfg: Any = None,
                         seed: int = 0, fs: float | None = None) -> pd.DataFrame:
    """The training table from record files: each read (its time and channel columns and its
    scenario metadata) and windowed by :func:`hexfdi.features.training_table`."""
    if not paths:
        raise ValueError("build_training_table: no record files given")
    channels = list(features_setting(features_cfg, "channels", DEFAULT_CHANNELS))
    records = [read_record(p, columns=["t", *channels]) for p in paths]
    return training_table(records, features_cfg, seed=seed, fs=fs)


def train_record_paths(cfg: Any) -> list[Path]:
    """Record files of the train phase listed in ``cfg.paths.index``."""
    if not Path(cfg.paths.index).exists():
        raise ConfigError(f"paths.index = {cfg.paths.index!r} does not exist "
                          "(run `hexfdi scenarios` first)")
    index = pd.read_parquet(cfg.paths.index, columns=None)
    for col in ("id", "phase"):
        if col not in index.columns:
            raise ConfigError(f"paths.index = {cfg.paths.index!r} lacks the column {col!r}")
    ids = index.loc[index["phase"] == "train", "id"].astype(str).tolist()
    if not ids:
        raise ConfigError(f"paths.index = {cfg.paths.index!r} lists no scenario of phase 'train'")
    sim_dir = Path(cfg.paths.sim_dir)
    paths = [sim_dir / f"{i}.parquet" for i in ids]
    absent = [p.name for p in paths if not p.exists()]
    if absent:
        raise ConfigError(f"paths.sim_dir = {str(sim_dir)!r} lacks {len(absent)} of "
                          f"{len(paths)} training records, e.g. {absent[0]} (simulate them first)")
    return paths


def run(cfg: Any, paths: Sequence[str | os.PathLike] | None = None) -> int:
    """The ``features`` stage: training table of the study -> ``cfg.paths.features`` (atomic)."""
    paths = list(paths) if paths else train_record_paths(cfg)
    table = build_training_table(paths, cfg.features, seed=int(cfg.grid.seed),
                                 fs=float(cfg.sim.sensors.fs))
    write_table_atomic(cfg.paths.features, table, metadata={
        "hexfdi.features": {"window": float(cfg.features.window),
                            "channels": list(cfg.features.channels),
                            "n_records": len(paths),
                            "counts": {str(k): v for k, v in class_counts(table).items()},
                            "balanced_counts": {str(k): v for k, v in
                                                class_counts(table, True).items()}},
    })
    counts = class_counts(table)
    print(f"hexfdi features: {len(table)} windows from {len(paths)} records "
          f"(per class {counts}, balanced {class_counts(table, True)}) -> {cfg.paths.features}")
    return 0
