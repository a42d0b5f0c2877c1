"""Training: perceptron and per-rotor Scheffé regressions from the feature table, the portable
bundle, the metrics and figures (:func:`train_models`), and the other diagnosers
(:func:`fit_diagnoser`). The ``train`` stage that reads the table, writes the files and logs
the run to MLflow is hexfdi/stages/train.py (the edge rule keeps atomic writes and MLflow out
of this module, tests/test_edge_rules.py); what it writes:

``hexfdi train <overrides>`` reads ``cfg.paths.features`` and writes into ``cfg.paths.model_dir``
(each file atomically): ``model.json`` (architecture.md bundle), ``perceptron.pt`` (state dict +
scaler), ``metrics.json`` (confusion matrix and accuracies of the held-out test split, R², RMSE
and interval widths beside the paper's), ``confusion.png`` and ``regression_r{k}.png``.
With ``tracking.enabled`` the run ``train <study> perceptron-<optimizer>`` (tagged study/stage/
config hash/git commit/user/source) gets the params, loss and accuracy per epoch, final metrics
(counts such as epochs as params), the feature table as its training dataset input, the torch
perceptron (scaler folded in) as a LoggedModel, the whole monitor as the pyfunc model
``monitor`` (hexfdi.tracking.Tracker.log_monitor_model: class, probabilities, d̂ and interval),
registered as a new version of ``hexfdi-<study>`` (alias ``@champion`` for the default study),
so ``monitor.model=models:/hexfdi-<study>/latest`` finds this run, and every file above as
artifacts under ``model/`` (``model/model.json`` is what the monitor downloads).

The perceptron trains on the ``balanced`` rows of the table, split 50:25:25 stratified by class
(seed ``model.perceptron.seed``); the scaler is fitted on the learn split only. The regressions use
every fault window of their rotor.

Another diagnoser (``model=<name>``, conf/model/<name>.yaml; hexfdi.diagnosers): the paper's
models are fitted first as above (most methods reuse its perceptron or lines, and Tables 2–3 of
the report stay the paper's reference), then the method is fitted on the same table
(:func:`fit_diagnoser`; the sequential rules also read the training records' window streams,
formed as the monitor forms them) and ``model.json`` is its bundle (format
``hexfdi.diagnoser/1``), which ``hexfdi monitor`` decides with. ``perceptron.pt``, the
figures and ``metrics.json`` are the paper's models of the same table, plus
``metrics.json["diagnoser"]`` (method, params, the fit's own record). The MLflow run logs
model.json as an artifact and registers the pyfunc ``monitor`` model for every method (its
wrapper evaluates the paper's bundle with the monitor's kernel and any other bundle with its
per-window step). ``model=paper`` is the code path of before, so its model.json does not move.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hexfdi import labels
from hexfdi.features import class_counts, feature_columns
from hexfdi.models import bundle as bundle_mod
from hexfdi.models import perceptron as pmod
from hexfdi.models import regression as rmod


@dataclass
class TrainOutputs:
    result: pmod.TrainResult
    split: pmod.Split
    fits: dict[int, rmod.RegressionFit]
    bundle: bundle_mod.Bundle
    metrics: dict[str, Any]
    confusion: np.ndarray
    figures: dict[str, Any] = field(default_factory=dict)  # file name -> matplotlib Figure


def _check_table(table: pd.DataFrame, cs: labels.ClassSet = labels.PAPER,
                 channels: tuple[str, ...] = ()) -> None:
    need = ["label", "degradation", *feature_columns(channels)]
    missing = [c for c in need if c not in table.columns]
    if missing:
        raise ValueError(f"feature table lacks columns {missing}")
    cs.check_labels(table["label"].unique().tolist(), "feature table: labels")


def train_models(table: pd.DataFrame, cfg: Any, provenance: dict[str, Any] | None = None
                 ) -> TrainOutputs:
    """Everything the stage computes, without I/O (``cfg``: the composed config)."""
    cs = labels.from_config(cfg)
    classes = cs.classes
    channels = tuple(str(c) for c in cfg.features.channels)
    _check_table(table, cs, channels)
    pc, rc = cfg.model.perceptron, cfg.model.regression
    bal = table[table["balanced"]] if "balanced" in table.columns else table
    present = sorted(int(c) for c in bal["label"].unique())
    if present != list(classes):
        raise ValueError(f"feature table: the classifier needs every class {list(classes)}, "
                         f"found {present}")
    X = bal[list(feature_columns(channels))].to_numpy(np.float64)
    y = bal["label"].to_numpy(np.int64)
    result, split = pmod.train_on_split(X, y, pc, classes, channels)
    acc = {}
    for name, idx in (("learn", split.learn), ("val", split.val), ("test", split.test)):
        acc[name] = float(np.mean(pmod.predict_labels(result, X[idx]) == y[idx]))
    cm = pmod.confusion_matrix(y[split.test], pmod.predict_labels(result, X[split.test]), classes)

    fits = rmod.fit_regressions(table, list(rc.rotors), float(rc.alpha), str(rc.interval),
                                bool(rc.simultaneous))
    b = bundle_mod.Bundle(
        classes=classes, channels=channels, window_s=float(cfg.features.window),
        stride_s=float(cfg.features.stride), fs=float(cfg.sim.sensors.fs),
        mean=result.scaler.mean.copy(), scale=result.scaler.scale.copy(), weight=result.weight,
        bias=result.bias, regressions={k: rmod.to_bundle(f) for k, f in fits.items()},
        provenance=dict(provenance or {}))
    metrics = {
        "perceptron": {
            "classes": list(classes), "confusion_test": cm.tolist(),
            "confusion_rows": "true class", "confusion_columns": "predicted class",
            "accuracy_learn": acc["learn"], "accuracy_val": acc["val"],
            "accuracy_test": acc["test"], "n_learn": int(split.learn.size),
            "n_val": int(split.val.size), "n_test": int(split.test.size),
            "best_epoch": result.best_epoch, "epochs": result.epochs,
            "stopped_early": result.stopped_early, "optimizer": str(pc.optimizer),
            "val_loss_best": float(min(result.history["val_loss"])),
        },
        "regression": {str(k): rmod.summary(f) for k, f in fits.items()},
        "paper": {"r2": {str(k): v for k, v in rmod.PAPER_R2.items()},
                  "rmse_pct": {str(k): v for k, v in rmod.PAPER_RMSE_PCT.items()}},
        "features": {"n_windows": len(table), "counts": _str_keys(class_counts(
                         table, classes=classes)),
                     "balanced_counts": _str_keys(class_counts(
                         table, balanced_only="balanced" in table.columns, classes=classes))},
        "provenance": dict(provenance or {}),
    }
    out = TrainOutputs(result=result, split=split, fits=fits, bundle=b, metrics=metrics,
                       confusion=cm)
    out.figures = make_figures(out)
    return out


def _str_keys(d: dict[int, int]) -> dict[str, int]:
    return {str(k): v for k, v in d.items()}


def make_figures(out: TrainOutputs) -> dict[str, Any]:
    from matplotlib.figure import Figure

    figs: dict[str, Any] = {}
    cm = out.confusion
    fig = Figure(figsize=(4.8, 4.2), layout="constrained")
    ax = fig.add_subplot()
    ax.imshow(cm, cmap="Blues")
    names = [labels.class_name(c) for c in out.bundle.classes]
    ax.set_xticks(range(len(names)), names)
    ax.set_yticks(range(len(names)), names)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    for i in range(cm.shape[0]):
        for j in range(cm.shape[1]):
            ax.text(j, i, str(cm[i, j]), ha="center", va="center",
                    color="white" if cm[i, j] > cm.max() / 2 else "black")
    acc = out.metrics["perceptron"]["accuracy_test"]
    ax.set_title(f"held-out test split: accuracy {100 * acc:.2f} %")
    figs["confusion.png"] = fig

    for k, f in out.fits.items():
        fig = Figure(figsize=(5.5, 4.2), layout="constrained")
        ax = fig.add_subplot()
        ax.plot(f.x, 100 * f.y, ".", ms=3 if f.n > 200 else 6, alpha=0.4 if f.n > 200 else 0.8,
                label="training windows")
        xs = np.linspace(min(f.x.min(), 0.0), max(f.x.max(), 1.0), 200)
        d, lo, hi = rmod.band(f, xs)
        kind = ("Scheffé " if f.simultaneous else "") + f.interval
        ax.plot(xs, 100 * d, "k-", label=f"fit d = {f.beta[0]:.3f} + {f.beta[1]:.3f} x")
        ax.fill_between(xs, 100 * lo, 100 * hi, color="C1", alpha=0.3,
                        label=f"{100 * (1 - f.alpha):g} % {kind} band")
        ax.set_xlabel("normalised strain x = (μ_ε − ε_k)/μ_ε")
        ax.set_ylabel("degradation (%)")
        pr2, prm = rmod.PAPER_R2.get(k), rmod.PAPER_RMSE_PCT.get(k)
        paper = f" (paper {pr2}, {prm} %)" if pr2 is not None else ""
        ax.set_title(f"rotor {k}: R² = {f.r2:.3f}, RMSE = {f.rmse_pct:.2f} %{paper}",
                     fontsize=9)
        ax.legend(fontsize=8, loc="upper left")
        figs[f"regression_r{k}.png"] = fig
    return figs


def model_label(cfg: Any) -> str:
    """What the run trains, for its name: 'perceptron-lbfgs' (the paper, with its optimiser),
    else the diagnoser's name ('kofn')."""
    name = str(cfg.model.name)
    return f"perceptron-{cfg.model.perceptron.optimizer}" if name == "paper" else name


def training_ids(cfg: Any) -> list[str]:
    """Ids of the study's training scenarios (``paths.index``)."""
    from hexfdi.config import ConfigError

    path = Path(cfg.paths.index)
    if not path.exists():
        raise ConfigError(f"paths.index = {str(path)!r} does not exist (run the study's "
                          "scenarios rule first)")
    idx = pd.read_parquet(path, columns=["id", "phase"])
    return idx.loc[idx["phase"] == "train", "id"].astype(str).tolist()


def fit_diagnoser(table: pd.DataFrame, cfg: Any, paper: bundle_mod.Bundle,
                  provenance: dict[str, Any], train_records: Any = None) -> dict[str, Any]:
    """The bundle document of the method ``cfg.model.name`` fitted on ``table`` (no I/O when
    ``train_records`` is given; else the sequential rules read the study's training records).
    ``paper``: the paper's bundle of the same table (the parts the method shares with it)."""
    from omegaconf import DictConfig, OmegaConf

    from hexfdi import diagnosers
    from hexfdi.diagnosers.base import FitContext
    from hexfdi.diagnosers.stream import study_streams

    name = str(cfg.model.name)
    method = diagnosers.get(name)
    p = cfg.model.params
    params = OmegaConf.to_container(p, resolve=True) if isinstance(p, DictConfig) else dict(p)
    stride = float(cfg.features.stride)
    if train_records is None:
        train_records = (study_streams(cfg, training_ids(cfg), paper.channels, paper.fs,
                                       paper.window_s, stride)
                         if getattr(method, "needs_streams", False) else ())
    ctx = FitContext(classes=labels.from_config(cfg), channels=tuple(paper.channels),
                     window_s=float(paper.window_s), stride_s=stride, fs=float(paper.fs),
                     seed=int(cfg.grid.seed), train_records=train_records,
                     provenance=dict(provenance), cfg=cfg, paper=paper)
    return method.fit(table, params, ctx)
