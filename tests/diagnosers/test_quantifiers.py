"""The quantifiers' degree and level are validated on degradation levels the fit never saw
(hexfdi/diagnosers/quantifiers.py): a curve that fits the three training levels must not be
chosen when it misses the levels between and beyond them, as the test grid's do."""

from __future__ import annotations

import numpy as np
import pytest

from hexfdi.diagnosers import base, fitting
from hexfdi.diagnosers import quantifiers as q

# mean normalised strain x̄(d) of the default study's rotor-1 records: training levels 0.1, 0.5,
# 0.9 (feature table) and the test levels between (issue 14): S-shaped in d
D = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0])
XBAR = np.array([0.091, 0.175, 0.263, 0.355, 0.466, 0.596, 0.733, 0.853, 0.948, 1.0])
UNSEEN = (0.2, 0.3, 0.4, 0.6, 0.7, 0.8, 1.0)


def _windows(levels, xbar, seed=0, flights=15, per=48):
    """(x, y, scenario id) of windows: per flight an offset of x (flight state, 0.03) and
    window noise (0.01), as the study's scatter of x within a level."""
    rng = np.random.default_rng(seed)
    x, y, sid = [], [], []
    for d in levels:
        for s in range(flights):
            x.append(xbar(d) + rng.normal(0, 0.03) + rng.normal(0, 0.01, per))
            y.append(np.full(per, d))
            sid += [f"{d}-{s}"] * per
    return np.concatenate(x), np.concatenate(y), np.array(sid)


def _max_bias(entry, xbar, levels=UNSEEN):
    f = base.Poly(entry, "")
    return max(abs(f(float(xbar(d)))[0] - d) for d in levels)


def _study_xbar(d):
    return np.interp(d, D, XBAR)


def test_quantifier_is_not_biased_at_degradation_levels_it_was_not_trained_on():
    x, y, sid = _windows((0.1, 0.5, 0.9), _study_xbar)
    entry, sel = q.fit_quad_rotor(x, y, 1, (1, 2, 3), 0.05)
    assert _max_bias(entry, _study_xbar) < 0.06
    # what the scenario-split selection chose here: the cubic, 9.7 % off at an unseen level
    rng = np.random.default_rng(0)
    ids = np.unique(sid)
    val = np.isin(sid, rng.permutation(ids)[: ids.size // 4])
    by_scenario = min((1, 2, 3), key=lambda d: fitting.rmse(
        fitting.fit_poly(x[~val], y[~val], d)["beta"], x[val], y[val]))
    assert by_scenario == 3
    assert _max_bias(fitting.fit_poly(x, y, 3), _study_xbar) > 0.09


def test_three_training_levels_leave_only_the_straight_line():
    y = np.repeat([0.1, 0.5, 0.9], 10)
    assert q.candidate_degrees(y, (1, 2, 3)) == [1]
    assert q.candidate_degrees(np.repeat([0.1, 0.3, 0.5, 0.7, 0.9], 4), (1, 2, 3)) == [1, 2, 3]
    with pytest.raises(ValueError, match="2 degradation levels"):
        q.candidate_degrees(np.repeat([0.1, 0.9], 10), (1, 2, 3))


def test_a_curve_is_chosen_when_enough_levels_show_it():
    def curved(d):
        return 0.6 * np.asarray(d) ** 2 + 0.4 * np.asarray(d)

    x, y, _ = _windows((0.1, 0.3, 0.5, 0.7, 0.9), curved)
    deg, rows = q.select_degree(x, y, (1, 2, 3), False, 1)
    rmse = {r["degree"]: r["val_rmse"] for r in rows}
    assert deg >= 2 and rmse[2] < 0.7 * rmse[1]


def test_huber_level_is_chosen_by_the_coverage_of_held_out_levels():
    x, y, _ = _windows((0.1, 0.5, 0.9), _study_xbar, seed=1)
    entry, sel = q.fit_huber_rotor(x, y, 1, (1, 2, 3), (0.05, 0.01), 0.99)
    cov = {r["level"]: r["val_coverage"] for r in sel if "level" in r}
    assert set(cov) == {0.05, 0.01} and cov[0.01] >= cov[0.05]
    assert len(entry["beta"]) == 2  # the line: three levels
    # extrapolating folds (0.1 from 0.5, 0.9; 0.9 from 0.1, 0.5) are scored too: pessimistic
    by_hand = q.held_out_coverage(x, y, 1, 0.05)
    assert by_hand == pytest.approx(cov[0.05]) and 0.0 < by_hand < 0.95


def test_two_degradation_levels_take_the_papers_degree_unchosen_and_say_so():
    x = np.repeat([0.3, 0.8], 10) + np.linspace(0, 0.01, 20)
    y = np.repeat([0.3, 0.8], 10)
    deg, rows = q.select_degree(x, y, (1, 2, 3), False, 2)
    assert deg == 1 and len(rows) == 1 and "not chosen" in rows[0]["note"]
