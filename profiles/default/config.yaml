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
# Snakemake's own CPU beside the jobs (issue 19; docs/timings.md): it ran 47 s of the default
# study's ~500 s on 2 cores. Two settings caused most of it:
# - the job rate limiter (default 100/1s) re-runs the scheduler loop one timespan after each of
#   its passes, and every job start or end begins another such chain: 3,107 passes for 36 jobs,
#   each taking the sizes of every ready job's inputs (the monitor jobs wait with ~80 records
#   each). 5 s cuts the passes by 5; jobs still start the moment a job ends (that wakes the
#   loop too), and the pending timer is cancelled when the run is over (Snakefile, onsuccess).
# - at each job's end Snakemake checksums every input once per output: a link or monitor job
#   with 80 records in and 80 files out hashed 6,400 records (119,058 in the study). Records
#   (75-160 kB) are written once under a content address (their config's key) and a relinked
#   record reruns what follows by design (workflow/rules/simulate.smk), so only files up to
#   64 KiB are checksummed: the model, decisions and index keep Snakemake's checksum triggers.
max-jobs-per-timespan: 100/5s
max-checksum-file-size: 65536
