"""Sequential decision rules on the paper's class probabilities (issue 14, variant 3): k-of-n
persistence (``kofn``) and a CUSUM on the log posterior ratio of each fault class against healthy
(``cusum``); the paper's perceptron and quantifier unchanged (hexfdi.diagnosers.base.KofN,
Cusum).

Why: the paper decides every 0.1 s window on its own, so a gust or a turbulence burst that
pushes one window over the class boundary is a false alarm; accumulating evidence over the
stream trades detection delay for false alarms, and the trade is a curve (the report plots it).

Operating point, chosen on the training scenarios only: a perceptron is fitted as the train
stage does on the fit part of the scenario split (hexfdi.diagnosers.fitting), the held-out
training scenarios are decided with every candidate of the grid (``params``), and the candidate
with no false alarm on them and the smallest maximum detection delay is chosen (ties: the
smaller mean delay, then the earlier grid entry); without one, the fewest false alarms. The
final model keeps the rule and the perceptron fitted on every training window (the train
stage's model.json). On a grid too small for the perceptron's learn/validation split of the fit
part (the smoke grid) the rule is scored with the perceptron of every training window instead,
and the bundle says so (``fit.validation_model = all_training_windows``; Table 1: ``fit_part``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from typing import Any

from hexfdi.diagnosers import base, fitting


def _grid(kind: str, params: Mapping[str, Any]) -> list[dict[str, Any]]:
    if kind == "k_of_n":
        ns = params.get("n", (2, 3, 4))
        return [{"kind": kind, "k": int(k), "n": int(n)} for n in ns for k in range(2, int(n) + 1)]
    hs = params.get("h", (1.0, 2.0, 4.0, 8.0, 16.0))
    clips = params.get("clip", (5.0, 10.0))
    return [{"kind": kind, "h": float(h), "clip": float(c)}
            for c, h in itertools.product(clips, hs)]


def _key(s: Mapping[str, float]) -> tuple:
    dmax = s["det_max"] if math.isfinite(s["det_max"]) else math.inf
    dmean = s["det_mean"] if math.isfinite(s["det_mean"]) else math.inf
    return (s["false_alarms"] > 0, s["false_alarms"] if s["false_alarms"] else 0,
            s["missed"], dmax, dmean)


class Sequential:
    needs_streams = True  # FitContext.train_records: the training records' window streams

    def __init__(self, name: str, kind: str):
        self.name, self.kind = name, kind

    def select(self, table: Any, params: Mapping[str, Any], ctx: base.FitContext
               ) -> tuple[dict[str, Any], list[dict[str, Any]], int, str]:
        """(chosen rule, every candidate's validation scores, validation streams, the
        perceptron the rule was scored with: 'fit_part' or 'all_training_windows')."""
        fit_m, val_m = fitting.scenario_split(table, ctx.seed)
        val_ids = set(table.loc[val_m, "scenario_id"].astype(str))
        streams = [s for s in ctx.train_records if str(s[3].get("id")) in val_ids]
        if not streams:
            raise ValueError(f"{self.name}: no decision streams of the validation scenarios "
                             "(FitContext.train_records)")
        sub = fitting.rebalance(table[fit_m], ctx.seed)
        try:
            b = fitting.paper_style_bundle(sub, ctx.cfg, ctx.provenance)
            vm = "fit_part"
        except ValueError as e:
            if "validation sets" not in str(e):
                raise
            # a grid too small for the perceptron's own learn/validation split of the fit part
            # (the smoke grid: 2 balanced windows per class): the rule is scored with the
            # perceptron of every training window, so the held-out streams were in its fit
            # (stated in the bundle's fit.validation_model; Table 1 never takes this branch)
            b = ctx.paper_bundle(table)
            vm = "all_training_windows"
        clf, quant = fitting.linear_from_bundle(b), fitting.poly_from_bundle(b)
        sel = []
        for rule in _grid(self.kind, params):
            doc = base.document(self.name, ctx, clf, quant, rule)
            s = fitting.stream_scores(base.Composite(doc), streams)
            sel.append({**rule, **s})
        best = min(range(len(sel)), key=lambda i: (_key(sel[i]), i))
        chosen = {k: sel[best][k] for k in _grid(self.kind, params)[0]}
        return chosen, sel, len(streams), vm

    def fit(self, table: Any, params: Mapping[str, Any], ctx: base.FitContext) -> dict[str, Any]:
        rule, sel, n, vm = self.select(table, params, ctx)
        paper = ctx.paper_bundle(table)
        return base.document(self.name, ctx, fitting.linear_from_bundle(paper),
                             fitting.poly_from_bundle(paper), rule,
                             extra={"selection": sel, "chosen": rule,
                                    "n_validation_streams": n,
                                    "validation_model": vm})


METHODS = {"kofn": Sequential("kofn", "k_of_n"), "cusum": Sequential("cusum", "cusum")}
