"""Fusion sets as rows of the diagnoser table (hexfdi.diagnosers.fusion.fit_row): a Composite
bundle whose classifier reads a subset of the channels or their window standard deviations
(``classifier.inputs``), batch equal to streaming, a JSON round trip, the field named when an
input is malformed, and a set that carries the fault beating one that does not."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from hexfdi import diagnosers
from hexfdi.diagnosers import fusion, stream
from hexfdi.diagnosers.base import classifier_inputs, input_features
from hexfdi.diagnosers.fitting import poly_from_bundle
from hexfdi.models.bundle import BundleError
from tests.diagnosers.conftest import flights
from tests.diagnosers.test_fusion import _record

NO_LIMITS = np.empty(0)


@pytest.fixture(scope="module")
def rows(train_table, ctx):
    train = pd.concat([fusion.windows(_record(t, X, i), m, 1.0)
                       for i, (t, X, m) in enumerate(flights())], ignore_index=True)
    q = poly_from_bundle(ctx.paper_bundle(train_table))
    return {k: fusion.fit_row(k, train, ctx.cfg, ctx, q) for k in fusion.SETS}


def _set_samples(df, name):
    j = [fusion.ALL_CHANNELS.index(c) for c in fusion.set_channels(name)]
    return df["t"].to_numpy(np.float64), fusion.record_matrix(df)[:, j]


def test_std_input_is_the_window_standard_deviation_from_the_mean_square():
    rng = np.random.default_rng(0)
    w = rng.normal(2.0, 0.5, 10)
    chans = ("a", "b", "sq_b")
    inputs = classifier_inputs(["b", "std_b", "a"], chans)
    m = np.array([3.0, w.mean(), (w ** 2).mean()])
    f = input_features(m, inputs)
    assert np.allclose(f, [w.mean(), w.std(ddof=0), 3.0], rtol=1e-12)


@pytest.mark.parametrize("names,match", [(["nope"], "classifier.inputs"),
                                         (["std_a"], "sq_<c>"), ([], "non-empty")])
def test_a_malformed_input_list_names_the_field(names, match):
    with pytest.raises(BundleError, match=match):
        classifier_inputs(names, ("a", "b"))


@pytest.mark.parametrize("name", list(fusion.SETS))
def test_fusion_row_batch_equals_streaming_and_survives_json(name, rows, test_flights):
    doc = json.loads(json.dumps(rows[name]))
    dec = diagnosers.load(doc)
    assert dec.channels == fusion.set_channels(name)
    for i, (t, X, _) in enumerate(test_flights):
        tt, XX = _set_samples(_record(t, X, 200 + i), name)
        batch = stream.decide_record(dec, tt, XX, limits=NO_LIMITS)
        mon = stream.DiagnoserMonitor(dec, limits=NO_LIMITS)
        live = mon.frame(mon.push_many(tt, XX))
        pd.testing.assert_frame_equal(batch, live, check_exact=True)
        again = stream.decide_record(diagnosers.load(rows[name]), tt, XX, limits=NO_LIMITS)
        pd.testing.assert_frame_equal(batch, again, check_exact=True)


def test_the_local_row_beats_the_remote_row_on_flights_whose_remote_channels_are_noise(
        rows, test_flights):
    from hexfdi.monitor import metrics

    acc = {}
    for name in ("local", "remote"):
        dec = diagnosers.load(rows[name])
        ok = n = 0
        for i, (t, X, meta) in enumerate(test_flights):
            tt, XX = _set_samples(_record(t, X, 300 + i), name)
            a = metrics.annotate(stream.decide_record(dec, tt, XX, limits=NO_LIMITS), meta)
            s = a[~a["withheld"].astype(bool)]
            ok += int((s["label"] == s["true_label"]).sum())
            n += len(s)
        acc[name] = ok / n
    assert acc["local"] > 0.9 and acc["local"] > acc["remote"] + 0.2


def test_the_quantifier_of_a_fusion_row_reads_the_strains_alone(rows, test_flights):
    """μ_ε of x = (μ_ε − ε_k)/μ_ε averages the six boom strains, not the IMU channels too."""
    from hexfdi.diagnosers.base import normalised_strain

    dec = diagnosers.load(rows["both"])
    t, X, _ = test_flights[2]  # a rotor-1 fault
    df = _record(t, X, 400)
    tt, XX = _set_samples(df, "both")
    m = XX[-10:].mean(axis=0)
    dec.reset()
    out = dec.step(m)
    K = len(dec.classes)
    k = int(out[0])
    assert k != 0
    expect = dec.quant[k](normalised_strain(m[:6], k - 1))  # strain_out_k is channel k - 1
    assert np.allclose(out[K + 1:], expect, rtol=0, atol=0)
