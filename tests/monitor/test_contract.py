"""The input contract of ``hexfdi monitor``: every broken log is one line with exit code 2, and
every log the contract accepts gives decisions (never a silent zero)."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pandas as pd
import pytest

from hexfdi.cli import main
from hexfdi.models.bundle import bundle_from_dict, write_bundle
from hexfdi.monitor import decide_record
from hexfdi.monitor.stage import read_decisions
from tests.monitor.conftest import CHANNELS, make_bundle_dict, make_record


@pytest.fixture
def setup(tmp_path):
    b = bundle_from_dict(make_bundle_dict())
    write_bundle(tmp_path / "model.json", b)
    t, X = make_record(rotor=1, degradation=0.6, onset=10.0)
    return tmp_path, b, t, X


def _csv(path, t, X, time="t", cols=CHANNELS):
    pd.DataFrame({time: t, **{c: X[:, j] for j, c in enumerate(cols)}}).to_csv(path, index=False)
    return path


def _run(d, path, *extra):
    return main(["monitor", f"paths.results={d}", f"input={path}", f"model={d / 'model.json'}",
                 "monitor.plot=false", *extra])


def _one_line_error(capsys, *fragments):
    err = capsys.readouterr().err
    assert err.startswith("hexfdi monitor: error: ") and err.count("\n") == 1, err
    for f in fragments:
        assert f in err, err
    return err


def test_time_in_ms_needs_time_unit_and_the_error_suggests_it(setup, capsys):
    d, b, t, X = setup
    p = _csv(d / "ms.csv", np.round(t * 1e3), X)
    assert _run(d, p) == 2
    _one_line_error(capsys, "monitor.time_unit = 's'", "monitor.time_unit=ms gives 10 Hz")
    assert _run(d, p, "monitor.time_unit=ms") == 0
    got, _ = read_decisions(d / "ms.decisions.parquet")
    assert np.array_equal(got["label"], decide_record(b, t, X)["label"])


def test_microsecond_clock_read_as_seconds_names_us(setup, capsys):
    d, b, t, X = setup
    assert _run(d, _csv(d / "us.csv", (t * 1e6).astype(np.int64) + 123_456_789, X)) == 2
    _one_line_error(capsys, "is the time column in us?")


def test_float32_epoch_times_are_refused(setup, capsys):
    d, b, t, X = setup
    df = pd.DataFrame({"t": (1.7e9 + t).astype(np.float32),
                       **{c: X[:, j] for j, c in enumerate(CHANNELS)}})
    df.to_parquet(d / "f32.parquet")
    assert _run(d, d / "f32.parquet") == 2
    _one_line_error(capsys, "is float32 with a resolution of 128 s")


def test_float64_epoch_times_with_jitter_give_decisions_in_epoch_time(setup, capsys):
    d, b, t, X = setup
    rng = np.random.default_rng(3)
    t100 = np.arange(1, 3001) / 100.0
    X100 = np.repeat(X, 10, axis=0)
    p = _csv(d / "epoch.csv", 1.7e9 + t100 + rng.uniform(-2e-3, 2e-3, t100.size), X100)
    assert _run(d, p) == 0
    assert "resampled to the model's 10 Hz" in capsys.readouterr().out
    got, _ = read_decisions(d / "epoch.decisions.parquet")
    assert got["t"].min() > 1.7e9 and len(got) > 250
    assert (got["flag"] == "").mean() > 0.95


def test_reversed_rows_are_an_error(setup, capsys):
    d, b, t, X = setup
    assert _run(d, _csv(d / "rev.csv", t[::-1], X[::-1])) == 2
    _one_line_error(capsys, "decreases at 299 of 299 steps", "sort the log")


def test_wrong_channel_names_name_the_missing_columns(setup, capsys):
    d, b, t, X = setup
    p = _csv(d / "names.csv", t, X, cols=[f"sg{i}" for i in range(1, 7)])
    assert _run(d, p) == 2
    _one_line_error(capsys, "'strain_out_1', 'strain_out_2'", "monitor.channels")
    assert not (d / "names.decisions.parquet").exists()


def test_channel_mapping_from_own_column_names_in_any_order(setup):
    d, b, t, X = setup
    own = ["sg4", "sg2", "sg6", "sg1", "sg5", "sg3"]  # column j of the file is boom own[j][-1]
    order = [int(c[-1]) - 1 for c in own]
    p = _csv(d / "map.csv", t, X[:, order], cols=own)
    mapping = "{" + ",".join(f"{c}:strain_out_{c[-1]}" for c in own) + "}"
    assert _run(d, p, f"monitor.channels={mapping}") == 0
    got, _ = read_decisions(d / "map.decisions.parquet")
    ref = decide_record(b, t, X)
    assert np.array_equal(got["label"], ref["label"])
    assert np.array_equal(got["p_rotor1"], ref["p_rotor1"])


def test_mapping_that_misses_or_repeats_a_model_channel_is_an_error(setup, capsys):
    d, b, t, X = setup
    p = _csv(d / "m.csv", t, X)
    assert _run(d, p, "monitor.channels={strain_out_1:strain_out_1}") == 2
    _one_line_error(capsys, "does not map strain_out_2")
    assert _run(d, p, "monitor.channels={a:strain_out_1,b:strain_out_1}") == 2
    _one_line_error(capsys, "map each model channel once")


def test_microstrain_given_as_strain_and_strain_given_as_microstrain(setup, capsys):
    d, b, t, X = setup
    p = _csv(d / "ue.csv", t, X * 1e6)
    assert _run(d, p) == 2
    _one_line_error(capsys, "monitor.strain_unit", "monitor.strain_unit=microstrain")
    assert _run(d, p, "monitor.strain_unit=microstrain") == 0
    assert _run(d, _csv(d / "s.csv", t, X), "monitor.strain_unit=microstrain") == 2
    _one_line_error(capsys, "is the input already strain")
    assert _run(d, p, "monitor.strain_unit=furlongs") == 2
    _one_line_error(capsys, "monitor.strain_unit = 'furlongs' is not one of")


@pytest.mark.parametrize("content", [b"", b"PAR1\x00\x00\x00", "random"])
def test_truncated_empty_or_random_parquet_is_one_line(setup, capsys, content):
    d, b, t, X = setup
    if content == "random":
        content = np.random.default_rng(0).bytes(4096)
    elif content:
        good = d / "good.parquet"
        pd.DataFrame({"t": t, "strain_out_1": X[:, 0]}).to_parquet(good)
        content = good.read_bytes()[:200]  # truncated
    (d / "bad.parquet").write_bytes(content)
    assert _run(d, d / "bad.parquet") == 2
    _one_line_error(capsys, "monitor.input")


def test_log_shorter_than_a_window_is_an_error_not_zero_decisions(setup, capsys):
    d, b, t, X = setup
    assert _run(d, _csv(d / "short.csv", t[:8], X[:8])) == 2
    _one_line_error(capsys, "0 decisions", "less than one 1 s window")


def test_lower_rate_than_the_model_is_refused(setup, capsys):
    d, b, t, X = setup
    assert _run(d, _csv(d / "slow.csv", t[::2], X[::2])) == 2
    _one_line_error(capsys, "below the model's 10 Hz")


def test_plot_memory_is_bounded_for_a_log_with_a_huge_time_jump(setup):
    d, b, t, X = setup
    tt = np.concatenate([t, t + 5e5])  # a clock jump of ~6 days between two flights
    p = _csv(d / "jump.csv", tt, np.concatenate([X, X]))
    tracemalloc.start()
    try:
        assert main(["monitor", f"paths.results={d}", f"input={p}",
                     f"model={d / 'model.json'}"]) == 0
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 200e6
    assert (d / "jump.decisions.png").stat().st_size > 10_000


def test_ulog_log_array_field_topic_choice_and_corrupt_file(setup, capsys):
    pytest.importorskip("pyulog")
    from hexfdi.stages.readers import write_ulog

    d, b, t, X = setup
    t_us = (t * 1e6).astype(np.uint64) + 50_000_000
    write_ulog(d / "f.ulg", "boom_strain", t_us, {"strain": ("float", (X * 1e6).astype(np.float32))})
    chans = "monitor.channels=[" + ",".join(f"'strain[{j}]'" for j in range(6)) + "]"
    base = ["monitor.time_column=timestamp", "monitor.time_unit=us", chans,
            "monitor.strain_unit=microstrain"]
    assert _run(d, d / "f.ulg", *base) == 2
    _one_line_error(capsys, "set monitor.ulog_topic")
    assert _run(d, d / "f.ulg", *base, "monitor.ulog_topic=sensor_combined") == 2
    _one_line_error(capsys, "'sensor_combined' is not logged", "boom_strain")
    assert _run(d, d / "f.ulg", *base, "monitor.ulog_topic=boom_strain") == 0
    got, _ = read_decisions(d / "f.decisions.parquet")
    ref = decide_record(b, t, (X * 1e6).astype(np.float32).astype(np.float64) * 1e-6)
    assert np.array_equal(got["label"], ref["label"])
    (d / "bad.ulg").write_bytes(b"ULog\x01\x12\x35\x01" + bytes(5))
    assert _run(d, d / "bad.ulg", *base, "monitor.ulog_topic=boom_strain") == 2
    _one_line_error(capsys, "monitor.input")


def test_stream_that_ends_before_a_window_is_an_error(setup, capsys, monkeypatch):
    import io
    import sys

    d, b, t, X = setup
    rows = "\n".join(f"{t[i]},{','.join(map(str, X[i]))}" for i in range(5))
    monkeypatch.setattr(sys, "stdin", io.StringIO("t," + ",".join(CHANNELS) + "\n" + rows))
    assert main(["monitor", f"paths.results={d}", "input=-", f"model={d / 'model.json'}"]) == 2
    _one_line_error(capsys, "0 decisions", "before one 1 s window")
