"""Trim: the solver against momentum-theory closed forms, and the BET trim against the issue's
independent references (momentum inflow, force balance, pitch-moment pattern)."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from hexfdi.config import compose, sim_params
from hexfdi.sim.quasi_steady import QuasiSteadyVehicle
from hexfdi.sim.trim import solve_trim, solve_trim_sweep

sys.path.insert(0, str(Path(__file__).parent))
from _momentum_reference import K_T, MomentumVehicle  # noqa: E402

G, RHO, AREA = 9.81, 1.225, math.pi * 0.127**2


def test_trim_solver_reproduces_momentum_hover_speed():
    for W in (2.0, 4.0):
        tp = solve_trim(MomentumVehicle(W), 0.0)
        assert np.allclose(tp.omega, math.sqrt(W * G / (6 * K_T)), rtol=1e-9)
        assert abs(tp.theta) < 1e-10 and abs(tp.phi) < 1e-10


def test_trim_solver_pitch_balances_drag_in_closed_form():
    """Thrust-only rotors (no H): level flight needs tanθ = −D/W with D = ½ρf|V|², |V| = u/cosθ."""
    V, W = 8.0, 3.0
    tp = solve_trim(MomentumVehicle(W, c_h=0.0, drag_area=0.03), V)
    th = 0.0
    for _ in range(50):
        th = -math.atan(0.5 * RHO * 0.03 * (V / math.cos(th)) ** 2 / (W * G))
    assert math.isclose(tp.theta, th, rel_tol=1e-6)
    assert np.ptp(tp.omega) < 1e-6  # no pitch moment: all rotors equal


@pytest.fixture(scope="module")
def bet_trims():
    sim = sim_params(compose([]))
    return {W: solve_trim_sweep(QuasiSteadyVehicle(sim, W), [0, 2, 4, 6, 8, 10])
            for W in (2.0, 3.0, 4.0)}


def test_hover_inflow_is_momentum_theory_and_thrust_is_weight(bet_trims):
    for W, trims in bet_trims.items():
        h = trims[0]
        T = h.loads.rotor_loads[:, 6]
        v_h = np.sqrt(T / (2 * RHO * AREA))  # momentum theory, per rotor
        v_m = math.sqrt(3.0) * h.loads.inflow[:, 0]  # Peters–He mean inflow (rotor.py)
        assert np.allclose(v_m / v_h, 1.0, atol=0.02)
        assert abs(T.sum() / (W * G) - 1.0) < 1e-3


def test_forward_flight_pitch_nose_down_growing_and_force_balanced(bet_trims):
    for W, trims in bet_trims.items():
        thetas = [tp.theta for tp in trims[1:]]
        assert all(t < 0 for t in thetas)
        assert all(b < a for a, b in zip(thetas, thetas[1:], strict=False))
        for tp in trims[1:]:
            L = tp.loads
            # tanθ = (fuselage drag + Σ rotor H)/W, both along −x_body
            ratio = math.tan(-tp.theta) / (-(L.rotor_loads[:, 0].sum() + L.drag_b[0]) / (W * G))
            assert abs(ratio - 1.0) < 0.05


def test_rear_rotors_faster_and_roll_small(bet_trims):
    for trims in bet_trims.values():
        for tp in trims[1:]:
            front, rear = tp.omega[[0, 1, 5]].mean(), tp.omega[[2, 3, 4]].mean()
            assert rear > front
            assert tp.controls[2] < 0  # ΩP < 0 (physics-reference §5)
            assert abs(tp.phi) < math.radians(0.5)
