"""Quantifiers that respect where the paper's straight line fails (issue 14, variant 5), with the
paper's perceptron and argmax rule unchanged:

- ``quad``: a low-order polynomial d̂ = Σ β_i x^i per rotor (the steady-state x of the test
  records is S-shaped in d: x − d runs from −0.045 to +0.053), OLS with the paper's Scheffé
  observation bands generalised to p coefficients (sqrt(p F(p, n − p))). The degree (1–3) is
  chosen per rotor by the RMSE on the validation split of the training scenarios.
- ``huber``: the same polynomial fitted robustly (statsmodels RLM, Huber's T norm: the error
  tails are heavy, std 6–7 % against a mean of 4.2 %), degree chosen the same way, and a
  residual-based heteroscedastic interval d̂ + [q_lo(x), q_hi(x)]: linear quantile regressions
  (statsmodels QuantReg) of the training residuals on x at levels a/2 and 1 − a/2 (the scatter
  of x doubles from d = 0.2 to d = 0.8). The level a is chosen on the validation split: the
  widest a (narrowest interval) whose validation coverage is at least 99 % (the paper's
  quantification target), else the smallest a of ``params.level``.

Both are fitted on every fault window of their rotor (not only the balanced subset), as the
paper's lines. Simplification: the training windows are steady-state (straddling windows are
dropped), so neither quantifier learns the transient windows just after detection; the report's
"held back" column measures what that costs.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from hexfdi.diagnosers import base, fitting


def _degree(table: Any, rotor: int, fit_m: np.ndarray, val_m: np.ndarray, degrees, robust: bool
            ) -> tuple[int, list[dict[str, float]]]:
    xf, yf = fitting.rotor_xy(table[fit_m], rotor)
    xv, yv = fitting.rotor_xy(table[val_m], rotor)
    sel = []
    for d in degrees:
        beta = _huber(xf, yf, int(d)) if robust else np.asarray(
            fitting.fit_poly(xf, yf, int(d))["beta"])
        sel.append({"rotor": rotor, "degree": int(d), "val_rmse": fitting.rmse(beta, xv, yv)})
    return min(sel, key=lambda r: r["val_rmse"])["degree"], sel


def _huber(x: np.ndarray, y: np.ndarray, degree: int) -> np.ndarray:
    import statsmodels.api as sm

    return np.asarray(sm.RLM(y, fitting.vander(x, degree), M=sm.robust.norms.HuberT()).fit().params)


def _bands(x: np.ndarray, r: np.ndarray, a: float) -> tuple[list[float], list[float]]:
    import statsmodels.api as sm

    A = sm.add_constant(x, has_constant="add")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lo = sm.QuantReg(r, A).fit(q=a / 2).params
        hi = sm.QuantReg(r, A).fit(q=1 - a / 2).params
    return [float(v) for v in lo], [float(v) for v in hi]


def _hetero(x: np.ndarray, y: np.ndarray, degree: int, a: float) -> dict[str, Any]:
    beta = _huber(x, y, degree)
    lo, hi = _bands(x, y - fitting.vander(x, degree) @ beta, a)
    return {"beta": beta.tolist(), "lo": lo, "hi": hi}


def _coverage(entry: Mapping[str, Any], x: np.ndarray, y: np.ndarray) -> float:
    q = base.PolyHetero(entry, "")
    inside = [lo <= v <= hi for (_, lo, hi), v in zip(map(q, x), y, strict=True)]
    return float(np.mean(inside)) if inside else float("nan")


class Quad:
    name = "quad"

    def fit(self, table: Any, params: Mapping[str, Any], ctx: base.FitContext) -> dict[str, Any]:
        alpha = float(ctx.cfg.model.regression.alpha)
        fit_m, val_m = fitting.scenario_split(table, ctx.seed)
        rotors, sel = {}, []
        for k in ctx.classes.rotors:
            deg, s = _degree(table, k, fit_m, val_m, params.get("degrees", (1, 2, 3)), False)
            sel += s
            x, y = fitting.rotor_xy(table, k)
            rotors[str(k)] = fitting.fit_poly(x, y, deg, alpha)
        paper = ctx.paper_bundle(table)
        return base.document(self.name, ctx, fitting.linear_from_bundle(paper),
                             {"kind": "poly", "rotors": rotors}, extra={"selection": sel})


class Huber:
    name = "huber"

    def fit(self, table: Any, params: Mapping[str, Any], ctx: base.FitContext) -> dict[str, Any]:
        fit_m, val_m = fitting.scenario_split(table, ctx.seed)
        levels = [float(a) for a in params.get("level", (0.05, 0.02, 0.01, 0.005, 0.002))]
        target = float(params.get("target_coverage", 0.99))
        rotors, sel = {}, []
        for k in ctx.classes.rotors:
            deg, s = _degree(table, k, fit_m, val_m, params.get("degrees", (1, 2, 3)), True)
            xf, yf = fitting.rotor_xy(table[fit_m], k)
            xv, yv = fitting.rotor_xy(table[val_m], k)
            cov = [{"rotor": k, "level": a, "val_coverage": _coverage(_hetero(xf, yf, deg, a),
                                                                      xv, yv)} for a in levels]
            ok = [c["level"] for c in cov if c["val_coverage"] >= target]
            a = max(ok) if ok else min(levels)
            sel += s + cov
            x, y = fitting.rotor_xy(table, k)
            rotors[str(k)] = {**_hetero(x, y, deg, a)}
        paper = ctx.paper_bundle(table)
        return base.document(self.name, ctx, fitting.linear_from_bundle(paper),
                             {"kind": "poly_hetero", "rotors": rotors}, extra={"selection": sel})


METHODS = {"quad": Quad(), "huber": Huber()}
