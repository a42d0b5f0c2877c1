"""The allocation quantifier's x(d) against an independent solution of the hover balance with the
package's own mixer, its inverse, and the leave-one-level-out check that motivates it
(hexfdi/diagnosers/allocation.py)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import fsolve

from hexfdi.diagnosers import allocation, base
from hexfdi.sim.airframe import mixer_matrix


def _balanced_x(d: float, k: int) -> float:
    """x of rotor k (0-based) from the four steady-hover equations solved numerically:
    Ω = D·M c (speed degradation), T ∝ Ω², ΣT = W and zero roll, pitch and yaw moments, the
    moment arms being the mixer's own columns (its geometric form)."""
    M = mixer_matrix()
    D = np.ones(M.shape[0])
    D[k] = 1.0 - d

    def balance(c):
        T = (D * (M @ c)) ** 2
        return M.T @ T - np.array([6.0, 0.0, 0.0, 0.0])

    c = fsolve(balance, np.array([1.0, 0.0, 0.0, 0.0]), xtol=1e-13)
    assert np.max(np.abs(balance(c))) < 1e-10
    T = (D * (M @ c)) ** 2
    return 1.0 - T[k] / T.mean()


@pytest.mark.parametrize("k", [0, 1, 5])
@pytest.mark.parametrize("d", [0.1, 0.3, 0.5, 0.7, 0.9])
def test_closed_form_x_of_d_solves_the_hover_balance_of_the_hexacopter_mixer(d, k):
    assert allocation.steady_x(d) == pytest.approx(_balanced_x(d, k), abs=1e-9)


def test_x_of_d_is_s_shaped_about_the_diagonal_as_the_records_are():
    d = np.array([0.2, 0.3, 0.4, 0.6, 0.7, 0.8])
    gap = allocation.steady_x(d) - d
    assert np.all(gap[:3] < -0.04) and np.all(gap[-2:] > 0.0)
    assert allocation.steady_x(0.0) == pytest.approx(0.0, abs=1e-15)
    assert allocation.steady_x(1.0) == pytest.approx(1.0)


def test_allocation_degradation_inverts_x_of_d():
    d = np.linspace(0.0, 1.0, 21)
    z = allocation.z_of(allocation.steady_x(d))
    assert np.max(np.abs(z - d)) < 1e-12


def test_allocation_degradation_is_finite_and_monotone_over_every_x():
    x = np.linspace(-5.0, 3.0, 801)
    z = allocation.z_of(x)
    assert np.all(np.isfinite(z)) and np.all(np.diff(z) >= 0.0)
    assert base.allocation_degradation(2.0) == 1.0


def test_a_line_in_z_predicts_unseen_levels_of_speed_degraded_hover_better_than_a_line_in_x():
    """Windows scattered about x(d) (flight state 0.03, window 0.01, as in the study), trained
    on Table 1's levels 0.1, 0.5, 0.9: the held-out-level RMSE drops with z."""
    rng = np.random.default_rng(1)
    levels = (0.1, 0.5, 0.9)
    y = np.repeat(levels, 15 * 48)
    x = allocation.steady_x(y) + np.repeat(rng.normal(0, 0.03, 45), 48) + rng.normal(0, 0.01,
                                                                                      y.size)
    rmse_x = allocation.held_out_level_rmse(x, y)
    rmse_z = allocation.held_out_level_rmse(allocation.z_of(x), y)
    assert rmse_z < 0.7 * rmse_x


def test_a_method_is_found_by_its_module_beside_a_config_of_its_name():
    """allocation is two files (hexfdi/diagnosers/allocation.py, conf/model/allocation.yaml) and
    in no list: the registry finds it by that convention."""
    from hexfdi import diagnosers

    assert "allocation" not in diagnosers.REGISTRY
    assert "allocation" in diagnosers.discovered() and "allocation" in diagnosers.names()
    assert diagnosers.get("allocation") is allocation.METHOD
    # modules without a config of their name are not methods
    assert "fitting" not in diagnosers.names() and "base" not in diagnosers.names()


def test_allocation_on_a_vehicle_other_than_the_hexacopter_is_a_one_line_error(train_table, ctx):
    import dataclasses

    from hexfdi.config import ConfigError, compose

    octo = dataclasses.replace(ctx, cfg=compose(["sim/vehicle=octocopter"]))
    with pytest.raises(ConfigError, match="sim.vehicle.n_rotors = 8") as e:
        allocation.METHOD.fit(train_table, {}, octo)
    assert "\n" not in str(e.value)
