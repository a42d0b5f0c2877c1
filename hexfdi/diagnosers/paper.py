"""The paper's diagnoser (Dutta et al. §III; mission.md §3): the softmax perceptron on the six
window-mean strains and per-rotor straight lines in x with Scheffé prediction bands.

Its bundle is the monitor's ``model.json`` (hexfdi.models.bundle, format hexfdi.monitor/1),
fitted by :func:`hexfdi.train.train_models` exactly as the ``train`` stage does, and it decides
with the monitor's fused numba kernel (hexfdi.monitor.batch.decide_into), so ``model=paper``
moves neither model.json nor the decisions nor Table 4.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from hexfdi.diagnosers.base import FitContext


class PaperDecider:
    """Decider over a model.json Bundle: one call of the monitor's kernel per window."""

    def __init__(self, bundle: Any):
        from hexfdi.monitor.batch import as_bundle, pack_bundle

        self.bundle = as_bundle(bundle)
        self.packed = pack_bundle(self.bundle)
        self.classes = tuple(int(k) for k in self.bundle.classes)
        self.channels = tuple(self.bundle.channels)
        self.window_s, self.stride_s, self.fs = (self.packed.window_s, self.packed.stride_s,
                                                 self.packed.fs)
        self.provenance = dict(self.bundle.provenance)
        self.method = "paper"

    def reset(self) -> None:
        pass

    def step(self, m: np.ndarray) -> np.ndarray:
        from hexfdi.monitor.batch import decide_into

        p = self.packed
        out = np.empty(p.classes.size + 4)
        decide_into(np.ascontiguousarray(m, dtype=np.float64), p.mean, p.scale, p.weight,
                    p.bias, p.classes, p.channel, p.reg, out)
        return out

    def to_dict(self) -> dict[str, Any]:
        from hexfdi.models.bundle import bundle_to_dict

        return bundle_to_dict(self.bundle)


class Paper:
    name = "paper"

    def fit(self, table: Any, params: Mapping[str, Any], ctx: FitContext) -> dict[str, Any]:
        """model.json of the train stage; ``params['cfg']`` is the composed configuration."""
        from hexfdi.models.bundle import bundle_to_dict
        from hexfdi.train import train_models

        out = train_models(table, params["cfg"], ctx.provenance)
        return bundle_to_dict(out.bundle)


METHOD = Paper()
