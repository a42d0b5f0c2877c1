"""Window statistics of the strain signals: the one windowing function shared by training and
monitoring, the labels and class balancing of the training table (the ``features`` stage,
which reads the records and writes the table, is hexfdi/stages/features.py).

The windowing contract (used verbatim by the online monitor's batch path, hexfdi/monitor/)::

    window_features(t, X, window=1.0, stride=0.1, fs=10.0, *, complete_only=True) -> Windows
        t       (n,) float, sample times in s; strictly increasing, on the grid k/fs (k integer)
        X       (n, c) float, one column per channel (or (n,) for one channel)
        window  s, window length; window*fs must be a whole number of samples (n_w)
        stride  s, distance between consecutive window ends; stride*fs whole (n_s)
        fs      Hz, sampling rate of t
    Windows(t_end (m,), mean (m, c), count (m,) int)

- Window j ends at t_end_j = window + j*stride (j = 0, 1, ...), i.e. at sample index
  e_j = n_w + j*n_s of the absolute grid t = k/fs, independent of where the record starts, and
  covers the samples with t in (t_end_j - window, t_end_j]: exactly n_w samples (10 at 1 s, 10 Hz).
  At 10 Hz from t = 0 the first window is (0, 1] (samples 0.1 ... 1.0) and ends at t = 1.0 s.
- Windows are emitted for the ends with t[0] <= t_end_j <= t[-1]: none ends before the first or
  after the last sample, so a call on the latest n_w samples of a stream costs O(n_w).
- ``mean`` is the arithmetic mean of the samples present in the window; ``count`` how many are
  present (samples missing from the grid are gaps). A NaN sample makes its window's mean NaN.
- ``complete_only=True`` (default) keeps only windows with count == n_w; ``False`` keeps every
  window end in [t[0], t[-1]] (mean NaN where count == 0), so a monitor can withhold a decision.
- Training uses disjoint windows: stride = window (:func:`record_windows` with ``disjoint=True``);
  monitoring uses stride 0.1 s, so a decision is due every 0.1 s from t = 1 s.

Labels (mission.md §3): a window ending at or before the fault onset is healthy (label 0); a window
starting at or after the onset (t_end - window >= onset) carries the fault class (the rotor
number); a window straddling the onset is dropped (``features.drop_straddling``; when false it is
labelled by the majority of its samples). Records whose health is ``healthy`` or ``gust`` are
healthy throughout. The sample at t = onset is pre-fault: with block-mean anti-aliasing it averages
(onset - 1/fs, onset], before the commanded speed changes.

Balancing: the table keeps every window and marks a balanced subset in the boolean column
``balanced``: every class keeps min(class counts) windows, chosen by seeded subsampling (numpy
``default_rng(seed)`` permutation within each class, over the table sorted by scenario id and
window end, so the choice does not depend on the order the records were read in). The perceptron
trains on the balanced rows; the regressions use every fault window of their rotor.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
import pandas as pd

from hexfdi import labels
from hexfdi.config import ConfigError

CLASSES = labels.PAPER.classes  # the default class set (hexfdi.labels; architecture.md)
DEFAULT_CHANNELS = tuple(f"strain_out_{i}" for i in range(1, 7))
HEALTHY_KINDS = ("healthy", "gust")
_GRID_TOL = 1e-6  # in samples: how far t*fs may sit from an integer (float32 times, rounding)


class Windows(NamedTuple):
    t_end: np.ndarray  # (m,) s, window end times
    mean: np.ndarray  # (m, c) window means
    count: np.ndarray  # (m,) int, samples present in each window


def samples_per(duration: float, fs: float, name: str) -> int:
    """Whole number of samples in ``duration`` at ``fs``; ConfigError naming ``name`` if not."""
    if not (isinstance(fs, (int, float)) and math.isfinite(fs) and fs > 0):
        raise ConfigError(f"fs = {fs!r} is outside the allowed range (0, inf) Hz")
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ConfigError(f"{name} = {duration!r} is outside the allowed range (0, inf) s")
    n = duration * fs
    k = round(n)
    if k < 1 or abs(n - k) > 1e-6 * max(1.0, n):
        raise ConfigError(f"{name} = {duration!r} s is not a whole number (>= 1) of samples at "
                          f"fs = {fs:g} Hz (allowed: multiples of {1.0 / fs:g} s)")
    return k


def _grid_index(t: np.ndarray, fs: float) -> np.ndarray:
    """Integer sample index k = t*fs of each time, checked to lie on the grid and increase."""
    kf = np.asarray(t, dtype=np.float64) * fs
    if not np.all(np.isfinite(kf)):
        raise ValueError("t: sample times must be finite")
    k = np.rint(kf)
    off = np.abs(kf - k)
    if off.size and off.max() > _GRID_TOL * np.maximum(1.0, np.abs(kf)).max():
        i = int(np.argmax(off))
        raise ValueError(f"t[{i}] = {t[i]!r} s is not on the sampling grid k/fs of fs = {fs:g} Hz")
    k = k.astype(np.int64)
    if k.size > 1 and np.any(np.diff(k) <= 0):
        i = int(np.argmax(np.diff(k) <= 0))
        raise ValueError(f"t must be strictly increasing (t[{i}] = {t[i]!r}, "
                         f"t[{i + 1}] = {t[i + 1]!r})")
    return k


def window_features(t: Any, X: Any, window: float = 1.0, stride: float = 0.1, fs: float = 10.0,
                    *, complete_only: bool = True) -> Windows:
    """Means of ``X`` over windows of ``window`` s ending every ``stride`` s (module docstring)."""
    n_w = samples_per(window, fs, "features.window")
    n_s = samples_per(stride, fs, "features.stride")
    t = np.asarray(t, dtype=np.float64).ravel()
    X = np.asarray(X, dtype=np.float64)
    if X.ndim == 1:
        X = X[:, None]
    if X.ndim != 2 or X.shape[0] != t.size:
        raise ValueError(f"X must have shape (len(t), channels) = ({t.size}, c), got {X.shape}")
    c = X.shape[1]
    empty = Windows(np.empty(0), np.empty((0, c)), np.empty(0, dtype=np.int64))
    if t.size == 0:
        return empty
    k = _grid_index(t, fs)
    k_first, k_last = int(k[0]), int(k[-1])
    # window ends e_j = n_w + j*n_s (j >= 0) with k_first <= e_j <= k_last
    j0 = max(0, -(-(k_first - n_w) // n_s))
    e0 = n_w + j0 * n_s
    if e0 > k_last:
        return empty
    ends = np.arange(e0, k_last + 1, n_s, dtype=np.int64)
    # dense grid over the samples those windows cover, (e0 - n_w, k_last]
    lo = e0 - n_w + 1
    size = k_last - lo + 1
    inside = k >= lo
    vals = np.zeros((size, c))
    present = np.zeros(size, dtype=np.int64)
    vals[k[inside] - lo] = X[inside]
    present[k[inside] - lo] = 1
    starts = ends - n_w + 1 - lo  # first dense row of each window: (e - n_w, e]
    # cumulative sums would let a NaN poison every later window; a strided view keeps windows apart
    view = np.lib.stride_tricks.sliding_window_view(vals, n_w, axis=0)  # (size-n_w+1, c, n_w)
    pview = np.lib.stride_tricks.sliding_window_view(present, n_w)
    count = pview[starts].sum(axis=1)
    sums = view[starts].sum(axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = sums / count[:, None]
    mean[count == 0] = np.nan
    t_end = ends / fs
    if complete_only:
        keep = count == n_w
        return Windows(t_end[keep], mean[keep], count[keep])
    return Windows(t_end, mean, count)


def infer_fs(t: Any) -> float:
    """Sampling rate of a uniformly sampled time column (1 / median step, rounded to 1e-6 Hz)."""
    t = np.asarray(t, dtype=np.float64)
    if t.size < 2:
        raise ValueError("t: at least two samples are needed to infer the sampling rate")
    dt = float(np.median(np.diff(t)))
    if not dt > 0:
        raise ValueError("t must be strictly increasing")
    return round(1.0 / dt, 6)


def label_windows(t_end: np.ndarray, window: float, meta: Mapping[str, Any],
                  drop_straddling: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(label, keep) per window from the scenario metadata (rules in the module docstring)."""
    t_end = np.asarray(t_end, dtype=np.float64)
    n = t_end.size
    rotor = labels.parse_health(meta.get("health", ""), meta.get("rotor"),
                                f"scenario {meta.get('id')!r}")
    if rotor == labels.HEALTHY:
        return np.zeros(n, dtype=np.int64), np.ones(n, dtype=bool)
    onset = float(meta["onset"])
    eps = 1e-9  # float times: a window ending exactly at the onset is pre-fault
    before = t_end <= onset + eps
    after = t_end - window >= onset - eps
    label = np.where(after, rotor, 0).astype(np.int64)
    if drop_straddling:
        keep = before | after
    else:
        keep = np.ones(n, dtype=bool)
        straddle = ~(before | after)
        label[straddle] = np.where(t_end[straddle] - onset >= window / 2, rotor, 0)
    return label, keep


def feature_columns(channels: Sequence[str]) -> tuple[str, ...]:
    """The feature-table columns of ``channels``: their window means, ``mean_<channel>``."""
    return tuple(f"mean_{c}" for c in channels)


def table_channels(table: pd.DataFrame) -> tuple[str, ...]:
    """The channels whose window means a feature table holds (its ``mean_*`` columns, in
    column order: the order ``features.channels`` gave them)."""
    return tuple(c[len("mean_"):] for c in table.columns if str(c).startswith("mean_"))


FEATURE_COLUMNS = feature_columns(DEFAULT_CHANNELS)  # the hexacopter's six booms


def record_windows(df: pd.DataFrame, meta: Mapping[str, Any], *, window: float = 1.0,
                   stride: float | None = None, fs: float | None = None,
                   channels: Sequence[str] = DEFAULT_CHANNELS, drop_straddling: bool = True,
                   disjoint: bool = True) -> pd.DataFrame:
    """Labelled feature rows of one record (architecture.md "Feature table" columns).

    ``disjoint=True`` (training) uses stride = window; otherwise ``stride`` (default 0.1 s).
    ``fs`` defaults to the rate inferred from ``df.t``.
    """
    missing = [c for c in ("t", *channels) if c not in df.columns]
    if missing:
        raise ValueError(f"scenario {meta.get('id')!r}: record lacks columns {missing}")
    t = df["t"].to_numpy(np.float64)
    fs = infer_fs(t) if fs is None else fs
    step = window if disjoint else (0.1 if stride is None else stride)
    w = window_features(t, df[list(channels)].to_numpy(np.float64), window, step, fs)
    label, keep = label_windows(w.t_end, window, meta, drop_straddling)
    health = str(meta.get("health", ""))
    deg = float(meta.get("degradation") or 0.0)
    out = pd.DataFrame({
        "scenario_id": str(meta.get("id", "")),
        "t_start": w.t_end - window,
        "t_end": w.t_end,
        "label": label.astype(np.int64),
        "degradation": np.where(label > 0, deg, 0.0),
        "speed": float(meta.get("speed", np.nan)),
        "weight": float(meta.get("weight", np.nan)),
        "health": health,
        "phase": str(meta.get("phase", "")),
    })
    for j, ch in enumerate(channels):
        out[f"mean_{ch}"] = w.mean[:, j]
    return out[keep].reset_index(drop=True)


def balance(labels: Any, seed: int = 0) -> np.ndarray:
    """Boolean mask keeping min(class counts) rows of every class, chosen by a seeded permutation.

    The mask depends only on ``labels`` (in the given order) and ``seed``.
    """
    labels = np.asarray(labels)
    classes, counts = np.unique(labels, return_counts=True)
    mask = np.zeros(labels.size, dtype=bool)
    if classes.size == 0:
        return mask
    n_min = int(counts.min())
    rng = np.random.default_rng(seed)
    for c in classes:  # sorted: the rng stream is consumed in a fixed class order
        idx = np.flatnonzero(labels == c)
        mask[idx[rng.permutation(idx.size)[:n_min]]] = True
    return mask


def features_setting(features_cfg: Any, key: str, default: Any) -> Any:
    """``features_cfg[key]`` of a FeaturesConfig-like object or mapping (None: ``default``)."""
    if features_cfg is None:
        return default
    if isinstance(features_cfg, Mapping):
        return features_cfg.get(key, default)
    return getattr(features_cfg, key, default)


def training_table(records: Sequence[tuple[pd.DataFrame, Mapping[str, Any]]],
                   features_cfg: Any = None, seed: int = 0,
                   fs: float | None = None) -> pd.DataFrame:
    """The training table from records already read, each ``(frame, scenario metadata)``
    (disjoint windows, labels, ``balanced``); the stage reads them
    (hexfdi/stages/features.py ``build_training_table``).

    ``features_cfg`` is a ``FeaturesConfig``-like object or mapping (window, channels,
    balance, drop_straddling; None = defaults). Rows are sorted by (scenario_id, t_end).
    """
    window = float(features_setting(features_cfg, "window", 1.0))
    channels = list(features_setting(features_cfg, "channels", DEFAULT_CHANNELS))
    drop = bool(features_setting(features_cfg, "drop_straddling", True))
    do_balance = bool(features_setting(features_cfg, "balance", True))
    statistic = str(features_setting(features_cfg, "statistic", "mean"))
    if statistic != "mean":
        raise ConfigError(f"features.statistic = {statistic!r} is not one of mean")
    if not records:
        raise ValueError("training_table: no records given")
    parts = [record_windows(df, meta, window=window, fs=fs, channels=channels,
                            drop_straddling=drop, disjoint=True) for df, meta in records]
    table = pd.concat(parts, ignore_index=True)
    table = table.sort_values(["scenario_id", "t_end"], kind="stable").reset_index(drop=True)
    table["balanced"] = balance(table["label"].to_numpy(), seed) if do_balance else True
    return table


def class_counts(table: pd.DataFrame, balanced_only: bool = False,
                 classes: Sequence[int] = CLASSES) -> dict[int, int]:
    """Windows per class of ``classes`` (the paper's set by default)."""
    sel = table[table["balanced"]] if balanced_only else table
    vc = sel["label"].value_counts()
    return {int(c): int(vc.get(c, 0)) for c in classes}
