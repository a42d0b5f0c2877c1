"""Linearisation and LQR schedule: stability at every trim point, hover decoupling."""

import numpy as np
import pytest

from hexfdi.config import ConfigError, compose, sim_params
from hexfdi.sim import controller as ctl


@pytest.fixture(scope="module")
def schedule():
    return ctl.design_schedule(sim_params(compose([])))


def test_schedule_covers_every_2_m_s_and_the_weight_range(schedule):
    assert np.allclose(schedule.speeds, [0, 2, 4, 6, 8, 10])
    assert np.allclose(schedule.weights, [2, 3, 4])


def test_design_closed_loop_stable_at_every_trim_point(schedule):
    assert np.all(schedule.eig_cl.real < -0.1)


def test_implemented_scheduled_law_with_motor_lag_is_stable():
    """Closed loop of plant + true motor lag + the controller's actuator model, with the law's
    own Jacobian (trim-schedule slopes included), at every speed and weight."""
    from hexfdi.sim.quasi_steady import QuasiSteadyVehicle

    sim = sim_params(compose([]))
    sched = ctl.design_schedule(sim)
    worst = -np.inf
    for W in (2.0, 3.0, 4.0):
        arrays = sched.at_weight(W)
        qs = QuasiSteadyVehicle(sim, W)
        for V in (0.0, 2.0, 5.0, 10.0):  # grid points and between them
            dp = ctl.design_point(qs, V)
            cmd = np.array([V, 0.0, 0.0, 0.0])
            J = ctl.law_jacobian(arrays, dp.trim.x12, cmd, dp.trim.controls)
            ev = np.linalg.eigvals(ctl.closed_loop_matrix(dp, J))
            worst = max(worst, ev.real.max())
    assert worst < -0.1


def test_hover_longitudinal_and_lateral_dynamics_decouple(schedule):
    A = schedule.A[0, 1]
    B = schedule.B[0, 1]
    K = schedule.K[0, 1]
    lon = [0, 2, 4, 7, 9]  # u w q θ Z
    lat = [1, 3, 5, 6, 8]  # v p r φ ψ
    scale = np.abs(A).max()
    assert np.abs(A[np.ix_(lon, lat)]).max() < 1e-4 * scale
    assert np.abs(A[np.ix_(lat, lon)]).max() < 1e-4 * scale
    # inputs: Ω0, ΩP act longitudinally, ΩR, ΩY laterally
    assert np.abs(B[np.ix_(lon, [1, 3])]).max() < 1e-6 * np.abs(B).max()
    assert np.abs(B[np.ix_(lat, [0, 2])]).max() < 1e-6 * np.abs(B).max()
    lon_k = lon + [10, 12, 14, 16]
    lat_k = lat + [11, 13, 15, 17]
    assert np.abs(K[np.ix_([0, 2], lat_k)]).max() < 1e-4 * np.abs(K).max()
    assert np.abs(K[np.ix_([1, 3], lon_k)]).max() < 1e-4 * np.abs(K).max()


def test_bandwidths_near_the_targets(schedule):
    """Hover, every weight: the decoupled longitudinal / lateral closed loops have a velocity
    mode at 0.8–1.5 rad/s, heave / yaw at 2–3.5 rad/s and attitude above 10 rad/s (§5)."""
    lon = [0, 2, 4, 7, 9, 10, 12, 14, 16]
    lat = [1, 3, 5, 6, 8, 11, 13, 15, 17]
    for j in range(len(schedule.weights)):
        Aa, Ba = ctl.augment(schedule.A[0, j], schedule.B[0, j], 0.04)
        M = Aa - Ba @ schedule.K[0, j]
        for idx in (lon, lat):
            mags = np.abs(np.linalg.eigvals(M[np.ix_(idx, idx)]))
            assert np.any((mags >= 0.8) & (mags <= 1.5))
            assert np.any((mags >= 2.0) & (mags <= 3.5))
            assert np.sort(mags)[-1] > 10.0


def test_bad_weights_are_rejected_with_the_field_name():
    with pytest.raises(ConfigError, match="q_weights"):
        ctl.weights(q_weights=[1.0, 2.0])
    with pytest.raises(ConfigError, match="r_weights"):
        ctl.weights(r_weights=[1.0, -1.0, 1.0, 1.0])


def _rates(flags, e=(0.3, -0.2, 0.5, 0.1)):
    from hexfdi.sim.airframe import mixer_matrix

    sched = ctl.design_schedule(sim_params(compose([])))
    K = np.ascontiguousarray(sched.K[:, 1])
    omega = np.full(6, 600.0)
    omega[0] = 940.0  # a dead rotor's command sits at the limit for good
    x12 = np.zeros(12)
    x12[6] = 6.0
    out = np.empty(4)
    ctl.integrator_rates(np.array(e), x12, sched.speeds, K, mixer_matrix(), omega, 0.0, 940.0,
                         flags, out)
    return out


def test_a_clipped_rotor_alone_holds_no_integrator():
    """After a rotor loss the mixer re-allocates the clipped (dead) rotor's deficit, so every
    loop must keep integrating; the old "any clipped rotor pushed further" rule froze them."""
    from hexfdi.sim.airframe import MIX_CLIPPED

    e = np.array([0.3, -0.2, 0.5, 0.1])
    assert np.array_equal(_rates(0, e), e)
    assert np.array_equal(_rates(MIX_CLIPPED, e), e)


def test_integrators_are_held_while_their_channel_is_given_up():
    from hexfdi.sim.airframe import MIX_CLIPPED, MIX_UNREALISED, MIX_YAW_REDUCED

    e = np.array([0.3, -0.2, 0.5, 0.1])
    assert np.array_equal(_rates(MIX_CLIPPED | MIX_YAW_REDUCED, e), [0.3, -0.2, 0.5, 0.0])
    assert np.array_equal(_rates(MIX_CLIPPED | MIX_UNREALISED, e), [0.0, 0.0, 0.0, 0.0])


def _five_rotor_trim(overrides, rotor, guess=None):
    """(unknowns, max residual, rotor speeds) of the 5-rotor trim at 6 m/s, 3 kg."""
    from scipy.optimize import root

    from hexfdi.sim.quasi_steady import QuasiSteadyVehicle
    from hexfdi.sim.trim import accelerations, solve_trim, trim_state

    qs = QuasiSteadyVehicle(sim_params(compose(overrides)), 3.0)
    M = qs.airframe.mixer
    tp = solve_trim(qs, 6.0)
    scale = np.array([tp.controls[0], 10.0, 10.0, 10.0, 0.1, 0.1])

    def omega_of(y):
        om = M @ (y[:4] * scale[:4])
        om[rotor - 1] = 0.0
        return om

    def residual(y):
        x = trim_state(6.0, y[4] * scale[4], y[5] * scale[5])
        return accelerations(qs, x, omega_of(y))[6:12] / np.array([9.81] * 3 + [10.0] * 3)

    y0 = np.concatenate([tp.controls, [tp.phi, tp.theta]]) / scale if guess is None else guess
    sol = root(residual, y0, tol=1e-12)
    return sol.x, float(np.abs(residual(sol.x)).max()), omega_of(sol.x)


@pytest.mark.parametrize("rotor,opposite", [(1, 4), (2, 5), (6, 3)])
def test_five_rotor_trim_exists_inside_the_limits(rotor, opposite):
    """McKay et al. (peers.md §4.6): with a front or front-side rotor stopped the classical
    hexacopter trims in forward flight with the opposite rotor slowed. 6 m/s, 3 kg, channels
    (Ω0 ΩR ΩP ΩY) and φ, θ solved with Ω_rotor = 0: measured rotor speeds (rad/s) at the
    reference numerics' 8 × 12 blade points
    rotor 1 → [0, 652, 660, 203, 659, 651], 2 → [649, 0, 672, 666, 182, 643],
    6 → [645, 656, 100, 679, 669, 0] (healthy 518–559). For rotor 6 the trim is not unique:
    scipy's hybrid solver lands on a second one with rotor 3 at 19 rad/s (its thrust is nearly
    flat in Ω at μ ≈ 3); the closed loop settles at the 100 rad/s one. With the default 8 × 8
    points the same trims exist (the rotor speeds agree to the rad/s); for rotor 6 the solver
    started from the healthy trim wanders off, so it starts from the 8 × 12 solution there."""
    ref = ["sim/numerics=reference"]
    x_ref, res_ref, om_ref = _five_rotor_trim(ref, rotor)
    x, res, om = _five_rotor_trim([], rotor, None if rotor != 6 else x_ref)
    for r, o in ((res_ref, om_ref), (res, om)):
        assert r < 1e-8
        alive = np.delete(o, rotor - 1)
        assert alive.min() > 0.0 and alive.max() < 940.0
        assert np.argmin(o + 1e6 * (np.arange(6) == rotor - 1)) == opposite - 1
    assert np.abs(om - om_ref).max() < 2.0


def _law(x12, cmd=(6.0, 0.0, -5.0, 0.0, 0.0)):
    arr = ctl.design_schedule(sim_params(compose([]))).at_weight(3.0)
    z = np.zeros(8)
    z[4:] = arr.c_trim[3]
    c, e = np.empty(4), np.empty(4)
    ctl.control_law(np.asarray(x12, float), z, np.asarray(cmd, float), arr.speeds, arr.x_trim,
                    arr.c_trim, arr.K, c, e)
    return c, e


def _x12(u=6.0, v=0.0, psi=0.0, r=0.0):
    x = np.zeros(12)
    x[2], x[5], x[6], x[7], x[11] = -5.0, psi, u, v, r
    return x


def test_speed_and_heading_errors_are_bounded_and_shrink_while_spinning():
    """Outside a spin the law acts on speed errors clipped to ±E_UV_MAX and a heading error
    clipped to ±E_PSI_MAX; from |r| = R_SPIN_1 on to ±E_UV_SPIN and 0 (controller docstring,
    "Spin regime"), so a yawing body-axis frame cannot command large tilts."""
    # the law is scheduled in the measured u: compare errors at the same u, command moved
    for r in (0.0, 0.5 * ctl.R_SPIN_0):
        _, e = _law(_x12(u=6.0, v=9.0, psi=3.0, r=r), cmd=(-3.0, 0.0, -5.0, 0.0, 0.0))
        assert e[0] == ctl.E_UV_MAX and e[1] == ctl.E_UV_MAX and e[3] == ctl.E_PSI_MAX
    for r in (ctl.R_SPIN_1, -3.0):
        c_big, e = _law(_x12(u=6.0, v=-9.0, psi=3.0, r=r), cmd=(-3.0, 0.0, -5.0, 0.0, 0.0))
        assert e[0] == ctl.E_UV_SPIN and e[1] == -ctl.E_UV_SPIN and e[3] == 0.0
        c_small, _ = _law(_x12(u=6.0, v=-ctl.E_UV_SPIN, psi=0.0, r=r),
                          cmd=(6.0 - ctl.E_UV_SPIN, 0.0, -5.0, 0.0, 0.0))
        np.testing.assert_allclose(c_big, c_small, rtol=0, atol=1e-9)
    r_mid = 0.5 * (ctl.R_SPIN_0 + ctl.R_SPIN_1)  # linear blend in between
    _, e = _law(_x12(u=6.0, v=9.0, r=r_mid), cmd=(-3.0, 0.0, -5.0, 0.0, 0.0))
    assert e[1] == pytest.approx(0.5 * (ctl.E_UV_MAX + ctl.E_UV_SPIN))


def test_speed_integrators_are_held_while_spinning():
    from hexfdi.sim.airframe import mixer_matrix

    sched = ctl.design_schedule(sim_params(compose([])))
    e = np.array([0.2, -0.2, 0.5, 0.1])
    out = np.empty(4)
    held = [0.0, 0.0, 0.5, 0.1]
    for r, expect in ((0.9 * ctl.R_SPIN_0, e), (-0.9 * ctl.R_SPIN_0, e),
                      (1.1 * ctl.R_SPIN_0, held), (-1.1 * ctl.R_SPIN_0, held)):
        ctl.integrator_rates(e, _x12(r=r), sched.speeds, np.ascontiguousarray(sched.K[:, 1]),
                             mixer_matrix(), np.full(6, 600.0), 0.0, 940.0, 0, out)
        assert np.array_equal(out, expect)
