"""The train stage end to end: records -> features -> bundle, files and the MLflow run."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hexfdi.config import compose
from hexfdi.features import FEATURE_COLUMNS
from hexfdi.models import bundle as bm
from hexfdi.models import perceptron as pm
from hexfdi.stages.features import build_training_table


def _load_sibling(name: str):
    # the suite runs with --import-mode=importlib: sibling test modules are not importable
    spec = importlib.util.spec_from_file_location(f"_hexfdi_{name}",
                                                  Path(__file__).with_name(f"{name}.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


make_record = _load_sibling("test_features").make_record


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """A small training set: 2 flight states, healthy + 3 rotors × 3 degradations."""
    root = tmp_path_factory.mktemp("study")
    sim = root / "results" / "st" / "sim"
    sim.mkdir(parents=True)
    rows, i = [], 0
    for speed, weight in ((4.0, 2.0), (8.0, 4.0)):
        i += 1
        make_record(sim / f"h{i}.parquet", f"h{i}", duration=30.0, speed=speed, weight=weight,
                    seed=i)
        rows.append(f"h{i}")
        for k in (1, 2, 6):
            for d in (0.1, 0.5, 0.9):
                i += 1
                make_record(sim / f"f{i}.parquet", f"f{i}", health=f"rotor{k}", rotor=k,
                            degradation=d, duration=12.0, speed=speed, weight=weight, seed=i)
                rows.append(f"f{i}")
    pd.DataFrame({"id": rows, "phase": "train"}).to_parquet(root / "results" / "st" /
                                                           "scenarios.parquet")
    return root


def cfg_for(root, *extra):
    return compose([f"paths.results={root / 'results'}", "study=st", *extra])


def test_train_stage_writes_bundle_and_logs_run(study):
    from hexfdi import tracking
    from hexfdi.stages import features, train

    cfg = cfg_for(study)
    assert features.run(cfg) == 0
    assert train.run(cfg) == 0
    mdir = study / "results" / "st" / "model"
    names = {"model.json", "perceptron.pt", "metrics.json", "confusion.png",
             "regression_r1.png", "regression_r2.png", "regression_r6.png"}
    assert names <= {p.name for p in mdir.iterdir()}
    b = bm.read_bundle(mdir / "model.json")
    metrics = json.loads((mdir / "metrics.json").read_text())
    p = metrics["perceptron"]
    assert p["accuracy_test"] == 1.0  # the synthetic classes are well separated
    cm = np.array(p["confusion_test"])
    assert cm.trace() == cm.sum() == p["n_test"]
    for k in ("1", "2", "6"):
        r = metrics["regression"][k]
        assert r["r2"] > 0.99 and r["paper_r2"] is not None and r["paper_rmse_pct"] > 0
    assert b.provenance["study"] == "st" and b.provenance["mlflow_run_id"]

    # the portable numpy bundle reproduces the torch model's probabilities
    table = pd.read_parquet(cfg.paths.features)
    X = table[list(FEATURE_COLUMNS)].to_numpy()
    torch_p = pm.predict_proba(pm.load_perceptron(mdir / "perceptron.pt"), X)
    np.testing.assert_allclose(bm.predict_proba(b, X), torch_p, rtol=1e-9, atol=1e-12)
    # ... and a degradation estimate close to the truth on the training windows of rotor 2
    r2 = table[table.label == 2]
    d_hat, lo, hi = bm.quantify(b, 2, r2[list(FEATURE_COLUMNS)].to_numpy())
    assert np.mean((lo <= r2.degradation) & (r2.degradation <= hi)) > 0.95

    rec = tracking.load_run(cfg, b.provenance["mlflow_run_id"])
    assert rec.status == "FINISHED" and rec.tags["hexfdi.stage"] == "train"
    assert rec.tags["hexfdi.config_hash"] == b.provenance["config_hash"]
    assert rec.metrics["accuracy_test"] == 1.0 and "r2_r6" in rec.metrics
    hist = tracking.metric_history(cfg, rec.run_id, "val_loss")
    assert len(hist) == p["epochs"]
    assert {f"model/{n}" for n in names} | {"plots/confusion.png", "config.json"} <= \
        set(rec.artifacts)
    # the torch model (scaler folded in) is an MLflow 3 LoggedModel that loads and predicts
    import torch

    models = tracking.logged_models(cfg, rec.run_id)
    assert sorted(models) == ["monitor", "perceptron"]
    assert models["perceptron"].startswith("models:/")
    loaded = tracking.load_torch_model(cfg, models["perceptron"])
    import mlflow

    versions = mlflow.MlflowClient(tracking.tracking_uri(cfg)).search_model_versions(
        "name = 'hexfdi-st'")
    assert [v.run_id for v in versions] == [rec.run_id]

    with torch.no_grad():
        np.testing.assert_allclose(loaded(torch.tensor(X[:20])).numpy(), torch_p[:20],
                                   rtol=1e-9)


def test_same_data_and_seed_give_identical_bundle(study):
    from hexfdi.train import train_models

    cfg = cfg_for(study, "tracking=off")
    paths = sorted((study / "results" / "st" / "sim").glob("*.parquet"))
    table = build_training_table(paths, cfg.features, seed=1)
    a = bm.bundle_to_dict(train_models(table, cfg).bundle)
    b = bm.bundle_to_dict(train_models(table, cfg).bundle)
    assert a == b
    c = bm.bundle_to_dict(train_models(table, cfg_for(study, "tracking=off",
                                                      "model.perceptron.seed=5")).bundle)
    assert c["perceptron"] != a["perceptron"]


def test_cli_train_without_tracking(study, tmp_path, capsys):
    from hexfdi.cli import main

    over = [f"paths.results={study / 'results'}", "study=st", "tracking=off",
            f"paths.reports={tmp_path}", f"paths.model_dir={tmp_path / 'm'}",
            "model.regression.interval=curve"]
    assert main(["features", *over]) == 0
    assert main(["train", *over]) == 0
    b = bm.read_bundle(tmp_path / "m" / "model.json")
    assert b.provenance["mlflow_run_id"] is None
    assert all(r.interval == "curve" for r in b.regressions.values())
    assert "test accuracy" in capsys.readouterr().out


def test_train_rejects_table_without_all_classes(study):
    from hexfdi.train import train_models

    cfg = cfg_for(study, "tracking=off")
    table = pd.read_parquet(cfg.paths.features) if (study / "results" / "st" / "features"
                                                    ).exists() else None
    if table is None:
        paths = sorted((study / "results" / "st" / "sim").glob("*.parquet"))
        table = build_training_table(paths, cfg.features)
    with pytest.raises(ValueError, match="every class"):
        train_models(table[table.label != 6], cfg)


def test_missing_inputs_are_one_line_errors(tmp_path, capsys):
    from hexfdi.cli import main

    over = [f"paths.results={tmp_path}", "study=none", "tracking=off"]
    assert main(["train", *over]) == 2
    assert "paths.features" in capsys.readouterr().err
    assert main(["features", *over]) == 2
    assert "paths.index" in capsys.readouterr().err
