"""Rotor degradation schedule (hexfdi.sim.fault): multiplier, failure flag, validation."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hexfdi.sim.fault import (
    ConfigError,
    FaultSchedule,
    RotorFault,
    degradation_at,
    failed,
    fault_active,
    pack_fault_schedule,
    speed_scale,
)

sys.path.insert(0, str(Path(__file__).parent))
from _params import fault_schedule, rotor_fault, sim_with  # noqa: E402


def _scale(t, sched):
    out = np.empty(6)
    speed_scale(t, sched, out)
    return out


def _failed(t, sched):
    out = np.empty(6, dtype=np.bool_)
    failed(t, sched, out)
    return out


def test_healthy_schedule_leaves_every_rotor_at_full_command():
    sched = pack_fault_schedule(fault_schedule())
    assert sched.shape == (0, 4)
    for t in (0.0, 2.0, 50.0):
        np.testing.assert_array_equal(_scale(t, sched), np.ones(6))
        assert not _failed(t, sched).any()
        assert not fault_active(t, sched)


def test_abrupt_fault_multiplies_command_by_one_minus_d_from_onset():
    sched = pack_fault_schedule([rotor_fault(rotor=2, degradation=0.3)])  # onset 2 s default
    expect_before = np.ones(6)
    expect_after = np.ones(6)
    expect_after[1] = 0.7
    np.testing.assert_array_equal(_scale(1.999999, sched), expect_before)
    np.testing.assert_allclose(_scale(2.0, sched), expect_after, rtol=0, atol=1e-15)  # inclusive
    np.testing.assert_allclose(_scale(30.0, sched), expect_after, rtol=0, atol=1e-15)
    assert not fault_active(1.5, sched) and fault_active(2.0, sched)


def test_ramp_is_linear_in_time_and_then_holds():
    sched = pack_fault_schedule([rotor_fault(rotor=6, degradation=0.8, onset=1.0, ramp=2.0)])
    for t, d in ((0.5, 0.0), (1.0, 0.0), (1.5, 0.2), (2.0, 0.4), (2.5, 0.6), (3.0, 0.8),
                 (10.0, 0.8)):
        assert _scale(t, sched)[5] == pytest.approx(1.0 - d, abs=1e-12), t
        assert degradation_at(t, sched, 0) == pytest.approx(d, abs=1e-12)
        assert np.all(_scale(t, sched)[:5] == 1.0)


def test_several_simultaneous_faults_act_on_their_own_rotors():
    sched = pack_fault_schedule(fault_schedule(
        {"rotor": 1, "degradation": 0.1, "onset": 2.0},
        {"rotor": 2, "degradation": 1.0, "onset": 3.0},
        {"rotor": 6, "degradation": 0.5, "onset": 0.0, "ramp": 1.0},
    ))
    np.testing.assert_allclose(_scale(2.5, sched), [0.9, 1.0, 1.0, 1.0, 1.0, 0.5], atol=1e-15)
    np.testing.assert_allclose(_scale(4.0, sched), [0.9, 0.0, 1.0, 1.0, 1.0, 0.5], atol=1e-15)
    np.testing.assert_array_equal(_failed(2.5, sched), [False] * 6)
    np.testing.assert_array_equal(_failed(4.0, sched),
                                  [False, True, False, False, False, False])


def test_complete_failure_flag_only_for_d_equal_one_and_after_ramp():
    sched = pack_fault_schedule([rotor_fault(rotor=1, degradation=1.0, onset=2.0, ramp=0.5),
                                 rotor_fault(rotor=4, degradation=0.99, onset=0.0)])
    assert not _failed(2.25, sched)[0]  # half way down the ramp: still spinning at 50 %
    assert _scale(2.25, sched)[0] == pytest.approx(0.5)
    assert _failed(2.5, sched)[0] and _scale(2.5, sched)[0] == 0.0
    assert not _failed(100.0, sched)[3]  # 99 % degradation is not a failure


@given(st.floats(0.0, 1.0), st.floats(0.0, 5.0), st.floats(0.0, 3.0), st.floats(0.0, 20.0))
def test_multiplier_is_within_unit_interval_and_failed_iff_zero(d, onset, ramp, t):
    sched = pack_fault_schedule([rotor_fault(rotor=3, degradation=d, onset=onset, ramp=ramp)])
    s = _scale(t, sched)[2]
    assert 0.0 <= s <= 1.0
    assert _failed(t, sched)[2] == (s == 0.0)
    if t < onset:
        assert s == 1.0


def test_from_config_builds_primary_and_additional_faults():
    from hexfdi.config import FaultConfig, RotorFaultConfig

    cfg = FaultConfig(kind="rotor", rotor=2, degradation=0.4, onset=2.0,
                      additional=[RotorFaultConfig(rotor=6, degradation=0.2, onset=3.0)])
    sched = FaultSchedule.from_config(cfg)
    assert [(f.rotor, f.degradation) for f in sched.faults] == [(2, 0.4), (6, 0.2)]
    assert FaultSchedule.from_config(FaultConfig(kind="none")).faults == ()


def test_same_rotor_twice_is_rejected():
    with pytest.raises(ConfigError, match=r"sim.fault.additional\[1\].rotor = 2 is degraded "
                                          "twice"):
        fault_schedule({"rotor": 2, "degradation": 0.1},
                       {"rotor": 2, "degradation": 0.5, "onset": 5.0})


@pytest.mark.parametrize("kw,msg", [
    ({"rotor": 0, "degradation": 0.5}, r"fault.additional\[0\].rotor = 0 is outside the allowed "
                                       r"range \[1, 6\]"),
    ({"rotor": 1, "degradation": 1.2}, r"fault.additional\[0\].degradation = 1.2 is outside "
                                       r".*\[0, 1\]"),
    ({"rotor": 1, "degradation": -0.1}, r"fault.additional\[0\].degradation = -0.1"),
    ({"rotor": 1, "degradation": math.nan}, r"fault.additional\[0\].degradation = nan"),
    ({"rotor": 1, "degradation": 0.5, "onset": -1.0}, r"fault.additional\[0\].onset = -1.0"),
    ({"rotor": 1, "degradation": 0.5, "ramp": -0.5}, r"fault.additional\[0\].ramp = -0.5"),
])
def test_bad_fault_fields_name_field_value_and_range(kw, msg):
    """Non-integer and boolean rotors are the schema's type errors (tests/test_config.py)."""
    with pytest.raises(ConfigError, match=msg):
        rotor_fault(**kw)


def test_a_rotor_beyond_the_vehicles_rotor_count_is_rejected_and_within_it_accepted():
    from dataclasses import replace

    from hexfdi.config import FaultConfig, SimConfig

    cfg = FaultConfig(kind="rotor", rotor=7, degradation=0.5)
    with pytest.raises(ConfigError, match=r"fault.rotor = 7 is outside the allowed range \[1, 6\]"):
        sim_with(fault=cfg)
    with pytest.raises(ConfigError, match=r"fault.rotor = 7 is outside the allowed range \[1, 4\]"):
        pack_fault_schedule([RotorFault(rotor=7, degradation=0.5, onset=2.0, ramp=0.0)],
                            n_rotors=4)
    octo = replace(SimConfig().vehicle, n_rotors=8, spin=[1.0, -1.0] * 4)
    sim = sim_with(fault=cfg, vehicle=octo)
    sched = pack_fault_schedule(FaultSchedule.from_config(sim.fault), n_rotors=8)
    out = np.ones(8)
    speed_scale(3.0, sched, out)  # an octocopter's rotor 7 is degraded, the others not
    np.testing.assert_array_equal(out, [1, 1, 1, 1, 1, 1, 0.5, 1])


def test_unknown_fault_kind_is_rejected():
    from hexfdi.config import FaultConfig

    with pytest.raises(ConfigError, match="sim.fault.kind = 'sensor'"):
        sim_with(fault=FaultConfig(kind="sensor"))
