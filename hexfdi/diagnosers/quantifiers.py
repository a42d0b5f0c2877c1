"""Quantifiers that respect where the paper's straight line fails (issue 14, variant 5), with the
paper's perceptron and argmax rule unchanged:

- ``quad``: a low-order polynomial d̂ = Σ β_i x^i per rotor (the steady-state x of the test
  records is S-shaped in d: x − d runs from −0.045 to +0.053), OLS with the paper's Scheffé
  observation bands generalised to p coefficients (sqrt(p F(p, n − p))).
- ``huber``: the same polynomial fitted robustly (statsmodels RLM, Huber's T norm: the error
  tails are heavy, std 6–7 % against a mean of 4.2 %) and a residual-based heteroscedastic
  interval d̂ + [q_lo(x), q_hi(x)]: linear quantile regressions (statsmodels QuantReg) of the
  training residuals on x at levels a/2 and 1 − a/2 (the scatter of x doubles from d = 0.2 to
  d = 0.8). The level a is the widest (narrowest interval) whose held-out coverage is at least
  ``params.target_coverage`` (the paper's 99 %), else the smallest of ``params.level``.

**Degree and level are chosen by leaving one degradation level out** (:func:`level_folds`):
each fold fits on the windows of every other training level and scores the windows of the held
-out one, so the score sees interpolation between levels and extrapolation beyond them, which is
all the test grid asks for (Table 1 trains on d = 0.1, 0.5, 0.9 and tests on 0.2 … 1.0). A
degree is a candidate only when every fold still determines it from its level means
(degree ≤ levels − 2); with Table 1's three levels that leaves the straight line.

Why (measured on the default study, 2026-12-17): the first version chose the degree by RMSE on
a validation split of whole training *scenarios*, which share the training's three levels.
Within a level d is constant while x scatters with the flight state, so a curve that flattens
inside each level's x range and climbs between them (a staircase) wins that score: the cubic
was chosen for every rotor of ``quad`` (validation RMSE 2.3–3.4 % against the line's
3.4–4.6 %; ``huber``: cubic for rotors 1 and 2, quadratic for 6), and on the test grid it was
biased at the unseen levels (rotor 1: +8.7 % at d = 0.7, −9.9 % at d = 1.0, interval coverage
0 % at d = 1.0), which made ``quad``'s coverage 72.7 % and ``huber``'s 81.2 % against the
line's 94.8 %. Held-out-level RMSE of the OLS cubic is 203–212 % (rotors 1, 2, 6; the line's
8.9–9.3 %): the old selection could not see it. The quadratic's (4.9–11.3 %) is not a fair
score either: a fold with two levels fixes only a line through their means, and the quadratic
term is set by the scatter inside the levels.

Both are fitted on every fault window of their rotor (not only the balanced subset), as the
paper's lines. Simplification: the training windows are steady-state (straddling windows are
dropped), so neither quantifier learns the transient windows just after detection; the report's
"held back" column measures what that costs.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from hexfdi.diagnosers import base, fitting


def level_folds(y: np.ndarray) -> list[tuple[float, np.ndarray]]:
    """(held-out level, its mask) for every distinct degradation level in ``y``."""
    return [(float(v), y == v) for v in np.unique(y)]


def candidate_degrees(y: np.ndarray, degrees: Sequence[int]) -> list[int]:
    """The degrees every leave-one-level-out fold determines from its level means: a
    polynomial of degree p needs p + 1 distinct levels, and a fold has one level fewer."""
    n_levels = np.unique(y).size
    ok = [int(d) for d in degrees if 1 <= int(d) <= n_levels - 2]
    if not ok:
        raise ValueError(f"quantifier: {n_levels} degradation levels in the training windows; "
                         "choosing a degree by leaving one level out needs at least 3")
    return ok


def _beta(x: np.ndarray, y: np.ndarray, degree: int, robust: bool) -> np.ndarray:
    return _huber(x, y, degree) if robust else np.asarray(fitting.fit_poly(x, y, degree)["beta"])


def select_degree(x: np.ndarray, y: np.ndarray, degrees: Sequence[int], robust: bool,
                  rotor: int) -> tuple[int, list[dict[str, Any]]]:
    """(degree with the smallest held-out-level RMSE, one row per candidate and fold).

    Fewer than 3 degradation levels (the smoke grid's 2) leave no degree to choose by leaving
    one level out: the paper's degree 1 is taken unchosen, and its row says so (Table 1's
    training grid has 3 levels, so it never takes this branch)."""
    if np.unique(y).size < 3:
        return 1, [{"rotor": rotor, "degree": 1, "val_rmse": None,
                    "note": f"{np.unique(y).size} levels: degree 1 taken, not chosen"}]
    rows = []
    for d in candidate_degrees(y, degrees):
        sq = []
        for _level, held in level_folds(y):
            b = _beta(x[~held], y[~held], d, robust)
            r = fitting.vander(x[held], d) @ b - y[held]
            sq.append(r * r)
        rows.append({"rotor": rotor, "degree": d,
                     "val_rmse": float(np.sqrt(np.mean(np.concatenate(sq))))})
    return min(rows, key=lambda r: (r["val_rmse"], r["degree"]))["degree"], rows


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


def held_out_coverage(x: np.ndarray, y: np.ndarray, degree: int, a: float) -> float:
    """Share of windows inside the band fitted without their degradation level."""
    inside = []
    for _, held in level_folds(y):
        q = base.PolyHetero(_hetero(x[~held], y[~held], degree, a), "")
        inside += [lo <= v <= hi for (_, lo, hi), v in zip(map(q, x[held]), y[held],
                                                           strict=True)]
    return float(np.mean(inside)) if inside else float("nan")


def fit_quad_rotor(x: np.ndarray, y: np.ndarray, rotor: int, degrees: Sequence[int],
                   alpha: float) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The ``quad`` entry of one rotor (OLS of the chosen degree on every window) and its
    selection rows."""
    deg, sel = select_degree(x, y, degrees, False, rotor)
    return fitting.fit_poly(x, y, deg, alpha), sel


def fit_huber_rotor(x: np.ndarray, y: np.ndarray, rotor: int, degrees: Sequence[int],
                    levels: Sequence[float], target: float
                    ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The ``huber`` entry of one rotor and its selection rows (degree, then level a)."""
    deg, sel = select_degree(x, y, degrees, True, rotor)
    cov = [{"rotor": rotor, "level": float(a),
            "val_coverage": held_out_coverage(x, y, deg, float(a))} for a in levels]
    ok = [c["level"] for c in cov if c["val_coverage"] >= target]
    a = max(ok) if ok else min(float(v) for v in levels)
    return _hetero(x, y, deg, a), sel + cov


class Quad:
    name = "quad"

    def fit(self, table: Any, params: Mapping[str, Any], ctx: base.FitContext) -> dict[str, Any]:
        alpha = float(ctx.cfg.model.regression.alpha)
        rotors, sel = {}, []
        for k in ctx.classes.rotors:
            x, y = fitting.rotor_xy(table, k)
            rotors[str(k)], s = fit_quad_rotor(x, y, k, params.get("degrees", (1, 2, 3)), alpha)
            sel += s
        paper = ctx.paper_bundle(table)
        return base.document(self.name, ctx, fitting.linear_from_bundle(paper),
                             {"kind": "poly", "rotors": rotors}, extra={"selection": sel})


class Huber:
    name = "huber"

    def fit(self, table: Any, params: Mapping[str, Any], ctx: base.FitContext) -> dict[str, Any]:
        levels = [float(a) for a in params.get("level", (0.05, 0.02, 0.01, 0.005, 0.002))]
        target = float(params.get("target_coverage", 0.99))
        rotors, sel = {}, []
        for k in ctx.classes.rotors:
            x, y = fitting.rotor_xy(table, k)
            rotors[str(k)], s = fit_huber_rotor(x, y, k, params.get("degrees", (1, 2, 3)),
                                                levels, target)
            sel += s
        paper = ctx.paper_bundle(table)
        return base.document(self.name, ctx, fitting.linear_from_bundle(paper),
                             {"kind": "poly_hetero", "rotors": rotors}, extra={"selection": sel})


METHODS = {"quad": Quad(), "huber": Huber()}
