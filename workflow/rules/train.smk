# Stage 2 and 3: the training feature table and the trained monitor (perceptron + regressions).


rule mlflow_init:
    # the one process that creates the study's MLflow experiment before any job logs to it
    # (framework-conventions §3.4); early, so train never waits behind the test simulations
    priority: 100
    output:
        MLFLOW_MARKER,
    params:
        tracking=_section_hash("tracking", "paths"),
    log:
        log_path("mlflow_init", "init"),
    shell:
        "{PY} -m hexfdi.tracking --marker {output:q} init {STUDY_ARGS} > {log:q} 2>&1"


rule features:
    priority: 60
    input:
        index=P.index,
        records=[sim_path(s) for s in TRAIN],
    output:
        P.features,
    params:
        config=_section_hash("features", "grid"),
        fs=float(CFG.sim.sensors.fs),
        code=CODE["features"],
    log:
        log_path("features", "train"),
    benchmark:
        bench_path("features", "train")
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
        **SLURM,
    shell:
        "{PY} -m hexfdi.cli features {STUDY_ARGS} > {log:q} 2>&1"


rule train:
    priority: 60
    input:
        features=P.features,
        mlflow=[MLFLOW_MARKER] if TRACKING else [],
    output:
        MODEL,
        f"{P.model_dir}/perceptron.pt",
        f"{P.model_dir}/metrics.json",
    params:
        config=_section_hash("features", "model", "tracking"),
        code=CODE["train"],
    log:
        log_path("train", "model"),
    benchmark:
        bench_path("train", "model")
    # one: the perceptron fits on one torch thread (hexfdi/models/perceptron.py) and the fit's
    # results do not depend on the BLAS threads; two made a local run hold the job until both
    # cores were free (the SLURM profile sets its own)
    threads: 1
    resources:
        mem_mb=4000,
        runtime=60,
        **SLURM,
    shell:
        "HEXFDI_RULE=train {PY} -m hexfdi.cli train {STUDY_ARGS} > {log:q} 2>&1"
