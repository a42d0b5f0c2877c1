"""Softmax perceptron of the classifier (mission.md §3): torch ``Linear(6, 4)`` on standardised
window means, cross-entropy loss, stratified learn/validation/test split, early stopping on the
validation loss, seeded and reproducible.

Public API::

    fit_scaler(X) -> Scaler                     mean and population std (ddof=0) of the learn split
    stratified_split(y, fractions, seed) -> Split   index arrays learn/val/test, per-class cut
    train_perceptron(X_learn, y_learn, X_val, y_val, cfg=None, classes=CLASSES) -> TrainResult
    predict_labels(result, X) -> (m,) labels;  predict_proba(result, X) -> (m, 4)
    confusion_matrix(y_true, y_pred, classes) -> (k, k) int (rows true, columns predicted)
    save_perceptron(path, result) / load_perceptron(path) -> TrainResult   (perceptron.pt)

Training runs in float64 on the full batch. ``optimizer='lbfgs'`` (default) takes one L-BFGS
step of up to 20 inner iterations per epoch with a strong-Wolfe line search (its unit initial step
replaces ``lr``, which only the Adam path uses); ``'adam'`` takes one full-batch Adam step per
epoch. After every epoch the validation loss is evaluated; training stops when it has not
improved by more than 1e-9 (relative) for ``patience`` epochs and the best weights are restored.
Reproducibility: weights are initialised under ``torch.manual_seed(seed)`` with a private
generator state and deterministic algorithms, so the same data and seed give identical weights.
Threads: ``threads`` (default 1) is set with ``torch.set_num_threads`` for the duration of the fit
and the caller's setting restored afterwards (``threads=None`` keeps the caller's). A 6 × 4 layer on
a few thousand rows is far too small to share between threads: on a loaded 2-core machine one
thread fitted 3000 rows in 0.34 s, two threads took 5.6 s (OpenMP synchronisation per tiny op).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hexfdi import labels
from hexfdi.atomic import atomic_path
from hexfdi.config import ConfigError

CLASSES = labels.PAPER.classes  # default class set (hexfdi.labels)
LBFGS_INNER = 20
MIN_REL_IMPROVEMENT = 1e-9


@dataclass(frozen=True)
class Scaler:
    mean: np.ndarray
    scale: np.ndarray

    def transform(self, X: Any) -> np.ndarray:
        return (np.asarray(X, dtype=np.float64) - self.mean) / self.scale


def fit_scaler(X: Any) -> Scaler:
    """Standardisation fitted on ``X`` (the learn split only); a constant column gets scale 1."""
    X = np.asarray(X, dtype=np.float64)
    mean = X.mean(axis=0)
    scale = X.std(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    return Scaler(mean, scale)


@dataclass(frozen=True)
class Split:
    learn: np.ndarray
    val: np.ndarray
    test: np.ndarray


def stratified_split(y: Any, fractions: Sequence[float] = (0.5, 0.25, 0.25), seed: int = 0
                     ) -> Split:
    """Per class: seeded permutation, then cut at round(n·f1) and round(n·(f1+f2)).

    Every class is split in the same proportions, so each part keeps the class balance.
    """
    y = np.asarray(y)
    f = np.asarray(fractions, dtype=np.float64)
    if f.shape != (3,) or np.any(f <= 0) or abs(f.sum() - 1) > 1e-9:
        raise ConfigError(f"model.perceptron.split = {list(fractions)} must be 3 positive "
                          "fractions (learn, validation, test) summing to 1")
    rng = np.random.default_rng(seed)
    parts: list[list[np.ndarray]] = [[], [], []]
    for c in np.unique(y):
        idx = np.flatnonzero(y == c)
        idx = idx[rng.permutation(idx.size)]
        a = int(round(idx.size * f[0]))
        b = int(round(idx.size * (f[0] + f[1])))
        for part, sl in zip(parts, (idx[:a], idx[a:b], idx[b:]), strict=True):
            part.append(sl)
    learn, val, test = (np.sort(np.concatenate(p)) for p in parts)
    return Split(learn, val, test)


@dataclass
class TrainResult:
    model: torch.nn.Linear
    scaler: Scaler
    classes: tuple[int, ...]
    channels: tuple[str, ...] = ()
    history: dict[str, list[float]] = field(default_factory=dict)  # per epoch
    best_epoch: int = 0
    epochs: int = 0
    stopped_early: bool = False

    @property
    def weight(self) -> np.ndarray:
        return self.model.weight.detach().cpu().numpy().astype(np.float64)

    @property
    def bias(self) -> np.ndarray:
        return self.model.bias.detach().cpu().numpy().astype(np.float64)


def _get(cfg: Any, key: str, default: Any) -> Any:
    if cfg is None:
        return default
    if isinstance(cfg, Mapping):
        return cfg.get(key, default)
    return getattr(cfg, key, default)


def _class_index(y: Any, classes: Sequence[int]) -> torch.Tensor:
    y = np.asarray(y)
    lut = {int(c): i for i, c in enumerate(classes)}
    unknown = sorted(set(np.unique(y).tolist()) - set(lut))
    if unknown:
        raise ValueError(f"labels {unknown} are not among the classes {list(classes)}")
    return torch.as_tensor(np.fromiter((lut[int(v)] for v in y), np.int64, y.size))


def train_perceptron(X_learn: Any, y_learn: Any, X_val: Any, y_val: Any, cfg: Any = None,
                     classes: Sequence[int] = CLASSES, channels: Sequence[str] = (),
                     threads: int | None = 1) -> TrainResult:
    """Fit ``Linear(c, len(classes))`` with cross-entropy; ``cfg`` is a PerceptronConfig-like
    object or mapping (optimizer, lr, max_epochs, patience, weight_decay, seed)."""
    threads_before = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(int(threads))
    try:
        return _train(X_learn, y_learn, X_val, y_val, cfg, classes, channels)
    finally:
        torch.set_num_threads(threads_before)


def train_on_split(X: Any, y: Any, cfg: Any, classes: Sequence[int] = CLASSES,
                   channels: Sequence[str] = ()) -> tuple[TrainResult, Split]:
    """Table 2's recipe on one table: the stratified learn/validation/test split of ``cfg.split``
    (seed ``cfg.seed``), then :func:`train_perceptron` on learn with early stopping on
    validation; the split is returned for scoring on its test part."""
    split = stratified_split(y, list(cfg.split), int(cfg.seed))
    res = train_perceptron(X[split.learn], y[split.learn], X[split.val], y[split.val], cfg,
                           classes, channels)
    return res, split


def _train(X_learn: Any, y_learn: Any, X_val: Any, y_val: Any, cfg: Any,
           classes: Sequence[int], channels: Sequence[str]) -> TrainResult:
    optimizer = str(_get(cfg, "optimizer", "lbfgs"))
    lr = float(_get(cfg, "lr", 0.05))
    max_epochs = int(_get(cfg, "max_epochs", 500))
    patience = int(_get(cfg, "patience", 20))
    wd = float(_get(cfg, "weight_decay", 0.0))
    seed = int(_get(cfg, "seed", 0))
    if optimizer not in ("lbfgs", "adam"):
        raise ConfigError(f"model.perceptron.optimizer = {optimizer!r} is not one of lbfgs|adam")
    X_learn = np.asarray(X_learn, dtype=np.float64)
    X_val = np.asarray(X_val, dtype=np.float64)
    if X_learn.ndim != 2 or X_learn.shape[0] == 0 or X_val.shape[0] == 0:
        raise ValueError(f"train_perceptron: need non-empty 2-D learn and validation sets, got "
                         f"{X_learn.shape} and {X_val.shape}")
    scaler = fit_scaler(X_learn)
    xl = torch.as_tensor(scaler.transform(X_learn))
    xv = torch.as_tensor(scaler.transform(X_val))
    yl = _class_index(y_learn, classes)
    yv = _class_index(y_val, classes)

    det_before = torch.are_deterministic_algorithms_enabled()
    torch.use_deterministic_algorithms(True)
    try:
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            model = torch.nn.Linear(X_learn.shape[1], len(classes), dtype=torch.float64)
        loss_fn = torch.nn.CrossEntropyLoss()

        def objective(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
            loss = loss_fn(model(x), y)
            if wd > 0:
                loss = loss + 0.5 * wd * (model.weight ** 2).sum()
            return loss

        if optimizer == "lbfgs":
            opt: torch.optim.Optimizer = torch.optim.LBFGS(
                model.parameters(), lr=1.0, max_iter=LBFGS_INNER, history_size=20,
                line_search_fn="strong_wolfe", tolerance_grad=1e-12, tolerance_change=1e-14)
        else:
            opt = torch.optim.Adam(model.parameters(), lr=lr)

        def closure() -> torch.Tensor:
            opt.zero_grad()
            loss = objective(xl, yl)
            loss.backward()
            return loss

        history: dict[str, list[float]] = {"learn_loss": [], "val_loss": [], "learn_accuracy": [],
                                           "val_accuracy": []}
        best = (float("inf"), 0, {k: v.clone() for k, v in model.state_dict().items()})
        wait = 0
        epoch = 0
        stopped = False
        for epoch in range(1, max_epochs + 1):
            opt.step(closure)
            with torch.no_grad():
                zl, zv = model(xl), model(xv)
                ll = float(objective(xl, yl))
                lv = float(loss_fn(zv, yv))
                history["learn_loss"].append(ll)
                history["val_loss"].append(lv)
                history["learn_accuracy"].append(float((zl.argmax(1) == yl).double().mean()))
                history["val_accuracy"].append(float((zv.argmax(1) == yv).double().mean()))
            if not np.isfinite(lv):
                raise FloatingPointError(f"perceptron: validation loss became {lv} at epoch "
                                         f"{epoch} (lower model.perceptron.lr)")
            if lv < best[0] * (1 - MIN_REL_IMPROVEMENT):
                best = (lv, epoch, {k: v.clone() for k, v in model.state_dict().items()})
                wait = 0
            else:
                wait += 1
                if wait >= patience:
                    stopped = True
                    break
        model.load_state_dict(best[2])
    finally:
        torch.use_deterministic_algorithms(det_before)
    return TrainResult(model=model, scaler=scaler, classes=tuple(int(c) for c in classes),
                       channels=tuple(channels), history=history, best_epoch=best[1],
                       epochs=epoch, stopped_early=stopped)


def predict_proba(result: TrainResult, X: Any) -> np.ndarray:
    with torch.no_grad():
        z = result.model(torch.as_tensor(result.scaler.transform(np.atleast_2d(X))))
        return torch.softmax(z, dim=1).numpy()


def predict_labels(result: TrainResult, X: Any) -> np.ndarray:
    return np.asarray(result.classes)[np.argmax(predict_proba(result, X), axis=1)]


def confusion_matrix(y_true: Any, y_pred: Any, classes: Sequence[int] = CLASSES) -> np.ndarray:
    """Counts: row = true class, column = predicted class, both in ``classes`` order."""
    lut = {int(c): i for i, c in enumerate(classes)}
    cm = np.zeros((len(classes), len(classes)), dtype=np.int64)
    for a, b in zip(np.asarray(y_true).tolist(), np.asarray(y_pred).tolist(), strict=True):
        cm[lut[int(a)], lut[int(b)]] += 1
    return cm


def save_perceptron(path: str | os.PathLike, result: TrainResult) -> None:
    """perceptron.pt: state dict plus scaler, classes and channels (atomic write)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "state_dict": {k: v.detach().clone() for k, v in result.model.state_dict().items()},
        "scaler_mean": torch.as_tensor(result.scaler.mean),
        "scaler_scale": torch.as_tensor(result.scaler.scale),
        "classes": list(result.classes),
        "channels": list(result.channels),
        "best_epoch": int(result.best_epoch),
        "epochs": int(result.epochs),
    }
    # through a file object: torch names the archive folder after a path's file name, which
    # here is the random temp name, so a rerun would differ in those bytes
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        torch.save(payload, fh)


def load_perceptron(path: str | os.PathLike) -> TrainResult:
    payload = torch.load(path, map_location="cpu", weights_only=True)
    sd = payload["state_dict"]
    n_out, n_in = sd["weight"].shape
    model = torch.nn.Linear(n_in, n_out, dtype=sd["weight"].dtype)
    model.load_state_dict(sd)
    scaler = Scaler(payload["scaler_mean"].numpy(), payload["scaler_scale"].numpy())
    return TrainResult(model=model, scaler=scaler, classes=tuple(payload["classes"]),
                       channels=tuple(payload["channels"]), best_epoch=payload["best_epoch"],
                       epochs=payload["epochs"])


class ProbabilityModule(torch.nn.Module):
    """Raw window means -> class probabilities: the scaler folded in front of the trained layer,
    so a served copy (MLflow) needs no separate preprocessing."""

    def __init__(self, result: TrainResult):
        super().__init__()
        self.register_buffer("mean", torch.as_tensor(result.scaler.mean, dtype=torch.float64))
        self.register_buffer("scale", torch.as_tensor(result.scaler.scale, dtype=torch.float64))
        self.linear = torch.nn.Linear(result.model.in_features, result.model.out_features,
                                      dtype=torch.float64)
        self.linear.load_state_dict(result.model.state_dict())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.softmax(self.linear((x - self.mean) / self.scale), dim=1)
