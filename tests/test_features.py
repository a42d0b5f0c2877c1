"""Window statistics, labels around the onset, balancing, and the features stage."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexfdi.config import ConfigError
from hexfdi.features import (
    CLASSES,
    FEATURE_COLUMNS,
    balance,
    class_counts,
    label_windows,
    record_windows,
    window_features,
)
from hexfdi.stages.features import build_training_table

FS = 10.0
EPS0 = -2.0e-4  # healthy window-mean strain magnitude (thrust ⇒ negative)


def synthetic_strain(t: np.ndarray, rotor: int | None, degradation: float, onset: float,
                     speed: float, weight: float, rng: np.random.Generator) -> np.ndarray:
    """Six strains: thrust share per rotor set by the flight state; a degraded rotor k loses
    the fraction d of its strain after the onset and the others share the loss (thrust held)."""
    base = EPS0 * weight / 3.0 * (1 + 0.02 * (speed - 6) * np.cos(np.arange(6) * np.pi / 3))
    eps = np.tile(base, (t.size, 1))
    if rotor is not None:
        after = t > onset + 1e-9
        lost = base[rotor - 1] * degradation
        eps[after, rotor - 1] -= lost
        others = [j for j in range(6) if j != rotor - 1]
        eps[np.ix_(after, others)] += lost / 5
    return eps + rng.normal(0.0, 2e-6, eps.shape)


def make_record(path, sid: str, health: str = "healthy", rotor: int | None = None,
                degradation: float = 0.0, onset: float = 2.0, duration: float = 10.0,
                speed: float = 6.0, weight: float = 3.0, seed: int = 0, phase: str = "train"):
    """A real hexfdi Parquet record with synthetic strains (written by hexfdi.io)."""
    from hexfdi.io import write_record

    t = np.arange(1, int(round(duration * FS)) + 1) / FS  # block-mean samples (0, dt], ...
    rng = np.random.default_rng(seed)
    eps = synthetic_strain(t, rotor, degradation, onset, speed, weight, rng)
    df = pd.DataFrame({"t": t})
    for i in range(6):
        df[f"strain_out_{i + 1}"] = eps[:, i]
        df[f"strain_in_{i + 1}"] = 0.1 * eps[:, i]
    df["fault_active"] = (t > onset) if rotor else np.zeros(t.size, bool)
    meta = {"id": sid, "phase": phase, "label": "", "health": health, "rotor": rotor,
            "degradation": degradation, "onset": onset if rotor else None, "speed": speed,
            "weight": weight, "turbulence": "severe", "gust_magnitude": 0.0,
            "gust_direction": None, "duration": duration, "seed": seed, "config_hash": "x",
            "hexfdi_version": "test"}
    write_record(path, df, meta, {"sim": {"sensors": {"fs": FS}}})
    return path


# ------------------------------------------------------------------------------------------
# window_features
# ------------------------------------------------------------------------------------------


def test_windows_match_hand_computation():
    t = np.arange(1, 21) / FS  # 0.1 ... 2.0
    x = np.arange(1, 21, dtype=float)  # sample k has value k
    w = window_features(t, x, 1.0, 0.1, FS)
    # (0, 1] holds samples 1..10 (mean 5.5); each 0.1 s shifts the window by one sample
    np.testing.assert_allclose(w.t_end, [1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 1.9, 2.0])
    np.testing.assert_allclose(w.mean[:, 0], 5.5 + np.arange(11))
    assert np.all(w.count == 10)
    d = window_features(t, x, 1.0, 1.0, FS)
    np.testing.assert_allclose(d.t_end, [1.0, 2.0])
    np.testing.assert_allclose(d.mean[:, 0], [5.5, 15.5])


def test_sample_at_time_zero_is_outside_the_first_window():
    t = np.arange(0, 11) / FS  # 0.0 ... 1.0
    x = np.r_[1000.0, np.ones(10)]
    w = window_features(t, x, 1.0, 0.1, FS)
    assert w.t_end.tolist() == [1.0] and w.mean[0, 0] == 1.0


def test_windows_are_aligned_to_absolute_time_not_record_start():
    t = np.arange(3, 31) / FS  # starts at 0.3 s
    w = window_features(t, np.ones(t.size), 1.0, 0.5, FS)
    # ends 1.0, 1.5 (not complete: samples 0.1, 0.2 absent), 2.0, 2.5, 3.0
    np.testing.assert_allclose(w.t_end, [1.5, 2.0, 2.5, 3.0])
    a = window_features(t, np.ones(t.size), 1.0, 0.5, FS, complete_only=False)
    np.testing.assert_allclose(a.t_end, [1.0, 1.5, 2.0, 2.5, 3.0])
    assert a.count.tolist() == [8, 10, 10, 10, 10]


def test_gap_makes_window_incomplete_and_nan_stays_local():
    t = np.arange(1, 31) / FS
    x = np.ones((30, 2))
    x[14, 1] = np.nan  # t = 1.5
    keep = np.ones(30, bool)
    keep[24] = False  # t = 2.5 missing
    w = window_features(t[keep], x[keep], 1.0, 1.0, FS, complete_only=False)
    assert w.count.tolist() == [10, 10, 9]
    assert np.isnan(w.mean[1, 1]) and not np.isnan(w.mean[1, 0])
    assert np.all(np.isfinite(w.mean[[0, 2]]))
    c = window_features(t[keep], x[keep], 1.0, 1.0, FS)
    np.testing.assert_allclose(c.t_end, [1.0, 2.0])


def test_bad_window_and_grid_raise_clear_errors():
    t = np.arange(1, 31) / FS
    with pytest.raises(ConfigError, match="features.window"):
        window_features(t, np.ones(30), 0.15, 0.1, FS)
    with pytest.raises(ConfigError, match="features.stride"):
        window_features(t, np.ones(30), 1.0, 0.0, FS)
    with pytest.raises(ValueError, match="sampling grid"):
        window_features(t + 0.03, np.ones(30), 1.0, 0.1, FS)
    with pytest.raises(ValueError, match="increasing"):
        window_features(t[::-1], np.ones(30), 1.0, 0.1, FS)
    with pytest.raises(ValueError, match="shape"):
        window_features(t, np.ones((29, 6)), 1.0, 0.1, FS)


def naive_windows(t, X, n_w, n_s, fs):
    """Reference: loop over window ends with a boolean mask on the times."""
    t_end, means = [], []
    j = 0
    while True:
        e = (n_w + j * n_s) / fs
        if e > t[-1] + 1e-9:
            break
        m = (t > e - n_w / fs + 1e-9) & (t <= e + 1e-9)
        if m.sum() == n_w:
            t_end.append(e)
            means.append(X[m].mean(axis=0))
        j += 1
    return np.array(t_end), np.array(means).reshape(-1, X.shape[1])


@settings(max_examples=60, deadline=None)
@given(k0=st.integers(0, 15), n=st.integers(0, 120), n_w=st.integers(1, 15),
       n_s=st.integers(1, 15), c=st.integers(1, 6), fs=st.sampled_from([10.0, 20.0, 4.0]),
       drop=st.lists(st.integers(0, 119), max_size=5), seed=st.integers(0, 2**16))
def test_windows_equal_naive_loop(k0, n, n_w, n_s, c, fs, drop, seed):
    k = np.arange(k0, k0 + n)
    k = np.delete(k, [d for d in set(drop) if d < n])
    t = k / fs
    X = np.random.default_rng(seed).normal(size=(k.size, c))
    w = window_features(t, X, n_w / fs, n_s / fs, fs)
    if k.size == 0:
        assert w.t_end.size == 0
        return
    te, me = naive_windows(t, X, n_w, n_s, fs)
    np.testing.assert_allclose(w.t_end, te, atol=1e-12)
    np.testing.assert_allclose(w.mean, me, rtol=1e-12, atol=1e-12)
    assert np.all(w.count == n_w)
    # bounds: no window ends after the data; every mean lies within its samples' range
    assert np.all(w.t_end <= t[-1] + 1e-9)
    if w.t_end.size:
        assert np.all(w.mean <= X.max(axis=0) + 1e-12) and np.all(w.mean >= X.min(axis=0) - 1e-12)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 200), n_w=st.integers(1, 12), n_s=st.integers(1, 12))
def test_window_count_on_a_complete_record(n, n_w, n_s):
    t = np.arange(1, n + 1) / FS
    w = window_features(t, np.zeros(n), n_w / FS, n_s / FS, FS)
    expected = 0 if n < n_w else (n - n_w) // n_s + 1
    assert w.t_end.size == expected


# ------------------------------------------------------------------------------------------
# labels and balancing
# ------------------------------------------------------------------------------------------


def test_labels_around_onset():
    t_end = np.arange(1, 11, dtype=float)  # disjoint 1 s windows (t_end-1, t_end]
    meta = {"id": "f", "health": "rotor2", "rotor": 2, "onset": 2.0}
    label, keep = label_windows(t_end, 1.0, meta)
    assert keep.all()  # onset on a window boundary: nothing straddles
    assert label.tolist() == [0, 0, 2, 2, 2, 2, 2, 2, 2, 2]
    meta["onset"] = 2.5
    label, keep = label_windows(t_end, 1.0, meta)
    assert keep.tolist() == [True, True, False] + [True] * 7  # (2, 3] straddles 2.5
    assert label[keep].tolist() == [0, 0] + [2] * 7
    meta["onset"] = 2.3
    label, keep = label_windows(t_end, 1.0, meta, drop_straddling=False)
    assert keep.all() and label[2] == 2  # 0.7 s of (2, 3] is after the onset: majority fault
    meta["onset"] = 2.7
    label, _ = label_windows(t_end, 1.0, meta, drop_straddling=False)
    assert label[2] == 0


def test_sliding_windows_straddling_onset_are_dropped():
    t_end = np.round(np.arange(10, 41) / FS, 10)  # 1.0 ... 4.0 every 0.1 s
    label, keep = label_windows(t_end, 1.0, {"health": "rotor6", "rotor": 6, "onset": 2.0})
    kept = t_end[keep]
    assert not np.any((kept > 2.0 + 1e-9) & (kept < 3.0 - 1e-9))
    assert set(label[t_end <= 2.0]) == {0} and set(label[t_end >= 3.0]) == {6}


def test_gust_and_healthy_records_are_healthy_throughout():
    t_end = np.arange(1, 11, dtype=float)
    for health in ("healthy", "gust"):
        label, keep = label_windows(t_end, 1.0, {"health": health, "onset": None})
        assert keep.all() and not label.any()
    with pytest.raises(ValueError, match="health"):
        label_windows(t_end, 1.0, {"health": "broken"})


def test_balance_keeps_min_count_per_class_and_is_seeded():
    labels = np.repeat([0, 1, 2, 6], [30, 50, 45, 80])
    m = balance(labels, seed=3)
    assert {int(c): int(m[labels == c].sum()) for c in CLASSES} == {0: 30, 1: 30, 2: 30, 6: 30}
    assert np.array_equal(m, balance(labels, seed=3))
    assert not np.array_equal(m, balance(labels, seed=4))
    assert m[labels == 0].all()  # the smallest class is kept whole


def test_training_table_counts_labels_and_balance(tmp_path):
    recs = [make_record(tmp_path / "h.parquet", "h", duration=20.0, seed=1),
            make_record(tmp_path / "g.parquet", "g", health="gust", duration=10.0, seed=2)]
    for k, seed in ((1, 3), (2, 4), (6, 5)):
        recs.append(make_record(tmp_path / f"r{k}.parquet", f"r{k}", health=f"rotor{k}",
                                rotor=k, degradation=0.5, onset=2.5, duration=12.0, seed=seed))
    table = build_training_table(recs, None, seed=0)
    # healthy: 20 + 10 windows, plus (0,1], (1,2] of each fault record; (2,3] straddles 2.5
    # fault: (3,4] ... (11,12] = 9 windows per rotor
    assert class_counts(table) == {0: 36, 1: 9, 2: 9, 6: 9}
    assert class_counts(table, balanced_only=True) == {0: 9, 1: 9, 2: 9, 6: 9}
    assert list(table.columns[:9]) == ["scenario_id", "t_start", "t_end", "label",
                                       "degradation", "speed", "weight", "health", "phase"]
    assert set(FEATURE_COLUMNS) <= set(table.columns)
    r1 = table[table.scenario_id == "r1"]
    assert r1[r1.label == 1].degradation.eq(0.5).all() and r1[r1.label == 0].degradation.eq(0).all()
    assert r1.t_start.min() == 0.0 and not ((r1.t_end > 2.5) & (r1.t_end < 3.5)).any()
    # a healthy window mean of the synthetic signal is EPS0·weight/3 to within noise/sqrt(10)
    h = table[table.scenario_id == "h"]
    assert h["mean_strain_out_1"].sub(EPS0).abs().max() < 5e-6
    # the balanced choice does not depend on the order of the input files
    again = build_training_table(recs[::-1], None, seed=0)
    pd.testing.assert_frame_equal(table, again)


def test_features_stage_reads_index_and_writes_table(tmp_path):
    from hexfdi.config import compose
    from hexfdi.stages.features import run

    cfg = compose([f"paths.results={tmp_path}", "study=s", "tracking=off"])
    sim = tmp_path / "s" / "sim"
    sim.mkdir(parents=True)
    make_record(sim / "a.parquet", "a", duration=5.0, seed=1)
    make_record(sim / "b.parquet", "b", health="rotor1", rotor=1, degradation=0.9,
                duration=5.0, seed=2)
    make_record(sim / "c.parquet", "c", duration=5.0, seed=3, phase="test")
    pd.DataFrame({"id": ["a", "b", "c"], "phase": ["train", "train", "test"]}).to_parquet(
        cfg.paths.index)
    assert run(cfg) == 0
    out = pd.read_parquet(cfg.paths.features)
    assert sorted(out.scenario_id.unique()) == ["a", "b"]
    expected = build_training_table([sim / "a.parquet", sim / "b.parquet"], cfg.features,
                                    seed=int(cfg.grid.seed))
    pd.testing.assert_frame_equal(out, expected)


def test_record_windows_sliding_matches_window_features(tmp_path):
    from hexfdi.io import read_record

    p = make_record(tmp_path / "x.parquet", "x", duration=4.0)
    df, meta = read_record(p)
    rows = record_windows(df, meta, disjoint=False, stride=0.1)
    w = window_features(df.t, df[[f"strain_out_{i}" for i in range(1, 7)]], 1.0, 0.1, FS)
    np.testing.assert_allclose(rows.t_end, w.t_end)
    np.testing.assert_allclose(rows[list(FEATURE_COLUMNS)].to_numpy(), w.mean)


@settings(max_examples=60, deadline=None)
@given(k0=st.integers(0, 40), n=st.integers(1, 80), n_w=st.integers(1, 12),
       n_s=st.integers(1, 12), drop=st.lists(st.integers(1, 79), max_size=6),
       seed=st.integers(0, 2**16))
def test_partial_windows_equal_naive_loop(k0, n, n_w, n_s, drop, seed):
    k = np.delete(np.arange(k0, k0 + n), [d for d in set(drop) if d < n])
    t = k / FS
    X = np.random.default_rng(seed).normal(size=(k.size, 2))
    w = window_features(t, X, n_w / FS, n_s / FS, FS, complete_only=False)
    ends = [e for e in range(n_w, k[-1] + 1, n_s) if e >= k[0]]  # t[0] <= t_end <= t[-1]
    np.testing.assert_allclose(w.t_end, np.array(ends, float) / FS)
    for j, e in enumerate(ends):
        m = (k > e - n_w) & (k <= e)
        assert w.count[j] == m.sum()
        if m.any():
            np.testing.assert_allclose(w.mean[j], X[m].mean(axis=0), rtol=1e-12, atol=1e-12)
        else:
            assert np.all(np.isnan(w.mean[j]))


def test_stream_tail_gives_only_its_own_window():
    t = np.arange(2991, 3001) / FS  # the latest 1 s of a 300 s stream
    w = window_features(t, np.ones((10, 6)), 1.0, 0.1, FS)
    assert w.t_end.tolist() == [300.0] and w.count.tolist() == [10]
    p = window_features(t, np.ones((10, 6)), 1.0, 0.1, FS, complete_only=False)
    np.testing.assert_allclose(p.t_end, np.arange(2991, 3001) / FS)  # no end before t[0]
    assert p.count.tolist() == list(range(1, 11))
