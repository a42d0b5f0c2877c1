"""The paper's Tables 2 and 3 (perceptron training, regression fits) beside a study's own.

Paper values are from its text (seed paper, Tables 2 and 3; mission.md §3); ours are read from the
train stage's ``results/<study>/model/metrics.json`` (hexfdi/train.py). Pure functions: the
report stage (hexfdi/stages/report.py) reads the file and writes the Markdown.

What is compared and how far it is comparable:

- split: the paper's learn:validation:test = 50:25:25 of the training data; ours are the shares
  of the balanced windows that ``hexfdi.models.perceptron.stratified_split`` put in each part
  (``n_learn``, ``n_val``, ``n_test``), so rounding shows.
- optimiser: the paper's Levenberg–Marquardt (MATLAB); ours ``model.perceptron.optimizer``.
- cross-entropy: the paper's "Performance 1.3 × 10⁻³" is MATLAB's performance figure, whose
  normalisation (per sample, or per sample and class) the paper does not state; ours is the best
  validation cross-entropy per sample (``val_loss_best``). Only the order of magnitude compares.
- R² and RMSE (% degradation) per rotor model: the same definitions on both sides (OLS fit of d on
  the normalised strain, hexfdi/models/regression.py).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

# paper Table 2 (perceptron) and Table 3 (regressions), seed paper §III.B
PAPER_TABLE2: dict[str, Any] = {"split": (50.0, 25.0, 25.0),
                                "optimizer": "Levenberg–Marquardt", "cross_entropy": 1.3e-3}
PAPER_TABLE3: dict[int, dict[str, float]] = {1: {"r2": 0.98, "rmse_pct": 3.73},
                                             2: {"r2": 0.97, "rmse_pct": 5.72},
                                             6: {"r2": 0.97, "rmse_pct": 5.49}}


def _f(x: Any, fmt: str) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return "—"
    return format(v, fmt) if math.isfinite(v) else "—"


def split_pct(perceptron: Mapping[str, Any]) -> tuple[float, float, float] | None:
    """Learn/validation/test shares (%) of the perceptron's windows, or None if not recorded."""
    n = [perceptron.get(k) for k in ("n_learn", "n_val", "n_test")]
    if any(v is None for v in n) or sum(n) <= 0:
        return None
    total = float(sum(n))
    return tuple(100.0 * float(v) / total for v in n)  # type: ignore[return-value]


def table2_rows(metrics: Mapping[str, Any]) -> list[tuple[str, str, str]]:
    """(specification, paper, ours) rows of Table 2."""
    pc = metrics.get("perceptron", {})
    sp = split_pct(pc)
    ours_split = ("—" if sp is None else ":".join(f"{x:.1f}" for x in sp)
                  + f" ({pc['n_learn']}/{pc['n_val']}/{pc['n_test']} windows)")
    return [
        ("data partition learn:validation:test (%)",
         ":".join(f"{x:g}" for x in PAPER_TABLE2["split"]), ours_split),
        ("training function (optimiser)", PAPER_TABLE2["optimizer"], str(pc.get("optimizer", "—"))),
        ("cross-entropy (paper: MATLAB 'performance'; ours: best validation, per sample)",
         f"{PAPER_TABLE2['cross_entropy']:.1e}", _f(pc.get("val_loss_best"), ".2e")),
        ("test-split accuracy (%)", "—", _f(100.0 * float(pc.get("accuracy_test", math.nan)),
                                           ".2f")),
    ]


def table3_rows(metrics: Mapping[str, Any]) -> list[tuple[str, str, str, str, str]]:
    """(rotor model, paper R², our R², paper RMSE %, our RMSE %) rows of Table 3."""
    reg = metrics.get("regression", {})
    rows = []
    for k in sorted({*PAPER_TABLE3, *(int(r) for r in reg)}):
        p = PAPER_TABLE3.get(k, {})
        o = reg.get(str(k), {})
        rows.append((f"rotor {k}", _f(p.get("r2"), ".2f"), _f(o.get("r2"), ".3f"),
                     _f(p.get("rmse_pct"), ".2f"), _f(o.get("rmse_pct"), ".2f")))
    return rows


def to_markdown(metrics: Mapping[str, Any] | None) -> str:
    """Tables 2 and 3 as Markdown, the paper's value beside ours; a note when not trained."""
    out = ["## Tables 2 and 3 — training, paper beside ours", ""]
    if metrics is None:
        return "\n".join(out + ["The study's `model/metrics.json` does not exist (the train "
                                "stage has not run), so Tables 2 and 3 are not shown.", ""])
    out += ["### Table 2 — perceptron training", "", "| specification | paper | ours |",
            "|---|---|---|"]
    out += [f"| {a} | {b} | {c} |" for a, b, c in table2_rows(metrics)]
    out += ["", "### Table 3 — linear regression models (R², RMSE in % degradation)", "",
            "| model | R² paper | R² ours | RMSE paper | RMSE ours |", "|---|---|---|---|---|"]
    out += [f"| {' | '.join(r)} |" for r in table3_rows(metrics)]
    out += ["", "The paper's cross-entropy is MATLAB's performance figure of unstated "
            "normalisation; compare its order of magnitude only (`hexfdi/report/training.py`).",
            ""]
    return "\n".join(out)
