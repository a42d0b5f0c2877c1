"""Degradation regressions (mission.md §3): for each fault rotor k an OLS y = β1 + β2·x of the
degradation fraction y on the normalised strain x = (μ_ε − ε_k)/μ_ε, with Scheffé simultaneous
prediction intervals (physics-reference §6).

Public API::

    fit_rotor(x, y, rotor, alpha=0.05, interval='observation', simultaneous=True) -> RegressionFit
    fit_regressions(table, rotors=(1, 2, 6), alpha, interval, simultaneous) -> {k: RegressionFit}
    multiplier(p, df_resid, alpha, simultaneous) -> c
    band(fit, x0, interval=None, simultaneous=None) -> (d_hat, low, high)   via statsmodels
    to_bundle(fit) -> hexfdi.models.bundle.Regression

Interval at x0 (physics-reference §6): d̂ ± c·SE with SE² = x0ᵀΣx0 (+ s² for 'observation'),
Σ = s²(XᵀX)⁻¹, s² = RSS/(n − p); c = sqrt(p·F_{1−α}(p, n − p)) (Scheffé, k = p = 2 for this model
with an intercept) when simultaneous, else t_{1−α/2, n−p}. statsmodels has no Scheffé option, so
the standard errors come from ``get_prediction`` and the multiplier is applied here.
RMSE is reported as MATLAB's fitlm does, s = sqrt(RSS/(n − p)), in % degradation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
import scipy.stats
import statsmodels.api as sm

from hexfdi.config import ConfigError
from hexfdi.features import feature_columns, table_channels
from hexfdi.models import bundle as bundle_mod

# paper values (mission.md §3), for the report beside ours
PAPER_R2 = {1: 0.98, 2: 0.97, 6: 0.97}
PAPER_RMSE_PCT = {1: 3.73, 2: 5.72, 6: 5.49}
P = 2  # coefficients: intercept and slope


@dataclass(frozen=True)
class RegressionFit:
    rotor: int
    beta: np.ndarray  # (2,) β1 intercept, β2 slope
    xtx_inv: np.ndarray  # (2, 2)
    s2: float
    df_resid: int
    n: int
    r2: float
    rmse_pct: float  # 100·s
    alpha: float
    interval: str
    simultaneous: bool
    multiplier: float
    x: np.ndarray  # training inputs (for plots)
    y: np.ndarray
    result: Any = None  # statsmodels RegressionResults (not serialised)


def multiplier(p: int, df_resid: int, alpha: float = 0.05, simultaneous: bool = True) -> float:
    """Scheffé sqrt(p·F_{1−α}(p, ν)) or, non-simultaneous, t_{1−α/2, ν} (physics-reference §6)."""
    if df_resid < 1:
        raise ValueError(f"regression: df_resid = {df_resid} must be >= 1 (need n > p)")
    if simultaneous:
        return float(np.sqrt(p * scipy.stats.f.ppf(1 - alpha, p, df_resid)))
    return float(scipy.stats.t.ppf(1 - alpha / 2, df_resid))


def _check(alpha: float, interval: str) -> None:
    if not 0 < alpha < 0.5:
        raise ConfigError(f"model.regression.alpha = {alpha!r} is outside the allowed range "
                          "(0, 0.5)")
    if interval not in bundle_mod.INTERVALS:
        raise ConfigError(f"model.regression.interval = {interval!r} is not one of "
                          f"{'|'.join(bundle_mod.INTERVALS)}")


def fit_rotor(x: Any, y: Any, rotor: int, alpha: float = 0.05, interval: str = "observation",
              simultaneous: bool = True) -> RegressionFit:
    """OLS of y (degradation fraction) on x (normalised strain) with statsmodels."""
    _check(alpha, interval)
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if x.size <= P:
        raise ValueError(f"rotor {rotor}: {x.size} usable fault windows; the regression needs "
                         f"more than {P}")
    if np.ptp(x) == 0:
        raise ValueError(f"rotor {rotor}: the normalised strain is constant; cannot fit a slope")
    X = sm.add_constant(x, has_constant="add")
    res = sm.OLS(y, X).fit()
    df_resid = int(round(res.df_resid))
    return RegressionFit(
        rotor=int(rotor), beta=np.asarray(res.params, dtype=np.float64),
        xtx_inv=np.asarray(res.normalized_cov_params, dtype=np.float64), s2=float(res.scale),
        df_resid=df_resid, n=int(x.size), r2=float(res.rsquared),
        rmse_pct=100.0 * float(np.sqrt(res.scale)), alpha=float(alpha), interval=interval,
        simultaneous=bool(simultaneous), multiplier=multiplier(P, df_resid, alpha, simultaneous),
        x=x, y=y, result=res)


def rotor_inputs(table: pd.DataFrame, rotor: int) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) of rotor k from the feature table: its fault windows (label == k); μ_ε is the
    mean over every boom the table holds (``features.channels``)."""
    rows = table[table["label"] == rotor]
    channels = table_channels(table)
    W = rows[list(feature_columns(channels))].to_numpy(np.float64)
    x = bundle_mod.normalised_strain(W, rotor, channels)
    return x, rows["degradation"].to_numpy(np.float64)


def fit_regressions(table: pd.DataFrame, rotors: Sequence[int] = (1, 2, 6), alpha: float = 0.05,
                    interval: str = "observation", simultaneous: bool = True
                    ) -> dict[int, RegressionFit]:
    """One fit per rotor on every fault window of that rotor (not only the balanced subset)."""
    out = {}
    for k in rotors:
        x, y = rotor_inputs(table, int(k))
        if x.size == 0:
            raise ValueError(f"rotor {k}: the feature table has no fault windows (label {k})")
        out[int(k)] = fit_rotor(x, y, int(k), alpha, interval, simultaneous)
    return out


def band(fit: RegressionFit, x0: Any, interval: str | None = None,
         simultaneous: bool | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(d̂, low, high) at x0 from statsmodels' prediction standard errors."""
    interval = fit.interval if interval is None else interval
    simultaneous = fit.simultaneous if simultaneous is None else simultaneous
    _check(fit.alpha, interval)
    if fit.result is None:
        raise ValueError("band: the fit carries no statsmodels result (use bundle.quantify)")
    x0 = np.atleast_1d(np.asarray(x0, dtype=np.float64))
    pr = fit.result.get_prediction(sm.add_constant(x0, has_constant="add"))
    se = np.asarray(pr.se_mean)
    if interval == "observation":
        se = np.sqrt(se**2 + fit.result.scale)
    c = multiplier(P, fit.df_resid, fit.alpha, simultaneous)
    mean = np.asarray(pr.predicted_mean)
    return mean, mean - c * se, mean + c * se


def to_bundle(fit: RegressionFit) -> bundle_mod.Regression:
    return bundle_mod.Regression(beta=fit.beta.copy(), xtx_inv=fit.xtx_inv.copy(), s2=fit.s2,
                                 df_resid=fit.df_resid, n=fit.n, p=P, alpha=fit.alpha,
                                 interval=fit.interval, simultaneous=fit.simultaneous,
                                 multiplier=fit.multiplier)


def summary(fit: RegressionFit) -> dict[str, Any]:
    """Fit quality beside the paper's (R², RMSE in %), and the mean full interval width in %."""
    half = bundle_mod.interval_halfwidth(to_bundle(fit), fit.x)
    return {"rotor": fit.rotor, "n": fit.n, "beta": fit.beta.tolist(), "r2": fit.r2,
            "rmse_pct": fit.rmse_pct, "paper_r2": PAPER_R2.get(fit.rotor),
            "paper_rmse_pct": PAPER_RMSE_PCT.get(fit.rotor), "multiplier": fit.multiplier,
            "interval": fit.interval, "simultaneous": fit.simultaneous, "alpha": fit.alpha,
            "mean_width_pct": float(200.0 * half.mean())}
