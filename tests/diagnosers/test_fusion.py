"""The local/remote feature sets (hexfdi/diagnosers/fusion.py): windows of every channel as the
training table forms them, and a set that carries the fault beats one that does not."""

from __future__ import annotations

import numpy as np
import pandas as pd

from hexfdi.diagnosers import fusion
from tests.diagnosers.conftest import CHANNELS, flights


def _record(t, X, seed):
    rng = np.random.default_rng(seed)
    df = pd.DataFrame({"t": t, **{c: X[:, j] for j, c in enumerate(CHANNELS)}})
    for c in fusion.IMU + fusion.TIP:  # remote channels that know nothing of the fault
        df[c] = rng.normal(0.0, 1.0, t.size)
    return df


def test_windows_hold_every_channels_mean_and_the_tip_standard_deviations():
    t, X, meta = flights()[0]
    df = _record(t, X, 0)
    w = fusion.windows(df, meta, 1.0)
    first = df[(df["t"] > 0) & (df["t"] <= 1.0 + 1e-9)]
    assert np.isclose(w.loc[0, "mean_acc_z"], first["acc_z"].mean())
    assert np.isclose(w.loc[0, "std_tip_acc_z_3"], first["tip_acc_z_3"].std(ddof=0))
    assert set(fusion.columns("both")) <= set(w.columns)


def test_the_set_that_carries_the_fault_beats_the_one_that_does_not():
    from hexfdi.config import compose

    rows = [fusion.windows(_record(t, X, i), m, 1.0) for i, (t, X, m) in enumerate(flights())]
    train = pd.concat(rows, ignore_index=True)
    test = pd.concat([fusion.windows(_record(t, X, 100 + i), m, 1.0)
                      for i, (t, X, m) in enumerate(flights(seed0=50))], ignore_index=True)
    cfg = compose()
    local = fusion.fit_and_score(train, test, cfg, "local")
    remote = fusion.fit_and_score(train, test, cfg, "remote")
    assert local["cls_fault"] > 90.0 and local["cls_all"] > remote["cls_all"] + 20.0
