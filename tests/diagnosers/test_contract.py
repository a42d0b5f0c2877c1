"""The diagnoser contract: fit -> portable bundle -> decide on a window stream, batch equal to
streaming, for every registered method."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from hexfdi import diagnosers
from hexfdi.diagnosers import stream
from hexfdi.models.bundle import BundleError

METHODS = diagnosers.names()


def _bad_record(t, X):
    """The same flight with a NaN sample, a 0.5 s gap and a repeated timestamp."""
    X = X.copy()
    X[25, 3] = np.nan
    keep = np.ones(t.size, bool)
    keep[40:45] = False
    t2, X2 = t[keep], X[keep]
    return np.insert(t2, 60, t2[59]), np.insert(X2, 60, X2[59], axis=0)


@pytest.mark.parametrize("name", METHODS)
def test_batch_and_streaming_decisions_are_identical(name, fitted, test_flights):
    dec = diagnosers.load(fitted[name])
    for t, X, _ in test_flights:
        for tt, XX in ((t, X), _bad_record(t, X)):
            batch = stream.decide_record(dec, tt, XX)
            mon = stream.DiagnoserMonitor(dec)
            live = mon.frame(mon.push_many(tt, XX))
            pd.testing.assert_frame_equal(batch, live, check_exact=True)
            assert (batch["flag"] != "").any() or tt is t


@pytest.mark.parametrize("name", METHODS)
def test_bundle_survives_a_json_round_trip_with_identical_decisions(name, fitted, test_flights,
                                                                    tmp_path):
    from hexfdi.diagnosers.base import write_document

    path = tmp_path / f"{name}.json"
    write_document(path, fitted[name])
    back = diagnosers.load_path(path)
    assert json.loads(path.read_text()) == json.loads(json.dumps(fitted[name]))
    for t, X, _ in test_flights:
        pd.testing.assert_frame_equal(stream.decide_record(diagnosers.load(fitted[name]), t, X),
                                      stream.decide_record(back, t, X), check_exact=True)


@pytest.mark.parametrize("name", METHODS)
def test_decisions_follow_the_decision_columns_contract(name, fitted, test_flights):
    dec = diagnosers.load(fitted[name])
    K = len(dec.classes)
    t, X, _ = test_flights[2]
    df = stream.decide_record(dec, t, X)
    probs = [c for c in df.columns if c.startswith("p_")]
    assert probs == ["p_healthy", "p_rotor1", "p_rotor2", "p_rotor6"] and len(probs) == K
    scored = df[df["flag"] == ""]
    assert len(scored) > 0
    assert np.allclose(scored[probs].sum(axis=1), 1.0, atol=1e-12)
    assert set(scored["label"].unique()) <= set(dec.classes)
    healthy = scored["label"] == 0
    assert scored.loc[healthy, ["d_hat", "d_low", "d_high"]].isna().all().all()
    fault = scored[~healthy]
    assert (fault["d_low"] <= fault["d_hat"]).all() and (fault["d_hat"] <= fault["d_high"]).all()


@pytest.mark.parametrize("name", METHODS)
def test_each_method_beats_chance_on_unseen_flights(name, fitted, test_flights):
    from hexfdi.monitor import metrics

    dec = diagnosers.load(fitted[name])
    _, summary = metrics.evaluate([(stream.decide_record(dec, t, X), m)
                                   for t, X, m in test_flights])
    assert summary["classification_strict_pct"].iloc[0] > 100.0 / len(dec.classes) + 25.0


def test_paper_decider_on_the_window_stream_equals_the_monitor_kernel(fitted, test_flights):
    from hexfdi.diagnosers.paper import PaperDecider
    from hexfdi.monitor.batch import decide_record as monitor_decide

    dec = diagnosers.load(fitted["paper"])
    assert isinstance(dec, PaperDecider)
    for t, X, _ in test_flights:
        t2, X2 = _bad_record(t, X)
        ref = monitor_decide(dec.bundle, t2, X2)
        got = stream.decide_windows(dec, *stream.record_windows(dec, t2, X2))
        pd.testing.assert_frame_equal(got, ref, check_exact=True)


def test_paper_fit_is_the_train_stage_bundle(fitted, train_table, ctx):
    from hexfdi.models.bundle import bundle_to_dict
    from hexfdi.train import train_models

    ref = bundle_to_dict(train_models(train_table, ctx.cfg, ctx.provenance).bundle)
    assert fitted["paper"] == json.loads(json.dumps(ref))


def test_withheld_windows_are_never_shown_to_the_rule(fitted, test_flights):
    dec = diagnosers.load(fitted["kofn"])
    calls = []
    step = dec.step
    dec.step = lambda m: calls.append(1) or step(m)
    t, X, _ = test_flights[3]
    df = stream.decide_record(dec, *_bad_record(t, X))
    assert len(calls) == int((df["label"] >= 0).sum()) < len(df)


def test_k_of_n_needs_k_fault_windows_among_the_last_n():
    from hexfdi.diagnosers.base import KofN

    r = KofN({"k": 2, "n": 3}, 4)
    fault, ok = np.array([0.1, 0.7, 0.1, 0.1]), np.array([0.9, 0.05, 0.03, 0.02])
    assert [r.update(p) for p in (ok, fault, ok, fault, fault, ok, ok)] == [0, 0, 0, 1, 1, 1, 0]


def test_cusum_alarms_when_the_accumulated_log_ratio_reaches_h():
    from hexfdi.diagnosers.base import Cusum

    r = Cusum({"h": 3.0, "clip": 10.0}, 4)
    p = np.array([0.25, 0.5, 0.125, 0.125])  # log(p1/p0) = log 2 per window
    out = [r.update(p) for _ in range(6)]
    assert out == [0, 0, 0, 0, 1, 1]  # 5 log 2 = 3.47 >= 3 > 4 log 2
    r.reset()
    assert r.update(np.array([0.97, 0.01, 0.01, 0.01])) == 0 and r.S.max() == 0.0


@pytest.mark.parametrize("key, value, match", [
    ("format", "nope", "format"),
    ("classes", [1, 2], "classes"),
    ("rule", {"kind": "k_of_n", "k": 5, "n": 2}, "rule"),
    ("classifier", {"kind": "svm"}, "classifier.kind"),
])
def test_a_malformed_bundle_is_a_one_line_error_naming_the_field(fitted, key, value, match):
    doc = json.loads(json.dumps(fitted["kofn"]))
    doc[key] = value
    with pytest.raises((BundleError, ValueError), match=match) as e:
        diagnosers.load(doc)
    assert "\n" not in str(e.value)


def test_an_unknown_method_name_names_the_allowed_ones():
    from hexfdi.config import ConfigError

    with pytest.raises(ConfigError, match="paper\\|normalised"):
        diagnosers.get("svm")


def test_every_method_has_its_config_file():
    for name in METHODS:
        assert diagnosers.method_config(name)["name"] == name


def test_normalised_features_are_invariant_to_a_uniform_strain_change():
    from hexfdi.diagnosers.base import transform

    m = np.array([-4.0, -4.1, -3.9, -4.2, -4.0, -3.8]) * 1e-5
    assert np.allclose(transform(m, "normalised"), transform(1.3 * m, "normalised"),
                       rtol=0, atol=1e-15)
    assert math.isclose(float(transform(m, "normalised").sum()), 6.0)
