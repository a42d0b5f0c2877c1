"""Run one stage over many scenarios in one process (the workflow's batched jobs).

:func:`run_batch` is what workflow/scripts/run_batch.py calls: imports, JIT loading and Hydra's
defaults pass are paid once per batch instead of once per scenario. It looks the stage up in the
CLI's stage table (:data:`hexfdi.cli.STAGES`), so it lives at the edge with the stages.
"""

from __future__ import annotations

import importlib
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from omegaconf import DictConfig

from hexfdi.cli import STAGES
from hexfdi.config import ConfigError, compose
from hexfdi.names import prepare_outputs


def stage_function(stage: str) -> Callable[[DictConfig], Any]:
    """The ``run(cfg)`` of a ``hexfdi`` stage (the table in :mod:`hexfdi.cli`)."""
    if stage not in STAGES:
        raise ConfigError(f"stage = {stage!r} is not one of {'|'.join(STAGES)}")
    module, func = STAGES[stage][0].split(":")
    return getattr(importlib.import_module(module), func)


def run_batch(stage: str, items: Sequence[Sequence[str]], log: Any = None) -> list[dict]:
    """Run ``stage`` once per override list in ``items``, all in this one process.

    Imports, JIT loading and Hydra's defaults pass are paid once per batch instead of once per
    scenario. Stops at the first failure (the job fails and Snakemake removes its outputs).
    Returns one timing row per item and prints it to ``log`` (a stream) as it goes.
    """
    log = log or sys.stderr
    t0 = time.perf_counter()
    fn = stage_function(stage)
    t_import = time.perf_counter() - t0
    print(f"[{stage}] {len(items)} items; import {t_import:.2f} s", file=log, flush=True)
    stats = []
    for k, ovs in enumerate(items):
        t1 = time.perf_counter()
        cfg = compose(ovs)
        prepare_outputs(cfg, stage)  # outputs under results/ or reports/; stale temps swept
        t2 = time.perf_counter()
        rc = fn(cfg)
        t3 = time.perf_counter()
        if rc not in (None, 0):
            raise RuntimeError(f"{stage} {cfg.scenario.id}: exit status {rc}")
        row = {"item": k, "id": str(cfg.scenario.id), "compose_s": t2 - t1, "run_s": t3 - t2}
        stats.append(row)
        print(f"[{stage}] {k + 1}/{len(items)} {row['id']}: compose {row['compose_s']:.3f} s, "
              f"run {row['run_s']:.2f} s", file=log, flush=True)
    print(f"[{stage}] done in {time.perf_counter() - t0:.1f} s", file=log, flush=True)
    return stats
