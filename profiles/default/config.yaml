# Local defaults, applied automatically to every `snakemake` run of this workflow (Snakemake
# picks up profiles/default/ beside the Snakefile). Command-line flags override these.
cores: all                # plain `snakemake all` works; -j2 still limits it to 2 jobs
nolock: true              # hexfdi locks per study instead (common.smk): studies run side by side
rerun-incomplete: true    # after a crash/kill -9, redo the jobs whose outputs were in flight
printshellcmds: true      # show the hexfdi command of each job
show-failed-logs: true    # print the job log (results/<study>/logs/...) of a failed job
keep-going: true          # a failed job (e.g. one diverging scenario) does not stop the others
latency-wait: 5           # seconds to wait for an output to appear (local disk)
# greedy job selection instead of the default ILP (pulp/CBC): the ILP solves a new integer
# programme, in a CBC subprocess, every time a job finishes; with 100-odd jobs of one thread
# each on 2 cores it only spent CPU beside the jobs (issue 19; docs/timings.md)
scheduler: greedy
