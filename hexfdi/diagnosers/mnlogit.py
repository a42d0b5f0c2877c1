"""Multinomial logistic regression (statsmodels ``MNLogit``, issue 14 variant 4): the linear
reference for the perceptron, fitted by (penalised) maximum likelihood instead of early-stopped
L-BFGS, the paper's quantifier.

The balanced training windows are close to linearly separable, so the unpenalised MLE does not
exist (statsmodels returns NaN coefficients: measured on the default study's table); the fit is
L1-penalised (``fit_regularized``), its weight α chosen on the validation split of the training
scenarios by the validation log-loss (grid ``params.alpha``), then refitted with that α on every
balanced training window. Inputs are standardised with the mean/std of the fit windows. The
reference class (healthy) has zero coefficients, so the model is the softmax
p = softmax(W·((m − mean)/scale) + b) with W row 0 = 0 and decides through the same kernel as
the paper's perceptron (hexfdi.diagnosers.base.LinearSoftmax).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from hexfdi.diagnosers import base, fitting


def _fit(X: np.ndarray, y: np.ndarray, K: int, alpha: float) -> tuple[np.ndarray, np.ndarray,
                                                                       np.ndarray]:
    import statsmodels.api as sm

    from hexfdi.models.perceptron import fit_scaler

    sc = fit_scaler(X)
    A = sm.add_constant(sc.transform(X), has_constant="add")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # convergence chatter of the penalised optimiser
        r = sm.MNLogit(y, A).fit_regularized(alpha=alpha, disp=0, maxiter=500)
    params = np.asarray(r.params, dtype=np.float64)  # (1 + c, K - 1), class 0 the reference
    if params.shape != (A.shape[1], K - 1):
        raise ValueError(f"MNLogit: every class must occur in the fit windows, got params of "
                         f"shape {params.shape}")
    weight = np.vstack([np.zeros(X.shape[1]), params[1:].T])
    bias = np.concatenate([[0.0], params[0]])
    return sc.mean, sc.scale, np.column_stack([bias, weight])


def _logloss(mean, scale, wb, X, y) -> float:
    z = ((X - mean) / scale) @ wb[:, 1:].T + wb[:, 0]
    z -= z.max(axis=1, keepdims=True)
    lp = z - np.log(np.exp(z).sum(axis=1, keepdims=True))
    return float(-lp[np.arange(y.size), y].mean())


class MNLogitMethod:
    name = "mnlogit"

    def fit(self, table: Any, params: Mapping[str, Any], ctx: base.FitContext) -> dict[str, Any]:
        K = len(ctx.classes)
        fit_m, val_m = fitting.scenario_split(table, ctx.seed)
        Xl, yl = fitting.xy(fitting.rebalance(table[fit_m], ctx.seed))
        Xv, yv = fitting.xy(table[val_m], balanced=False)
        yl, yv = fitting.class_index(yl, ctx.classes), fitting.class_index(yv, ctx.classes)
        sel = []
        for a in params.get("alpha", (0.003, 0.03, 0.3)):
            mean, scale, wb = _fit(Xl, yl, K, float(a))
            sel.append({"alpha": float(a), "val_logloss": _logloss(mean, scale, wb, Xv, yv)})
        alpha = min(sel, key=lambda r: r["val_logloss"])["alpha"]
        X, y = fitting.xy(table)
        mean, scale, wb = _fit(X, fitting.class_index(y, ctx.classes), K, alpha)
        clf = {"kind": "linear", "features": "raw", "mean": mean.tolist(),
               "scale": scale.tolist(), "weight": wb[:, 1:].tolist(), "bias": wb[:, 0].tolist()}
        quant = fitting.poly_from_bundle(ctx.paper_bundle(table))
        return base.document(self.name, ctx, clf, quant,
                             extra={"selection": sel, "chosen": {"alpha": alpha}})


METHOD = MNLogitMethod()
