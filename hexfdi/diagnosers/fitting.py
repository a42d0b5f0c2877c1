"""Shared fitting pieces of the diagnosers: the validation split of the *training* scenarios
(hyper-parameters are chosen on it, never on the test grid), the paper's classifier and
quantifier as generic bundle parts, polynomial OLS with Scheffé bands, and scoring a rule on
decision streams.

Validation split: the training scenarios (``scenario_id``) are split per health kind (healthy,
gust, rotor<k>) by a seeded permutation, ``VAL_FRACTION`` of each kind held out; a fit for
model selection sees only the other scenarios, so the held-out windows come from flights it
never saw (windows of one flight are strongly correlated: a window-level split would flatter
every method).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
import scipy.stats

from hexfdi import labels
from hexfdi.features import feature_columns, table_channels

VAL_FRACTION = 0.25


def scenario_split(table: pd.DataFrame, seed: int = 0, fraction: float = VAL_FRACTION
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(fit mask, validation mask) over the rows of the feature table, by whole scenarios."""
    per = table.groupby("scenario_id", sort=True)["health"].first()
    rng = np.random.default_rng(seed)
    val_ids: set[str] = set()
    for _, ids in per.groupby(per.values, sort=True):
        ids = np.asarray(sorted(ids.index.astype(str)))
        n = int(round(ids.size * fraction))
        if ids.size >= 2:
            n = min(max(n, 1), ids.size - 1)
        else:
            n = 0
        val_ids.update(ids[rng.permutation(ids.size)[:n]].tolist())
    val = table["scenario_id"].astype(str).isin(val_ids).to_numpy()
    return ~val, val


def xy(table: pd.DataFrame, balanced: bool = True) -> tuple[np.ndarray, np.ndarray]:
    sel = table[table["balanced"]] if balanced and "balanced" in table.columns else table
    cols = list(feature_columns(table_channels(table)))  # every boom the table holds
    return (sel[cols].to_numpy(np.float64), sel["label"].to_numpy(np.int64))


def class_index(y: np.ndarray, cs: labels.ClassSet) -> np.ndarray:
    lut = {k: i for i, k in enumerate(cs.classes)}
    return np.fromiter((lut[int(v)] for v in y), np.int64, y.size)


def linear_from_bundle(bundle: Any, features: str = "raw") -> dict[str, Any]:
    """The classifier part of a model.json Bundle (the paper's perceptron) as a 'linear' dict."""
    return {"kind": "linear", "features": features, "mean": bundle.mean.tolist(),
            "scale": bundle.scale.tolist(), "weight": bundle.weight.tolist(),
            "bias": bundle.bias.tolist()}


def poly_from_bundle(bundle: Any) -> dict[str, Any]:
    """The paper's per-rotor lines with their Scheffé observation bands as a 'poly' quantifier."""
    rotors = {}
    for k, r in bundle.regressions.items():
        if r.interval != "observation":
            raise ValueError(f"regression of rotor {k}: interval = {r.interval!r}; the poly "
                             "quantifier implements 'observation' bands only")
        rotors[str(k)] = {"beta": r.beta.tolist(), "xtx_inv": r.xtx_inv.tolist(),
                          "s2": float(r.s2), "multiplier": float(r.multiplier)}
    return {"kind": "poly", "rotors": rotors}


def rotor_xy(table: pd.DataFrame, rotor: int) -> tuple[np.ndarray, np.ndarray]:
    from hexfdi.models.regression import rotor_inputs

    return rotor_inputs(table, rotor)


def vander(x: np.ndarray, degree: int) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)[:, None] ** np.arange(degree + 1)


def fit_poly(x: np.ndarray, y: np.ndarray, degree: int, alpha: float = 0.05) -> dict[str, Any]:
    """OLS of y on (1, x, …, x^degree) with the Scheffé multiplier sqrt(p F(p, n − p)) of the
    paper's bands (physics-reference §6), as a 'poly' rotor entry."""
    A = vander(x, degree)
    p = A.shape[1]
    n = A.shape[0]
    if n <= p:
        raise ValueError(f"polynomial of degree {degree}: {n} windows, need more than {p}")
    beta, *_ = np.linalg.lstsq(A, y, rcond=None)
    r = y - A @ beta
    s2 = float(r @ r / (n - p))
    xtx_inv = np.linalg.inv(A.T @ A)
    mult = float(np.sqrt(p * scipy.stats.f.ppf(1 - alpha, p, n - p)))
    return {"beta": beta.tolist(), "xtx_inv": xtx_inv.tolist(), "s2": s2, "multiplier": mult}


def rmse(beta: Sequence[float], x: np.ndarray, y: np.ndarray) -> float:
    return float(np.sqrt(np.mean((vander(x, len(beta) - 1) @ np.asarray(beta) - y) ** 2)))


# ------------------------------------------------------------------------------------------
# streams: scoring a decider on training scenarios held out for validation
# ------------------------------------------------------------------------------------------


def stream_scores(decider: Any, streams: Sequence[tuple[Any, Any, Any, Mapping[str, Any]]]
                  ) -> dict[str, float]:
    """False-alarm decisions (healthy truth, non-healthy class), their share, and the mean and
    max detection delay (s) of the fault streams (undetected: counted apart), via the report's
    own metrics (hexfdi.monitor.metrics)."""
    from hexfdi.diagnosers.stream import decide_windows
    from hexfdi.monitor import metrics

    fa = healthy = 0
    delays, missed = [], 0
    for t_end, means, flags, meta in streams:
        df = decide_windows(decider, t_end, means, flags)
        a = metrics.annotate(df, meta)
        fa += int(a["false_alarm"].sum())
        healthy += int(a["healthy_truth"].sum())
        if labels.parse_health(meta.get("health"), meta.get("rotor")):
            dt = metrics.detection_time(df, meta)
            if math.isfinite(dt):
                delays.append(dt)
            else:
                missed += 1
    return {"false_alarms": fa, "healthy_decisions": healthy,
            "false_alarm_pct": 100.0 * fa / healthy if healthy else math.nan,
            "det_mean": float(np.mean(delays)) if delays else math.nan,
            "det_max": float(np.max(delays)) if delays else math.nan, "missed": missed}


def paper_style_bundle(table: pd.DataFrame, cfg: Any, provenance: Mapping[str, Any] | None = None
                       ) -> Any:
    """The train stage's model.json Bundle fitted on ``table`` (hexfdi.train.train_models)."""
    from hexfdi.train import train_models

    return train_models(table, cfg, dict(provenance or {})).bundle


def rebalance(table: pd.DataFrame, seed: int) -> pd.DataFrame:
    """``table`` with its ``balanced`` column redrawn over its own rows (hexfdi.features)."""
    from hexfdi.features import balance

    t = table.sort_values(["scenario_id", "t_end"], kind="stable").reset_index(drop=True)
    t["balanced"] = balance(t["label"].to_numpy(), seed)
    return t
