"""Batch decisions: the sliding-window computation over a whole record, and the decision rule
shared with the streaming path.

Public API::

    pack_bundle(bundle) -> Packed               bundle arrays for the numba decision kernel
    decide_means(packed, means) -> (m, K+4)     decisions from window means (rows: label,
                                                p_class..., d_hat, d_low, d_high)
    decide_record(bundle, t, X, *, fs=None, stride=None, dead_channel_window=1.0,
                  absent=(), extra_bits=0) -> DataFrame
                                                decision columns of one record
    decisions_frame(t, out, bits, classes) -> DataFrame

Decision rule (one window of means m, channel order ``bundle.channels``; architecture.md):
- p = softmax(W·((m − mean)/scale) + b), the class is the argmax of p (first on ties);
- for a fault class k, with μ = mean of the 6 means, x = (μ − m_k)/μ (mission.md §3, Eq. 8),
  d̂ = β1 + β2·x (Eq. 7) and the interval d̂ ± multiplier·sqrt(s2·q + s2) ('observation') or
  d̂ ± multiplier·sqrt(s2·q) ('curve'), q = x0ᵀ(XᵀX)⁻¹x0, x0 = (1, x). The interval is reported
  raw, not clipped to [0, 1]: clipping would hide how wide the model's uncertainty is, and the
  interval-width metric uses the raw width. d̂ may therefore leave [0, 1] slightly too (a
  d̂ whose whole interval lies outside [0, 1] is clipped and flagged: hexfdi.monitor.plausibility);
- healthy: d̂, d_low, d_high are NaN.

The kernel does the arithmetic in one fixed order, scalar by scalar, so the streaming path (one
window per call) and this batch path (a loop over windows) give bit-identical results;
hexfdi.models.bundle.predict_proba/quantify (BLAS matmul) agree with it to rounding (tested).
Window means come from :func:`hexfdi.features.window_features`, the one windowing function.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numba
import numpy as np
import pandas as pd

from hexfdi.config import ConfigError
from hexfdi.features import infer_fs, samples_per, window_features
from hexfdi.monitor import plausibility, quality

REG_COLS = 10  # has, beta1, beta2, A00, A01, A10, A11, s2, multiplier, observation(1/0)


class Packed(NamedTuple):
    """Bundle arrays for the numba kernel (plain float64/int64, no objects)."""

    mean: np.ndarray  # (c,)
    scale: np.ndarray  # (c,)
    weight: np.ndarray  # (K, c)
    bias: np.ndarray  # (K,)
    classes: np.ndarray  # (K,) int64
    channel: np.ndarray  # (K,) int64, index of the faulty rotor's boom channel (-1 healthy)
    reg: np.ndarray  # (K, REG_COLS)
    fs: float
    window_s: float
    stride_s: float
    channels: tuple[str, ...]


def as_bundle(bundle: Any) -> Any:
    """A hexfdi.models.bundle.Bundle from a Bundle or a decoded model.json dict."""
    from hexfdi.models.bundle import Bundle, bundle_from_dict

    return bundle if isinstance(bundle, Bundle) else bundle_from_dict(bundle)


def pack_bundle(bundle: Any) -> Packed:
    """The bundle as flat arrays (``reg`` row of class k: its rotor's regression, or zeros)."""
    b = as_bundle(bundle)
    classes = np.asarray(b.classes, dtype=np.int64)
    K = classes.size
    reg = np.zeros((K, REG_COLS))
    channel = np.full(K, -1, dtype=np.int64)
    for i, k in enumerate(b.classes):
        if k == 0:
            continue
        r = b.regressions.get(int(k))
        if r is None:
            raise ConfigError(f"model: class {k} has no regression in the bundle "
                              f"(regressions for rotors {sorted(b.regressions)})")
        name = f"strain_out_{k}"
        channel[i] = b.channels.index(name) if name in b.channels else k - 1
        A = r.xtx_inv
        reg[i] = (1.0, r.beta[0], r.beta[1], A[0, 0], A[0, 1], A[1, 0], A[1, 1], r.s2,
                  r.multiplier, 1.0 if r.interval == "observation" else 0.0)
    return Packed(np.ascontiguousarray(b.mean, dtype=np.float64),
                  np.ascontiguousarray(b.scale, dtype=np.float64),
                  np.ascontiguousarray(b.weight, dtype=np.float64),
                  np.ascontiguousarray(b.bias, dtype=np.float64), classes, channel, reg,
                  float(b.fs), float(b.window_s), float(b.stride_s), tuple(b.channels))


@numba.njit(cache=True, error_model="numpy")
def decide_into(m, mean, scale, weight, bias, classes, channel, reg, out):  # pragma: no cover
    """One decision from the window means ``m`` into ``out`` (label, p..., d_hat, d_low, d_high)."""
    K, c = weight.shape
    zmax = -np.inf
    for i in range(K):
        z = bias[i]
        for j in range(c):
            z += weight[i, j] * ((m[j] - mean[j]) / scale[j])  # Eq. 6 on standardised inputs
        out[1 + i] = z
        if z > zmax:
            zmax = z
    s = 0.0
    for i in range(K):
        e = math.exp(out[1 + i] - zmax)  # shift-invariant softmax, no overflow
        out[1 + i] = e
        s += e
    best = 0
    for i in range(K):
        out[1 + i] = out[1 + i] / s
        if out[1 + i] > out[1 + best]:
            best = i
    out[0] = classes[best]
    if reg[best, 0] == 0.0:
        out[K + 1] = np.nan
        out[K + 2] = np.nan
        out[K + 3] = np.nan
        return
    mu = 0.0
    for j in range(c):
        mu += m[j]
    mu = mu / c
    x = (mu - m[channel[best]]) / mu  # Eq. 8, normalised strain of the faulty boom
    d = reg[best, 1] + reg[best, 2] * x  # Eq. 7
    q = reg[best, 3] + (reg[best, 4] + reg[best, 5]) * x + reg[best, 6] * x * x
    var = reg[best, 7] * q + (reg[best, 7] if reg[best, 9] != 0.0 else 0.0)
    h = reg[best, 8] * math.sqrt(var) if var >= 0.0 else np.nan
    out[K + 1] = d
    out[K + 2] = d - h
    out[K + 3] = d + h


@numba.njit(cache=True, error_model="numpy")
def _decide_rows(means, ok, mean, scale, weight, bias, classes, channel, reg, check, out,
                 obits):  # pragma: no cover
    K = weight.shape[0]
    for r in range(means.shape[0]):
        if ok[r]:
            decide_into(means[r], mean, scale, weight, bias, classes, channel, reg, out[r])
            if check:
                obits[r] = plausibility.check_output(out[r], K)
                if obits[r] & quality.WITHHOLD:
                    ok[r] = False
        if not ok[r]:
            out[r, 0] = -1.0
            for i in range(1, K + 4):
                out[r, i] = np.nan


def decide_means(packed: Packed, means: Any, ok: Any = None, check: bool = False) -> Any:
    """Decisions (m, K+4) from window means (m, c); rows where ``ok`` is False are withheld.

    ``check``: also apply plausibility.check_output and return (decisions, its bits (m,)).
    """
    means = np.ascontiguousarray(means, dtype=np.float64)
    if means.ndim != 2 or means.shape[1] != packed.mean.size:
        raise ValueError(f"means must have shape (m, {packed.mean.size}), got {means.shape}")
    ok = (np.ones(means.shape[0], dtype=np.bool_) if ok is None
          else np.array(ok, dtype=np.bool_))
    out = np.empty((means.shape[0], packed.classes.size + 4))
    obits = np.zeros(means.shape[0], dtype=np.int64)
    _decide_rows(means, ok, packed.mean, packed.scale, packed.weight, packed.bias,
                 packed.classes, packed.channel, packed.reg, check, out, obits)
    return (out, obits) if check else out


def prob_columns(classes: Sequence[int]) -> list[str]:
    """Probability column names of ``classes`` (hexfdi.labels.prob_column)."""
    from hexfdi.labels import prob_column

    return [prob_column(k) for k in classes]


def decisions_frame(t: np.ndarray, out: np.ndarray, bits: np.ndarray,
                    classes: Sequence[int]) -> pd.DataFrame:
    """The decision columns (architecture.md "Monitor decisions") from kernel rows and flags."""
    K = len(classes)
    cols: dict[str, Any] = {"t": np.asarray(t, dtype=np.float64),
                            "label": out[:, 0].astype(np.int8)}
    for i, name in enumerate(prob_columns(classes)):
        cols[name] = out[:, 1 + i]
    cols["d_hat"] = out[:, K + 1]
    cols["d_low"] = out[:, K + 2]
    cols["d_high"] = out[:, K + 3]
    cols["flag"] = pd.array([quality.flag_text(b) for b in bits.tolist()], dtype="str")
    return pd.DataFrame(cols)  # one construction: column-by-column insertion costs 10x


def decide_record(bundle: Any, t: Any, X: Any, *, fs: float | None = None,
                  stride: float | None = None, dead_channel_window: float = 1.0,
                  absent: Sequence[int] = (), extra_bits: int = 0,
                  row_bits: np.ndarray | None = None, packed: Packed | None = None,
                  limits: np.ndarray | None = None, with_means: bool = False) -> Any:
    """Decisions over a whole record (rows in file order), as the streaming monitor emits them.

    ``t`` (n,) s and ``X`` (n, c) strains in ``bundle.channels`` order, as they arrive; ``fs`` is
    the record's rate (default: inferred from the median step of the finite times). A rate other
    than the model's withholds every decision (``rate_mismatch``; resample first to avoid it).
    ``absent``: 0-based channels missing from the input (their column is ignored);
    ``row_bits``: per-row event bits from upstream (hexfdi.monitor.streaming.Resampler);
    ``limits``: plausibility limits (hexfdi.monitor.plausibility.limits; None: the default
    configuration's, empty: no plausibility checks); ``with_means``: also return the window
    means (m, c) of the decisions, for the plot.
    """
    lim = plausibility.limits() if limits is None else np.asarray(limits, dtype=np.float64)
    p = packed if packed is not None else pack_bundle(bundle)
    t = np.asarray(t, dtype=np.float64).ravel()
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 2 or X.shape != (t.size, p.mean.size):
        raise ValueError(f"X must have shape ({t.size}, {p.mean.size}), got {X.shape}")
    stride = p.stride_s if stride is None else float(stride)
    n_w = samples_per(p.window_s, p.fs, "features.window")
    n_s = samples_per(stride, p.fs, "features.stride")
    n_dead = quality.dead_samples(dead_channel_window, p.fs)
    glob = int(extra_bits) | quality.absent_bits(tuple(absent), p.mean.size)
    if fs is None:
        tf = t[np.isfinite(t)]
        fs = infer_fs(tf) if tf.size >= 2 and np.all(np.diff(tf) > 0) else p.fs
    if quality.rate_mismatch(float(fs), p.fs):
        glob |= quality.RATE
    if absent:
        X = X.copy()
        X[:, list(absent)] = 0.0  # ignored: every window of an absent channel is withheld
    rows, k, bits = quality.accept_samples(t, X, p.fs, n_dead, row_bits=row_bits)
    def empty() -> Any:
        df = decisions_frame(np.empty(0), np.empty((0, p.classes.size + 4)),
                             np.empty(0, np.int64), p.classes.tolist())
        return (df, np.empty((0, p.mean.size))) if with_means else df

    if rows.size == 0:
        return empty()
    # No window spans a jump of more than n_w samples, so the record is cut there: windowing
    # each piece alone is the same computation without dense rows across the jump (epoch times,
    # a far-off timestamp); the grid origin of each piece moves by whole strides.
    cuts = np.flatnonzero(np.diff(k) > n_w) + 1
    first = quality.first_window_end(int(k[0]), n_w, n_s)
    all_ends, all_means, all_bits = [], [], []
    for sl in np.split(np.arange(k.size), cuts):
        ks = k[sl]
        k0 = max(0, (int(ks[0]) - 1) // n_s * n_s)
        w = window_features((ks - k0) / p.fs, X[rows[sl]], p.window_s, stride, p.fs,
                            complete_only=False)
        ends = np.rint(w.t_end * p.fs).astype(np.int64) + k0
        keep = (ends >= first) & np.isin(ends, ks)  # a decision needs the sample at its end
        if keep.any():
            wb = quality.window_bits(ks, bits[sl], ends[keep], n_w, glob)
            if lim.size:
                pos = np.searchsorted(ks, ends[keep])
                wb |= plausibility.windows_flags(np.ascontiguousarray(X[rows[sl]]), pos,
                                                 wb == 0, n_w, lim)
            all_ends.append(ends[keep])
            all_means.append(w.mean[keep])
            all_bits.append(wb)
    if not all_ends:
        return empty()
    ends, means, wb = (np.concatenate(a) for a in (all_ends, all_means, all_bits))
    if lim.size:
        out, ob = decide_means(p, means, wb == 0, check=True)
        wb = wb | ob
    else:
        out = decide_means(p, means, wb == 0)
    df = decisions_frame(ends / p.fs, out, wb, p.classes.tolist())
    return (df, means) if with_means else df
