"""Synthetic flights for the diagnoser tests: physics-shaped boom strains (weight-scaled
thrust strain, gust common mode, a degraded rotor's boom losing strain that the others pick up),
turned into a training table and window streams by the framework's own functions."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

CHANNELS = tuple(f"strain_out_{i}" for i in range(1, 7))
FS = 10.0


def flight(health: str, rotor: int = 0, d: float = 0.0, weight: float = 3.0, seed: int = 0,
           duration: float = 8.0, onset: float = 3.0, gust: float = 0.0):
    """(t, X, meta) of one synthetic record at 10 Hz."""
    rng = np.random.default_rng(seed)
    t = np.arange(1, int(duration * FS) + 1) / FS
    base = -4e-5 * weight / 3.0 * (1 + 0.02 * np.arange(6) / 6)
    X = np.tile(base, (t.size, 1)) * (1 + 0.03 * np.sin(0.7 * t))[:, None]
    if gust:
        X *= (1 + gust * np.clip(np.sin(np.pi * (t - 2) / 4), 0, None) * (t > 2))[:, None]
    if rotor:
        f = t > onset
        mu = X[f].mean(axis=1, keepdims=True)
        X[f, rotor - 1] -= 0.9 * d * mu[:, 0]
        X[f] += (0.9 * d * mu / 5) * (np.arange(6) != rotor - 1)
    X = (X + rng.normal(0, 1e-6, X.shape)).astype(np.float32).astype(np.float64)
    meta = {"id": f"{health}-r{rotor}-d{d:g}-m{weight:g}-s{seed}", "health": health,
            "rotor": rotor or None, "degradation": d if rotor else 0.0,
            "onset": onset if rotor else None, "speed": 6.0, "weight": weight,
            "phase": "train", "label": "modeled", "turbulence": "severe",
            "gust_magnitude": gust * 50}
    return t, X, meta


def flights(seed0: int = 0):
    out = []
    s = seed0
    for w in (2.0, 3.0, 4.0, 3.5):
        out.append(flight("healthy", weight=w, seed=s))
        s += 1
    for g in (0.1, 0.2):
        out.append(flight("gust", gust=g, seed=s))
        s += 1
    for k in (1, 2, 6):
        for d in (0.2, 0.5, 0.8, 1.0):
            for w in (2.5, 3.5):
                out.append(flight(f"rotor{k}", k, d, w, seed=s))
                s += 1
    return out


@pytest.fixture(scope="session")
def train_table():
    from hexfdi.features import balance, record_windows

    parts = [record_windows(pd.DataFrame({"t": t, **{c: X[:, j] for j, c in
                                                     enumerate(CHANNELS)}}), meta)
             for t, X, meta in flights()]
    table = pd.concat(parts, ignore_index=True).sort_values(["scenario_id", "t_end"],
                                                            kind="stable")
    table = table.reset_index(drop=True)
    table["balanced"] = balance(table["label"].to_numpy(), 0)
    return table


WINDOWING = SimpleNamespace(channels=CHANNELS, fs=FS, window_s=1.0, stride_s=0.1)


@pytest.fixture(scope="session")
def train_streams():
    from hexfdi.diagnosers.stream import record_windows

    return [(*record_windows(WINDOWING, t, X), meta) for t, X, meta in flights()]


@pytest.fixture(scope="session")
def test_flights():
    out = [flight("healthy", weight=2.7, seed=101), flight("gust", gust=0.15, seed=102)]
    for i, k in enumerate((1, 2, 6)):
        out.append(flight(f"rotor{k}", k, 0.6, 3.2, seed=103 + i))
    return out


@pytest.fixture(scope="session")
def ctx(train_streams):
    from hexfdi import labels
    from hexfdi.config import compose
    from hexfdi.diagnosers.base import FitContext

    return FitContext(classes=labels.PAPER, channels=CHANNELS, window_s=1.0, stride_s=0.1,
                      fs=FS, seed=0, train_records=train_streams, cfg=compose())


@pytest.fixture(scope="session")
def fitted(train_table, ctx):
    """Every registered method's bundle document, fitted once per session."""
    from hexfdi import diagnosers

    docs = {}
    for name in diagnosers.names():
        params = diagnosers.method_config(name)["params"]
        if name == "paper":
            params = {"cfg": ctx.cfg}
        docs[name] = diagnosers.get(name).fit(train_table, params, ctx)
    return docs
