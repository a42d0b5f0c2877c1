"""Every registered diagnoser beats chance (1/K of the decisions: 25 % for the paper's four
classes) on the smoke grid's simulated flights (slow: it simulates the grid's 15 scenarios
in-process, a few seconds once numba's cache is warm); each method with the params of its
conf/model/<name>.yaml, as ``hexfdi train model=<name>`` fits it."""

from __future__ import annotations

from types import SimpleNamespace

import pandas as pd
import pytest

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def smoke():
    from hexfdi.config import compose
    from hexfdi.scenarios import expand_grid, scenario_metadata
    from hexfdi.sim.simulate import simulate

    out = []
    for s in expand_grid(compose(["grid=smoke"]).grid):
        cfg = compose([*s.overrides(), "grid=smoke"])
        out.append((simulate(cfg, s.id), scenario_metadata(cfg)))
    return out


def test_each_variant_beats_chance_on_the_smoke_grid(smoke):
    from hexfdi import diagnosers, labels
    from hexfdi.config import compose
    from hexfdi.diagnosers import stream
    from hexfdi.diagnosers.base import FitContext
    from hexfdi.features import DEFAULT_CHANNELS, balance, record_windows
    from hexfdi.monitor import metrics

    cfg = compose(["grid=smoke"])
    win = SimpleNamespace(channels=DEFAULT_CHANNELS, fs=float(cfg.sim.sensors.fs),
                          window_s=float(cfg.features.window),
                          stride_s=float(cfg.features.stride))
    train = [(df, m) for df, m in smoke if m["phase"] == "train"]
    test = [(df, m) for df, m in smoke if m["phase"] == "test"]
    table = pd.concat([record_windows(df, m) for df, m in train], ignore_index=True)
    table = table.sort_values(["scenario_id", "t_end"], kind="stable").reset_index(drop=True)
    table["balanced"] = balance(table["label"].to_numpy(), int(cfg.grid.seed))

    def windows(df):
        return stream.record_windows(win, df["t"].to_numpy(), df[list(DEFAULT_CHANNELS)]
                                     .to_numpy())

    ctx = FitContext(classes=labels.PAPER, channels=DEFAULT_CHANNELS, window_s=win.window_s,
                     stride_s=win.stride_s, fs=win.fs, seed=int(cfg.grid.seed),
                     train_records=[(*windows(df), m) for df, m in train], cfg=cfg)
    test_streams = [(*windows(df), m) for df, m in test]
    for name in diagnosers.names():
        params = diagnosers.method_config(name)["params"]
        doc = diagnosers.get(name).fit(table, {"cfg": cfg} if name == "paper" else params, ctx)
        dec = diagnosers.load(doc)
        _, summary = metrics.evaluate([(stream.decide_windows(dec, *s[:3]), s[3])
                                       for s in test_streams])
        share = float(summary["classification_strict_pct"].iloc[0])
        chance = 100.0 / len(dec.classes)  # 25 % for the paper's 4 classes
        assert share > chance, f"{name}: {share:.1f} % is not above chance ({chance:.0f} %)"
