"""The diagnoser interface: fit on the feature table -> portable JSON bundle -> decide on a window
stream, one decision per window, batch and streaming identical.

A diagnoser is three parts evaluated per window of means m (channel order ``channels``):
- a **classifier** m -> class probabilities p (K,), columns in ``classes`` (hexfdi.labels);
- a **rule** p -> decided class, possibly with state along the stream (argmax, k-of-n
  persistence, CUSUM): the only part that looks back in time;
- a **quantifier** (k, m) -> (d̂, low, high) for a decided fault class k, from the normalised
  strain x = (μ_ε − ε_k)/μ_ε of the paper's Eq. 8.

Contract (every method, hexfdi/diagnosers/<method>.py)::

    METHOD.name                                  registry name = conf/model/<name>.yaml
    METHOD.fit(table, params, ctx) -> dict       the bundle document (JSON-able, numpy-free)
    load(doc) -> Decider                         validates the document (BundleError naming
                                                 the field)
    Decider.reset(); Decider.step(m) -> (K+4,)   label, p..., d_hat, d_low, d_high

``Decider.step`` is called once per scored window in stream order, never for a withheld window
(the rule's state skips it); batch and streaming both call it, so they are identical by
construction (tests/diagnosers/test_contract.py pins it through the monitor's own windowing).
The paper's method keeps its fused numba kernel (hexfdi.monitor.batch.decide_into): its bundle
is today's ``model.json`` and its decisions do not move.

Bundle document of the other methods (``format`` = hexfdi.diagnoser/1)::

    {"format", "method", "classes", "channels", "window_s", "stride_s", "fs",
     "classifier": {"kind": "linear" | "mlp", "features": "raw" | "normalised", ...,
                    "inputs": [names]  (optional: a subset of the channels or std_<c>)},
     "rule": {"kind": "argmax" | "k_of_n" | "cusum", ...},
     "quantifier": {"kind": "poly" | "poly_hetero" | "poly_allocation", "rotors": {"<k>": {...}}},
     "provenance": {...}}

Size (≈520 lines, one concern, kept whole): the bundle format's every part — each classifier,
rule and quantifier kind, their validation and the composite that chains them — is read by one
``load``; split, a new kind would touch the format in several files.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from hexfdi import labels
from hexfdi.models.bundle import BundleError, write_json_atomic

FORMAT = "hexfdi.diagnoser/1"
FEATURE_KINDS = ("raw", "normalised")
ACTIVATIONS = ("tanh", "relu")


class Decider(Protocol):
    classes: tuple[int, ...]
    channels: tuple[str, ...]

    def reset(self) -> None: ...

    def step(self, m: np.ndarray) -> np.ndarray: ...


@dataclass
class FitContext:
    """What every fit may use besides its own parameters: the study's windowing, the class set,
    the training records (for rules that need decision streams), and a seed."""

    classes: labels.ClassSet
    channels: tuple[str, ...]
    window_s: float
    stride_s: float
    fs: float
    seed: int = 0
    train_records: Sequence[Any] = ()  # (t_end, means, flags, meta) window streams, train phase
    provenance: dict[str, Any] = field(default_factory=dict)
    cfg: Any = None  # the composed configuration (model.perceptron/regression settings)
    paper: Any = None  # the paper's Bundle fitted on the same table (fitted on demand)

    def paper_bundle(self, table: Any) -> Any:
        if self.paper is None:
            from hexfdi.diagnosers.fitting import paper_style_bundle

            self.paper = paper_style_bundle(table, self.cfg, self.provenance)
        return self.paper


class Method(Protocol):
    name: str

    def fit(self, table: Any, params: Mapping[str, Any], ctx: FitContext) -> dict[str, Any]: ...


def _err(key: str, msg: str) -> BundleError:
    return BundleError(f"diagnoser bundle: {key} {msg}")


def _arr(d: Mapping[str, Any], key: str, shape: tuple[int, ...] | None, where: str) -> np.ndarray:
    if key not in d:
        raise _err(f"{where}{key}", "is missing")
    a = np.asarray(d[key], dtype=np.float64)
    if shape is not None and a.shape != shape:
        raise _err(f"{where}{key}", f"has shape {a.shape}, expected {shape}")
    if not np.all(np.isfinite(a)):
        raise _err(f"{where}{key}", "has non-finite values")
    return a


# ------------------------------------------------------------------------------------------
# features
# ------------------------------------------------------------------------------------------


def transform(m: np.ndarray, kind: str) -> np.ndarray:
    """Classifier inputs from window means: 'raw' (the paper) or 'normalised' ε_i/μ_ε, which is
    invariant to weight and to any uniform thrust change such as a vertical gust."""
    if kind == "raw":
        return m
    mu = m.mean(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return m / mu


def normalised_strain(m: np.ndarray, j: int) -> float:
    """x = (μ_ε − ε_k)/μ_ε of channel j (Eq. 8), μ_ε summed in channel order as the kernel."""
    mu = 0.0
    for v in m:
        mu += float(v)
    mu /= m.shape[0]
    return (mu - float(m[j])) / mu


def classifier_inputs(names: Any, channels: Sequence[str]
                      ) -> tuple[np.ndarray, np.ndarray] | None:
    """The classifier's inputs when it reads a subset of the window means or derived features
    (``classifier.inputs``; absent: every channel in order, as the paper's perceptron).

    Each name is a channel of the bundle (its window mean) or ``std_<c>``, the window standard
    deviation of channel ``<c>``, which needs ``<c>`` and ``sq_<c>`` (the squared signal, whose
    window mean is E[c²]) among the channels: std = sqrt(max(E[c²] − E[c]², 0)). Returns
    (index of the mean, index of the mean square or −1) per input.
    """
    if names is None:
        return None
    if isinstance(names, str) or not isinstance(names, Sequence) or not names:
        raise _err("classifier.inputs", f"= {names!r} must be a non-empty list of channel "
                   "names")
    chan = list(channels)
    mean_i, sq_i = [], []
    for n in names:
        n = str(n)
        if n in chan:
            mean_i.append(chan.index(n))
            sq_i.append(-1)
        elif n.startswith("std_") and n[4:] in chan and f"sq_{n[4:]}" in chan:
            mean_i.append(chan.index(n[4:]))
            sq_i.append(chan.index(f"sq_{n[4:]}"))
        else:
            raise _err("classifier.inputs", f"{n!r} is neither a channel ({', '.join(chan)}) "
                       "nor std_<c> of a channel c with sq_<c>")
    return np.asarray(mean_i, dtype=np.int64), np.asarray(sq_i, dtype=np.int64)


def input_features(m: np.ndarray, inputs: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """The classifier inputs of ``classifier_inputs`` from one window's means."""
    mean_i, sq_i = inputs
    f = m[mean_i].astype(np.float64)
    s = sq_i >= 0
    if s.any():
        f[s] = np.sqrt(np.maximum(m[sq_i[s]] - f[s] ** 2, 0.0))
    return f


# ------------------------------------------------------------------------------------------
# classifiers
# ------------------------------------------------------------------------------------------


class LinearSoftmax:
    """p = softmax(W·((f − mean)/scale) + b) on features f (Eq. 6), through the monitor's numba
    kernel with no regressions, so its rounding is the paper monitor's."""

    def __init__(self, d: Mapping[str, Any], K: int, c: int):
        from hexfdi.monitor.batch import REG_COLS

        self.features = str(d.get("features", "raw"))
        if self.features not in FEATURE_KINDS:
            raise _err("classifier.features", f"= {self.features!r} is not one of "
                       f"{'|'.join(FEATURE_KINDS)}")
        self.mean = _arr(d, "mean", (c,), "classifier.")
        self.scale = _arr(d, "scale", (c,), "classifier.")
        if np.any(self.scale <= 0):
            raise _err("classifier.scale", "must be positive")
        self.weight = _arr(d, "weight", (K, c), "classifier.")
        self.bias = _arr(d, "bias", (K,), "classifier.")
        self._cls = np.arange(K, dtype=np.int64)
        self._chan = np.full(K, -1, dtype=np.int64)
        self._reg = np.zeros((K, REG_COLS))
        self._out = np.empty(K + 4)
        self.K = K

    def proba(self, m: np.ndarray) -> np.ndarray:
        from hexfdi.monitor.batch import decide_into

        f = np.ascontiguousarray(transform(m, self.features), dtype=np.float64)
        decide_into(f, self.mean, self.scale, self.weight, self.bias, self._cls, self._chan,
                    self._reg, self._out)
        return self._out[1:self.K + 1].copy()

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "linear", "features": self.features, "mean": self.mean.tolist(),
                "scale": self.scale.tolist(), "weight": self.weight.tolist(),
                "bias": self.bias.tolist()}


class MLP:
    """One hidden layer: p = softmax(W2·act(W1·((f − mean)/scale) + b1) + b2), numpy per window."""

    def __init__(self, d: Mapping[str, Any], K: int, c: int):
        self.features = str(d.get("features", "raw"))
        if self.features not in FEATURE_KINDS:
            raise _err("classifier.features", f"= {self.features!r} is not one of "
                       f"{'|'.join(FEATURE_KINDS)}")
        self.activation = str(d.get("activation", "tanh"))
        if self.activation not in ACTIVATIONS:
            raise _err("classifier.activation", f"= {self.activation!r} is not one of "
                       f"{'|'.join(ACTIVATIONS)}")
        self.mean = _arr(d, "mean", (c,), "classifier.")
        self.scale = _arr(d, "scale", (c,), "classifier.")
        self.w1 = _arr(d, "w1", None, "classifier.")
        if self.w1.ndim != 2 or self.w1.shape[1] != c:
            raise _err("classifier.w1", f"has shape {self.w1.shape}, expected (hidden, {c})")
        h = self.w1.shape[0]
        self.b1 = _arr(d, "b1", (h,), "classifier.")
        self.w2 = _arr(d, "w2", (K, h), "classifier.")
        self.b2 = _arr(d, "b2", (K,), "classifier.")

    def proba(self, m: np.ndarray) -> np.ndarray:
        z = (transform(m, self.features) - self.mean) / self.scale
        a = self.w1 @ z + self.b1
        a = np.tanh(a) if self.activation == "tanh" else np.maximum(a, 0.0)
        s = self.w2 @ a + self.b2
        e = np.exp(s - s.max())
        return e / e.sum()

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "mlp", "features": self.features, "activation": self.activation,
                "mean": self.mean.tolist(), "scale": self.scale.tolist(),
                "w1": self.w1.tolist(), "b1": self.b1.tolist(), "w2": self.w2.tolist(),
                "b2": self.b2.tolist()}


CLASSIFIERS = {"linear": LinearSoftmax, "mlp": MLP}


# ------------------------------------------------------------------------------------------
# rules
# ------------------------------------------------------------------------------------------


class Argmax:
    """The paper's rule: the most probable class of this window (first on ties)."""

    def __init__(self, d: Mapping[str, Any], K: int):
        self.K = K

    def reset(self) -> None:
        pass

    def update(self, p: np.ndarray) -> int:
        return int(np.argmax(p))

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "argmax"}


class KofN:
    """k-of-n persistence: a fault class is declared when it was the argmax in at least k of the
    last n windows (the most frequent such class; the latest on ties), else healthy."""

    def __init__(self, d: Mapping[str, Any], K: int):
        self.k, self.n = int(d.get("k", 0)), int(d.get("n", 0))
        if not 1 <= self.k <= self.n <= 50:
            raise _err("rule", f"k = {self.k}, n = {self.n}: need 1 <= k <= n <= 50")
        self.K = K
        self.reset()

    def reset(self) -> None:
        self._hist: list[int] = []

    def update(self, p: np.ndarray) -> int:
        self._hist.append(int(np.argmax(p)))
        if len(self._hist) > self.n:
            self._hist.pop(0)
        best, count = 0, 0
        for i in range(1, self.K):
            c = self._hist.count(i)
            if c >= self.k and (c > count or (c == count and self._hist[-1] == i)):
                best, count = i, c
        return best

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "k_of_n", "k": self.k, "n": self.n}


class Cusum:
    """CUSUM on the log-likelihood ratio of each fault class j against healthy, from the window's
    posterior: S_j <- max(0, S_j + clip(log p_j − log p_0, ±clip)); class argmax_j S_j once
    max S_j >= h, else healthy (Page's test with the posterior ratio standing in for the
    likelihood ratio: equal class priors, as the balanced training set has)."""

    def __init__(self, d: Mapping[str, Any], K: int):
        self.h = float(d.get("h", math.nan))
        self.clip = float(d.get("clip", math.nan))
        if not (math.isfinite(self.h) and self.h > 0):
            raise _err("rule.h", f"= {self.h!r} must be a positive number")
        if not (math.isfinite(self.clip) and self.clip > 0):
            raise _err("rule.clip", f"= {self.clip!r} must be a positive number")
        self.K = K
        self.reset()

    def reset(self) -> None:
        self.S = np.zeros(self.K)

    def update(self, p: np.ndarray) -> int:
        tiny = 1e-300
        lp0 = math.log(max(float(p[0]), tiny))
        best, smax = 0, -1.0
        for j in range(1, self.K):
            llr = math.log(max(float(p[j]), tiny)) - lp0
            llr = min(max(llr, -self.clip), self.clip)
            s = max(0.0, float(self.S[j]) + llr)
            self.S[j] = s
            if s > smax:
                best, smax = j, s
        return best if smax >= self.h else 0

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "cusum", "h": self.h, "clip": self.clip}


RULES = {"argmax": Argmax, "k_of_n": KofN, "cusum": Cusum}


# ------------------------------------------------------------------------------------------
# quantifiers
# ------------------------------------------------------------------------------------------


class Poly:
    """d̂ = Σ β_i x^i (degree len(β) − 1; the paper's line is degree 1) with the OLS interval
    d̂ ± multiplier·sqrt(s²·x0ᵀ(XᵀX)⁻¹x0 + s²), x0 = (1, x, …) ('observation'), as Eq. 7 and
    physics-reference §6 for p coefficients."""

    def __init__(self, d: Mapping[str, Any], where: str):
        self.beta = _arr(d, "beta", None, where)
        p = self.beta.size
        if self.beta.ndim != 1 or not 2 <= p <= 6:
            raise _err(f"{where}beta", "must hold 2 to 6 coefficients")
        self.xtx_inv = _arr(d, "xtx_inv", (p, p), where)
        self.s2 = float(d.get("s2", math.nan))
        self.multiplier = float(d.get("multiplier", math.nan))
        if not (math.isfinite(self.s2) and self.s2 >= 0):
            raise _err(f"{where}s2", f"= {self.s2!r} must be a non-negative number")
        if not (math.isfinite(self.multiplier) and self.multiplier > 0):
            raise _err(f"{where}multiplier", f"= {self.multiplier!r} must be positive")

    def __call__(self, x: float) -> tuple[float, float, float]:
        x0 = x ** np.arange(self.beta.size)
        d = float(self.beta @ x0)
        var = self.s2 * (float(x0 @ self.xtx_inv @ x0) + 1.0)
        h = self.multiplier * math.sqrt(var) if var >= 0 else math.nan
        return d, d - h, d + h

    def to_dict(self) -> dict[str, Any]:
        return {"beta": self.beta.tolist(), "xtx_inv": self.xtx_inv.tolist(), "s2": self.s2,
                "multiplier": self.multiplier}


class PolyHetero:
    """d̂ = Σ β_i x^i from a robust fit, interval d̂ + [lo(x), hi(x)] with lo, hi linear in x:
    quantile fits of the training residuals (residual-based, heteroscedastic)."""

    def __init__(self, d: Mapping[str, Any], where: str):
        self.beta = _arr(d, "beta", None, where)
        if self.beta.ndim != 1 or not 1 <= self.beta.size <= 6:
            raise _err(f"{where}beta", "must hold 1 to 6 coefficients")
        self.lo = _arr(d, "lo", (2,), where)
        self.hi = _arr(d, "hi", (2,), where)

    def __call__(self, x: float) -> tuple[float, float, float]:
        d = float(self.beta @ (x ** np.arange(self.beta.size)))
        return d, d + self.lo[0] + self.lo[1] * x, d + self.hi[0] + self.hi[1] * x

    def to_dict(self) -> dict[str, Any]:
        return {"beta": self.beta.tolist(), "lo": self.lo.tolist(), "hi": self.hi.tolist()}


X_ALLOCATION_MIN = -0.5  # x below this (healthy-looking windows) is clipped: z stays finite


def allocation_degradation(x: float) -> float:
    """z(x): the degradation a steady hovering hexacopter shows as normalised strain x, the
    inverse of x(d) = 2(1 − r²)/(2 + r²), r = 2(1 − d)/(2 − d) (derivation and its assumptions:
    hexfdi/diagnosers/allocation.py). x is clipped to [X_ALLOCATION_MIN, 1]."""
    x = min(max(float(x), X_ALLOCATION_MIN), 1.0)
    r = math.sqrt(2.0 * (1.0 - x) / (2.0 + x))  # r = Ω_k/Ω_other, from x = 1 − 3r²/(r² + 2)
    return 2.0 * (1.0 - r) / (2.0 - r)  # d from r = 2(1 − d)/(2 − d)


class PolyAllocation(Poly):
    """The paper's line and Scheffé band fitted in z = allocation_degradation(x), not in x."""

    def __call__(self, x: float) -> tuple[float, float, float]:
        return super().__call__(allocation_degradation(x))


QUANTIFIERS = {"poly": Poly, "poly_hetero": PolyHetero, "poly_allocation": PolyAllocation}


# ------------------------------------------------------------------------------------------
# the generic decider and its bundle
# ------------------------------------------------------------------------------------------


class Composite:
    """classifier -> rule -> quantifier, one window at a time (module docstring)."""

    def __init__(self, doc: Mapping[str, Any]):
        if doc.get("format") != FORMAT:
            raise _err("format", f"= {doc.get('format')!r}, expected {FORMAT!r}")
        self.method = str(doc.get("method", ""))
        self.cs = labels.from_labels(doc.get("classes", ()))
        self.classes = self.cs.classes
        self.channels = tuple(str(c) for c in doc.get("channels", ()))
        if not self.channels:
            raise _err("channels", "is empty")
        for key in ("window_s", "stride_s", "fs"):
            v = doc.get(key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise _err(key, f"= {v!r} must be a positive number")
        self.window_s, self.stride_s, self.fs = (float(doc[k]) for k in
                                                 ("window_s", "stride_s", "fs"))
        K = len(self.classes)
        cd, rd, qd = (dict(doc.get(k) or {}) for k in ("classifier", "rule", "quantifier"))
        self.inputs = classifier_inputs(cd.get("inputs"), self.channels)
        c = len(self.channels) if self.inputs is None else len(self.inputs[0])
        for what, table, d in (("classifier", CLASSIFIERS, cd), ("rule", RULES, rd),
                               ("quantifier", QUANTIFIERS, qd)):
            if d.get("kind") not in table:
                raise _err(f"{what}.kind", f"= {d.get('kind')!r} is not one of "
                           f"{'|'.join(table)}")
        self.classifier = CLASSIFIERS[cd["kind"]](cd, K, c)
        self.rule = RULES[rd["kind"]](rd, K)
        self.qkind = qd["kind"]
        self.quant: dict[int, Any] = {}
        rotors = dict(qd.get("rotors") or {})
        for k in self.cs.rotors:
            if str(k) not in rotors:
                raise _err(f"quantifier.rotors.{k}", "is missing (every fault class needs one)")
            self.quant[k] = QUANTIFIERS[self.qkind](rotors[str(k)], f"quantifier.rotors.{k}.")
        # the quantifier's x = (μ_ε − ε_k)/μ_ε reads the boom strains alone: with other
        # channels in the bundle (fusion rows) μ_ε is the mean of the strain channels only
        strain = [i for i, ch in enumerate(self.channels) if ch.startswith("strain_out_")]
        self._strain = None if len(strain) == len(self.channels) else np.asarray(strain)
        names = [self.channels[i] for i in strain]
        self.chan = {}
        for k in self.cs.rotors:
            name = f"strain_out_{k}"
            if name not in names:
                raise _err("channels", f"lack {name!r}, the boom of fault class {k}")
            self.chan[k] = names.index(name)
        self.provenance = dict(doc.get("provenance") or {})
        self._doc = dict(doc)

    def reset(self) -> None:
        self.rule.reset()

    def step(self, m: np.ndarray) -> np.ndarray:
        K = len(self.classes)
        out = np.empty(K + 4)
        p = self.classifier.proba(m if self.inputs is None else input_features(m, self.inputs))
        i = self.rule.update(p)
        k = self.classes[i]
        out[0] = k
        out[1:K + 1] = p
        if k == labels.HEALTHY:
            out[K + 1:] = math.nan
        else:
            ms = m if self._strain is None else m[self._strain]
            out[K + 1:] = self.quant[k](normalised_strain(ms, self.chan[k]))
        return out

    def to_dict(self) -> dict[str, Any]:
        return dict(self._doc)


def document(method: str, ctx: FitContext, classifier: Mapping[str, Any],
             quantifier: Mapping[str, Any], rule: Mapping[str, Any] | None = None,
             extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """A bundle document in the key order of the module docstring (validated by loading it)."""
    doc = {"format": FORMAT, "method": method, "classes": list(ctx.classes.classes),
           "channels": list(ctx.channels), "window_s": float(ctx.window_s),
           "stride_s": float(ctx.stride_s), "fs": float(ctx.fs),
           "classifier": dict(classifier), "rule": dict(rule or {"kind": "argmax"}),
           "quantifier": dict(quantifier), "fit": dict(extra or {}),
           "provenance": dict(ctx.provenance)}
    doc = json.loads(json.dumps(doc, allow_nan=False))  # JSON-able, plain floats
    Composite(doc)
    return doc


def write_document(path: str | os.PathLike, doc: Mapping[str, Any]) -> None:
    write_json_atomic(path, dict(doc))


def read_document(path: str | os.PathLike) -> dict[str, Any]:
    with open(path, encoding="utf-8") as fh:
        try:
            return json.load(fh)
        except json.JSONDecodeError as e:
            raise BundleError(f"{path}: not JSON ({e})") from None
