"""Rosenbrock-W integration of the coupled model (hexfdi/sim/integrators.py, loop.py) against explicit RK4.

The reference is the classical RK4 of the same loop with 8 sub-steps per 2 ms step (h = 0.25 ms,
|λ|h ≤ 0.7 for the stiffest inflow mode), i.e. the previous method at a quarter of its step.
The tableau tests run at the reference numerics (``sim/numerics=reference``: 2 ms, 8 × 12 blade
points, controller 500 Hz); the default numerics (``sim/numerics=fast``: ROS3Pw at 4 ms, 8 × 8,
250 Hz) are tested against the same RK4 at their own step and quadrature, and against the
reference numerics' RK4, at the end.
"""

import dataclasses
import math

import numpy as np
import pytest

from hexfdi.config import compose, sim_params
from hexfdi.sim import dynamics, integrators, pack, rotor, state
from hexfdi.sim.controller import design_schedule

COLS = state.output_columns(6)  # the default hexacopter
I_IN = state.inflow_offset(6)  # first inflow state of the hexacopter
GROUPS = {
    "strain": [c for c in COLS if c.startswith("strain_")],
    "attitude": ["phi", "theta", "psi"],
    "speed": ["u", "v", "w"],
    "rates": ["p", "q", "r"],
    "omega": [f"omega_{i}" for i in range(1, 7)],
}
SCENARIOS = {
    "trim_calm": ["sim.duration=3"],
    "severe_turbulence": ["sim.duration=4", "sim/turbulence=severe"],
    "rotor1_fault_50": ["sim.duration=4", "sim/fault=rotor", "sim.fault.degradation=0.5",
                        "sim.fault.onset=2.0"],
    "vertical_gust_10": ["sim.duration=4", "sim/gust=one_minus_cosine", "sim.gust.magnitude=10",
                         "sim.gust.direction=[0,0,-1]", "sim.gust.start=0.5", "sim.gust.rise=1.0",
                         "sim.gust.hold=0.5", "sim.gust.fall=1.0"],
}


REFERENCE = ["sim/numerics=reference"]


@pytest.fixture(scope="module")
def schedule():
    return design_schedule(sim_params(compose(REFERENCE)))


def _sim(overrides, numerics=REFERENCE):
    return sim_params(compose([*numerics, *overrides]))


def _run(sim, schedule, **kw):
    mp = pack.pack_model(sim, "integrator", schedule=schedule, **kw)
    rec, _, status = pack.run_pack(mp)
    assert status[0] == 0, status
    return rec, mp


def _rel_err(rec, ref, cols):
    """max |rec − ref| over the channels of a group, relative to the reference signal: its
    peak-to-peak, or 1 % of its level for a signal that is nearly constant (trim hold)."""
    idx = [COLS.index(c) for c in cols]
    err = np.max(np.abs(rec[:, idx] - ref[:, idx]))
    scale = max(float(np.max(np.ptp(ref[:, idx], axis=0))), 0.01 * float(np.max(np.abs(ref[:, idx]))))
    return err / scale


# ---- the tableaux ----------------------------------------------------------------------------


def _unpack(rw):
    """(s, γ, a, C, m) of a packed tableau (``integrators.rosw_tableau``)."""
    s = int(rw[integrators.RW_S])
    o = integrators.RW_HEAD
    return (s, rw[integrators.RW_GAMMA], rw[o:o + s * s].reshape(s, s),
            rw[o + s * s:o + 2 * s * s].reshape(s, s), rw[o + 2 * s * s:o + 2 * s * s + s])


def _rosw_solve(f, jac_w, y0, t_end, n, rw):
    """Python transcription of ``integrators.rosw_substep`` (transformed variables) on y' = f(y)."""
    s, g, a, C, m = _unpack(rw)
    h = t_end / n
    y = np.array(y0, float)
    for _ in range(n):
        W = jac_w(y)
        M = np.eye(y.size) / (h * g) - W
        U = np.zeros((s, y.size))
        for i in range(s):
            Y = y + a[i, :i] @ U[:i]
            U[i] = np.linalg.solve(M, f(Y) + (C[i, :i] / h) @ U[:i])
        y = y + m @ U
    return y


def _van_der_pol(w_kind, mu=1.0):
    """f, its Jacobian and the W of kind "zero" | "exact" | "arbitrary" (mildly non-linear,
    non-stiff at μ = 1)."""

    def f(y):
        return np.array([y[1], mu * (1.0 - y[0] ** 2) * y[1] - y[0]])

    def jac(y):
        return np.array([[0.0, 1.0], [-2.0 * mu * y[0] * y[1] - 1.0, mu * (1.0 - y[0] ** 2)]])

    W_arb = np.array([[-0.7, 0.3], [1.1, -2.0]])
    jac_w = {"zero": lambda y: np.zeros((2, 2)), "exact": jac, "arbitrary": lambda y: W_arb}[w_kind]
    return f, jac, jac_w


@pytest.mark.parametrize("name, order", [("ros34pw2", 3), ("ros2", 2)])
@pytest.mark.parametrize("w_kind", ["zero", "exact", "arbitrary"])
def test_rosw_tableau_reaches_its_order_for_any_w(name, order, w_kind):
    # van der Pol: a W-method keeps its order for any W
    rw = integrators.rosw_tableau(name)
    f, jac, jac_w = _van_der_pol(w_kind)
    y0 = [2.0, 0.0]
    ref = _rosw_solve(f, jac, y0, 1.0, 4096, integrators.rosw_tableau("ros34pw2"))
    errs = [np.max(np.abs(_rosw_solve(f, jac_w, y0, 1.0, n, rw) - ref)) for n in (20, 40, 80)]
    p_obs = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(p_obs > order - 0.3), (errs, p_obs)


def _stability_function(name):
    """R(z, w) of a Rosenbrock-W tableau on y' = λy with W = w/h (z = hλ)."""
    g, al, go, b = integrators.ROSW_METHODS[name]
    al, go, b = np.array(al), np.array(go), np.array(b)

    def R(z, w):
        k = np.zeros(len(b))
        for i in range(len(b)):
            k[i] = (z * (1.0 + al[i, :i] @ k[:i]) + w * (go[i, :i] @ k[:i])) / (1.0 - g * w)
        return 1.0 + b @ k

    return R


def test_ros34pw2_is_l_stable_and_tolerates_a_lagged_jacobian():
    # scalar test y' = λy with W = ρλ: |R| ≤ 1 for all hλ < 0 when ρ ≥ 0.7 (the refresh triggers
    # keep the lagged Jacobian within ±15 % of the current one), R(−∞) = 0 for ρ = 1
    R = _stability_function("ros34pw2")

    zs = -np.logspace(-3, 4, 700)
    for rho in (0.7, 0.85, 1.0, 1.15, 2.0):
        assert max(abs(R(z, rho * z)) for z in zs) <= 1.0
    assert abs(R(-1e9, -1e9)) < 1e-6
    # and it can fail: a Jacobian far too small is unstable at the inflow's |λ|h ≈ 5
    assert abs(R(-9.0, -0.45 * 9.0)) > 1.0


def test_explicit_rows_stability_radius_matches_the_rk_polynomial():
    # ROS2's explicit rows are Heun's method: R(z) = 1 + z + z²/2, |R(−x)| ≤ 1 up to x = 2
    assert integrators.explicit_stability_radius("ros2") == pytest.approx(2.0, abs=2e-3)
    assert 1.5 < integrators.explicit_stability_radius("ros34pw2") < 3.0
    assert integrators.rosw_substeps(0.002, 25.0) == 1
    assert integrators.rosw_substeps(0.002, 5000.0) > 1


# ---- the coupled model -----------------------------------------------------------------------


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_rosw_matches_small_step_rk4_at_the_10_hz_outputs(schedule, scenario):
    sim = _sim(SCENARIOS[scenario])
    ref, _ = _run(sim, schedule, method="rk4", n_sub=8)
    rec, mp = _run(sim, schedule, method="rosw")
    assert int(mp.opts[state.LO_N_SUB]) == 1  # one Rosenbrock-W step per 2 ms: 4 rotor calls
    for group, cols in GROUPS.items():
        assert _rel_err(rec, ref, cols) < 2.5e-3, group  # measured ≤ 1.5e-3


@pytest.mark.parametrize("scenario", ["rotor1_fault_50", "vertical_gust_10"])
def test_half_step_changes_root_strain_by_less_than_one_percent(schedule, scenario):
    over = SCENARIOS[scenario]
    rec2, _ = _run(_sim(over), schedule, method="rosw")
    rec1, _ = _run(_sim(over + ["sim.integrator.dt=0.001"]), schedule, method="rosw")
    cols = [c for c in COLS if c.startswith("strain_out_")]
    assert _rel_err(rec1, rec2, cols) < 0.01


def _linear_amplification(A, W, h, rw):
    """One-step matrix of the Rosenbrock-W method on y' = A y with the stage matrix W."""
    s, g, a, C, m = _unpack(rw)
    n = A.shape[0]
    Minv = np.linalg.inv(np.eye(n) / (h * g) - W)
    U = []
    for i in range(s):
        Y = np.eye(n) + sum(a[i, j] * U[j] for j in range(i))
        U.append(Minv @ (A @ Y + sum(C[i, j] / h * U[j] for j in range(i))))
    return np.eye(n) + sum(m[j] * U[j] for j in range(s))


def _vehicle_linearisation(mp, omega, v_body):
    """Jacobian A of the 96-state vehicle RHS and the block-diagonal inflow W at a state with all
    rotors at ``omega`` (rad/s, commanded too), the inflow at its steady state for the hub
    velocities of body velocity ``v_body`` (no rotation), in still air."""
    n_x = mp.n_x
    n_rk = I_IN + 6 * n_x
    y = np.zeros(n_rk)
    y[state.I_OMEGA:I_IN] = omega
    y[6:9] = v_body
    for i in range(6):
        y[I_IN + i * n_x:I_IN + (i + 1) * n_x] = rotor.steady_inflow(
            omega, mp.spin[i], np.asarray(v_body, float), mp.rp, mp.tab)
    om_cmd = np.full(6, float(omega))
    A, J6 = dynamics.vehicle_jacobian(y, om_cmd, mp.gust, mp.ap, mp.hubs, mp.spin, mp.rp, mp.tab,
                                   n_x, want_inflow_jac=True)
    W = np.zeros((n_rk, n_rk))
    for i in range(6):
        o = I_IN + i * n_x
        W[o:o + n_x, o:o + n_x] = J6[i]
    return A, W


def _rk4_amplification(A, h):
    Z = h * A
    n = A.shape[0]
    return np.eye(n) + Z + Z @ Z / 2 + Z @ Z @ Z / 6 + Z @ Z @ Z @ Z / 24


@pytest.mark.parametrize("case", ["omega_max_hover", "vertical_gust_10"])
def test_rosw_step_is_stable_where_explicit_rk4_is_not(schedule, case):
    sim = _sim(["sim.duration=0.1"])
    mp = pack.pack_model(sim, "stiff", schedule=schedule)
    omega = sim.rotor.omega_max
    v_body = (0.0, 0.0, 0.0) if case == "omega_max_hover" else (6.0, 0.0, 10.0)  # 10 m/s up-gust
    A, W = _vehicle_linearisation(mp, omega, v_body)
    lam = np.linalg.eigvals(A)
    assert np.max(np.abs(lam)) * mp.dt > 2.785  # beyond RK4's real-axis limit at dt = 2 ms
    assert np.max(np.abs(np.linalg.eigvals(_rk4_amplification(A, mp.dt)))) > 1.5
    # the open-loop airframe has slowly divergent modes (Re λ ≈ 1 1/s): the step may grow by
    # the exact factor exp(dt·max Re λ) but no more
    exact = math.exp(mp.dt * max(float(np.max(lam.real)), 0.0))
    rho = np.max(np.abs(np.linalg.eigvals(_linear_amplification(A, W, mp.dt, mp.rw))))
    assert rho < exact + 1e-5
    # a Jacobian lagged to the refresh limits (5 % slower rotor, 1 m/s other airspeed) stays stable
    _, W_lag = _vehicle_linearisation(mp, (1 - integrators.JAC_OMEGA_TOL) * omega,
                                      (v_body[0], v_body[1], v_body[2] - integrators.JAC_VHUB_TOL))
    rho_lag = np.max(np.abs(np.linalg.eigvals(_linear_amplification(A, W_lag, mp.dt, mp.rw))))
    assert rho_lag < exact + 1e-5


def test_run_from_omega_max_matches_reference(schedule):
    # every rotor starts at omega_max (its steady inflow, |λ|dt ≈ 5.5): the motors spin down to
    # the controller's command over ~0.1 s through the stiffest inflow states of the envelope
    sim = _sim(["sim.duration=1"])
    packs = {}
    for key, kw in {"ref": dict(method="rk4", n_sub=8), "rosw": dict(method="rosw")}.items():
        mp = pack.pack_model(sim, "omega_max", schedule=schedule, **kw)
        y0 = mp.y0.copy()
        om = sim.rotor.omega_max
        y0[state.I_OMEGA:I_IN] = om
        v = y0[6:9]
        for i in range(6):
            o = I_IN + i * mp.n_x
            y0[o:o + mp.n_x] = rotor.steady_inflow(om, mp.spin[i], v, mp.rp, mp.tab)
        packs[key] = dataclasses.replace(mp, y0=y0)
    ref, _, st_ref = pack.run_pack(packs["ref"])
    rec, _, st = pack.run_pack(packs["rosw"])
    assert st_ref[0] == 0 and st[0] == 0
    assert np.all(np.isfinite(rec))
    for group, cols in GROUPS.items():
        assert _rel_err(rec, ref, cols) < 2.5e-3, group


def test_jacobian_refresh_triggers_follow_the_flow(schedule):
    # calm trim: only the periodic refresh; a fault or gust adds triggered refreshes
    calm = pack.pack_model(_sim(["sim.duration=2"]), "j", schedule=schedule, method="rosw")
    n_steps = int(calm.opts[state.LO_N_STEPS])
    n_calm = pack.run_pack_stats(calm)[3]
    assert n_calm == math.ceil(n_steps / integrators.N_JAC_DEFAULT)
    fault = pack.pack_model(_sim(["sim.duration=2", "sim/fault=rotor", "sim.fault.degradation=1.0",
                                   "sim.fault.onset=1.0"]), "j", schedule=schedule,
                             method="rosw")
    assert pack.run_pack_stats(fault)[3] > n_calm


def test_pack_rejects_unknown_method_and_refresh_period(schedule):
    sim = _sim(["sim.duration=0.1"])
    with pytest.raises(ValueError, match="sim.integrator.method"):
        pack.pack_model(sim, schedule=schedule, method="euler")
    with pytest.raises(ValueError, match="n_jac"):
        pack.pack_model(sim, schedule=schedule, n_jac=0)
    with pytest.raises(ValueError, match="Rosenbrock-W method"):
        integrators.rosw_tableau("ros99")


def test_rosw_run_is_deterministic(schedule):
    mp = pack.pack_model(_sim(SCENARIOS["severe_turbulence"][1:] + ["sim.duration=1"]), "det",
                          schedule=schedule, method="rosw")
    a = pack.run_pack(mp)[0]
    b = pack.run_pack(mp)[0]
    np.testing.assert_array_equal(a, b)


def test_inflow_jacobian_takes_the_secant_across_the_in_plane_wake_cusp():
    """At λ = λ_c + λ_m ≈ 0 the wake skew X = μ/(|λ| + V_T) has a cusp. A tiny central
    difference straddling it gave a Jacobian with eigenvalues up to +800 1/s at the state below
    (test-fault-r2-d100-v4.5-m2.5 at 14.69 s, rotor 4), and the Rosenbrock-W step diverged; the
    secant across the cusp is stable, like the exact one-sided Jacobians either side of it."""
    cfg = compose([])
    rp = rotor.pack_rotor_params(rotor.RotorParams.from_config(cfg.sim.rotor,
                                                               rho=cfg.sim.vehicle.rho))
    tab = rotor.build_rotor_tables(rp, inflow="peters_he", n_radial=8, n_azimuth=12,
                                   n_harmonics=3, max_power=4)
    n_x = rotor.n_inflow_states(tab)
    om, s = 522.1544505299647, -1.0
    v = np.array([10.70240685, 0.90048717, 4.67383216])
    x = np.array([2.698, -0.742, -0.637, 1.156, -1.356, -1.554, -0.556, -0.894, 2.191, 0.794,
                  0.835, 0.147, 0.15])

    def jac(x0):
        L, dx, J = np.zeros((1, 8)), np.zeros(n_x), np.zeros((1, n_x, n_x))
        rotor.rotors_step_jac(np.array([om]), np.array([s]), v[None].copy(), x0.copy(), rp, tab,
                              L, dx, J)
        return J[0]

    # move x_0 so that λ = 2e-7, the refresh state: a tiny central difference straddles the cusp
    OR = om * rp[rotor.RP_R]
    c0 = rotor._inflow.lam_m_coef_of(tab[int(tab[rotor._T_OFF_ITAB]):])  # λ_m = c0·x_0/(ΩR)
    fl = rotor.flow_state(om, s, v, x, rp, tab)
    x[0] += (2e-7 - fl["lambda_c"] - fl["lambda_m"]) * OR / c0
    fl = rotor.flow_state(om, s, v, x, rp, tab)
    assert abs(fl["lambda_c"] + fl["lambda_m"] - 2e-7) < 1e-9  # on the cusp
    assert np.linalg.eigvals(jac(x)).real.max() < 0.0
    # just outside the cusp the Jacobian is one-sided (exact) again, and stable on both sides
    hi, lo = x.copy(), x.copy()
    hi[0] += 1.5 * rotor.JAC_CUSP * OR / c0
    lo[0] -= 1.5 * rotor.JAC_CUSP * OR / c0
    for xs in (hi, lo):
        assert np.linalg.eigvals(jac(xs)).real.max() < 0.0


def test_in_plane_wake_cusp_scenario_runs_to_the_end(schedule):
    """The Table 1 scenario that diverged with the one-sided Jacobian (above) now finishes."""
    from hexfdi.scenarios import expand_grid

    sc = {s.id: s for s in expand_grid(compose(["grid=table1"]).grid)}
    sim = sim_params(compose(["grid=table1", *sc["test-fault-r2-d100-v4.5-m2.5"].overrides()]))
    rec, _ = _run(sim, None)
    assert np.isfinite(rec).all()


# ---- ROS3Pw (3 stages) ------------------------------------------------------------------------


@pytest.mark.parametrize("w_kind, order", [("exact", 3), ("zero", 2), ("arbitrary", 2)])
def test_ros3pw_is_order_3_with_the_exact_jacobian_and_order_2_for_any_w(w_kind, order):
    # α₃₂ = 0: with W ≠ J + O(h) the 3rd-order tree b·α·α·𝟙 = 1/6 is not met (order 2)
    rw = integrators.rosw_tableau("ros3pw")
    _, al, _, b = integrators.ROSW_METHODS["ros3pw"]
    al, b = np.array(al), np.array(b)
    c = al.sum(axis=1)
    assert b.sum() == pytest.approx(1.0, abs=1e-15)
    assert b @ c == pytest.approx(0.5, abs=1e-15)
    assert b @ c**2 == pytest.approx(1.0 / 3.0, abs=1e-15)
    assert b @ al @ c == 0.0
    f, jac, jac_w = _van_der_pol(w_kind)
    ref = _rosw_solve(f, jac, [2.0, 0.0], 1.0, 4096, integrators.rosw_tableau("ros34pw2"))
    errs = [np.max(np.abs(_rosw_solve(f, jac_w, [2.0, 0.0], 1.0, n, rw) - ref))
            for n in (20, 40, 80, 160)]
    p_obs = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(p_obs - order) < 0.3), (errs, p_obs)


def test_ros3pw_is_a_stable_with_a_lagged_jacobian_and_damps_the_stiff_inflow():
    R = _stability_function("ros3pw")

    zs = -np.logspace(-3, 4, 700)
    for rho in (0.7, 0.85, 1.0, 1.15, 2.0):
        assert max(abs(R(z, rho * z)) for z in zs) <= 1.0
    assert R(-1e9, -1e9) == pytest.approx(1.0 - math.sqrt(3.0), abs=1e-6)  # not L-stable
    # the fastest inflow mode at dt = 2 ms (|λ|h ≈ 5.4) is damped by 1/3 per step (ROS34PW2: 0.11)
    assert abs(R(-5.4, -5.4)) == pytest.approx(0.331, abs=1e-3)
    assert integrators.explicit_stability_radius("ros3pw") == pytest.approx(2.0, abs=2e-3)
    assert integrators.rosw_substeps(0.002, 25.0, "ros3pw") == 1


def test_rosw_tableau_option_lists_the_model_methods_and_is_read_by_pack(schedule):
    from hexfdi.config import ROSW_TABLEAUX, ConfigError

    assert sorted(ROSW_TABLEAUX) == sorted(integrators.ROSW_METHODS)
    with pytest.raises(ConfigError) as e:
        compose(["sim.integrator.rosw_tableau=ros99"])
    msg = str(e.value)
    assert "sim.integrator.rosw_tableau" in msg and "ros99" in msg
    assert all(name in msg for name in ROSW_TABLEAUX), msg
    for name, n_st in (("ros3pw", 3), ("ros34pw2", 4)):
        mp = pack.pack_model(_sim(["sim.duration=0.1", f"sim.integrator.rosw_tableau={name}"]),
                              schedule=schedule)
        assert int(mp.rw[integrators.RW_S]) == n_st
        assert pack.rhs_evaluations(mp) == int(mp.opts[state.LO_N_STEPS]) * n_st + 1


@pytest.mark.parametrize("scenario", ["severe_turbulence", "rotor1_fault_50"])
def test_ros3pw_matches_small_step_rk4_at_the_10_hz_outputs(schedule, scenario):
    sim = _sim(SCENARIOS[scenario])
    ref, _ = _run(sim, schedule, method="rk4", n_sub=8)
    rec, mp = _run(sim, schedule, method="rosw", tableau="ros3pw")
    assert int(mp.opts[state.LO_N_SUB]) == 1  # one 3-stage step per 2 ms
    for group, cols in GROUPS.items():
        # measured ≤ 3.1e-3 (body rates, severe turbulence); ROS34PW2 ≤ 1.5e-3
        assert _rel_err(rec, ref, cols) < 5e-3, group


# ---- the default numerics (sim/numerics=fast: ROS3Pw at 4 ms, 8 × 8 blade points, 250 Hz) -------

STRAIN_OUT = [c for c in COLS if c.startswith("strain_out_")]


@pytest.fixture(scope="module")
def default_schedule():
    return design_schedule(sim_params(compose([])))


@pytest.mark.parametrize("scenario", ["severe_turbulence", "rotor1_fault_50"])
def test_default_numerics_match_small_step_rk4_at_their_own_step_and_quadrature(
        default_schedule, scenario):
    # the integrator's error alone: RK4 at h = 0.25 ms with the same 8 × 8 quadrature and
    # controller rate
    sim = _sim(SCENARIOS[scenario], numerics=[])
    assert (sim.integrator.dt, sim.integrator.rosw_tableau, sim.rotor.n_azimuth) == \
        (0.004, "ros3pw", 8)
    ref, _ = _run(sim, default_schedule, method="rk4", n_sub=16)
    rec, mp = _run(sim, default_schedule, method="rosw")
    assert int(mp.opts[state.LO_N_SUB]) == 1  # one 3-stage step per 4 ms
    for group, cols in GROUPS.items():
        assert _rel_err(rec, ref, cols) < 1e-2, group  # measured ≤ 7.2e-3 (body rates)


@pytest.mark.parametrize("scenario", ["severe_turbulence", "rotor1_fault_50"])
def test_default_numerics_change_the_root_strain_by_less_than_the_gauge_noise(
        schedule, default_schedule, scenario):
    # issue 19's criterion, on the noise-free strain: against the reference numerics' RK4
    # (2 ms in 8 sub-steps, 8 × 12 points, 500 Hz) the rms change of each boom's 10 Hz
    # out-of-plane strain stays well below the gauge noise sigma_n (measured ≤ 0.16 sigma_n)
    sim = _sim(SCENARIOS[scenario], numerics=[])
    rec, _ = _run(sim, default_schedule, method="rosw")
    ref, _ = _run(_sim(SCENARIOS[scenario]), schedule, method="rk4", n_sub=8)
    idx = [COLS.index(c) for c in STRAIN_OUT]
    rms = np.sqrt(np.mean((rec[:, idx] - ref[:, idx]) ** 2, axis=0))
    assert rms.max() < 0.5 * sim.sensors.strain_noise, rms
