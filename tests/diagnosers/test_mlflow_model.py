"""Every diagnoser, not only the paper's, is the registered MLflow monitor: its pyfunc decides
as the diagnoser's own step does, and ``hexfdi monitor`` reads its bundle back from
``models:/`` (real SQLite store, real pyfunc; hexfdi/tracking.py, hexfdi/stages/bundles.py)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from hexfdi import diagnosers, tracking
from hexfdi.config import compose
from tests.diagnosers.conftest import CHANNELS


@pytest.mark.parametrize("name", ["kofn", "allocation"])
def test_a_diagnosers_registered_monitor_decides_as_its_own_step(name, fitted, tmp_path):
    import mlflow

    from hexfdi.monitor.stage import load_model

    doc = fitted[name]
    path = tmp_path / "model.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    cfg = compose([f"paths.results={tmp_path / 'results'}", f"study={name}"])
    rng = np.random.default_rng(3)
    means = np.full((12, 6), -40e-6) + rng.normal(0, 0.3e-6, (12, 6))
    means[6:, 1] *= 0.4  # rotor 2 degraded from the 7th window on
    example = pd.DataFrame(means[:5], columns=list(CHANNELS))
    with tracking.start_run(cfg, "train") as tr:
        tr.log_artifacts([path], "model")  # as the train stage does: model/model.json
        uri = tr.log_monitor_model(path, list(doc["channels"]), list(doc["classes"]), example,
                                   registered_model_name=f"hexfdi-{name}")
    assert uri and uri.startswith("models:/")
    prev = mlflow.get_tracking_uri()
    mlflow.set_tracking_uri(tracking.tracking_uri(cfg))
    try:
        model = mlflow.pyfunc.load_model(f"models:/hexfdi-{name}/latest")
    finally:
        mlflow.set_tracking_uri(prev)
    got = model.predict(pd.DataFrame(means, columns=list(CHANNELS)))
    dec = diagnosers.load(doc)
    dec.reset()
    want = np.vstack([dec.step(m) for m in means])
    assert list(got["label"]) == [int(v) for v in want[:, 0]]
    assert got["label"].iloc[-1] == 2
    K = len(doc["classes"])
    np.testing.assert_array_equal(got[["d_hat", "d_low", "d_high"]].to_numpy(), want[:, K + 1:])
    # the monitor stage reads the same bundle back from the registry
    model2, _ = load_model(f"models:/hexfdi-{name}/latest", cfg)
    assert getattr(model2, "method", None) == doc["method"]
