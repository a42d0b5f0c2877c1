# hexfdi study workflow: simulate -> features -> train -> monitor -> report.
#
#   snakemake -j2 all                                   # the Table 1 study into results/default/
#   snakemake -j2 all --config grid=smoke study=smoke   # the tiny grid, results/smoke/
#   snakemake -j2 all --config study=gust10 'overrides=["sim.gust.magnitude=10"]'
#                                                       # a variant in its own results/gust10/
#   snakemake -n -q rules all                           # dry run: jobs per rule and why
#   snakemake all --workflow-profile workflow/profiles/slurm \
#       --config slurm_account=<account> slurm_partition=<partition>   # on a SLURM cluster
#
# --config keys: study (folder name), grid (conf/grid/<grid>.yaml), overrides (Hydra overrides
# of the study, appended after each scenario's own so they win), sim_batch_seconds and
# monitor_batch (job sizes), sim_wall_per_sim_s (SLURM runtime estimate), slurm_account and
# slurm_partition (sbatch -A/-p), code_trigger (rerun a stage when its hexfdi source changes;
# default true). Everything scientific is in conf/ (Hydra). profiles/default/ is applied
# automatically (rerun-incomplete, nolock etc.).
# Records live once in results/sims/<key>.parquet, shared by every study whose sim config of the
# scenario is equal; results/<study>/sim/<id>.parquet links there (workflow/rules/common.smk).
# After a crash or kill -9 the plain command resumes (incomplete jobs rerun); runs are locked
# per study, so another study may run meanwhile; `snakemake -j2 simulations` runs only the
# index and the simulated records.
#
# SLURM: put the repository and its venv on a shared file system, then from a login node:
#   snakemake all --workflow-profile workflow/profiles/slurm \
#       --config study=table1 slurm_account=<account> slurm_partition=<partition> \
#       'overrides=["tracking.uri=http://<mlflow-host>:5000"]'
# (SQLite must not live on NFS: run `mlflow server` on a local disk, or add tracking=off).
from snakemake.utils import min_version

min_version("9.0")


include: "workflow/rules/common.smk"


# the landing page of `snakemake --report`: what this study is
report: "workflow/report/workflow.rst"


localrules:
    all,
    simulations,
    scenarios,
    mlflow_init,


onstart:
    # one executing run per study (workflow/rules/common.smk, "one run per study")
    if workflow.is_main_process:
        lock_study()


# the run ends with its last job, not with the scheduler's pending re-evaluation timer
# (common.smk, cancel_reevaluation_timers; profiles/default/config.yaml)
onsuccess:
    cancel_reevaluation_timers()


onerror:
    cancel_reevaluation_timers()


rule all:
    input:
        final_targets(),
    default_target: True


rule simulations:
    # only the simulation stage: snakemake -j2 simulations
    input:
        P.index,
        [sim_path(s) for s in SCENARIOS],


include: "workflow/rules/simulate.smk"
include: "workflow/rules/train.smk"
include: "workflow/rules/monitor.smk"
include: "workflow/rules/report.smk"
