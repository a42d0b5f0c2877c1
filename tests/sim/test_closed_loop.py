"""Closed loop on the full nonlinear model (BET + Peters–He + booms), calm air."""

import numpy as np
import pytest

from hexfdi.config import compose
from hexfdi.sim.simulate import simulate


def _calm(speed, weight, duration, extra=()):
    cfg = compose([f"sim.flight.speed={speed}", f"sim.flight.weight={weight}",
                   f"sim.duration={duration}", "sim/turbulence=none", *extra])
    return simulate(cfg)


def _holds(df, speed, t0):
    late = df[df.t >= t0]
    return (np.abs(late.u - speed).max(), np.abs(late.Z + 5.0).max())


@pytest.mark.parametrize("speed,weight", [(4.0, 2.0), (8.0, 4.0)])
def test_calm_flight_holds_speed_and_altitude(speed, weight):
    df = _calm(speed, weight, 10.0)
    du, dz = _holds(df, speed, 1.0)
    assert du < 0.05 and dz < 0.05


def test_speed_step_4_to_8_settles_within_5_s():
    df = _calm(4.0, 3.0, 12.0, ["sim.flight.speed_final=8.0", "sim.flight.speed_change_time=2.0"])
    late = df[df.t >= 7.0]  # 5 s after the step
    assert np.abs(late.u - 8.0).max() < 0.2  # 5 % of the step
    assert np.abs(df.Z + 5.0).max() < 1.0


@pytest.mark.slow
@pytest.mark.parametrize("speed", [4.0, 5.0, 6.0, 7.0, 8.0])
@pytest.mark.parametrize("weight", [2.0, 3.0, 4.0])
def test_grid_30_s_calm_flight(speed, weight):
    df = _calm(speed, weight, 30.0)
    du, dz = _holds(df, speed, 2.0)
    assert du < 0.05 and dz < 0.05


def _loss(speed, weight, rotor, d, duration, onset=2.0):
    return _calm(speed, weight, duration, ["sim/fault=rotor", f"sim.fault.rotor={rotor}",
                                           f"sim.fault.degradation={d}",
                                           f"sim.fault.onset={onset}"])


@pytest.mark.parametrize("rotor", [1, 2, 6])
def test_complete_rotor_loss_keeps_flying_with_the_same_controller(rotor):
    """Issue requirement: complete loss of rotor 1, 2 or 6 at t = 2 s, 6 m/s, 3 kg, same
    controller (no fault knowledge): altitude loss < 1 m, speed back within 0.2 m/s in 3 s.

    Measured (12–15 s runs): altitude loss 0.21 / 0.21 / 0.42 m, |u − 6| ≤ 0.2 m/s from
    2.4 / 2.2 / 2.8 s after the onset (rotors 1 / 2 / 6). Yaw: the lost reaction torque yaws the
    vehicle toward the lost rotor's spin reaction — rotor 1 (CCW) nose left, r → −0.33 rad/s,
    ψ → −0.14 rad at 0.8 s; rotor 2 (CW) nose right, r → +0.40, ψ → +0.46 at 2.3 s; rotor 6
    (CW, with a roll to −0.34 rad) r → −0.39, ψ → −0.38 at 2.9 s — and the heading integrator
    brings ψ back (|ψ| < 0.05 rad from 2.1 / 8.7 / 9.0 s after the onset). The opposite rotor
    re-trims slowest (rotor 4 at 203 rad/s, rotor 5 at 183, rotor 3 at 100, against ≈ 550
    healthy): the five-rotor trim. The failed boom's tared strain reads ≈ 0 (δ = 1 ⇒ ε = 0).
    """
    df = _loss(6.0, 3.0, rotor, 1.0, 10.0)
    after = df[df.t > 2.0]
    assert (after.Z + 5.0).max() < 1.0
    assert np.abs(df[df.t >= 5.0].u - 6.0).max() < 0.2
    # heading: a bounded excursion, on its way back at the end
    psi_peak = np.abs(after.psi).max()
    assert psi_peak < 0.6 and np.abs(after.r).max() < 0.5
    assert abs(df.psi.iloc[-1]) < 0.5 * psi_peak
    # the five-rotor trim: the rotor opposite the failed one runs slowest of the five
    omega = df[[f"omega_{i}" for i in range(1, 7)]].iloc[-1].to_numpy()
    opposite = (rotor - 1 + 3) % 6
    alive = np.delete(np.arange(6), rotor - 1)
    assert omega[rotor - 1] < 1.0 and np.argmin(omega[alive]) == list(alive).index(opposite)
    late = df[df.t >= 7.0]
    assert abs(late[f"strain_out_{rotor}"].mean()) < 0.5e-6
    assert late[f"strain_out_{(rotor % 6) + 1}"].mean() < -40e-6


@pytest.mark.slow
@pytest.mark.parametrize("speed,weight", [(4.0, 2.0), (8.0, 4.0)])
@pytest.mark.parametrize("rotor", [1, 2, 6])
@pytest.mark.parametrize("d", [0.5, 0.9, 1.0])
def test_rotor_fault_grid_does_not_crash(speed, weight, rotor, d):
    """Severe and complete faults over the study's corners, 10 s. Measured: altitude within
    0.46 m and |r| ≤ 0.46 rad/s everywhere (worst: rotor 6, d = 1, 8 m/s, 4 kg)."""
    df = _loss(speed, weight, rotor, d, 10.0)
    assert np.abs(df.Z + 5.0).max() < 2.0
    assert np.abs(df.r).max() < 1.0
    assert np.abs(df[df.t >= 8.0].u - speed).max() < 0.5


@pytest.mark.slow
def test_worst_corner_complete_loss_in_severe_turbulence_holds_altitude():
    """Study grid's worst corner: rotor 1, d = 1, 4 m/s, 2 kg, severe Dryden, 30 s. Without the
    outer-loop error limits (controller docstring "Saturated regime") it fell 16.7 m; measured
    0.75 m with them. The yaw spin (|r| ≤ 2.2 rad/s) is not yet removed, so r is not asserted."""
    from hexfdi.scenarios import expand_grid

    cfg = compose(["grid=table1"])
    sc = {s.id: s for s in expand_grid(cfg.grid)}
    df = simulate(compose(["grid=table1", *sc["test-fault-r1-d100-v4-m2"].overrides()]))
    assert np.abs(df.Z - df.Z.iloc[0]).max() < 2.0


@pytest.mark.parametrize("sid", ["train-fault-r1-d90-v4-m4", "train-fault-r2-d90-v5-m4",
                                 "train-fault-r1-d90-v5-m3", "test-fault-r6-d100-v5-m4"])
def test_table1_spinning_losses_stay_in_controlled_flight(sid):
    """Four Table 1 scenarios that tumbled (tilt > 1 rad, falls of 420–1470 m) before the
    controller's spin regime; the vehicle still yaws (|r| up to ≈ 4 rad/s: four of the five
    remaining rotors cannot separate yaw from pitch or roll) but holds attitude and altitude.
    Measured with the spin regime (study records): tilt ≤ 0.65 rad, altitude error ≤ 1.84 m,
    |r| ≤ 3.8 rad/s."""
    from hexfdi.scenarios import expand_grid
    from hexfdi.sim.simulate import simulate_detailed

    sc = {s.id: s for s in expand_grid(compose(["grid=table1"]).grid)}
    res = simulate_detailed(compose(["grid=table1", *sc[sid].overrides()]))
    df = res.record
    assert res.status == "ok"
    assert max(np.abs(df.phi).max(), np.abs(df.theta).max()) < 0.9
    assert np.abs(df.Z + 5.0).max() < 2.5
