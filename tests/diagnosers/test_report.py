"""The comparison report's own figures of merit (hexfdi/report/diagnosers.py)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from hexfdi.report import diagnosers as rd


def _annotated(labels, truth, t=None, sid="a", p=None):
    n = len(labels)
    labels, truth = np.asarray(labels), np.asarray(truth)
    return pd.DataFrame({"scenario_id": sid, "t": np.arange(1, n + 1) * 0.1 if t is None else t,
                         "label": labels, "true_label": truth, "withheld": False,
                         "false_alarm": (truth == 0) & (labels != 0),
                         "healthy_truth": truth == 0,
                         "p_healthy": 0.9 if p is None else p, "p_rotor1": 0.1 if p is None
                         else 1 - np.asarray(p)})


def test_false_alarm_episodes_count_runs_per_healthy_hour():
    a = pd.concat([_annotated([0, 1, 1, 0, 1, 0], [0] * 6, sid="a"),
                   _annotated([1, 0], [0, 0], sid="b")])
    n, hours = rd.false_alarm_episodes(a, 0.1)
    assert n == 3 and math.isclose(hours, 8 * 0.1 / 3600)


def test_held_back_quantification_keeps_windows_wholly_after_detection():
    t = np.arange(21, 51) * 0.1  # decisions 2.1 .. 5.0 s
    a = pd.DataFrame({"t": t, "quantified": True, "onset": 2.0, "detection_time": 0.2,
                      "in_interval": t >= 3.4})
    # window wholly after detection: t - 1 >= 2.2, i.e. t >= 3.2; of those, t >= 3.4 covered
    assert math.isclose(rd.held_back_quantification(a, 1.0), 100 * 17 / 19)


def test_ece_is_zero_for_calibrated_and_the_gap_for_overconfident_decisions():
    # probability 0.8 on the decided class, right 8 times in 10: calibrated
    lab = np.array([0] * 10)
    truth = np.array([0] * 8 + [1] * 2)
    ece, conf, acc, n = rd.calibration(_annotated(lab, truth, p=np.full(10, 0.8)))
    assert ece == pytest.approx(0.0, abs=1e-9) and n.sum() == 10
    ece, *_ = rd.calibration(_annotated(lab, np.array([0] * 5 + [1] * 5), p=np.full(10, 0.95)))
    assert ece == pytest.approx(45.0)


def test_targets_are_the_papers():
    row = {"cls_healthy/modeled/light": 100.0, "cls_rotor1/modeled": 99.95,
           "cls_gust10/unmodeled": 99.7, "quantification_pct": 99.0, "det_max": 0.3}
    assert all(rd.targets(row).values())
    row["cls_gust10/unmodeled"] = 99.5
    row["det_max"] = 0.4
    t = rd.targets(row)
    assert not t["meets_gusts"] and not t["meets_detection"] and t["meets_classification"]


def test_n_params_counts_the_fitted_numbers_of_a_bundle():
    doc = {"format": "hexfdi.diagnoser/1", "classifier": {"kind": "linear", "mean": [1, 2],
                                                          "scale": [1, 1], "weight": [[1, 2]] * 3,
                                                          "bias": [0, 0, 0]},
           "rule": {"kind": "cusum", "h": 2.0, "clip": 5.0},
           "quantifier": {"kind": "poly", "rotors": {"1": {"beta": [0, 1], "s2": 0.1}}}}
    assert rd.n_params(doc) == 2 + 2 + 6 + 3 + 2 + 3


def test_only_replaces_the_rerun_rows_and_keeps_the_others_in_registry_order():
    old = pd.DataFrame({"method": ["paper", "kofn", "quad"], "err_mean": [1.0, 2.0, 3.0]})
    new = pd.DataFrame({"method": ["quad", "paper"], "err_mean": [9.0, 8.0],
                        "computed_at": ["abc features 1", "abc features 1"]})
    got = rd.merge_rows(new, old, ["paper", "kofn", "quad"])
    assert got["method"].tolist() == ["paper", "kofn", "quad"]
    assert got["err_mean"].tolist() == [8.0, 2.0, 9.0]
    assert got["computed_at"].tolist() == ["abc features 1", "", "abc features 1"]
    text = rd.readme(got.assign(quantification_pct=1.0, quant_held_pct=1.0, false_alarm_pct=0.0,
                                false_alarms_per_hour=0.0, err_std=0.0, det_mean=0.1,
                                det_max=0.2, n_undetected=0, ci_mean=1.0, ci_max=1.0,
                                ece_pct=0.1, us_per_decision=1.0, model_bytes=1,
                                **{"cls_rotor1/modeled": 99.0, "cls_gust5/unmodeled": 99.0},
                                meets_classification=False, meets_gusts=False,
                                meets_quantification=False, meets_detection=True),
                     {}, {}, "default", 1.0, 3, 2, "abc features 1")
    assert "Rows of different runs" in text and "paper, quad computed now" in text
    assert "compare rows only within one feature table" in text  # kofn's stamp is empty


def test_rows_of_two_commits_on_one_feature_table_are_said_to_share_the_records():
    df = pd.DataFrame({"method": ["paper", "paper_gust_aug"],
                       "computed_at": ["aaa features f1",
                                       "bbb features f1 trained on gust-aug features f2"]})
    text = rd.readme(df.assign(quantification_pct=1.0, quant_held_pct=1.0, false_alarm_pct=0.0,
                               false_alarms_per_hour=0.0, err_mean=1.0, err_std=0.0,
                               det_mean=0.1, det_max=0.2, n_undetected=0, ci_mean=1.0,
                               ci_max=1.0, ece_pct=0.1, us_per_decision=1.0, model_bytes=1,
                               **{"cls_rotor1/modeled": 99.0, "cls_gust5/unmodeled": 99.0},
                               meets_classification=False, meets_gusts=False,
                               meets_quantification=False, meets_detection=True),
                     {}, {}, "default", 1.0, 3, 2, "bbb features f1")
    assert "paper_gust_aug computed now" in text
    assert "all on the feature table `f1`, so on the same records" in text


def test_the_papers_reading_of_its_probabilities_is_measured_on_right_and_wrong_decisions():
    import pandas as pd

    from hexfdi.report.diagnosers import confidence_claim

    a = pd.DataFrame({"withheld": [False] * 5 + [True],
                      "label": [0, 0, 1, 2, 1, 1], "true_label": [0, 0, 1, 1, 2, 1],
                      "p_healthy": [0.99, 0.90, 0.0, 0.0, 0.0, 0.0],
                      "p_rotor1": [0.01, 0.10, 0.97, 0.45, 0.60, 0.99],
                      "p_rotor2": [0.0, 0.0, 0.03, 0.55, 0.40, 0.01]})
    got = confidence_claim(a)
    # right: 0.99, 0.90, 0.97 (two above 95 %); wrong: 0.55 and 0.60; the withheld row is out
    assert got["n_wrong"] == 2
    assert abs(got["p95_right_pct"] - 200 / 3) < 1e-9
    assert abs(got["p_wrong_mean_pct"] - 57.5) < 1e-9
