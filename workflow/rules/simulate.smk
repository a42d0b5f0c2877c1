# Stage 1: the scenario index and the simulated records (one Parquet per scenario).
#
# The records are made in batches: rule simulate_b<block>_<chunk> simulates ~sim_batch_seconds
# of scenarios of one phase in one Python process (workflow/scripts/run_batch.py), which
# pays interpreter start, imports, numba cache loading and Hydra's defaults pass once per batch
# instead of once per scenario. Every record is still its own explicit output, written
# atomically, so a killed batch leaves no truncated file and reruns as a whole.


rule scenarios:
    # first: it is cheap and the features stage needs it; the training records come next, so
    # features and train overlap with the test simulations instead of waiting for all of them
    priority: 100
    output:
        P.index,
    params:
        grid=_section_hash("grid"),
        sim=sorted({sim_hash(s) for s in SCENARIOS}),
        code=CODE["scenarios"],
    log:
        log_path("scenarios", "index"),
    benchmark:
        bench_path("scenarios", "index")
    threads: 1
    shell:
        "{PY} -m hexfdi.cli scenarios {INDEX_ARGS} > {log:q} 2>&1"


for _name, _group in SIM_BATCHES:

    rule:
        name:
            f"simulate_{_name}"
        # training records first (features and train wait for them), then the test records,
        # before any monitor job (priority 0): a monitor job fills a core only when no
        # simulation is left to start, so the last simulations never run beside an idle core;
        # within a phase the longest job first (common.smk, sim_priority; docs/timings.md)
        priority: sim_priority(_group)
        output:
            # the shared store (common.smk, "Content-addressed simulations"); the file name
            # is the config, so params need not repeat it
            [store_path(s) for s in _group],
        params:
            stage="simulate",
            # own overrides; run_batch.py appends the study's, then paths.output
            jobs=[[*s.overrides(), f"paths.output={store_path(s)}"] for s in _group],
            code=CODE["simulate"],
        log:
            log_path("simulate", _name),
        benchmark:
            bench_path("simulate", _name)
        threads: 1
        resources:
            mem_mb=1500,
            runtime=lambda wc, attempt, _s=sum(s.duration for s in _group): runtime_min(
                _s, attempt),
            **SLURM,
        script:
            "../scripts/run_batch.py"


for _name, _group in SIM_BATCHES:

    rule:
        # the study's sim/<id>.parquet -> ../../sims/<key>.parquet; Snakemake dates a symlink
        # by the link itself, so a re-simulated store record relinks and reruns what follows
        name:
            f"link_{_name}"
        localrule: True
        # at once: a link job waiting behind the simulations (greedy selection by priority) held
        # the features and train jobs until the last record (docs/timings.md)
        priority: 100
        input:
            [store_path(s) for s in _group],
        output:
            [sim_path(s) for s in _group],
        params:
            # evaluated here, at definition: a shell: expression is evaluated when the job runs,
            # where _group is the loop's last batch
            links=link_command([store_path(s) for s in _group], [sim_path(s) for s in _group]),
        shell:
            "{params.links}"


rule adopt_records:
    # one-off, for a study simulated before the shared store existed (regular files in
    # results/<study>/sim/): `snakemake -j1 adopt_records [--config study=...]` moves every
    # record whose config is still the study's into results/sims/ instead of simulating again
    localrule: True
    run:
        adopt_records()
