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
