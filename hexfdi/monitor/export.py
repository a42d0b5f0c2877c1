"""The trained monitor as one portable file.

The portable export IS the JSON bundle ``model.json`` (architecture.md "Trained monitor bundle",
written by hexfdi.models.bundle): scaler, perceptron weights and the three regressions with
everything their intervals need (β, (XᵀX)⁻¹, s², multiplier, interval kind). It is evaluated with
numpy/numba only (hexfdi.monitor.batch.decide_into), no torch, statsmodels or MLflow; the test
tests/monitor/test_export.py shows that it reproduces the torch perceptron's probabilities and
classes and statsmodels' Scheffé intervals.

Public API::

    bundle_from_models(result, fits, *, window_s, stride_s, fs, provenance=None) -> Bundle
        from a trained hexfdi.models.perceptron.TrainResult and {rotor: RegressionFit}
    torch_module(bundle) -> torch.nn.Module      raw window means -> probabilities (float64)
    export_onnx(bundle, path) -> Path            optional: needs the ``onnx`` package

Loading a bundle from a path or an MLflow run or registered model (``load_bundle``) is the
stages' part: :mod:`hexfdi.stages.bundles`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hexfdi.config import ConfigError


def bundle_from_models(result: Any, fits: Mapping[int, Any], *, window_s: float, stride_s: float,
                       fs: float, provenance: Mapping[str, Any] | None = None) -> Any:
    """A Bundle from a trained perceptron (TrainResult) and the per-rotor RegressionFits."""
    from hexfdi.models import bundle as bmod
    from hexfdi.models import regression as rmod

    channels = tuple(result.channels) or tuple(f"strain_out_{i}" for i in range(1, 7))
    return bmod.Bundle(classes=tuple(int(c) for c in result.classes), channels=channels,
                       window_s=float(window_s), stride_s=float(stride_s), fs=float(fs),
                       mean=result.scaler.mean.copy(), scale=result.scaler.scale.copy(),
                       weight=result.weight, bias=result.bias,
                       regressions={int(k): rmod.to_bundle(f) for k, f in fits.items()},
                       provenance=dict(provenance or {}))


def torch_module(bundle: Any) -> Any:
    """The bundle's classifier as a float64 torch module: window means -> probabilities."""
    import torch

    from hexfdi.monitor.batch import as_bundle

    b = as_bundle(bundle)

    class _Probabilities(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.register_buffer("mean", torch.as_tensor(b.mean, dtype=torch.float64))
            self.register_buffer("scale", torch.as_tensor(b.scale, dtype=torch.float64))
            self.linear = torch.nn.Linear(b.weight.shape[1], b.weight.shape[0],
                                          dtype=torch.float64)
            with torch.no_grad():
                self.linear.weight.copy_(torch.as_tensor(b.weight))
                self.linear.bias.copy_(torch.as_tensor(b.bias))

        def forward(self, x: torch.Tensor) -> torch.Tensor:
            return torch.softmax(self.linear((x - self.mean) / self.scale), dim=1)

    return _Probabilities().eval()


def export_onnx(bundle: Any, path: str | os.PathLike) -> Path:
    """The classifier (scaler + perceptron + softmax) as ONNX via torch.onnx (needs ``onnx``).

    The regressions are two coefficients each and stay in model.json; ONNX is offered for
    runtimes that want the classifier as a graph.
    """
    try:
        import onnx  # noqa: F401
    except ImportError:
        raise ConfigError("export_onnx needs the optional 'onnx' package "
                          "(pip install onnx); model.json is the portable export") from None
    import torch

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    module = torch_module(bundle)
    example = torch.as_tensor(module.mean[None, :].clone())
    torch.onnx.export(module, (example,), str(path), input_names=["window_means"],
                      output_names=["probabilities"],
                      dynamic_axes={"window_means": {0: "n"}, "probabilities": {0: "n"}})
    return path
