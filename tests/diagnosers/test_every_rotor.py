"""The 7-class study's figures (hexfdi/diagnosers/every_rotor.py): the confusion shares, the
mirror and fore-aft pair read-out and the any-fault detection delay, on annotated decisions
made by the monitor's metrics code."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from hexfdi.diagnosers import every_rotor as er
from hexfdi.monitor import metrics


def _decisions(labels_, t0=0.1):
    n = len(labels_)
    df = pd.DataFrame({"t": t0 + 0.1 * np.arange(n), "label": np.asarray(labels_, np.int8)})
    for c in ("p_healthy", "p_rotor1", "p_rotor2", "p_rotor6"):
        df[c] = 0.25
    for c in ("d_hat", "d_low", "d_high"):
        df[c] = np.nan
    df["flag"] = pd.array([""] * n, dtype="str")
    return df


def _annotated(rotor, labels_, onset=0.45):
    meta = {"id": f"r{rotor}", "health": f"rotor{rotor}", "rotor": rotor, "degradation": 0.5,
            "onset": onset, "speed": 6.0, "weight": 3.0}
    return metrics.annotate(_decisions(labels_), meta).assign(onset=onset)


def test_confusion_counts_only_scored_post_onset_decisions_of_fault_records():
    a = pd.concat([_annotated(3, [0, 0, 0, 0, 3, 3, 5, 3]),  # 4 before onset, then 3 3 5 3
                   _annotated(5, [0, 0, 0, 0, 5, 3, 5, 5])], ignore_index=True)
    cm = er.confusion(a, (0, 3, 5))
    assert cm.loc[3, 3] == pytest.approx(75.0) and cm.loc[3, 5] == pytest.approx(25.0)
    assert cm.loc[5, 3] == pytest.approx(25.0) and cm.loc[3, "n"] == 4
    pairs = er.pair_confusion(cm, er.MIRROR)
    assert pairs == [{"pair": "3-5", "i_as_j": pytest.approx(25.0),
                      "j_as_i": pytest.approx(25.0)}]


def test_any_fault_delay_is_the_first_fault_decision_of_any_class_after_onset():
    a = pd.concat([_annotated(4, [0, 0, 0, 0, 0, 1, 1, 1]),  # decided rotor 1 from t = 0.6
                   _annotated(5, [0] * 8)], ignore_index=True)
    d = er.any_fault_delays(a)
    assert d[0] == pytest.approx(0.6 - 0.45) and math.isnan(d[1])


def test_a_study_name_that_is_not_plain_is_a_one_line_error(capsys):
    assert er.main(["study7=../x"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "study7" in err[0]


def test_the_reading_quotes_the_opposite_and_mirror_confusions_from_the_matrix():
    a = pd.concat([_annotated(1, [0, 0, 0, 0, 1, 4, 1, 4]),
                   _annotated(4, [0, 0, 0, 0, 4, 4, 4, 1])], ignore_index=True)
    cm = er.confusion(a, (0, 1, 4))
    cm4 = pd.DataFrame({0: [0.0], 1: [99.0], "n": [10]}, index=[4])
    df = pd.DataFrame([{"method": "paper (7 classes)", "test_grid": "table1",
                        "quantification_pct": 97.0},
                       {"method": "paper (4 classes)", "test_grid": "table1",
                        "quantification_pct": 94.0}])
    text = er.summary(cm, cm4, df)
    assert "50.00–75.00 %" in text  # true rotor decided: rotor 1 50 %, rotor 4 75 %
    assert "37.50 %" in text  # opposite pair 1-4: (50 + 25) / 2
    assert "99.00–99.00 %" in text and "97.00 %" in text
