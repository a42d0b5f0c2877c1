"""The online monitor: strain samples in, one decision per stride once a full window is held.

Public API::

    OnlineMonitor(bundle, fs=None, window=None, stride=None, *, dead_channel_window=1.0,
                  absent=(), resample=False, limits=None)
        .push(t, strains) -> Decision | None      one sample (t in s, strains (c,) in strain)
        .push_many(t, X) -> list[Decision]        a chunk, in order
        .frame(decisions) -> DataFrame            decision columns (architecture.md)
    Decision(t, label, p, d_hat, d_low, d_high, flag)   NamedTuple; p in bundle.classes order
    Resampler(fs, max_gap=0.5)                    any-rate samples -> samples on the grid k/fs
        .push(t, x) -> list[(t_k, x_k, bits)]

The monitor keeps a ring buffer of the last n_w samples, written twice (rows s and s + n_w of a
(2·n_w, c) array) so that every window is one contiguous slice in time order; its mean is the
same sequential time-ordered sum as hexfdi.features.window_features performs, and the
decision the same numba kernel as the batch path (hexfdi.monitor.batch.decide_into), so the
streaming decisions equal the batch decisions bit for bit (tests/monitor/test_streaming.py).
Running sums were rejected: they drift from the batch means by rounding, and a NaN would poison
every later window.

Timing: the window ending at grid index e (t = e/fs, e = n_w + j·n_s) is decided when the sample
at e is accepted (latency zero beyond the computation). Bad data (NaN, gaps, dead channels,
out-of-order or repeated timestamps, a foreign rate) follows hexfdi.monitor.quality: the sample
checks run per sample in :func:`_ingest`, and a flagged window gives a withheld decision. A
window that passes them is examined by hexfdi.monitor.plausibility with ``limits``
(``plausibility.limits(cfg)``; None: those of the default configuration; an empty array turns
the plausibility checks off).

``fs`` is the rate of the input (default: the model's). If it differs from the model's rate,
every decision is withheld (``rate_mismatch``) unless ``resample=True``, which puts a
:class:`Resampler` in front: each model-grid sample is the mean of the input samples in
((k-1)/fs, k/fs] (the simulator's block-mean anti-aliasing, so an input at the model rate passes
unchanged), or, for an empty interval, the linear interpolation between the neighbouring input
samples when they are at most ``max_gap`` s apart (else the grid sample is missing: ``gap``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numba
import numpy as np
import pandas as pd

from hexfdi.config import ConfigError
from hexfdi.features import samples_per
from hexfdi.monitor import plausibility, quality
from hexfdi.monitor.batch import Packed, decide_into, decisions_frame, pack_bundle

_NO = np.iinfo(np.int64).min
# st[] layout of the integer state of _ingest
_LAST, _STARTED, _PENDING, _NEXT_E, _GLOBAL = 0, 1, 2, 3, 4


class Decision(NamedTuple):
    t: float  # s, window end
    label: int  # 0 healthy, else the rotor; -1 when withheld
    p: tuple[float, ...]  # class probabilities in bundle.classes order (NaN when withheld)
    d_hat: float  # degradation fraction (NaN when healthy or withheld)
    d_low: float
    d_high: float
    flag: str  # '' or the reason code(s) (hexfdi.monitor.quality)


@numba.njit(cache=True)
def _ingest(t, x, fs, n_w, n_s, n_dead, st, slot_k, slot_f, run, ring, prev, means,
            mean, scale, weight, bias, classes, channel, reg, lim, out):  # pragma: no cover
    """Accept or drop one sample; -1 if no decision is due, else the decision's flag bits
    (0 or D_CLIPPED alone: a decision was computed into ``out``)."""
    kf = t * fs
    if not abs(kf) < quality.MAX_INDEX:  # NaN, inf or beyond the integer grid
        st[_PENDING] |= quality.NAN
        return -1
    kr = np.rint(kf)
    if abs(kf - kr) > quality.GRID_TOL * max(1.0, abs(kf)):
        st[_PENDING] |= quality.RATE
        return -1
    k = np.int64(kr)
    if st[_STARTED] == 1:
        if k == st[_LAST]:
            st[_PENDING] |= quality.DUPLICATE
            return -1
        if k < st[_LAST]:
            st[_PENDING] |= quality.NON_MONOTONIC
            return -1
    c = x.shape[0]
    bits = st[_PENDING]
    st[_PENDING] = 0
    started = st[_STARTED] == 1
    for j in range(c):
        v = x[j]
        if not math.isfinite(v):
            bits |= quality.NAN
        if started and v == prev[j]:
            run[j] += 1
        else:
            run[j] = 1
        if run[j] >= n_dead:
            bits |= quality.DEAD0 << j
        prev[j] = v
    s = k % n_w
    for j in range(c):
        ring[s, j] = x[j]
        ring[s + n_w, j] = x[j]
    slot_k[s] = k
    slot_f[s] = bits
    st[_LAST] = k
    if not started:
        st[_STARTED] = 1
        lo = max(n_w, k + n_w - 1)  # quality.first_window_end
        st[_NEXT_E] = n_w + (-(-(lo - n_w) // n_s)) * n_s
    if k < st[_NEXT_E]:
        return -1
    # window ends skipped by a jump had no sample at their end: no decision for them
    st[_NEXT_E] = k + (n_s - (k - n_w) % n_s) % n_s
    if k != st[_NEXT_E]:
        return -1
    st[_NEXT_E] = k + n_s
    wb = 0
    for i in range(n_w):
        idx = k - i
        si = idx % n_w
        if slot_k[si] != idx:
            return quality.GAP | st[_GLOBAL]
        wb |= slot_f[si]
    wb |= st[_GLOBAL]
    if wb != 0:
        return wb
    # window mean as hexfdi.features.window_features: samples summed in time order from 0.0,
    # divided by the count (its strided reduction over time is this sequential sum; tested)
    a = (k + 1) % n_w
    if lim.size:
        pb = plausibility.window_flags(ring[a:a + n_w], lim)
        if pb != 0:
            return pb
    for j in range(c):
        acc = 0.0
        for i in range(n_w):
            acc += ring[a + i, j]
        means[j] = acc / n_w
    decide_into(means, mean, scale, weight, bias, classes, channel, reg, out)
    return plausibility.check_output(out, classes.size) if lim.size else 0


class Resampler:
    """Samples at any rate onto the grid k/fs (module docstring); events pass through as bits."""

    def __init__(self, fs: float, max_gap: float = 0.5):
        self.fs = float(fs)
        self.max_gap = float(max_gap)
        self._bin = _NO  # grid index k of the open interval ((k-1)/fs, k/fs]
        self._sum: np.ndarray | None = None
        self._n = 0  # samples in the open interval (0: none open)
        self._last_out = _NO  # grid index of the last emitted sample
        self._prev: tuple[float, np.ndarray] | None = None
        self._pending = 0

    def push(self, t: float, x: Any) -> list[tuple[float, np.ndarray, int]]:
        """Feed one input sample; the grid samples (t_k, x_k, event bits) it completes."""
        x = np.array(x, dtype=np.float64)
        out: list[tuple[float, np.ndarray, int]] = []
        t = float(t)
        if not abs(t * self.fs) < quality.MAX_INDEX:
            self._pending |= quality.NAN
            return out
        if self._prev is not None and t <= self._prev[0]:
            self._pending |= quality.DUPLICATE if t == self._prev[0] else quality.NON_MONOTONIC
            return out
        u = t * self.fs
        r = round(u)
        on_grid = abs(u - r) <= quality.GRID_TOL * max(1.0, abs(u))
        b = int(r) if on_grid else math.ceil(u)
        if self._n and b > self._bin:
            out.append(self._close())
        if self._n == 0 and self._prev is not None:
            t0, x0 = self._prev
            if t - t0 <= self.max_gap:  # empty intervals: interpolate, never across long gaps
                for k in range(self._last_out + 1, b):
                    tk = k / self.fs
                    out.append((tk, x0 + (x - x0) * ((tk - t0) / (t - t0)), self._take()))
                    self._last_out = k
            else:
                self._last_out = max(self._last_out, b - 1)
        if self._n == 0:
            self._bin, self._sum = b, x.copy()
        else:
            self._sum += x
        self._n += 1
        self._prev = (t, x)
        if on_grid:
            out.append(self._close())
        return out

    def _take(self) -> int:
        bits, self._pending = self._pending, 0
        return bits

    def _close(self) -> tuple[float, np.ndarray, int]:
        item = (self._bin / self.fs, self._sum / self._n, self._take())
        self._last_out = self._bin
        self._n = 0
        self._sum = None
        return item


class OnlineMonitor:
    """Streaming monitor over a model bundle (module docstring)."""

    def __init__(self, bundle: Any, fs: float | None = None, window: float | None = None,
                 stride: float | None = None, *, dead_channel_window: float = 1.0,
                 absent: Sequence[int] = (), resample: bool = False,
                 packed: Packed | None = None, limits: np.ndarray | None = None):
        p = packed if packed is not None else pack_bundle(bundle)
        self.packed = p
        self.fs = p.fs
        if window is not None and abs(float(window) - p.window_s) > 1e-9:
            raise ConfigError(f"window = {window!r} s is not the model's window "
                              f"{p.window_s:g} s (its features were trained on it)")
        self.stride = p.stride_s if stride is None else float(stride)
        self.n_w = samples_per(p.window_s, p.fs, "features.window")
        self.n_s = samples_per(self.stride, p.fs, "features.stride")
        self.n_dead = quality.dead_samples(dead_channel_window, p.fs)
        c = p.mean.size
        self.n_channels = c
        self.classes = tuple(int(k) for k in p.classes)
        self.fs_in = p.fs if fs is None else float(fs)
        glob = quality.absent_bits(tuple(absent), c)
        self.absent = tuple(int(j) for j in absent)
        mismatch = quality.rate_mismatch(self.fs_in, p.fs)
        self.resampler = Resampler(p.fs) if resample else None
        if mismatch and not resample:
            glob |= quality.RATE
        self._st = np.zeros(5, dtype=np.int64)
        self._st[_GLOBAL] = glob
        self._slot_k = np.full(self.n_w, _NO, dtype=np.int64)
        self._slot_f = np.zeros(self.n_w, dtype=np.int64)
        self._run = np.zeros(c, dtype=np.int64)
        self._ring = np.zeros((2 * self.n_w, c))
        self._prev = np.zeros(c)
        self._x = np.zeros(c)
        self._means = np.zeros(c)
        self._out = np.zeros(len(self.classes) + 4)
        self._nan_p = (math.nan,) * len(self.classes)
        self._lim = plausibility.limits() if limits is None else np.asarray(limits, np.float64)

    @property
    def last_means(self) -> np.ndarray:
        """Window means (c,) of the latest decision that was computed (not withheld): what a
        pluggable diagnoser (hexfdi.diagnosers) decides on after this monitor's windowing."""
        return self._means.copy()

    def push(self, t: float, strains: Any) -> Decision | None:
        """Feed one sample; returns the decision due at this sample, if any."""
        if self.resampler is not None:
            last = None
            for tk, xk, bits in self.resampler.push(float(t), strains):
                self._st[_PENDING] |= bits
                d = self._push(tk, xk)
                last = d if d is not None else last
            return last
        return self._push(t, strains)

    def _push(self, t: float, strains: Any) -> Decision | None:
        x = self._x
        x[:] = strains
        if self.absent:
            x[list(self.absent)] = 0.0
        p = self.packed
        out = self._out
        bits = _ingest(float(t), x, self.fs, self.n_w, self.n_s, self.n_dead, self._st,
                       self._slot_k, self._slot_f, self._run, self._ring, self._prev,
                       self._means, p.mean, p.scale, p.weight, p.bias, p.classes, p.channel,
                       p.reg, self._lim, out)
        if bits < 0:
            return None
        t_end = int(self._st[_LAST]) / self.fs
        if bits & quality.WITHHOLD:
            return Decision(t_end, -1, self._nan_p, math.nan, math.nan, math.nan,
                            quality.flag_text(bits))
        K = len(self.classes)
        return Decision(t_end, int(out[0]), tuple(out[1:K + 1].tolist()), float(out[K + 1]),
                        float(out[K + 2]), float(out[K + 3]), quality.flag_text(bits))

    def push_many(self, t: Any, X: Any) -> list[Decision]:
        """Feed a chunk of samples in order; the decisions due, in order."""
        t = np.asarray(t, dtype=np.float64).ravel()
        X = np.asarray(X, dtype=np.float64)
        if X.shape != (t.size, self.n_channels):
            raise ValueError(f"X must have shape ({t.size}, {self.n_channels}), got {X.shape}")
        out = []
        for i in range(t.size):
            if self.resampler is not None:
                for tk, xk, bits in self.resampler.push(float(t[i]), X[i]):
                    self._st[_PENDING] |= bits
                    d = self._push(tk, xk)
                    if d is not None:
                        out.append(d)
                continue
            d = self._push(t[i], X[i])
            if d is not None:
                out.append(d)
        return out

    def frame(self, decisions: Sequence[Decision]) -> pd.DataFrame:
        """The decision columns of a list of decisions."""
        return decisions_to_frame(decisions, self.classes)


def decisions_to_frame(decisions: Sequence[Decision], classes: Sequence[int]) -> pd.DataFrame:
    """The decision columns (batch.decisions_frame) of a list of streaming decisions, with each
    decision's flag text; shared by every streaming monitor (hexfdi.diagnosers.stream too)."""
    K = len(classes)
    rows = np.empty((len(decisions), K + 4))
    for i, d in enumerate(decisions):
        rows[i, 0] = d.label
        rows[i, 1:K + 1] = d.p
        rows[i, K + 1:] = (d.d_hat, d.d_low, d.d_high)
    df = decisions_frame(np.array([d.t for d in decisions], dtype=np.float64), rows,
                         np.zeros(len(decisions), dtype=np.int64), classes)
    df["flag"] = pd.array([d.flag for d in decisions], dtype="str")
    return df
