"""The portable export (model.json evaluated with numpy/numba) reproduces the torch perceptron
and statsmodels' Scheffé intervals; bundles load from paths and MLflow runs."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
import torch

from hexfdi.config import ConfigError
from hexfdi.models import perceptron as pmod
from hexfdi.models import regression as rmod
from hexfdi.models.bundle import bundle_from_dict, read_bundle, write_bundle
from hexfdi.monitor import decide_means, pack_bundle
from hexfdi.monitor.export import bundle_from_models, export_onnx, torch_module
from hexfdi.stages.bundles import load_bundle
from tests.monitor.conftest import make_bundle_dict


@pytest.fixture(scope="module")
def trained():
    """A small torch perceptron and three statsmodels regressions, as the train stage makes."""
    rng = np.random.default_rng(3)
    torch.manual_seed(0)
    X = -4e-5 + rng.normal(0, 3e-6, (400, 6))
    y = rng.choice([0, 1, 2, 6], 400)
    lin = torch.nn.Linear(6, 4, dtype=torch.float64)
    with torch.no_grad():
        lin.weight.copy_(torch.as_tensor(rng.normal(0, 2, (4, 6))))
        lin.bias.copy_(torch.as_tensor(rng.normal(0, 1, 4)))
    result = pmod.TrainResult(model=lin, scaler=pmod.fit_scaler(X), classes=(0, 1, 2, 6),
                              channels=tuple(f"strain_out_{i}" for i in range(1, 7)))
    fits = {}
    for k in (1, 2, 6):
        x = rng.uniform(0, 1, 200)
        fits[k] = rmod.fit_rotor(x, 0.02 + 0.95 * x + rng.normal(0, 0.04, 200), k)
    return result, fits, X, y


def test_json_bundle_reproduces_torch_and_statsmodels(trained, tmp_path):
    result, fits, X, _ = trained
    b = bundle_from_models(result, fits, window_s=1.0, stride_s=0.1, fs=10.0)
    write_bundle(tmp_path / "model.json", b)
    out = decide_means(pack_bundle(read_bundle(tmp_path / "model.json")), X)
    with torch.no_grad():
        p_torch = pmod.ProbabilityModule(result)(torch.as_tensor(X)).numpy()
    np.testing.assert_allclose(out[:, 1:5], p_torch, rtol=1e-12, atol=1e-14)
    assert np.array_equal(out[:, 0].astype(int), pmod.predict_labels(result, X))
    assert len(set(out[:, 0].astype(int))) > 2  # the comparison covers several classes
    for k in (1, 2, 6):
        sel = out[:, 0] == k
        mu = X[sel].mean(axis=1)
        x = (mu - X[sel, k - 1]) / mu  # Eq. 8
        d, lo, hi = rmod.band(fits[k], x)
        np.testing.assert_allclose(out[sel, 5:8], np.column_stack([d, lo, hi]), rtol=1e-10,
                                   atol=1e-12)


def test_torch_module_of_a_bundle_matches_the_kernel(tmp_path):
    b = bundle_from_dict(make_bundle_dict())
    X = -4e-5 + np.random.default_rng(0).normal(0, 4e-6, (64, 6))
    with torch.no_grad():
        p = torch_module(b)(torch.as_tensor(X)).numpy()
    np.testing.assert_allclose(decide_means(pack_bundle(b), X)[:, 1:5], p, rtol=1e-12)


def test_load_bundle_from_file_or_folder_and_clear_errors(tmp_path):
    b = bundle_from_dict(make_bundle_dict())
    write_bundle(tmp_path / "model.json", b)
    for src in (tmp_path / "model.json", tmp_path):
        assert np.array_equal(load_bundle(src).weight, b.weight)
    with pytest.raises(ConfigError, match="does not exist"):
        load_bundle(tmp_path / "absent.json")
    with pytest.raises(ConfigError, match="empty"):
        load_bundle("")
    with pytest.raises(ConfigError, match="models:/"):
        load_bundle("models:/only-a-name", cfg=object())


def test_load_bundle_from_an_mlflow_run(tmp_path):
    from hexfdi import tracking
    from hexfdi.config import compose

    cfg = compose([f"paths.results={tmp_path / 'results'}", "study=t"])
    b = bundle_from_dict(make_bundle_dict(seed=4))
    write_bundle(tmp_path / "model.json", b)
    with tracking.start_run(cfg, "train") as tr:
        tr.log_artifacts([tmp_path / "model.json"], "model")
        run_id = tr.run_id
    for src in (f"runs:/{run_id}", run_id, f"runs:/{run_id}/model/model.json"):
        assert np.array_equal(load_bundle(src, cfg).bias, b.bias)


@pytest.mark.skipif(importlib.util.find_spec("onnx") is None, reason="onnx not installed")
def test_onnx_export_reproduces_the_probabilities(tmp_path):  # pragma: no cover
    b = bundle_from_dict(make_bundle_dict())
    path = export_onnx(b, tmp_path / "perceptron.onnx")
    ort = pytest.importorskip("onnxruntime")
    X = -4e-5 + np.random.default_rng(0).normal(0, 4e-6, (16, 6))
    (p,) = ort.InferenceSession(str(path)).run(None, {"window_means": X})
    np.testing.assert_allclose(decide_means(pack_bundle(b), X)[:, 1:5], p, rtol=1e-9)


def test_onnx_export_without_onnx_is_a_clear_error(tmp_path):
    if importlib.util.find_spec("onnx") is not None:
        pytest.skip("onnx is installed")
    with pytest.raises(ConfigError, match="onnx"):
        export_onnx(bundle_from_dict(make_bundle_dict()), tmp_path / "p.onnx")


def test_corrupt_or_foreign_model_file_is_a_one_line_error(tmp_path):
    (tmp_path / "model.json").write_text('{"format": "hexfdi.monitor/1", "classes": [0, 1')
    (tmp_path / "perceptron.pt").write_bytes(b"\x80\x02PK\x03\x04torch")
    (tmp_path / "bad.json").write_text('{"format": "hexfdi.monitor/1"}')
    for src, what in (("model.json", "not a valid JSON bundle"),
                      ("perceptron.pt", "not a JSON bundle"), ("bad.json", "not a valid")):
        with pytest.raises(ConfigError, match=what) as e:
            load_bundle(tmp_path / src)
        assert "\n" not in str(e.value)


def test_runs_uri_outside_the_study_root_creates_no_store(tmp_path, monkeypatch):
    from hexfdi.config import compose

    monkeypatch.chdir(tmp_path)
    cfg = compose(["paths.results=results"])
    with pytest.raises(ConfigError, match="no MLflow store"):
        load_bundle("runs:/" + "a" * 32, cfg)
    with pytest.raises(ConfigError, match="no MLflow store"):
        load_bundle("models:/hexfdi-default/latest", cfg)
    assert not (tmp_path / "results").exists()


def test_artifact_path_leaving_the_store_is_refused_before_any_copy(tmp_path):
    from hexfdi import tracking
    from hexfdi.config import compose

    cfg = compose([f"paths.results={tmp_path / 'results'}", "study=t"])
    write_bundle(tmp_path / "model.json", bundle_from_dict(make_bundle_dict()))
    with tracking.start_run(cfg, "train") as tr:
        tr.log_artifacts([tmp_path / "model.json"], "model")
        run_id = tr.run_id
    (tmp_path / "secret.json").write_text("{}")
    for art in ("../../secret.json", "model/../../x", "/etc/passwd"):
        with pytest.raises(ConfigError, match="leaves the run's artifact store"):
            load_bundle(f"runs:/{run_id}/{art}", cfg)
    with pytest.raises(ConfigError, match="not an MLflow run id"):
        load_bundle("runs:/not-a-run/model/model.json", cfg)
