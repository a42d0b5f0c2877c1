"""Normalised-strain classifier (issue 14, variant 1): the paper's softmax perceptron on
ε_i/μ_ε instead of ε_i, the paper's quantifier unchanged.

Why: ε_i/μ_ε is invariant to the vehicle's weight and to any change of thrust shared by every
rotor (a vertical gust, a climb), which move all six strains together; a fault moves one boom
against the mean. The paper's x = (μ_ε − ε_k)/μ_ε of every boom is 1 − ε_k/μ_ε, the same
information, so it is not added. The six inputs sum to 6 (one is redundant); the perceptron's
scaler and cross-entropy cope with that (the softmax is unchanged along the redundant
direction). Training exactly as the train stage (balanced rows, 50:25:25 stratified split,
``model.perceptron`` settings, early stopping on the validation part): no hyper-parameter of its
own.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from hexfdi.diagnosers import base, fitting


class Normalised:
    name = "normalised"

    def fit(self, table: Any, params: Mapping[str, Any], ctx: base.FitContext) -> dict[str, Any]:
        from hexfdi.models import perceptron as pmod

        pc = ctx.cfg.model.perceptron
        X, y = fitting.xy(table)
        F = base.transform(X, "normalised")
        res, split = pmod.train_on_split(F, y, pc, ctx.classes.classes, ctx.channels)
        acc = float(np.mean(pmod.predict_labels(res, F[split.test]) == y[split.test]))
        clf = {"kind": "linear", "features": "normalised", "mean": res.scaler.mean.tolist(),
               "scale": res.scaler.scale.tolist(), "weight": res.weight.tolist(),
               "bias": res.bias.tolist()}
        quant = fitting.poly_from_bundle(ctx.paper_bundle(table))
        return base.document(self.name, ctx, clf, quant,
                             extra={"accuracy_test_split": acc, "epochs": res.epochs})


METHOD = Normalised()
