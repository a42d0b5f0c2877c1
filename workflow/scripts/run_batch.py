"""Snakemake job: run one hexfdi stage over the batch's scenarios in this one process.

Each item composes <the scenario's own overrides> + <the study's overrides> (which win); the
study's come from the workflow config, so they are not a rerun trigger themselves.
"""

import sys
import traceback

from hexfdi.stages.batch import run_batch

snakemake = globals()["snakemake"]  # injected by Snakemake's script preamble
study = list(snakemake.config["study_overrides"])
items = [[*own, *study] for own in snakemake.params.jobs]
with open(snakemake.log[0], "w", buffering=1) as log:
    sys.stdout = sys.stderr = log  # the stage's own prints go to the job log too
    try:
        run_batch(snakemake.params.stage, items, log=log)
    except BaseException:
        traceback.print_exc(file=log)  # the log is closed before the interpreter would print it
        raise SystemExit(1) from None
