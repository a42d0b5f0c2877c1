"""BET rotor + dynamic inflow against momentum theory, UIUC static data and physics-reference §2."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from hexfdi.sim import rotor as ro

sys.path.insert(0, str(Path(__file__).parent))
from _inflow_jacobian import central_difference_inflow_jacobian  # noqa: E402
from _params import rotor_params  # noqa: E402

RPM = 2.0 * math.pi / 60.0


@pytest.fixture(scope="module")
def rp():
    return ro.pack_rotor_params(rotor_params())


@pytest.fixture(scope="module")
def tab(rp):
    return ro.build_rotor_tables(rp)


@pytest.fixture(scope="module")
def hover_omegas(rp, tab):
    # per-rotor hover thrust for 2 / 3 / 4 kg (physics-reference §1.2 momentum check)
    return {T: ro.hover_omega_for_thrust(T, rp, tab) for T in (3.27, 4.91, 6.54)}


def _rk4(f, x, dt, n):
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def test_fast_atan2_matches_libm_in_all_quadrants():
    g = np.concatenate([-np.logspace(-6, 3, 60), [0.0], np.logspace(-6, 3, 60)])
    err = max(abs(ro.fast_atan2(y, x) - math.atan2(y, x)) for y in g for x in g)
    assert err < 2e-9


def test_hover_mean_inflow_matches_momentum_theory(rp, tab, hover_omegas):
    # disk-mean induced velocity vs √(T/2ρA) for the BET thrust (13-state truncation: 1.002)
    hp = ro.hover_performance(list(hover_omegas.values()), rp, tab)
    np.testing.assert_allclose(hp["v_mean"] / hp["v_h"], 1.0, atol=0.02)
    np.testing.assert_allclose(hp["T"], list(hover_omegas), rtol=1e-6)


def test_hover_speeds_for_2_3_4_kg_in_expected_range(hover_omegas):
    rpm = np.array(list(hover_omegas.values())) / RPM
    np.testing.assert_allclose(rpm, [4500.0, 5500.0, 6370.0], rtol=0.10)


def test_static_coefficients_match_uiuc_apc_10x47(rp, tab):
    # UIUC Propeller Data Site vol. 1 (Brandt & Selig, AIAA 2011-1255), APC SF 10x4.7 static:
    # CT = T/(ρn²D⁴) 0.11–0.13, CP 0.045–0.053 over 4000–6500 rpm; BET within ~15 %
    hp = ro.hover_performance(np.array([4000.0, 5000.0, 6500.0]) * RPM, rp, tab)
    assert np.all(np.abs(hp["CT_prop"] / 0.12 - 1.0) < 0.15)
    assert np.all(np.abs(hp["CP_prop"] / 0.049 - 1.0) < 0.15)
    assert np.all((hp["FM"] > 0.5) & (hp["FM"] < 0.85))


def test_load_projection_tau_10c_is_sqrt3_over_2_ct(rp, tab):
    R, rho = rp[ro.RP_R], rp[ro.RP_RHO]
    for om, v in [(600.0, (0.0, 0.0, 0.0)), (600.0, (8.0, -2.0, -0.5)), (450.0, (0.0, 0.0, 4.0))]:
        v = np.array(v)
        x = ro.steady_inflow(om, 1.0, v, rp, tab)
        loads, _ = ro.rotor_loads(om, 1.0, v, x, rp, tab)
        C_T = loads[6] / (rho * math.pi * R**2 * (om * R) ** 2)
        tau = ro.flow_state(om, 1.0, v, x, rp, tab)["tau"]
        assert tau[0] == pytest.approx(math.sqrt(3.0) / 2.0 * C_T, rel=1e-12)


def test_steady_inflow_zeroes_the_state_derivative(rp, tab):
    for om, v in [(640.0, (0.0, 0.0, 0.0)), (606.0, (7.99, 0.0, -0.32)), (500.0, (3.0, 4.0, 2.0))]:
        x = ro.steady_inflow(om, -1.0, np.array(v), rp, tab)
        _, dx = ro.rotor_loads(om, -1.0, np.array(v), x, rp, tab)
        # scale: Ω·ΩR, the derivative of a state of order ΩR over one radian of rotation
        assert np.max(np.abs(dx)) < 1e-7 * om * om * rp[ro.RP_R]


def _forward_flight(rp, tab, s):
    om = 5790.0 * RPM  # 4 kg, 8 m/s trim (physics-reference §1.2): 2.3° nose down
    th = math.radians(-2.3)
    v = np.array([8.0 * math.cos(th), 0.0, 8.0 * math.sin(th)])
    x = ro.steady_inflow(om, s, v, rp, tab)
    loads, _ = ro.rotor_loads(om, s, v, x, rp, tab)
    return loads, x


def test_forward_flight_hub_loads_match_reference_signs_and_size(rp, tab):
    # §2.1 check [D]: +0.086 N·m pitch (nose-up), −0.106 N·m roll (CCW), H ≈ 0.17 N
    loads, x = _forward_flight(rp, tab, 1.0)
    Fx, Fy, Fz, Mx, My, Mz, T, Q = loads
    assert 0.5 < My / 0.086 < 2.0
    assert 0.5 < Mx / -0.106 < 2.0
    assert 0.5 < -Fx / 0.17 < 2.0  # H points downstream (aft)
    assert T == pytest.approx(-Fz) and 5.5 < T < 7.5
    assert Mz == pytest.approx(Q) and Q > 0.0  # N = Σ s_i Q_i


def test_skewed_wake_puts_more_inflow_aft(rp, tab):
    _, x = _forward_flight(rp, tab, 1.0)
    r = np.array([0.5, 0.75, 0.9])
    aft = ro.induced_velocity(x, tab, r, 0.0)  # ψ_h = 0: blade over the tail (downstream)
    fwd = ro.induced_velocity(x, tab, r, math.pi)
    assert np.all(aft > fwd)


def test_clockwise_rotor_mirrors_lateral_loads(rp, tab):
    ccw, x_ccw = _forward_flight(rp, tab, 1.0)
    cw, x_cw = _forward_flight(rp, tab, -1.0)
    mirror = np.array([1, -1, 1, -1, 1, -1, 1, 1.0])
    np.testing.assert_allclose(cw, mirror * ccw, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(x_cw, x_ccw, rtol=1e-9, atol=1e-12)  # hub frame follows the spin


@pytest.mark.parametrize("s", [1.0, -1.0])
def test_loads_rotate_with_the_relative_wind(rp, tab, s):
    om = 600.0
    base = np.array([6.0, 0.0, -0.4])
    x0 = ro.steady_inflow(om, s, base, rp, tab)
    l0, _ = ro.rotor_loads(om, s, base, x0, rp, tab)
    for beta in (0.7, 2.0, -2.6):
        c, sn = math.cos(beta), math.sin(beta)
        v = np.array([c * base[0], sn * base[0], base[2]])
        x = ro.steady_inflow(om, s, v, rp, tab)
        loads, _ = ro.rotor_loads(om, s, v, x, rp, tab)
        rot = np.array([[c, -sn], [sn, c]])
        np.testing.assert_allclose(loads[:2], rot @ l0[:2], rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(loads[3:5], rot @ l0[3:5], rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(loads[[2, 5, 6, 7]], l0[[2, 5, 6, 7]], rtol=1e-8)


def test_stopped_rotor_gives_zero_loads_and_frozen_inflow(rp, tab):
    x = np.linspace(1.0, 2.0, ro.n_inflow_states(tab))
    loads, dx = ro.rotor_loads(0.0, 1.0, np.array([8.0, 0.0, 0.0]), x, rp, tab)
    assert np.all(loads == 0.0) and np.all(dx == 0.0)


def test_six_rotor_wrapper_equals_single_calls(rp, tab):
    n_x = ro.n_inflow_states(tab)
    rng = np.random.default_rng(3)
    om = np.array([600.0, 610.0, 0.0, 590.0, 620.0, 300.0])
    s = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    v = rng.normal(size=(6, 3)) * 3.0
    x = np.abs(rng.normal(size=6 * n_x))
    loads, dx = np.zeros((6, ro.N_LOADS)), np.zeros(6 * n_x)
    ro.rotors_step(om, s, v, x, rp, tab, loads, dx)
    for i in range(6):
        li, di = ro.rotor_loads(om[i], s[i], v[i], x[i * n_x:(i + 1) * n_x], rp, tab)
        np.testing.assert_array_equal(loads[i], li)
        np.testing.assert_array_equal(dx[i * n_x:(i + 1) * n_x], di)


def test_one_state_time_constant_matches_linearised_momentum_plus_bet(rp):
    # 1-state wake: K α' + V_T L⁻¹ α = ½τ with L = 3/4, τ = (√3/2) C_T, λ_m = √3 α.
    # Linearised in hover: T_c = K / (Ω [(4/3)·2V_T + (3/4)(−∂C_T/∂λ)]), ∂C_T/∂λ from BET by
    # a uniform axial-velocity perturbation at frozen inflow.
    tab1 = ro.build_rotor_tables(rp, n_harmonics=0, max_power=0)
    om, R, rho = 640.0, rp[ro.RP_R], rp[ro.RP_RHO]
    x = ro.steady_inflow(om, 1.0, np.zeros(3), rp, tab1)
    V_T = ro.flow_state(om, 1.0, np.zeros(3), x, rp, tab1)["V_T"]
    dv = 1e-3
    Tp = ro.rotor_loads(om, 1.0, np.array([0, 0, -dv]), x, rp, tab1)[0][6]
    Tm = ro.rotor_loads(om, 1.0, np.array([0, 0, dv]), x, rp, tab1)[0][6]
    dCT_dlam = (Tp - Tm) / (2 * dv / (om * R)) / (rho * math.pi * R**2 * (om * R) ** 2)
    K = 2.0 / math.pi
    Tc = K / (om * (4.0 / 3.0 * 2.0 * V_T - 0.75 * dCT_dlam))
    dt = Tc / 200.0
    f = lambda y: ro.rotor_loads(om, 1.0, np.zeros(3), y, rp, tab1)[1]  # noqa: E731
    x1 = _rk4(f, x * 0.99, dt, 200)  # small step: linear regime
    assert (x1[0] - x[0]) / (-0.01 * x[0]) == pytest.approx(math.exp(-1.0), rel=0.03)
    # order of magnitude of the simple estimate K/(2V_T)/Ω (which ignores L and BET feedback)
    assert 0.3 < Tc / (K / (2 * V_T) / om) < 1.0


def test_dynamic_inflow_settles_to_the_steady_solution(rp, tab, hover_omegas):
    om = hover_omegas[6.54]
    x_ss = ro.steady_inflow(om, 1.0, np.zeros(3), rp, tab)
    f = lambda y: ro.rotor_loads(om, 1.0, np.zeros(3), y, rp, tab)[1]  # noqa: E731
    x = _rk4(f, 0.7 * x_ss, 2e-4, 250)  # 50 ms ≫ the ~2–4 ms inflow time constants
    np.testing.assert_allclose(x, x_ss, atol=1e-4 * om * rp[ro.RP_R])


def test_pitt_peters_hover_agrees_with_peters_he(rp, tab):
    tab_pp = ro.build_rotor_tables(rp, inflow="pitt_peters")
    for om in (470.0, 640.0):
        hp = ro.hover_performance([om], rp, tab)
        pp = ro.hover_performance([om], rp, tab_pp)
        assert pp["v_mean"][0] == pytest.approx(hp["v_mean"][0], rel=0.03)
        assert pp["T"][0] == pytest.approx(hp["T"][0], rel=0.03)


@pytest.mark.parametrize("thrust", [3.27, 6.54])
def test_axial_sweep_through_vortex_ring_stays_bounded_and_continuous(rp, tab, hover_omegas,
                                                                      thrust):
    om = hover_omegas[thrust]
    v_h = math.sqrt(thrust / (2 * rp[ro.RP_RHO] * math.pi * rp[ro.RP_R] ** 2))
    vz = np.linspace(-15.0, 15.0, 61)  # climb (vz < 0, z down) … descent at 15 m/s
    T, vm, x = [], [], None
    for w in vz:
        v = np.array([0.0, 0.0, w])
        x = ro.steady_inflow(om, 1.0, v, rp, tab, x0=x)
        loads, _ = ro.rotor_loads(om, 1.0, v, x, rp, tab)
        T.append(loads[6])
        vm.append(ro.disk_mean_induced_velocity(x, tab))
    T, vm = np.array(T), np.array(vm)
    assert np.all(np.isfinite(T)) and np.all(np.isfinite(vm))
    assert np.max(np.abs(vm)) < 3.5 * v_h
    # continuity: no jump larger than a steep-but-smooth slope of 2 N per m/s
    assert np.max(np.abs(np.diff(T))) < 2.0 * (vz[1] - vz[0])
    # in climb thrust falls with climb rate (momentum theory)
    assert np.all(np.diff(T[vz <= 0]) > 0)


@pytest.mark.parametrize("vz", [-15.0, -5.0, 4.0, 7.0, 10.0, 15.0])
def test_vertical_gust_step_keeps_dynamic_inflow_bounded(rp, tab, hover_omegas, vz):
    om = hover_omegas[6.54]
    x = ro.steady_inflow(om, 1.0, np.zeros(3), rp, tab)
    v = np.array([0.5, 0.0, vz])
    f = lambda y: ro.rotor_loads(om, 1.0, v, y, rp, tab)[1]  # noqa: E731
    x_end = _rk4(f, x, 2.5e-4, 400)  # 0.1 s at a stable RK4 step
    x_ss = ro.steady_inflow(om, 1.0, v, rp, tab)
    assert np.all(np.isfinite(x_end))
    np.testing.assert_allclose(x_end, x_ss, atol=1e-3 * om * rp[ro.RP_R])


def test_rotor_params_reject_bad_values_naming_the_field():
    with pytest.raises(ValueError, match="sim.rotor.radius"):
        rotor_params(radius=-0.1)
    with pytest.raises(ValueError, match="sim.rotor.cl_max"):
        rotor_params(cl_max=0.0)


def test_rotor_params_from_config_take_the_config_values():
    from hexfdi.config import RotorConfig

    p = ro.RotorParams.from_config(RotorConfig(), rho=1.225)
    assert p == rotor_params() and (p.radius, p.n_blades, p.rho) == (0.127, 2, 1.225)


@pytest.mark.parametrize("inflow", ["peters_he", "pitt_peters"])
@pytest.mark.parametrize("om, s, v", [
    (640.0, 1.0, (0.0, 0.0, 0.0)),  # hover
    (606.0, -1.0, (7.99, 0.3, -0.32)),  # 8 m/s cruise, clockwise rotor
    (667.0, 1.0, (0.5, 0.0, 7.0)),  # 7 m/s descent: vortex-ring guard active
    (900.0, -1.0, (12.0, -3.0, -1.0)),  # near omega_max, fast edgewise flow
    (640.0, 1.0, (0.0, 0.0, -10.0)),  # 10 m/s climb
])
def test_analytic_inflow_jacobian_matches_central_differences(rp, inflow, om, s, v):
    tab = ro.build_rotor_tables(rp, inflow=inflow)
    n_x = ro.n_inflow_states(tab)
    v = np.array(v)
    # off the steady state (all harmonics excited) so no term vanishes by symmetry
    x = ro.steady_inflow(om, s, v, rp, tab) * (1.0 + 0.05 * np.sin(np.arange(n_x)))
    x[1:] += 0.01 * om * rp[ro.RP_R] * np.cos(np.arange(1, n_x))
    loads, dx, J = np.zeros((1, ro.N_LOADS)), np.zeros(n_x), np.zeros((1, n_x, n_x))
    ro.rotors_step_jac(np.array([om]), np.array([s]), v[None, :], x, rp, tab, loads, dx, J)
    l_ref, dx_ref = ro.rotor_loads(om, s, v, x, rp, tab)
    np.testing.assert_allclose(loads[0], l_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(dx, dx_ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(dx_ref)))
    J_fd = central_difference_inflow_jacobian(om, s, v, x, rp, tab)
    np.testing.assert_allclose(J[0], J_fd, atol=1e-7 * np.max(np.abs(J_fd)))


def test_inflow_jacobian_of_a_stopped_rotor_is_zero(rp, tab):
    n_x = ro.n_inflow_states(tab)
    J = np.ones((1, n_x, n_x))
    ro.rotors_step_jac(np.array([0.0]), np.array([1.0]), np.array([[5.0, 0.0, 0.0]]),
                       np.full(n_x, 0.5), rp, tab, np.zeros((1, ro.N_LOADS)), np.zeros(n_x), J)
    assert np.all(J == 0.0)


# ---- vectorised element sums (rotor._inflow_field / _load_projection) against the previous ------
# flat-index scalar loops of the kernel (kept here as the reference formulation)


def _flat_field_reference(tab, xw, lambda_c):
    n_x = int(tab[ro._T_NX])
    n_e = int(tab[ro._T_NR]) * int(tab[ro._T_NPSI])
    o = int(tab[ro._T_OFF_EPHI])
    lam = np.full(n_e, lambda_c)
    for k in range(n_x):
        for e in range(n_e):
            lam[e] += tab[o + k * n_e + e] * xw[k]
    return lam


def _flat_projection_reference(tab, dfz):
    n_x = int(tab[ro._T_NX])
    n_e = int(tab[ro._T_NR]) * int(tab[ro._T_NPSI])
    o = int(tab[ro._T_OFF_EPHI])
    out = np.zeros(n_x)
    for k in range(n_x):
        acc = 0.0
        for e in range(n_e):
            acc += tab[o + k * n_e + e] * dfz[e]
        out[k] = acc
    return out


@pytest.mark.parametrize("inflow, n_r, n_psi", [("peters_he", 8, 12), ("peters_he", 10, 16),
                                                ("pitt_peters", 8, 12)])
def test_vectorised_element_sums_equal_the_flat_scalar_loops(rp, inflow, n_r, n_psi):
    tab = ro.build_rotor_tables(rp, inflow=inflow, n_radial=n_r, n_azimuth=n_psi)
    n_x = ro.n_inflow_states(tab)
    rng = np.random.default_rng(7)
    for _ in range(5):
        xw = rng.normal(0.0, 0.05, n_x)
        lam_c = float(rng.normal(0.0, 0.02))
        lam = np.zeros(n_r * n_psi)
        ro._inflow_field(tab, xw, lam_c, lam)
        ref = _flat_field_reference(tab, xw, lam_c)
        assert np.max(np.abs(lam - ref)) <= 1e-12 * np.max(np.abs(ref))
        dfz = rng.normal(0.0, 1.0, n_r * n_psi)
        tau = np.zeros(n_x)
        ro._load_projection(tab, dfz, tau)
        ref = _flat_projection_reference(tab, dfz)
        assert np.max(np.abs(tau - ref)) <= 1e-12 * np.max(np.abs(ref))


@pytest.mark.parametrize("inflow, n_h, p_max", [("peters_he", 3, 4), ("pitt_peters", 3, 4),
                                                ("peters_he", 4, 6)])
def test_the_blocked_load_projection_is_bit_identical_to_the_flat_sums(rp, inflow, n_h, p_max):
    # 13, 3 and 24 states: one full block, a padded block, two blocks (rotor._PROJ_BLOCK)
    tab = ro.build_rotor_tables(rp, inflow=inflow, n_harmonics=n_h, max_power=p_max)
    n_x = ro.n_inflow_states(tab)
    rng = np.random.default_rng(11)
    for _ in range(5):
        dfz = rng.normal(0.0, 1.0, int(tab[ro._T_NR]) * int(tab[ro._T_NPSI]))
        tau = np.full(n_x, np.nan)
        ro._load_projection(tab, dfz, tau)
        assert tau.tobytes() == _flat_projection_reference(tab, dfz).tobytes()


def test_inflow_damping_equals_the_interpolated_inverse_gain_product():
    from hexfdi.sim import inflow as inf

    itab = inf.build_inflow_table(inf.make_inflow_model("peters_he", 3, 4))
    n_c, n_s = int(itab[inf._H_NC]), int(itab[inf._H_NS])
    vt = itab[int(itab[inf._H_OFF_VT]):int(itab[inf._H_OFF_VT]) + n_c + n_s] > 0.5
    rng = np.random.default_rng(3)
    Li, dLi = np.zeros(n_c * n_c + n_s * n_s), np.zeros(n_c * n_c + n_s * n_s)
    out = np.zeros(n_c + n_s)
    for X in (0.0, 0.137, 0.5, 0.93, 1.0):
        x = rng.normal(0.0, 0.05, n_c + n_s)
        V_T, V = 0.07, 0.09
        inf.inflow_damping(itab, X, V_T, V, x, out, np.zeros((2 * n_c, n_c)), np.zeros(n_c))
        inf.inverse_gain(itab, X, Li, dLi, False)
        ref = np.concatenate([Li[:n_c * n_c].reshape(n_c, n_c) @ x[:n_c],
                              Li[n_c * n_c:].reshape(n_s, n_s) @ x[n_c:]])
        ref *= np.where(vt, V_T, V)
        np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-14 * np.max(np.abs(ref)))
