"""Flexible booms: Ritz modes vs closed forms, statics, exact propagation, strain and tip outputs."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numba import njit
from scipy.integrate import quad
from scipy.linalg import expm
from scipy.optimize import brentq

from hexfdi.config import ConfigError

sys.path.insert(0, str(Path(__file__).parent))
from _params import boom_params  # noqa: E402

from hexfdi.sim.boom import (  # noqa: E402
    MC_I0,
    MC_MASS,
    MC_OMEGA,
    BoomParams,
    boom_accel,
    boom_generalised_forces,
    boom_rhs,
    boom_step,
    ddphi,
    dphi,
    hub_reaction,
    initial_state,
    modal_table,
    n_boom_states,
    pack_boom,
    phi,
    ritz_matrices,
    ritz_modes,
    root_strain,
    static_modal_response,
    tip_kinematics,
    tip_specific_force,
)

N_BOOM_STATES = n_boom_states(6)  # the default hexacopter's six booms

G = 9.81
R_ARM = 0.3048
BETA = np.arange(6) * np.pi / 3.0  # β_i = (i−1)·60°


# ------------------------------------------------------------------------------------------------
# independent references
# ------------------------------------------------------------------------------------------------


def exact_cantilever_tip_mass_omegas(p: BoomParams, n: int) -> np.ndarray:
    """Roots of 1 + cosβ coshβ + μβ(cosβ sinhβ − sinβ coshβ) = 0, ω = β² sqrt(EI/(m′L⁴)).

    Euler–Bernoulli cantilever with a tip point mass (physics-reference §3.4; e.g. Blevins,
    Formulas for Natural Frequency and Mode Shape, Table 8-8). Divided by coshβ for conditioning.
    """
    mu = p.tip_mass / (p.mass_per_length * p.length)

    def f(b):
        return 1.0 / math.cosh(b) + math.cos(b) + mu * b * (math.cos(b) * math.tanh(b) - math.sin(b))

    grid = np.linspace(0.05, 20.0, 4000)
    vals = [f(b) for b in grid]
    roots = [brentq(f, grid[i], grid[i + 1]) for i in range(len(grid) - 1)
             if vals[i] * vals[i + 1] < 0.0]
    beta = np.array(roots[:n])
    return beta**2 * math.sqrt(p.EI / (p.mass_per_length * p.length**4))


def hover_loads(thrusts, reaction_torque=None) -> np.ndarray:
    loads = np.zeros((6, 8))
    loads[:, 2] = -np.asarray(thrusts)  # thrust up = −z body
    if reaction_torque is not None:
        loads[:, 5] = reaction_torque
    return loads


def static_strains(p: BoomParams, loads, f_cg, omega=(0.0, 0.0, 0.0), omega_dot=(0.0, 0.0, 0.0)):
    pk = pack_boom(p, 1e-3)
    Q = np.zeros(24)
    boom_generalised_forces(np.ascontiguousarray(loads, dtype=float), np.asarray(f_cg, float),
                            np.asarray(omega, float), np.asarray(omega_dot, float), pk.geom,
                            pk.modal, Q)
    x = initial_state(Q, pk.modal)
    eo, ei = np.zeros(6), np.zeros(6)
    root_strain(x, pk.modal, eo, ei)
    return x, eo, ei, pk


# ------------------------------------------------------------------------------------------------
# parameters
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("field,value", [
    ("EI", 0.0), ("EI", -179.0), ("length", 0.0), ("length", -0.1), ("density", 0.0),
    ("tip_mass", -0.01), ("outer", 0.0), ("inner", 0.0156), ("inner", 0.02),
    ("damping_ratio", 1.0), ("damping_ratio", -0.01), ("EI", float("nan")),
])
def test_bad_boom_parameter_names_the_field(field, value):
    with pytest.raises(ConfigError, match=rf"boom\.{field} = "):
        boom_params(**{field: value})


@given(st.floats(max_value=0.0, allow_nan=False))
def test_non_positive_EI_always_rejected(v):
    with pytest.raises(ConfigError, match=r"boom\.EI"):
        boom_params(EI=v)


def test_section_properties_match_table5():
    p = boom_params()
    assert p.mass_per_length == pytest.approx(0.2008, rel=1e-3)
    # EI = 179 N m² with I from the section implies E ≈ 70 GPa (aluminium): Table 5 is consistent
    assert p.EI / p.second_moment == pytest.approx(70.0e9, rel=0.01)


# ------------------------------------------------------------------------------------------------
# Ritz discretisation and modes
# ------------------------------------------------------------------------------------------------


def test_ritz_matrices_equal_quadrature_of_kinetic_and_strain_energy():
    p = boom_params(tip_rotary_inertia=1e-5)
    M, K = ritz_matrices(p)
    mL, L = p.mass_per_length * p.length, p.length
    pw = (2, 3)
    for i in range(2):
        for j in range(2):
            m_ij = mL * quad(lambda x, i=i, j=j: x ** pw[i] * x ** pw[j], 0, 1)[0]
            m_ij += p.tip_mass + p.tip_rotary_inertia * pw[i] * pw[j] / L**2
            k_ij = p.EI / L**3 * quad(
                lambda x, i=i, j=j: pw[i] * (pw[i] - 1) * x ** (pw[i] - 2)
                * pw[j] * (pw[j] - 1) * x ** (pw[j] - 2), 0, 1)[0]
            assert M[i, j] == pytest.approx(m_ij, rel=1e-12)
            assert K[i, j] == pytest.approx(k_ij, rel=1e-12)


@pytest.mark.parametrize("tip_mass", [0.0, 0.05, 0.075, 0.10])
def test_first_frequency_matches_closed_form_cantilever_with_tip_mass(tip_mass):
    p = boom_params(tip_mass=tip_mass)
    w_exact = exact_cantilever_tip_mass_omegas(p, 2)
    w_ritz = ritz_modes(p).omega
    assert w_ritz[0] == pytest.approx(w_exact[0], rel=0.01)
    assert w_ritz[0] >= w_exact[0] * (1 - 1e-9)  # Rayleigh–Ritz upper bound


def test_first_frequency_project_default_is_93_hz_and_lumped_formula_agrees():
    p = boom_params()
    f1 = ritz_modes(p).freq_hz[0]
    assert f1 == pytest.approx(93.2, abs=0.1)  # physics-reference §3.4 table
    k = 3 * p.EI / p.length**3
    w_lumped = math.sqrt(k / (p.tip_mass + 33 / 140 * p.mass_per_length * p.length))
    assert 2 * math.pi * f1 == pytest.approx(w_lumped, rel=2e-3)


@pytest.mark.parametrize("tip_mass", [0.05, 0.075, 0.10])
def test_second_frequency_is_an_upper_bound_within_stated_tolerance(tip_mass):
    # Stated tolerance: the 2-term Ritz f₂ is an upper bound, at most 40 % high for M_t ≥ 0.05 kg
    # (34 % at the default 0.075 kg); it only shapes the sub-ms strain response.
    p = boom_params(tip_mass=tip_mass)
    w2_exact = exact_cantilever_tip_mass_omegas(p, 2)[1]
    w2 = ritz_modes(p).omega[1]
    assert w2_exact < w2 < 1.40 * w2_exact


def test_second_ritz_mode_lies_near_1500_hz():
    assert ritz_modes(boom_params()).freq_hz[1] == pytest.approx(1492.0, rel=0.01)


@pytest.mark.parametrize("tip_mass,jt", [(0.0, 0.0), (0.075, 0.0), (0.10, 2e-5)])
def test_ritz_modes_orthogonal_to_machine_precision(tip_mass, jt):
    m = ritz_modes(boom_params(tip_mass=tip_mass, tip_rotary_inertia=jt))
    for A in (m.M_modal, m.K_modal):
        off = abs(A[0, 1]) + abs(A[1, 0])
        assert off / np.max(np.abs(np.diag(A))) < 1e-12
    assert np.allclose(np.diag(m.K_modal), m.modal_mass * m.omega**2, rtol=1e-12)


def test_mode_shapes_satisfy_clamped_root_and_unit_tip():
    V = ritz_modes(boom_params()).coeffs
    assert np.allclose(phi(V, 0.0), 0.0) and np.allclose(dphi(V, 0.0), 0.0)
    assert np.allclose(phi(V, 1.0), 1.0, atol=1e-14)
    # physics-reference §3.4: φ₁ = 1.517ξ² − 0.517ξ³, φ₁″(0) = 3.03
    assert V[:, 0] == pytest.approx([1.517, -0.517], abs=1e-3)
    assert ddphi(V, 0.0)[0] == pytest.approx(3.034, abs=1e-3)


# ------------------------------------------------------------------------------------------------
# statics: closed forms
# ------------------------------------------------------------------------------------------------


def test_static_tip_force_gives_cantilever_deflection_and_root_strain():
    p = boom_params()
    F = 4.0  # N, down (+z) on every tip
    x, eo, _, pk = static_strains(p, hover_loads(-F * np.ones(6)), np.zeros(3))
    w_tip = x.reshape(6, 8)[:, 0] + x.reshape(6, 8)[:, 1]
    assert np.allclose(w_tip, F * p.length**3 / (3 * p.EI), rtol=0.01)
    assert np.allclose(eo, F * p.length * (p.outer / 2) / p.EI, rtol=0.01)


def test_static_tip_force_is_reached_by_the_discrete_propagation():
    p = boom_params(damping_ratio=0.05)
    pk = pack_boom(p, 2e-3)
    Q = np.zeros(24)
    boom_generalised_forces(hover_loads(-4.0 * np.ones(6)), np.zeros(3), np.zeros(3),
                            np.zeros(3), pk.geom, pk.modal, Q)
    x = np.zeros(N_BOOM_STATES)
    for _ in range(1000):  # 2 s ≫ 1/(ζω₁) = 34 ms
        boom_step(x, Q, pk.Phi, pk.Gam, x)
    eo, ei = np.zeros(6), np.zeros(6)
    root_strain(x, pk.modal, eo, ei)
    assert np.allclose(eo, 4.0 * p.length * (p.outer / 2) / p.EI, rtol=1e-9)


def test_healthy_hover_root_strain_is_minus_T_L_a_over_2EI_without_weight():
    p = boom_params()
    T = np.array([4.9, 5.1, 4.7, 5.3, 4.95, 5.05])  # N per rotor
    _, eo, ei, _ = static_strains(p, hover_loads(T), np.zeros(3))  # boom and tip weight off
    assert np.allclose(eo, -T * p.length * (p.outer / 2) / p.EI, rtol=0.01)
    assert np.all(eo < 0) and np.allclose(ei, 0.0, atol=1e-15)
    # more thrust ⇒ more negative strain (paper §II, Fig. 5 convention)
    assert np.array_equal(np.argsort(eo), np.argsort(-T))


@pytest.mark.parametrize("mass,table_ue", [(2.0, 26.0), (3.0, 45.0), (4.0, 63.0)])
def test_hover_strain_net_of_weight_matches_reference_table(mass, table_ue):
    p = boom_params()
    T = mass * G / 6
    _, eo, _, _ = static_strains(p, hover_loads(T * np.ones(6)), np.array([0.0, 0.0, -G]))
    # exact Euler–Bernoulli root moment: (−T + M_t g) L + m′ g L²/2 (weight is +z)
    q = p.mass_per_length * G
    exact = ((-T + p.tip_mass * G) * p.length + q * p.length**2 / 2) * (p.outer / 2) / p.EI
    # Ritz (ξ², ξ³) root curvature of a uniform load is 5/12 qL²/EI instead of 1/2 (documented)
    ritz = ((-T + p.tip_mass * G) * p.length + 5 / 12 * q * p.length**2) * (p.outer / 2) / p.EI
    assert np.allclose(eo, ritz, rtol=1e-9)
    assert np.allclose(eo, exact, atol=0.5e-6)  # the documented −0.49 µε Ritz offset
    assert np.allclose(-eo * 1e6, table_ue, atol=1.0)  # table is rounded to 1 µε


def test_in_plane_strain_from_tip_torque_and_tip_force():
    p = boom_params()
    s = np.array([1, -1, 1, -1, 1, -1.0])
    Qr = 0.08  # N m, rotor torque; reaction on the boom s_i Q_i about body z
    _, eo, ei, _ = static_strains(p, hover_loads(np.zeros(6), s * Qr), np.zeros(3))
    # pure tip moment: root moment = tip moment, ε = M (b/2)/EI (exact: v = Mx²/2EI ∈ span)
    assert np.allclose(ei, s * Qr * (p.outer / 2) / p.EI, rtol=1e-9)
    assert np.allclose(eo, 0.0, atol=1e-15)
    # in-plane tip force F along e_v: root moment F L
    F = 0.3
    loads = np.zeros((6, 8))
    loads[:, 0] = -np.sin(BETA) * F
    loads[:, 1] = np.cos(BETA) * F
    _, _, ei, _ = static_strains(p, loads, np.zeros(3))
    assert np.allclose(ei, F * p.length * (p.outer / 2) / p.EI, rtol=1e-9)


def test_out_of_plane_tip_moment_bends_like_a_pure_moment():
    p = boom_params()
    Mb = 0.05  # N m about +e_v: rotates the tip section by −w′, i.e. bends the tip up
    loads = np.zeros((6, 8))
    loads[:, 3] = -np.sin(BETA) * Mb
    loads[:, 4] = np.cos(BETA) * Mb
    _, eo, _, _ = static_strains(p, loads, np.zeros(3))
    assert np.allclose(eo, -Mb * (p.outer / 2) / p.EI, rtol=1e-9)


def test_steady_yaw_rate_loads_booms_in_plane_only_via_tip_moment_not_force():
    # centrifugal load is axial (along e1): no bending, no strain
    p = boom_params()
    _, eo, ei, _ = static_strains(p, np.zeros((6, 8)), np.zeros(3), omega=np.array([0, 0, 3.0]))
    assert np.allclose(eo, 0.0, atol=1e-15) and np.allclose(ei, 0.0, atol=1e-15)


def test_yaw_acceleration_bends_booms_in_plane_with_the_closed_form():
    # ṙ = α: distributed load −m′ α (r_root + x) along e_v, tip load −M_t α R_arm
    p = boom_params()
    alpha = 20.0
    _, _, ei, _ = static_strains(p, np.zeros((6, 8)), np.zeros(3),
                                 omega_dot=np.array([0, 0, alpha]))
    L, mp = p.length, p.mass_per_length
    F_tip = -p.tip_mass * alpha * (p.r_root + L)
    # Ritz static root moment for a linear load q(ξ) = q0 + q1 ξ: solve K c = Q in the basis
    _, K = ritz_matrices(p)
    q0, q1 = -mp * alpha * p.r_root, -mp * alpha * L
    Qp = np.array([L * (q0 / 3 + q1 / 4) + F_tip, L * (q0 / 4 + q1 / 5) + F_tip])
    c = np.linalg.solve(K, Qp)
    assert np.allclose(ei, 2 * c[0] / L**2 * (p.outer / 2), rtol=1e-9)
    # and within the Ritz distributed-load error of the exact root moment
    exact = (F_tip * L + q0 * L**2 / 2 + q1 * L**2 / 3) * (p.outer / 2) / p.EI
    assert np.allclose(ei, exact, rtol=0.05)


# ------------------------------------------------------------------------------------------------
# dynamics: exact propagation
# ------------------------------------------------------------------------------------------------


def test_free_decay_has_the_modal_frequency_and_damping():
    p = boom_params(damping_ratio=0.02)
    dt = 1e-4
    pk = pack_boom(p, dt)
    x = np.zeros(N_BOOM_STATES)
    x[0] = 1e-4  # boom 1, η_w1
    Q = np.zeros(24)
    n = 2000
    hist = np.empty(n)
    for i in range(n):
        hist[i] = x[0]
        boom_step(x, Q, pk.Phi, pk.Gam, x)
    peaks = [i for i in range(1, n - 1) if hist[i - 1] < hist[i] >= hist[i + 1]]
    period = np.mean(np.diff(peaks)) * dt
    w1, z = pk.modal[0, MC_OMEGA], p.damping_ratio
    assert 2 * np.pi / period == pytest.approx(w1 * math.sqrt(1 - z * z), rel=2e-3)
    delta = np.log(hist[peaks[0]] / hist[peaks[5]]) / 5
    assert delta / math.sqrt(4 * np.pi**2 + delta**2) == pytest.approx(z, rel=1e-2)


def test_boom_step_in_place_equals_out_of_place():
    pk = pack_boom(boom_params(), 2e-3)
    rng = np.random.default_rng(1)
    x = rng.normal(size=N_BOOM_STATES) * 1e-5
    Q = rng.normal(size=24)
    out = np.empty_like(x)
    boom_step(x, Q, pk.Phi, pk.Gam, out)
    boom_step(x, Q, pk.Phi, pk.Gam, x)
    assert np.array_equal(out, x)


def test_rhs_and_accel_agree_with_the_modal_equations():
    pk = pack_boom(boom_params(), 2e-3)
    rng = np.random.default_rng(2)
    x = rng.normal(size=N_BOOM_STATES) * 1e-5
    Q = rng.normal(size=24)
    dx, a = np.zeros(48), np.zeros(24)
    boom_rhs(x, Q, pk.modal, dx)
    boom_accel(x, Q, pk.modal, a)
    xs = x.reshape(6, 8)
    assert np.array_equal(dx.reshape(6, 8)[:, :4], xs[:, 4:])
    assert np.array_equal(dx.reshape(6, 8)[:, 4:], a.reshape(6, 4))
    m, w = pk.modal[:, MC_MASS], pk.modal[:, MC_OMEGA]
    ref = Q.reshape(6, 4) / m - 2 * 0.02 * w * xs[:, 4:] - w**2 * xs[:, :4]
    assert np.allclose(a.reshape(6, 4), ref, rtol=1e-13)


@njit
def _rk4_physical(q0, Minv, C, K, Qseq, dt, n_sub):
    """RK4 on the *physical* (ξ², ξ³) Ritz equations M q̈ + C q̇ + K q = Q, all booms/dirs.

    q0 (nb, 4): per boom-direction [q1 q2 q̇1 q̇2]; Qseq (steps, nb, 2) held per big step.
    """
    nb = q0.shape[0]
    h = dt / n_sub
    q = q0.copy()
    out = np.zeros((Qseq.shape[0] + 1, nb, 4))
    out[0] = q
    k1 = np.zeros(4)
    k2 = np.zeros(4)
    k3 = np.zeros(4)
    k4 = np.zeros(4)
    tmp = np.zeros(4)

    def f(s, Qv, o):
        o[0] = s[2]
        o[1] = s[3]
        r0 = Qv[0] - C[0, 0] * s[2] - C[0, 1] * s[3] - K[0, 0] * s[0] - K[0, 1] * s[1]
        r1 = Qv[1] - C[1, 0] * s[2] - C[1, 1] * s[3] - K[1, 0] * s[0] - K[1, 1] * s[1]
        o[2] = Minv[0, 0] * r0 + Minv[0, 1] * r1
        o[3] = Minv[1, 0] * r0 + Minv[1, 1] * r1

    for j in range(Qseq.shape[0]):
        for b in range(nb):
            s = q[b]
            Qv = Qseq[j, b]
            for _ in range(n_sub):
                f(s, Qv, k1)
                for i in range(4):
                    tmp[i] = s[i] + 0.5 * h * k1[i]
                f(tmp, Qv, k2)
                for i in range(4):
                    tmp[i] = s[i] + 0.5 * h * k2[i]
                f(tmp, Qv, k3)
                for i in range(4):
                    tmp[i] = s[i] + h * k3[i]
                f(tmp, Qv, k4)
                for i in range(4):
                    s[i] += h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i])
            out[j + 1, b] = s
    return out


def _physical_loads(p, loads, f_cg, omega, omega_dot):
    """Generalised forces on the basis (ξ², ξ³) per boom and direction, computed from scratch."""
    L, mL, Mt = p.length, p.mass_per_length * p.length, p.tip_mass
    out = np.zeros((6, 2, 2))
    for b in range(6):
        c, s = np.cos(BETA[b]), np.sin(BETA[b])
        e1, e2, e3 = np.array([c, s, 0]), np.array([-s, c, 0]), np.array([0, 0, 1.0])
        r_root = np.array([p.r_root * c, p.r_root * s, -p.plane_offset])

        def acc(r):
            return f_cg + np.cross(omega_dot, r) + np.cross(omega, np.cross(omega, r))

        A0 = acc(r_root)
        A1 = acc(r_root + L * e1) - A0  # the base field is affine in ξ
        F, Mo = loads[b, :3], loads[b, 3:6] - p.tip_rotary_inertia * omega_dot
        for d, (n, mvec) in enumerate(((e3, -e2), (e2, e3))):
            for j, pw in enumerate((2, 3)):
                out[b, d, j] = (F @ n + pw / L * (Mo @ mvec)
                                - mL * (A0 @ n / (pw + 1) + A1 @ n / (pw + 2))
                                - Mt * ((A0 + A1) @ n))
    return out


def test_exact_propagation_matches_tiny_step_rk4_for_forced_base_excited_booms():
    p = boom_params(tip_rotary_inertia=1e-5)
    dt, n_steps = 2e-3, 100  # 0.2 s
    pk = pack_boom(p, dt)
    modes = ritz_modes(p)
    rng = np.random.default_rng(7)
    Qmodal = np.zeros((n_steps, 24))
    Qphys = np.zeros((n_steps, 12, 2))
    for j in range(n_steps):
        loads = np.zeros((6, 8))
        loads[:, :3] = rng.normal(0, 0.5, (6, 3)) + [0, 0, -5.0]
        loads[:, 3:6] = rng.normal(0, 0.03, (6, 3))
        f_cg = np.array([0, 0, -G]) + rng.normal(0, 2.0, 3)
        om, omd = rng.normal(0, 1.0, 3), rng.normal(0, 10.0, 3)
        boom_generalised_forces(loads, f_cg, om, omd, pk.geom, pk.modal, Qmodal[j])
        Qphys[j] = _physical_loads(p, loads, f_cg, om, omd).reshape(12, 2)
    V = modes.coeffs
    Vinv = np.linalg.inv(V)
    C = Vinv.T @ modes.C_modal @ Vinv  # physical damping that is diag(2ζωm) in modal coords
    x = np.zeros(N_BOOM_STATES)
    hist = np.zeros((n_steps + 1, 6, 8))
    for j in range(n_steps):
        boom_step(x, Qmodal[j], pk.Phi, pk.Gam, x)
        hist[j + 1] = x.reshape(6, 8)
    ref = _rk4_physical(np.zeros((12, 4)), np.linalg.inv(modes.M), C, modes.K, Qphys, dt, 1000)
    # modal → physical: q = V η per boom and direction
    eta = hist[:, :, :4].reshape(n_steps + 1, 6, 2, 2)
    etad = hist[:, :, 4:].reshape(n_steps + 1, 6, 2, 2)
    q = np.einsum("ij,tbdj->tbdi", V, eta).reshape(n_steps + 1, 12, 2)
    qd = np.einsum("ij,tbdj->tbdi", V, etad).reshape(n_steps + 1, 12, 2)
    for got, want in ((q, ref[:, :, :2]), (qd, ref[:, :, 2:])):
        # tip deflection / rate and root curvature (2 q1) per boom-direction
        tip_err = np.max(np.abs(got.sum(-1) - want.sum(-1))) / np.max(np.abs(want.sum(-1)))
        root_err = np.max(np.abs(got[..., 0] - want[..., 0])) / np.max(np.abs(want[..., 0]))
        assert tip_err < 1e-6 and root_err < 1e-6, (tip_err, root_err)


def _smooth_history(t, rng_phases):
    """Loads and base motion with content 0.5–5 Hz (turbulence-like), hover mean thrust 5 N."""
    freqs = np.array([0.5, 1.3, 2.9, 5.0])
    s = np.sin(2 * np.pi * freqs * t + rng_phases[:4]).sum() / 4
    c = np.cos(2 * np.pi * freqs * t + rng_phases[4:8]).sum() / 4
    loads = np.zeros((6, 8))
    loads[:, 2] = -5.0 * (1 + 0.2 * s * np.cos(BETA + c))
    loads[:, 0] = 0.3 * c
    loads[:, 5] = 0.08 * np.array([1, -1, 1, -1, 1, -1]) * (1 + 0.2 * c)
    f_cg = np.array([1.0 * s, 1.0 * c, -G * (1 + 0.2 * s)])
    om = np.array([0.5 * c, 0.5 * s, 0.3 * c])
    omd = np.array([15 * s, 15 * c, 5 * s])
    return loads, f_cg, om, omd


def _run_smooth(dt, T_end, phases, average=True):
    p = boom_params()
    pk = pack_boom(p, dt)
    n = round(T_end / dt)
    x = np.zeros(N_BOOM_STATES)
    Q = np.zeros(24)
    Qs = np.zeros((3, 24))
    eps = np.zeros((n + 1, 6))
    ei = np.zeros(6)
    for j in range(n):
        t = j * dt
        ts = (t, t + dt / 2, t + dt) if average else (t,)
        for i, tt in enumerate(ts):
            boom_generalised_forces(*_smooth_history(tt, phases), pk.geom, pk.modal, Qs[i])
        # Simpson mean of the loads over the step = the RK4-weighted mean of stage loads
        Q[:] = (Qs[0] + 4 * Qs[1] + Qs[2]) / 6 if average else Qs[0]
        if j == 0:
            x = initial_state(Q, pk.modal)
        boom_step(x, Q, pk.Phi, pk.Gam, x)
        root_strain(x, pk.modal, eps[j + 1], ei)
    return eps


@pytest.mark.parametrize("average", [True, False])
def test_half_step_run_changes_root_strain_by_less_than_one_percent(average):
    phases = np.random.default_rng(3).uniform(0, 2 * np.pi, 8)
    dt = 2e-3  # the reference numerics' step (sim/numerics=reference; the default is 4 ms)
    e1 = _run_smooth(dt, 1.0, phases, average)
    e2 = _run_smooth(dt / 2, 1.0, phases, average)[::2]
    diff = np.max(np.abs(e1[1:] - e2[1:])) / np.max(np.abs(e2))
    assert diff < 0.01, diff


# ------------------------------------------------------------------------------------------------
# outputs: tip kinematics, tip accelerometer, hub reaction
# ------------------------------------------------------------------------------------------------


def test_tip_accelerometer_reads_rigid_body_kinematics_at_the_tip():
    p = boom_params()
    pk = pack_boom(p, 2e-3)
    x = np.zeros(N_BOOM_STATES)
    etadd = np.zeros(24)
    r = 2.0  # rad/s steady yaw in level flight
    f_cg = np.array([0.0, 0.0, -G])
    out = np.zeros((6, 3))
    tip_specific_force(x, etadd, f_cg, np.array([0, 0, r]), np.zeros(3), pk.geom, pk.modal, out)
    # centripetal −r² R_arm e1 in the plane, −g along z
    ref = np.stack([-r * r * R_ARM * np.cos(BETA), -r * r * R_ARM * np.sin(BETA),
                    -G * np.ones(6)], axis=1)
    assert np.allclose(out, ref, rtol=1e-12, atol=1e-12)


def test_tip_accelerometer_includes_elastic_acceleration_from_finite_differences():
    p = boom_params()
    dt = 1e-5
    pk = pack_boom(p, dt)
    x = np.zeros(N_BOOM_STATES)
    x.reshape(6, 8)[:, 0] = 1e-4  # released from a deflection: free vibration
    Q = np.zeros(24)
    etadd = np.zeros(24)
    boom_accel(x, Q, pk.modal, etadd)
    out = np.zeros((6, 3))
    tip_specific_force(x, etadd, np.zeros(3), np.zeros(3), np.zeros(3), pk.geom, pk.modal, out)
    disp = np.zeros((3, 6, 3))
    vel = np.zeros((6, 3))
    xm = x.copy()
    # central difference of the tip displacement around x (one step back, one forward)
    back = np.zeros(N_BOOM_STATES)
    for b in range(6):
        for k in range(4):
            w, z = pk.modal[k, MC_OMEGA], 0.02
            A = np.array([[0, 1], [-w * w, -2 * z * w]])
            s = expm(-A * dt) @ np.array([xm[8 * b + k], xm[8 * b + 4 + k]])
            back[8 * b + k], back[8 * b + 4 + k] = s
    fwd = np.zeros(N_BOOM_STATES)
    boom_step(xm, Q, pk.Phi, pk.Gam, fwd)
    for i, s in enumerate((back, xm, fwd)):
        tip_kinematics(s, pk.geom, pk.modal, disp[i], vel)
    fd = (disp[2] - 2 * disp[1] + disp[0]) / dt**2
    assert np.allclose(out, fd, rtol=1e-4, atol=1e-3)
    assert np.allclose(out[:, 2], -(pk.modal[0, MC_OMEGA] ** 2) * 1e-4, rtol=1e-12)


def test_static_state_has_no_elastic_hub_force_and_a_tiny_moment():
    p = boom_params()
    T = 3.0 * G / 6
    x, _, _, pk = static_strains(p, hover_loads(T * np.ones(6)), np.array([0, 0, -G]))
    etadd = np.zeros(24)
    Q = np.zeros(24)
    boom_generalised_forces(hover_loads(T * np.ones(6)), np.array([0, 0, -G]), np.zeros(3),
                            np.zeros(3), pk.geom, pk.modal, Q)
    boom_accel(x, Q, pk.modal, etadd)
    assert np.max(np.abs(etadd)) < 1e-9
    F, M = np.zeros(3), np.zeros(3)
    hub_reaction(x, etadd, hover_loads(T * np.ones(6)), np.array([0, 0, -G]), np.zeros(3),
                 np.zeros(3), pk.geom, pk.modal, F, M)
    assert np.max(np.abs(F)) < 1e-9
    # symmetric hover: the deflections' moment cancels over the six booms
    assert np.max(np.abs(M)) < 1e-12


def test_hub_reaction_elastic_force_balances_modal_momentum():
    # ΔF = −Σ∫dm ü: for an elastic acceleration alone, it equals −Σ_k I0_k η̈_k n_k
    p = boom_params(tip_mass=0.0)
    pk = pack_boom(p, 2e-3)
    x = np.zeros(N_BOOM_STATES)
    etadd = np.zeros(24)
    etadd[0] = 1.0  # boom 1, mode w1: ü(ξ) = φ₁(ξ) e3
    F, M = np.zeros(3), np.zeros(3)
    hub_reaction(x, etadd, np.zeros((6, 8)), np.zeros(3), np.zeros(3), np.zeros(3), pk.geom,
                 pk.modal, F, M)
    V = ritz_modes(p).coeffs[:, 0]
    mass_int = p.mass_per_length * p.length * quad(lambda s: phi(V, s), 0, 1)[0]
    assert F == pytest.approx([0, 0, -mass_int], rel=1e-12, abs=1e-15)
    # moment about the CG of −∫ φ₁ dm e3 at r = (r_root + ξL, 0, −d): M_y = +∫ x φ₁ dm
    mom = p.mass_per_length * p.length * quad(
        lambda s: (p.r_root + s * p.length) * phi(V, s), 0, 1)[0]
    assert M == pytest.approx([0, mom, 0], rel=1e-12, abs=1e-15)


def _hub_reaction_history(step_at=None, T_end=1.0, dt=2e-3):
    phases = np.random.default_rng(11).uniform(0, 2 * np.pi, 8)

    def hist(t):
        loads, f_cg, om, omd = _smooth_history(t, phases)
        if step_at is not None and t >= step_at:
            loads[0, 2] *= 0.5  # rotor 1 loses half its thrust within one step
        return loads, f_cg, om, omd

    pk = pack_boom(boom_params(), dt)
    x = None
    Qs, Q, etadd = np.zeros((3, 24)), np.zeros(24), np.zeros(24)
    F, M, F0, M0 = np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3)
    n = round(T_end / dt)
    out = np.zeros((n, 4, 3))
    T = np.zeros(n)
    for j in range(n):
        t = j * dt
        for i, tt in enumerate((t, t + dt / 2, t + dt)):
            boom_generalised_forces(*hist(tt), pk.geom, pk.modal, Qs[i])
        Q[:] = (Qs[0] + 4 * Qs[1] + Qs[2]) / 6
        if x is None:
            x = initial_state(Q, pk.modal)
        boom_step(x, Q, pk.Phi, pk.Gam, x)
        loads, f_cg, om, omd = hist(t + dt)
        boom_generalised_forces(loads, f_cg, om, omd, pk.geom, pk.modal, Q)
        boom_accel(x, Q, pk.modal, etadd)
        hub_reaction(x, etadd, loads, f_cg, om, omd, pk.geom, pk.modal, F, M)
        hub_reaction(x, np.zeros(24), loads, f_cg, om, omd, pk.geom, pk.modal, F0, M0)
        out[j] = F, M, F0, M0
        T[j] = -loads[:, 2].mean()
    return out, T.mean(), pk


def test_hub_reaction_correction_bound_under_smooth_loads():
    """Measured bound quoted in the boom.py docstring (two-way vs one-way coupling)."""
    out, T, _ = _hub_reaction_history()
    settled = out[150:]  # after 0.3 s the initialisation transient has decayed (1/ζω₁ = 85 ms)
    assert np.abs(settled[:, 0]).max() < 2e-3 * T
    assert np.abs(settled[:, 1]).max() < 2e-3 * T * R_ARM
    # the quasi-static part (deflected load positions and weight, no elastic inertia)
    assert np.abs(out[:, 2]).max() < 1e-12 and np.abs(out[:, 3]).max() < 2e-4 * T * R_ARM


def test_hub_reaction_rings_after_a_thrust_step_and_averages_out():
    out, T, pk = _hub_reaction_history(step_at=0.5)
    dT = 0.5 * 5.0  # ≈ half the mean thrust of rotor 1
    peak = np.abs(out[250:, 0, 2]).max()
    gain = pk.modal[0, MC_I0] / pk.modal[0, MC_MASS]  # elastic reaction per unit tip force step
    assert 0.5 * gain * dT < peak < 1.2 * gain * dT
    means = out[250:, 0].reshape(-1, 50, 3).mean(axis=1)  # 0.1 s means
    assert np.abs(means).max() < 0.02 * T


def test_static_response_helper_matches_modal_stiffness():
    modal = modal_table(boom_params())
    Q = np.arange(24.0)
    eta = static_modal_response(Q, modal)
    assert np.allclose(eta * modal[:, MC_MASS] * modal[:, MC_OMEGA] ** 2, Q.reshape(6, 4))


def test_from_config_uses_table5_values_and_the_vehicle_arm():
    from hexfdi.config import BoomConfig, VehicleConfig

    p = BoomParams.from_config(BoomConfig(), VehicleConfig())
    assert p.r_root == pytest.approx(0.3048 - 0.2617) and p.plane_offset == 0.03
    assert p == boom_params() and (p.length, p.EI, p.tip_mass) == (0.2617, 179.0, 0.075)


@pytest.mark.parametrize("dt", [1e-4, 2e-3, 1e-2])
def test_transition_is_stable_for_any_step(dt):
    pk = pack_boom(boom_params(), dt)
    for k in range(4):
        lam = np.abs(np.linalg.eigvals(pk.Phi[k]))
        z, w = pk.modal[k, 2], pk.modal[k, MC_OMEGA]
        assert np.allclose(lam, math.exp(-z * w * dt), rtol=1e-9)


def test_non_positive_step_is_rejected():
    with pytest.raises(ConfigError, match=r"integrator\.dt"):
        pack_boom(boom_params(), 0.0)
