"""Deciding with any diagnoser on the monitor's own windowing: the batch path over a record and
the streaming path sample by sample, identical decisions.

Public API::

    carrier(channels, fs, window_s, stride_s) -> Packed
                          a one-class bundle for the monitor's windowing alone: its kernel
                          decides 'healthy' with probability 1, so only the sample and window
                          checks (hexfdi.monitor.quality/plausibility) can withhold a window
    record_windows(decider, t, X, *, limits=None, dead_channel_window=1.0)
                       -> (t_end (m,), means (m, c), flags (m,) str)   the window stream
    decide_windows(decider, t_end, means, flags) -> DataFrame          decision columns
    decide_record(decider, t, X, **kw) -> DataFrame                    both in one call
    study_streams(cfg, ids, channels, fs, window_s, stride_s)
        -> [(t_end, means, flags, scenario)]   the window stream of each study record, formed by
                          the monitor stage's own input path (hexfdi.monitor.stage.decide_log)
    DiagnoserMonitor(decider, *, limits=None, dead_channel_window=1.0)
        .push(t, strains) -> Decision | None;  .frame(decisions) -> DataFrame

A window withheld by the checks is never shown to the diagnoser (its rule state skips it) and
its decision row is withheld as the paper monitor's; a computed decision passes
hexfdi.monitor.plausibility.check_output (non-finite output withheld, d̂ clipped and flagged
when its whole interval lies outside [0, 1]), as in the paper monitor's kernel. For the paper's
decider ``decide_record`` is the monitor's fused kernel path (hexfdi.monitor.batch) and
``DiagnoserMonitor`` its OnlineMonitor; ``decide_windows`` with the paper's decider gives the
same rows (tested), which is how the comparison report decides every method on windows computed
once per record.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from hexfdi.monitor import plausibility, quality
from hexfdi.monitor.batch import REG_COLS, Packed, decisions_frame
from hexfdi.monitor.streaming import Decision, OnlineMonitor, decisions_to_frame


def carrier(channels: Sequence[str], fs: float, window_s: float, stride_s: float) -> Packed:
    """The one-class bundle that only windows (module docstring)."""
    c = len(channels)
    return Packed(np.zeros(c), np.ones(c), np.zeros((1, c)), np.zeros(1),
                  np.zeros(1, dtype=np.int64), np.full(1, -1, dtype=np.int64),
                  np.zeros((1, REG_COLS)), float(fs), float(window_s), float(stride_s),
                  tuple(channels))


def _carrier_of(decider: Any) -> Packed:
    return carrier(decider.channels, decider.fs, decider.window_s, decider.stride_s)


def record_windows(decider: Any, t: Any, X: Any, *, limits: np.ndarray | None = None,
                   dead_channel_window: float = 1.0, fs: float | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The window stream of one record as the monitor forms it: ends, means, flag texts."""
    from hexfdi.monitor.batch import decide_record as batch_decide

    df, means = batch_decide(None, t, X, fs=fs, packed=_carrier_of(decider), limits=limits,
                             dead_channel_window=dead_channel_window, with_means=True)
    return (df["t"].to_numpy(np.float64), np.asarray(means, dtype=np.float64),
            df["flag"].astype(str).to_numpy())


def _checked(decider: Any, m: np.ndarray, K: int) -> tuple[np.ndarray, int]:
    out = np.ascontiguousarray(decider.step(np.ascontiguousarray(m, dtype=np.float64)),
                               dtype=np.float64)
    bits = int(plausibility.check_output(out, K))
    if bits & quality.WITHHOLD:
        out[0] = -1.0
        out[1:] = math.nan
    return out, bits


def decide_windows(decider: Any, t_end: Any, means: Any, flags: Any) -> pd.DataFrame:
    """Decision columns over one window stream, ``decider.step`` on every unflagged window."""
    K = len(decider.classes)
    t_end = np.asarray(t_end, dtype=np.float64)
    means = np.asarray(means, dtype=np.float64)
    flags = np.asarray(flags, dtype=object).astype(str)
    rows = np.full((t_end.size, K + 4), math.nan)
    rows[:, 0] = -1.0
    text = flags.astype(object)  # a '<U1' copy would cut 'd_hat_clipped' to 'd'
    decider.reset()
    for r in range(t_end.size):
        if flags[r] != "":
            continue
        rows[r], bits = _checked(decider, means[r], K)
        text[r] = quality.flag_text(bits)
    df = decisions_frame(t_end, rows, np.zeros(t_end.size, dtype=np.int64), decider.classes)
    df["flag"] = pd.array(text.tolist(), dtype="str")
    return df


def decide_record(decider: Any, t: Any, X: Any, **kw: Any) -> pd.DataFrame:
    """Decisions over a whole record (the paper's decider: the monitor's fused kernel path)."""
    from hexfdi.diagnosers.paper import PaperDecider

    if isinstance(decider, PaperDecider):
        from hexfdi.monitor.batch import decide_record as batch_decide

        return batch_decide(decider.bundle, t, X, packed=decider.packed, **kw)
    limits = kw.pop("limits", None)
    dead = kw.pop("dead_channel_window", 1.0)
    fs = kw.pop("fs", None)
    if kw:
        raise TypeError(f"decide_record: unexpected arguments {sorted(kw)}")
    return decide_windows(decider, *record_windows(decider, t, X, limits=limits,
                                                   dead_channel_window=dead, fs=fs))


def study_streams(cfg: Any, ids: Sequence[str], channels: Sequence[str], fs: float,
                  window_s: float, stride_s: float
                  ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]]:
    """(t_end, means, flags, scenario) of each record ``<paths.sim_dir>/<id>.parquet``, windowed
    as the monitor stage does (its input contract, resampling, sample and plausibility checks,
    ``cfg.monitor``), with the one-class carrier."""
    import contextlib
    import io
    from pathlib import Path

    from omegaconf import OmegaConf

    from hexfdi.monitor.stage import decide_log

    packed = carrier(channels, fs, window_s, stride_s)
    lim = plausibility.limits(cfg)
    out = []
    for sid in ids:
        path = Path(cfg.paths.sim_dir) / f"{sid}.parquet"
        c = OmegaConf.merge(cfg, {"monitor": {"input": str(path), "plot": False}})
        with contextlib.redirect_stdout(io.StringIO()):  # resampling notes, per record
            df, means, meta, _ = decide_log(c, None, packed, lim)
        out.append((df["t"].to_numpy(np.float64), np.asarray(means, dtype=np.float64),
                    df["flag"].astype(str).to_numpy(), dict(meta)))
    return out


class DiagnoserMonitor:
    """Streaming decisions of any diagnoser (module docstring); ``stride`` and ``resample`` as
    :class:`hexfdi.monitor.streaming.OnlineMonitor`'s."""

    def __init__(self, decider: Any, *, limits: np.ndarray | None = None,
                 dead_channel_window: float = 1.0, stride: float | None = None,
                 resample: bool = False):
        from hexfdi.diagnosers.paper import PaperDecider

        self.decider = decider
        self.classes = tuple(int(k) for k in decider.classes)
        self._paper = isinstance(decider, PaperDecider)
        packed = decider.packed if self._paper else _carrier_of(decider)
        self.monitor = OnlineMonitor(None, stride=stride, packed=packed, limits=limits,
                                     dead_channel_window=dead_channel_window,
                                     resample=resample)
        self._nan_p = (math.nan,) * len(self.classes)
        decider.reset()

    def push(self, t: float, strains: Any) -> Decision | None:
        d = self.monitor.push(t, strains)
        if d is None or self._paper:
            return d
        if d.label < 0:
            return Decision(d.t, -1, self._nan_p, math.nan, math.nan, math.nan, d.flag)
        K = len(self.classes)
        out, bits = _checked(self.decider, self.monitor.last_means, K)
        if bits & quality.WITHHOLD:
            return Decision(d.t, -1, self._nan_p, math.nan, math.nan, math.nan,
                            quality.flag_text(bits))
        return Decision(d.t, int(out[0]), tuple(out[1:K + 1].tolist()), float(out[K + 1]),
                        float(out[K + 2]), float(out[K + 3]), quality.flag_text(bits))

    def push_many(self, t: Any, X: Any) -> list[Decision]:
        t = np.asarray(t, dtype=np.float64).ravel()
        X = np.asarray(X, dtype=np.float64)
        out = []
        for i in range(t.size):
            d = self.push(float(t[i]), X[i])
            if d is not None:
                out.append(d)
        return out

    def frame(self, decisions: Sequence[Decision]) -> pd.DataFrame:
        return decisions_to_frame(decisions, self.classes)
