# SLURM cluster profile (snakemake-executor-plugin-slurm); select it with
#   snakemake all --workflow-profile workflow/profiles/slurm [--config study=... overrides=[...]]
# Every job is submitted with sbatch; the Snakefile is re-parsed on the node, so the same venv
# (and this repository) must be on a shared file system. Account and partition go on the
# command line: --config slurm_account=<account> slurm_partition=<partition>
executor: slurm
jobs: 100                     # jobs queued or running at once
latency-wait: 60              # NFS: wait for outputs written on another node to appear
nolock: true                  # hexfdi locks per study instead (common.smk)
rerun-incomplete: true        # resume after a crash or a cancelled allocation
retries: 1                    # one retry of a failed job; simulate_* batches ask for twice
                              # their runtime on it (common.smk runtime_min), the rest the same
printshellcmds: true
show-failed-logs: true        # SLURM deletes its own logs of successful jobs; ours stay
                              # under results/<study>/logs/
default-resources:
  # no slurm_account/slurm_partition here: give them with --config slurm_account=<account>
  # slurm_partition=<partition> (common.smk adds them to every cluster rule); without them the
  # executor guesses the account (sacctmgr) and sbatch takes the default partition. One rule
  # elsewhere: --set-resources train:slurm_partition=<bigmem partition>. (A command-line
  # --default-resources would replace this whole list, not add to it.)
  mem_mb: 2000
  runtime: 30                 # minutes
  cpus_per_task: 1
# Per-rule requests. The batch rules simulate_<block>_<chunk> and monitor_<block>_<chunk>
# request their own runtime from their batch size (workflow/rules/common.smk: runtime_min,
# scaled by --config sim_wall_per_sim_s) and mem_mb in their rule.
# train runs on one thread (the perceptron fits on one, hexfdi/models/perceptron.py), so no
# rule asks for more than one CPU
set-resources:               # cluster rules only: all, simulations, scenarios, mlflow_init
  features:                   # and link_* run on the login node (localrules), unrequested
    mem_mb: 8000
    runtime: 30
  train:
    mem_mb: 8000
    runtime: 120
  report:
    mem_mb: 8000
    runtime: 60
