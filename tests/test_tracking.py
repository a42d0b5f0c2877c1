"""MLflow tracking into a temporary SQLite store: logging, reading back, concurrency."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from hexfdi import tracking
from hexfdi.config import compose


def cfg_for(tmp_path: Path, study: str = "s1", enabled: bool = True):
    return compose([f"paths.results={tmp_path / 'results'}", f"study={study}",
                    f"tracking.enabled={str(enabled).lower()}"])


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    """One SQLite store for the module (a fresh one costs seconds of schema migration);
    each test logs into its own study's experiment in it."""
    return tmp_path_factory.mktemp("store")


def test_locations_follow_the_study_folder(tmp_path):
    cfg = cfg_for(tmp_path)
    res = (tmp_path / "results").resolve()
    assert tracking.tracking_uri(cfg) == f"sqlite:///{res / 'mlflow.db'}"
    assert tracking.artifact_location(cfg) == (res / "mlartifacts" / "hexfdi-s1").as_uri()
    assert tracking.experiment_name(cfg) == "hexfdi-s1"
    other = compose([f"paths.results={tmp_path}", "study=s1", "tracking.experiment=custom"])
    assert tracking.experiment_name(other) == "custom"


def test_disabled_tracking_is_inert(tmp_path):
    cfg = cfg_for(tmp_path, enabled=False)
    with tracking.start_run(cfg, "train") as tr:
        assert not tr.enabled and tr.run_id is None
        tr.log_metrics({"a": 1.0})
        tr.log_params({"x": 1})
        assert tr.log_torch_model(None, "m", None) is None
    assert not (tmp_path / "results").exists()


def test_run_logged_and_read_back(store, tmp_path):
    from matplotlib.figure import Figure

    cfg = cfg_for(store)
    f = tmp_path / "note.txt"
    f.write_text("hello")
    fig = Figure()
    fig.add_subplot().plot([0, 1], [1, 0])
    with tracking.start_run(cfg, "train", scenario="abc") as tr:
        tr.log_series("val_loss", [1.0, 0.5, 0.25])
        tr.log_metrics({"accuracy_test": 0.99, "bad": float("nan"), "width (%)": 18.0})
        tr.log_artifact(f, "files")
        tr.log_figure(fig, "plots/fig.png")
        run_id = tr.run_id
    rec = tracking.load_run(cfg, run_id)
    assert rec.status == "FINISHED" and rec.name == "train:abc"
    assert rec.tags["hexfdi.study"] == "s1" and rec.tags["hexfdi.stage"] == "train"
    assert rec.tags["hexfdi.scenario"] == "abc"
    assert rec.tags["git.commit"]
    from hexfdi.config import config_hash, to_dict

    assert rec.tags["hexfdi.config_hash"] == config_hash(to_dict(cfg))
    assert rec.params["model.perceptron.optimizer"] == "lbfgs"
    assert rec.params["features.window"] == "1.0"
    assert rec.metrics["accuracy_test"] == 0.99 and "bad" not in rec.metrics
    assert rec.metrics["width ___"] == 18.0  # a name MLflow would reject, made acceptable
    assert tracking.metric_history(cfg, run_id, "val_loss") == [(1, 1.0), (2, 0.5), (3, 0.25)]
    assert {"config.json", "files/note.txt", "plots/fig.png"} <= set(rec.artifacts)
    # artifacts live under the study's results folder, not under the cwd
    root = (store / "results" / "mlartifacts" / "hexfdi-s1").resolve()
    assert rec.artifact_uri.startswith(root.as_uri())
    assert (store / "results" / "mlflow.db").is_file()
    got = tracking.download_artifact(cfg, run_id, "config.json", tmp_path / "dl")
    assert json.loads(got.read_text())["study"] == "s1"
    assert [r.run_id for r in tracking.find_runs(cfg, "train")] == [run_id]
    assert tracking.find_runs(cfg, "monitor") == []


def test_failed_body_marks_run_failed(store):
    cfg = cfg_for(store, study="failing")
    with pytest.raises(RuntimeError), tracking.start_run(cfg, "train") as tr:
        run_id = tr.run_id
        raise RuntimeError("boom")
    assert tracking.load_run(cfg, run_id).status == "FAILED"


def test_init_store_idempotent_with_marker_and_log_report(store, tmp_path):
    cfg = cfg_for(store, study="s2")
    marker = tmp_path / "m" / "exp.json"
    eid = tracking.init_store(cfg, marker)
    tracking._EXPERIMENTS.clear()  # as a fresh process would
    assert tracking.init_store(cfg) == eid
    m = json.loads(marker.read_text())
    assert m["experiment_id"] == eid and m["experiment"] == "hexfdi-s2"
    f = tmp_path / "table4.csv"
    f.write_text("a,b\n1,2\n")
    rid = tracking.log_report(cfg, [f], {"mean_error_pct": 4.7}, params={"sets": 10})
    rec = tracking.load_run(cfg, rid)
    assert rec.tags["hexfdi.stage"] == "report" and rec.metrics["mean_error_pct"] == 4.7
    assert rec.params["report.sets"] == "10" and "table4.csv" in rec.artifacts


def test_retry_on_locked_database_only():
    calls = []

    def flaky():
        calls.append(1)
        if len(calls) < 3:
            raise RuntimeError("(sqlite3.OperationalError) database is locked")
        return "ok"

    old = tracking.RETRY_BASE_S
    tracking.RETRY_BASE_S = 0.001
    try:
        assert tracking.with_retry(flaky) == "ok" and len(calls) == 3
        with pytest.raises(KeyError):
            tracking.with_retry(lambda: {}["x"])
    finally:
        tracking.RETRY_BASE_S = old


def test_flatten():
    assert tracking.flatten({"a": {"b": 1, "c": [1, 2]}, "d": None}) == {
        "a.b": "1", "a.c": "[1, 2]", "d": "None"}


WORKER = textwrap.dedent("""
    import sys
    from hexfdi import tracking
    from hexfdi.config import compose
    results, name = sys.argv[1], sys.argv[2]
    cfg = compose([f"paths.results={results}", "study=conc"])
    with tracking.start_run(cfg, "train", run_name=name) as tr:
        for step in range(40):
            tr.log_metrics({"loss": 1.0 / (step + 1), "worker": float(name[-1])}, step=step)
        tr.log_dict({"name": name}, "who.json")
        tr.log_params({"worker": name})
    print(tr.run_id)
""")


def test_two_processes_logging_at_once_into_a_fresh_store(tmp_path):
    results = tmp_path / "results"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent)}
    procs = [subprocess.Popen([sys.executable, "-c", WORKER, str(results), f"w{i}"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=env) for i in (1, 2)]
    outs = [p.communicate(timeout=240) for p in procs]
    for p, (_, err) in zip(procs, outs, strict=True):
        assert p.returncode == 0, err[-2000:]
    run_ids = [o.strip().splitlines()[-1] for o, _ in outs]
    cfg = compose([f"paths.results={results}", "study=conc"])
    runs = tracking.find_runs(cfg, "train")
    assert sorted(r.run_id for r in runs) == sorted(run_ids)
    for rid, name in zip(run_ids, ("w1", "w2"), strict=True):
        rec = tracking.load_run(cfg, rid)
        assert rec.status == "FINISHED" and rec.name == name and rec.params["worker"] == name
        hist = tracking.metric_history(cfg, rid, "loss")
        assert [s for s, _ in hist] == list(range(40))
        assert hist[-1][1] == pytest.approx(1 / 40)
        assert rec.metrics["worker"] == float(name[-1])
        assert "who.json" in rec.artifacts
    import mlflow

    exps = mlflow.MlflowClient(tracking.tracking_uri(cfg)).search_experiments()
    assert [e.name for e in exps if e.name.startswith("hexfdi-")] == ["hexfdi-conc"]


# ------------------------------------------------------------------ conventions a researcher sees


def test_experiment_opens_on_runs_and_runs_carry_mlflows_standard_tags(store):
    import getpass

    import mlflow

    cfg = cfg_for(store, study="tags")
    with tracking.start_run(cfg, "train", run_name="train tags perceptron-lbfgs") as tr:
        run_id = tr.run_id
    client = mlflow.MlflowClient(tracking.tracking_uri(cfg))
    exp = client.get_experiment_by_name("hexfdi-tags")
    assert exp.tags["mlflow.experimentKind"] == "custom_model_development"
    assert "tags" in exp.tags["mlflow.note.content"]
    rec = tracking.load_run(cfg, run_id)
    assert rec.name == "train tags perceptron-lbfgs"
    assert rec.tags["mlflow.user"] == getpass.getuser()
    assert rec.tags["mlflow.source.name"] == "hexfdi train"
    assert rec.tags["mlflow.source.type"] in ("LOCAL", "JOB")
    commit = tracking.git_commit()
    assert rec.tags["mlflow.source.git.commit"] == commit.removesuffix("-dirty")
    assert rec.tags["git.dirty"] == str(commit.endswith("-dirty")).lower()


def test_report_run_is_named_for_its_study_and_is_a_child_of_its_train_run(store, tmp_path):
    cfg = cfg_for(store, study="linked")
    with tracking.start_run(cfg, "train", run_name="train linked perceptron-lbfgs") as tr:
        train_id = tr.run_id
    f = tmp_path / "table4.md"
    f.write_text("| set |\n")
    rid = tracking.log_report(cfg, [f], {"table4.all.class_pct": 99.0},
                              params={"table4.all.n_undetected": 0}, train_run_id=train_id)
    rec = tracking.load_run(cfg, rid)
    assert rec.name == "report linked"
    assert rec.tags["mlflow.parentRunId"] == train_id
    assert rec.tags["hexfdi.train_run_id"] == train_id
    assert rec.params["report.table4.all.n_undetected"] == "0"
    assert "table4.all.n_undetected" not in rec.metrics
    # a train run id the store does not hold links nothing (no dangling parent)
    orphan = tracking.log_report(cfg, [f], {}, train_run_id="0" * 32)
    assert "mlflow.parentRunId" not in tracking.load_run(cfg, orphan).tags


def test_feature_table_is_the_training_runs_dataset_input(store, tmp_path):
    import mlflow
    import pandas as pd

    cfg = cfg_for(store, study="data")
    table = pd.DataFrame({"strain_out_1": [1e-5, 2e-5], "label": [0, 1]})
    path = tmp_path / "train.parquet"
    table.to_parquet(path)
    with tracking.start_run(cfg, "train") as tr:
        tr.log_dataset(table, path, "features-data", targets="label")
        run_id = tr.run_id
    inputs = mlflow.MlflowClient(tracking.tracking_uri(cfg)).get_run(run_id).inputs
    (ds,) = inputs.dataset_inputs
    assert ds.dataset.name == "features-data" and str(path.resolve()) in ds.dataset.source
    assert {t.key: t.value for t in ds.tags}["mlflow.data.context"] == "training"
    assert "label" in ds.dataset.schema


def test_registered_monitor_returns_class_probabilities_d_hat_and_interval(store, tmp_path):
    import mlflow
    import numpy as np
    import pandas as pd

    from hexfdi.models.bundle import bundle_from_dict, write_bundle
    from hexfdi.monitor import decide_means, pack_bundle
    from tests.monitor.conftest import make_bundle_dict

    bundle = bundle_from_dict(make_bundle_dict())
    path = tmp_path / "model.json"
    write_bundle(path, bundle)
    cfg = cfg_for(store, study="default")
    chans = list(bundle.channels)
    example = pd.DataFrame(bundle.mean + np.outer(np.arange(-2.0, 3.0), bundle.scale),
                           columns=chans)
    with tracking.start_run(cfg, "train") as tr:
        uri = tr.log_monitor_model(path, chans, bundle.classes, example,
                                   registered_model_name="hexfdi-default",
                                   alias=tracking.CHAMPION_ALIAS)
        run_id = tr.run_id
    assert uri and uri.startswith("models:/")
    client = mlflow.MlflowClient(tracking.tracking_uri(cfg))
    mv = client.get_model_version_by_alias("hexfdi-default", "champion")
    assert mv.run_id == run_id
    prev = mlflow.get_tracking_uri()
    mlflow.set_tracking_uri(tracking.tracking_uri(cfg))
    try:
        model = mlflow.pyfunc.load_model("models:/hexfdi-default@champion")
    finally:
        mlflow.set_tracking_uri(prev)
    sig = model.metadata.signature
    assert sig.inputs.input_names() == chans
    assert sig.outputs.input_names() == ["label", "p_healthy", "p_rotor1", "p_rotor2",
                                         "p_rotor6", "d_hat", "d_low", "d_high"]
    assert model.metadata.saved_input_example_info is not None
    # windows with boom 2 (then 6) unloaded: the less negative strain of a slower rotor
    means = np.tile(bundle.mean, (3, 1))
    means[1, 1] += 3 * bundle.scale[1]
    means[2, 5] += 3 * bundle.scale[5]
    got = model.predict(pd.DataFrame(means, columns=chans))
    want = decide_means(pack_bundle(bundle), means)
    assert list(got["label"]) == [int(v) for v in want[:, 0]] and list(got["label"])[1:] == [2, 6]
    np.testing.assert_array_equal(got[["d_hat", "d_low", "d_high"]].to_numpy(), want[:, 5:8])
    fault = got.iloc[1:]
    assert (fault.d_low < fault.d_hat).all() and (fault.d_hat < fault.d_high).all()
    assert np.isnan(got.loc[0, ["d_hat", "d_low", "d_high"]].to_numpy(float)).all()
    np.testing.assert_allclose(got.filter(like="p_").sum(axis=1), 1.0)


KILLED = textwrap.dedent("""
    import os, signal, sys
    from hexfdi import tracking
    from hexfdi.config import compose
    cfg = compose([f"paths.results={sys.argv[1]}", "study=killed"])
    with tracking.start_run(cfg, "train") as tr:
        print(tr.run_id, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
""")


def test_a_killed_run_is_marked_failed_when_the_study_next_starts(store):
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent)}
    res = subprocess.run([sys.executable, "-c", KILLED, str(store / "results")],
                         capture_output=True, text=True, env=env, timeout=240)
    assert res.returncode == -9, res.stderr[-2000:]
    run_id = res.stdout.split()[0]
    cfg = cfg_for(store, study="killed")
    assert tracking.load_run(cfg, run_id).status == "RUNNING"  # nothing could end it
    with tracking.start_run(cfg, "train") as tr:  # a live run is left alone
        live = tr.run_id
        tracking._EXPERIMENTS.clear()  # the next start, as a fresh process
        tracking.init_store(cfg)
        assert tracking.load_run(cfg, live).status == "RUNNING"
    rec = tracking.load_run(cfg, run_id)
    assert rec.status == "FAILED" and "ended without closing the run" in rec.tags[
        "hexfdi.failure"]


def test_report_stage_links_its_run_to_the_train_run_of_model_json(store, tmp_path):
    from hexfdi.stages import report as stage

    cfg = compose([f"paths.results={store / 'results'}", "study=stagelink",
                   f"paths.reports={tmp_path / 'reports'}"])
    with tracking.start_run(cfg, "train") as tr:
        train_id = tr.run_id
    model_dir = Path(cfg.paths.model_dir)
    model_dir.mkdir(parents=True)
    (model_dir / "model.json").write_text(json.dumps({"provenance": {"mlflow_run_id": train_id}}))
    out = Path(cfg.paths.report_dir)
    out.mkdir(parents=True)
    for f in ("table4.md", "table4.csv", "scenarios.csv", "README.md"):
        (out / f).write_text("x\n")
    stage._track(cfg, out, [], {"table4.all.class_pct": 98.5, "table4.all.n_undetected": 2.0})
    (rep,) = tracking.find_runs(cfg, "report")
    assert rep.name == "report stagelink" and rep.tags["mlflow.parentRunId"] == train_id
    assert rep.metrics == {"table4.all.class_pct": 98.5}
    assert rep.params["report.table4.all.n_undetected"] == "2"
