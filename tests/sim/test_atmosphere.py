"""Dryden turbulence and 1-cosine gust (hexfdi.sim.atmosphere) against independent references.

References used here and *not* taken from the module under test: the transfer functions of
physics-reference §4.1 written out as |H(jω)|² (variances by quadrature, autocovariances by cosine
quadrature), scipy's tf2ss + matrix exponential (Van Loan), and the check numbers of §4.1.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numba import njit
from scipy import signal
from scipy.integrate import quad
from scipy.linalg import expm, solve_continuous_lyapunov, solve_discrete_lyapunov

sys.path.insert(0, str(Path(__file__).parent))
from _params import gust_params, turbulence_params  # noqa: E402

from hexfdi.sim.atmosphere import (  # noqa: E402
    N_NOISE,
    N_TURB_STATES,
    ConfigError,
    GustParams,
    TurbulenceParams,
    dryden_init,
    dryden_intensities,
    dryden_output,
    dryden_step,
    dryden_transition,
    gust_speed,
    gust_velocity_earth,
    hub_turbulence,
    pack_gust,
    pack_turbulence,
    scenario_seed_sequence,
    turbulence_noise,
)

CHANNELS = ("u", "v", "w", "p", "q", "r")
V0, DT0, T_REC = 6.0, 0.002, 600.0  # m/s, s, s (the verification setting of the issue)
B_HUB = 0.6096


# ---------------------------------------------------------------------------------------------
# independent references: the §4.1 spectra as written in the MIL-F-8785C forms
# ---------------------------------------------------------------------------------------------


def analytic_psd(params: TurbulenceParams, V: float):
    """|H(jω)|² for u v w p q r (one-sided in ω: ∫₀^∞ Φ dω = σ²), from §4.1 directly."""
    sc = dryden_intensities(params)
    b = params.wingspan
    Tu, Tv, Tw = sc.L_u / V, sc.L_v / V, sc.L_w / V
    Tp = Tq = 4.0 * b / (math.pi * V)
    Tr = 3.0 * b / (math.pi * V)

    def Hu2(w):
        return sc.sigma_u**2 * 2.0 * sc.L_u / (math.pi * V) / (1.0 + (Tu * w) ** 2)

    def Hv2(w):
        return (sc.sigma_v**2 * sc.L_v / (math.pi * V) * (1.0 + 3.0 * (Tv * w) ** 2)
                / (1.0 + (Tv * w) ** 2) ** 2)

    def Hw2(w):
        return (sc.sigma_w**2 * sc.L_w / (math.pi * V) * (1.0 + 3.0 * (Tw * w) ** 2)
                / (1.0 + (Tw * w) ** 2) ** 2)

    def Hp2(w):
        K2 = sc.sigma_w**2 * 0.8 / V * (math.pi / (4.0 * b)) ** (1.0 / 3.0) / sc.L_w ** (2 / 3)
        return K2 / (1.0 + (Tp * w) ** 2)

    def Hq2(w):
        return (w / V) ** 2 / (1.0 + (Tq * w) ** 2) * Hw2(w)

    def Hr2(w):
        return (w / V) ** 2 / (1.0 + (Tr * w) ** 2) * Hv2(w)

    return {"u": Hu2, "v": Hv2, "w": Hw2, "p": Hp2, "q": Hq2, "r": Hr2}


def analytic_variance(params, V):
    return {k: quad(f, 0.0, np.inf, limit=2000)[0] for k, f in analytic_psd(params, V).items()}


def analytic_autocov(params, V, tau):
    """R(τ) = ∫₀^∞ Φ(ω) cos(ωτ) dω (Wiener–Khinchin), by QUADPACK's Fourier integral."""
    out = {}
    for k, f in analytic_psd(params, V).items():
        if tau == 0.0:
            out[k] = quad(f, 0.0, np.inf, limit=2000)[0]
        else:
            out[k] = quad(f, 0.0, np.inf, weight="cos", wvar=tau, limlst=200)[0]
    return out


def variance_rel_se(params, V, T):
    """Standard error of the sample variance over T s: √((2/T)·π∫Φ²dω)/σ² (Parseval)."""
    out = {}
    for k, f in analytic_psd(params, V).items():
        var = quad(f, 0.0, np.inf, limit=2000)[0]
        i2 = quad(lambda w, f=f: f(w) ** 2, 0.0, np.inf, limit=2000)[0]
        out[k] = math.sqrt(2.0 / T * math.pi * i2) / var
    return out


def output_matrix(tp):
    """C with vel6 = C x (dryden_output is linear), by probing unit states."""
    C = np.zeros((6, N_TURB_STATES))
    e = np.zeros(N_TURB_STATES)
    y = np.empty(6)
    for j in range(N_TURB_STATES):
        e[:] = 0.0
        e[j] = 1.0
        dryden_output(e, tp, y)
        C[:, j] = y
    return C


@njit(cache=True)
def _record(tp, noise, V, dt, out):
    x = np.empty(8)
    v6 = np.empty(6)
    dryden_init(tp, noise[0], x)
    for k in range(noise.shape[0] - 1):
        dryden_step(x, V, dt, tp, noise[k + 1], x, v6)
        for j in range(6):
            out[k, j] = v6[j]


def record(params, V=V0, dt=DT0, T=T_REC, seed=7, scenario="dryden-test"):
    tp = pack_turbulence(params)
    n = int(round(T / dt))
    noise = turbulence_noise(seed, scenario, n)
    out = np.empty((n, 6))
    _record(tp, noise, V, dt, out)
    return out


@pytest.fixture(scope="module")
def rec_severe():
    return record(turbulence_params(level="severe"))


@pytest.fixture(scope="module")
def rec_override():
    return record(turbulence_params(level="severe", scale_length_override=0.6096))


# ---------------------------------------------------------------------------------------------
# intensities and scale lengths
# ---------------------------------------------------------------------------------------------


def test_intensities_reproduce_reference_numbers_at_5_m():
    sev = dryden_intensities(turbulence_params(level="severe"))
    assert sev.L_w == pytest.approx(5.0)
    assert sev.L_u == pytest.approx(36.6, abs=0.05) and sev.L_v == sev.L_u
    assert sev.sigma_w == pytest.approx(2.31, abs=0.006)
    assert sev.sigma_u == pytest.approx(4.49, abs=0.006) and sev.sigma_v == sev.sigma_u
    assert sev.sigma_u / sev.sigma_w == pytest.approx(1.941, abs=5e-4)
    assert sev.sigma_p == pytest.approx(1.8, abs=0.01)  # §4.1: σ_p ≈ 1.8 rad/s in severe
    light = dryden_intensities(turbulence_params(level="light"))
    assert light.sigma_w == pytest.approx(0.77, abs=0.003)
    assert light.sigma_u == pytest.approx(1.50, abs=0.005)
    mod = dryden_intensities(turbulence_params(level="moderate"))
    assert mod.sigma_w == pytest.approx(1.543, abs=0.001)
    assert dryden_intensities(turbulence_params(level="none")).sigma_w == 0.0


def test_w20_override_replaces_level_table_value():
    assert dryden_intensities(turbulence_params(level="light", w20_kt=45.0)).sigma_w == \
        pytest.approx(dryden_intensities(turbulence_params(level="severe")).sigma_w)


def test_scale_length_override_replaces_linear_scales_only():
    base = dryden_intensities(turbulence_params())
    ov = dryden_intensities(turbulence_params(scale_length_override=0.6096))
    assert (ov.L_u, ov.L_v, ov.L_w) == (0.6096, 0.6096, 0.6096)
    assert ov.sigma_u == base.sigma_u and ov.sigma_w == base.sigma_w


def test_levels_are_ordered_light_moderate_severe(rec_severe):
    sig = [dryden_intensities(turbulence_params(level=lv)) for lv in ("light", "moderate",
                                                                      "severe")]
    for name in ("sigma_u", "sigma_v", "sigma_w", "sigma_p"):
        vals = [getattr(s, name) for s in sig]
        assert vals[0] < vals[1] < vals[2]
    stds = [record(turbulence_params(level=lv), T=60.0).std(axis=0) for lv in ("light",
                                                                              "moderate")]
    stds.append(rec_severe[:30000].std(axis=0))
    assert np.all(stds[0] < stds[1]) and np.all(stds[1] < stds[2])


def test_no_turbulence_gives_exact_zeros():
    out = record(turbulence_params(level="none"), T=2.0)
    assert np.all(out == 0.0)


def test_angular_off_gives_zero_rates_and_same_linear_components():
    on = record(turbulence_params(angular=True), T=5.0)
    off = record(turbulence_params(angular=False), T=5.0)
    assert np.all(off[:, 3:] == 0.0)
    np.testing.assert_array_equal(on[:, :3], off[:, :3])


# ---------------------------------------------------------------------------------------------
# exactness of the discretisation (deterministic)
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("override", [None, 0.6096])
def test_stationary_covariance_matches_quadrature_of_analytic_psd(override):
    params = turbulence_params(scale_length_override=override)
    tp = pack_turbulence(params)
    C = output_matrix(tp)
    Phi, F = np.empty((8, 8)), np.empty((8, 8))
    dryden_transition(V0, DT0, tp, Phi, F)
    P = solve_discrete_lyapunov(Phi, F @ F.T)  # stationary covariance of the recursion
    var = np.diag(C @ P @ C.T)
    ref = analytic_variance(params, V0)
    for i, k in enumerate(CHANNELS):
        assert var[i] == pytest.approx(ref[k], rel=1e-7), k


@pytest.mark.parametrize("dt", [0.001, 0.002, 0.005, 0.1])
@pytest.mark.parametrize("V", [1.0, 6.0, 12.0])
def test_sampled_autocovariance_equals_continuous_at_any_step(dt, V):
    """Exact discretisation: R_k = C Φ^k P Cᵀ equals the continuous R(k·dt) for every dt."""
    params = turbulence_params()
    tp = pack_turbulence(params)
    C = output_matrix(tp)
    Phi, F = np.empty((8, 8)), np.empty((8, 8))
    dryden_transition(V, dt, tp, Phi, F)
    P = solve_discrete_lyapunov(Phi, F @ F.T)
    for k in (0, 1, 7):
        Rk = np.diag(C @ np.linalg.matrix_power(Phi, k) @ P @ C.T)
        ref = analytic_autocov(params, V, k * dt)
        for i, name in enumerate(CHANNELS):
            scale = analytic_variance(params, V)[name] if k else ref[name]
            assert Rk[i] == pytest.approx(ref[name], abs=1e-6 * scale), (name, k)


def test_transition_matches_van_loan_on_tf2ss_realisation():
    """Φ, Q_d of the (w, q) block vs scipy tf2ss + expm(Van Loan): same output statistics."""
    params = turbulence_params(scale_length_override=0.6096)  # near-coincident poles
    sc = dryden_intensities(params)
    V, dt = 6.0, 0.002
    Tw, Tq = sc.L_w / V, 4.0 * B_HUB / (math.pi * V)
    g = sc.sigma_w * math.sqrt(sc.L_w / (math.pi * V))
    den = np.polymul(np.polymul([Tw, 1.0], [Tw, 1.0]), [Tq, 1.0])
    num_w = np.polymul([g * math.sqrt(3.0) * Tw, g], [Tq, 1.0])
    num_q = -np.polymul([g * math.sqrt(3.0) * Tw, g], [1.0 / V, 0.0])  # "-q" variant
    A, B, Cw, _ = signal.tf2ss(num_w, den)
    _, _, Cq, _ = signal.tf2ss(num_q, den)
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:], M[n:, n:] = -A, math.pi * B @ B.T, A.T
    E = expm(M * dt)
    Phi_ref = E[n:, n:].T
    Qd_ref = Phi_ref @ E[:n, n:]
    P_ref = solve_continuous_lyapunov(A, -math.pi * B @ B.T)
    Cref = np.vstack([Cw, Cq])
    tp = pack_turbulence(params)
    C = output_matrix(tp)[[2, 4]]
    Phi, F = np.empty((8, 8)), np.empty((8, 8))
    dryden_transition(V, dt, tp, Phi, F)
    P = solve_discrete_lyapunov(Phi, F @ F.T)
    # one-step innovation covariance C Q_d Cᵀ and lagged covariances are realisation-invariant
    np.testing.assert_allclose(C @ (F @ F.T) @ C.T, Cref @ Qd_ref @ Cref.T, rtol=1e-7,
                               atol=1e-12)
    for k in (1, 5, 50):
        np.testing.assert_allclose(C @ np.linalg.matrix_power(Phi, k) @ P @ C.T,
                                   Cref @ np.linalg.matrix_power(Phi_ref, k) @ P_ref @ Cref.T,
                                   rtol=1e-7)


@pytest.mark.parametrize("override", [None, 0.6096, 3.0 * B_HUB / math.pi, 4.0 * B_HUB / math.pi])
def test_closed_form_transition_equals_matrix_exponential(override):
    """Closed-form Φ(s) vs scipy expm(A₁ s) over s = 1 µm … 30 m, incl. coincident poles
    (L_v = 3b/π or L_w = 4b/π, where partial fractions would divide by zero)."""
    from hexfdi.sim.atmosphere import I_G_V, I_G_W, I_L_V, I_L_W, I_LQ, I_LR, _block_matrices

    tp = pack_turbulence(turbulence_params(scale_length_override=override))
    Phi, F = np.empty((8, 8)), np.empty((8, 8))
    A_v, _ = _block_matrices(tp[I_L_V], tp[I_G_V], tp[I_LR])
    A_w, _ = _block_matrices(tp[I_L_W], tp[I_G_W], tp[I_LQ])
    for s in np.logspace(-6, 1.5, 23):
        dryden_transition(1.0, s, tp, Phi, F)  # V = 1 m/s: dt = s
        np.testing.assert_allclose(Phi[1:4, 1:4], expm(A_v * s), rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(Phi[4:7, 4:7], expm(A_w * s), rtol=1e-10, atol=1e-13)


def test_covariance_stays_stationary_while_airspeed_varies():
    tp = pack_turbulence(turbulence_params())
    Phi, F = np.empty((8, 8)), np.empty((8, 8))
    dryden_transition(6.0, DT0, tp, Phi, F)
    P0 = solve_discrete_lyapunov(Phi, F @ F.T)
    P = P0.copy()
    for V in np.random.default_rng(3).uniform(0.0, 15.0, 200):
        dryden_transition(V, DT0, tp, Phi, F)
        P = Phi @ P @ Phi.T + F @ F.T
    np.testing.assert_allclose(P, P0, rtol=1e-8, atol=1e-12 * np.abs(P0).max())


def test_tiny_steps_keep_a_valid_noise_factor():
    """Q_d is nearly rank one at s = V dt → 0; the pivoted factor must stay finite and exact."""
    tp = pack_turbulence(turbulence_params())
    Phi, F = np.empty((8, 8)), np.empty((8, 8))
    for dt in (1e-6, 1e-5, 1e-4):
        dryden_transition(1.0, dt, tp, Phi, F)
        assert np.all(np.isfinite(F))
        P = solve_discrete_lyapunov(Phi, F @ F.T)
        P_ref = solve_discrete_lyapunov(*_ref_transition(tp, 6.0, 0.002))
        np.testing.assert_allclose(np.diag(P)[[0, 1, 2, 4, 5, 7]],
                                   np.diag(P_ref)[[0, 1, 2, 4, 5, 7]], rtol=1e-5)


def _ref_transition(tp, V, dt):
    Phi, F = np.empty((8, 8)), np.empty((8, 8))
    dryden_transition(V, dt, tp, Phi, F)
    return Phi, F @ F.T


def test_airspeed_is_floored_at_min_airspeed():
    tp = pack_turbulence(turbulence_params(min_airspeed=1.0))
    a, b = (np.empty((8, 8)), np.empty((8, 8))), (np.empty((8, 8)), np.empty((8, 8)))
    dryden_transition(0.0, DT0, tp, *a)
    dryden_transition(1.0, DT0, tp, *b)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_initial_state_is_drawn_from_stationary_distribution():
    params = turbulence_params()
    tp = pack_turbulence(params)
    noise = turbulence_noise(11, "init", 40000 - 1)
    x = np.empty(8)
    y = np.empty((40000, 6))
    yi = np.empty(6)
    for i in range(40000):
        dryden_init(tp, noise[i], x)
        dryden_output(x, tp, yi)
        y[i] = yi
    ref = analytic_variance(params, V0)
    var = y.var(axis=0)
    for i, k in enumerate(CHANNELS):  # independent draws: SE of the variance = √(2/N) = 0.7 %
        assert var[i] / ref[k] == pytest.approx(1.0, abs=0.03), k


# ---------------------------------------------------------------------------------------------
# Monte Carlo: 600 s records at V = 6 m/s, dt = 2 ms
# ---------------------------------------------------------------------------------------------


def test_600s_variances_within_5pct_override_scales(rec_override):
    params = turbulence_params(scale_length_override=0.6096)
    ref = analytic_variance(params, V0)
    var = rec_override.var(axis=0)
    for i, k in enumerate(CHANNELS):
        assert var[i] / ref[k] == pytest.approx(1.0, abs=0.05), (k, var[i] / ref[k])


def test_600s_variances_default_scales(rec_severe):
    """p, q, r within 5 %. u, v, w hold only ~100 (u, v) and ~700 (w) correlation lengths in
    600 s at 6 m/s, so their sample variance has a standard error of 14 / 11 / 4 %; they are
    checked at 3 standard errors here and to 5 % in the slow ensemble test."""
    params = turbulence_params()
    ref = analytic_variance(params, V0)
    se = variance_rel_se(params, V0, T_REC)
    var = rec_severe.var(axis=0)
    for i, k in enumerate(CHANNELS):
        tol = 0.05 if k in "pqr" else 3.0 * se[k]
        assert var[i] / ref[k] == pytest.approx(1.0, abs=tol), (k, var[i] / ref[k])


@pytest.mark.slow
def test_ensemble_variances_within_5pct_default_scales():
    """40 independent 600 s records (24 000 s): standard error of u's variance 2.3 %."""
    params = turbulence_params()
    ref = analytic_variance(params, V0)
    acc = np.zeros(6)
    n_rec = 40
    for j in range(n_rec):
        acc += record(params, scenario=f"ensemble-{j}").var(axis=0)
    var = acc / n_rec
    for i, k in enumerate(CHANNELS):
        assert var[i] / ref[k] == pytest.approx(1.0, abs=0.05), (k, var[i] / ref[k])


@pytest.mark.parametrize("dt", [0.001, 0.005])
def test_variance_is_independent_of_step(dt, rec_override):
    """Same 600 s at dt = 1 and 5 ms (2 ms is the fixture): variances agree with σ² to 5 %."""
    params = turbulence_params(scale_length_override=0.6096)
    ref = analytic_variance(params, V0)
    var = record(params, dt=dt, scenario=f"dt-{dt}").var(axis=0)
    var2 = rec_override.var(axis=0)
    for i, k in enumerate(CHANNELS):
        assert var[i] / ref[k] == pytest.approx(1.0, abs=0.05), (k, dt)
        assert var[i] / var2[i] == pytest.approx(1.0, abs=0.08), (k, dt)


def _band_ratios(x, fs, psd, f_lo, f_hi, nperseg, min_bins):
    """Mean of Welch/analytic ratios in log-spaced bands with at least ``min_bins`` bins each."""
    f, pw = signal.welch(x, fs=fs, window="hann", nperseg=nperseg, detrend=False)
    ref = 2.0 * math.pi * psd(2.0 * math.pi * f)  # one-sided in Hz: ∫₀^{fs/2} P df = σ²
    df = f[1] - f[0]
    ratios = []
    lo = f_lo
    while lo < f_hi:
        hi = min(max(lo * 1.3, lo + min_bins * df), f_hi)
        sel = (f >= lo) & (f < hi)
        if sel.sum() >= min_bins:
            ratios.append((lo, hi, float(np.mean(pw[sel] / ref[sel]))))
        lo = hi
    return ratios


@pytest.mark.parametrize("override", [None, 0.6096])
def test_welch_spectra_within_10pct_of_analytic(override, rec_severe, rec_override):
    """Resolved band: 0.2 Hz (3 bins of the 16.4 s Hann segments, above the leakage-biased first
    bins) to fs/20 = 25 Hz, where the aliased tail of the ω⁻² spectra is < 1 %. Each band averages ≥ 40 bins of the ratio, so the
    per-band standard error (≈ 72 segments) is about 2.5 %."""
    params = turbulence_params(scale_length_override=override)
    rec = rec_severe if override is None else rec_override
    psd = analytic_psd(params, V0)
    fs = 1.0 / DT0
    n_bands = 0
    for i, k in enumerate(CHANNELS):
        for lo, hi, ratio in _band_ratios(rec[:, i], fs, psd[k], 0.2, fs / 20, 8192, 40):
            assert ratio == pytest.approx(1.0, abs=0.10), (k, lo, hi, ratio)
            n_bands += 1
    assert n_bands >= 6 * 6


# ---------------------------------------------------------------------------------------------
# seeds
# ---------------------------------------------------------------------------------------------


def test_same_seed_and_id_give_identical_turbulence():
    a = record(turbulence_params(), T=5.0, seed=3, scenario="train-healthy-4-2")
    b = record(turbulence_params(), T=5.0, seed=3, scenario="train-healthy-4-2")
    np.testing.assert_array_equal(a, b)


def test_different_ids_seeds_and_streams_are_independent():
    n = 200_000
    base = turbulence_noise(3, "scenario-A", n)
    others = [turbulence_noise(3, "scenario-B", n), turbulence_noise(4, "scenario-A", n),
              turbulence_noise(3, "scenario-A", n, stream="sensors")]
    for o in others:
        assert not np.array_equal(base, o)
        r = np.corrcoef(base.ravel(), o.ravel())[0, 1]
        assert abs(r) < 4.0 / math.sqrt(base.size)
    assert base.shape == (n + 1, N_NOISE)


def test_different_ids_give_uncorrelated_turbulence_records(rec_override):
    other = record(turbulence_params(scale_length_override=0.6096), scenario="another-scenario")
    se = variance_rel_se(turbulence_params(scale_length_override=0.6096), V0, T_REC)
    for i, k in enumerate(CHANNELS):
        r = np.corrcoef(rec_override[:, i], other[:, i])[0, 1]
        # SE of the cross-correlation of two independent records = SE(variance)/√2
        assert abs(r) < 4.0 * se[k] / math.sqrt(2.0), (k, r)


def test_seed_sequence_is_stable_across_processes():
    """sha256-derived spawn keys: this number must never change (regeneration bit-for-bit)."""
    ss = scenario_seed_sequence(2022, "train-healthy-4-2", "turbulence")
    first = np.random.default_rng(ss).standard_normal(2)
    ss2 = scenario_seed_sequence(2022, "train-healthy-4-2", "turbulence")
    np.testing.assert_array_equal(first, np.random.default_rng(ss2).standard_normal(2))
    assert ss.spawn_key == ss2.spawn_key and len(ss.spawn_key) == 2
    assert all(0 <= k < 2**64 for k in ss.spawn_key)


# ---------------------------------------------------------------------------------------------
# hub velocities
# ---------------------------------------------------------------------------------------------


def _hubs():
    beta = np.deg2rad(60.0 * np.arange(6))
    return np.column_stack([0.3048 * np.cos(beta), 0.3048 * np.sin(beta), np.full(6, -0.03)])


def test_hub_turbulence_is_cg_velocity_plus_omega_cross_r():
    rng = np.random.default_rng(0)
    r_hub = _hubs()
    out = np.empty((6, 3))
    for _ in range(20):
        vel6 = rng.standard_normal(6)
        hub_turbulence(vel6, r_hub, out)
        np.testing.assert_allclose(out, vel6[:3] + np.cross(vel6[3:], r_hub), rtol=1e-14)


@pytest.mark.parametrize("override", [None, 0.6096])
def test_q_and_r_are_the_specified_filters_of_w_and_v(override):
    """q = −(s/V)/(1 + (4b/πV)s)·w and r = +(s/V)/(1 + (3b/πV)s)·v (§4.1, variant "-q+r"):
    the recorded w, v passed through those filters (bilinear, scipy) reproduce q, r."""
    rec = record(turbulence_params(scale_length_override=override), T=120.0)
    n0 = int(5.0 / DT0)  # the reference filter starts from rest
    for iy, ix, T, sign in ((4, 2, 4.0 * B_HUB / (math.pi * V0), -1.0),
                            (5, 1, 3.0 * B_HUB / (math.pi * V0), 1.0)):
        bd, ad, _ = signal.cont2discrete(([sign / V0, 0.0], [T, 1.0]), DT0, method="bilinear")
        ref = signal.lfilter(bd.ravel(), ad, rec[:, ix])[n0:]
        assert np.corrcoef(ref, rec[n0:, iy])[0, 1] > 0.999
        assert ref.std() / rec[n0:, iy].std() == pytest.approx(1.0, abs=0.005)


@pytest.mark.parametrize("signs,expect", [("-q+r", 1.0), ("+q-r", -1.0)])
def test_front_hub_sees_the_frozen_field_ahead(signs, expect):
    """With "-q+r", w at the front hub minus w at the CG follows +x·∂w/∂x = x·ẇ/V (Taylor's
    frozen field): positively correlated with the central difference of w over ±T_q (the
    white-noise-like small scales of w keep the coefficient near 0.3, far above its SE 0.01)."""
    rec = record(turbulence_params(scale_length_override=0.6096, angular_signs=signs), T=120.0)
    r_hub = _hubs()
    hub = np.empty((rec.shape[0], 6, 3))
    out = np.empty((6, 3))
    for k in range(rec.shape[0]):
        hub_turbulence(rec[k], r_hub, out)
        hub[k] = out
    lag = int(round(4.0 * B_HUB / (math.pi * V0) / DT0))
    dw = rec[2 * lag:, 2] - rec[:-2 * lag, 2]  # w(t + T_q) − w(t − T_q)
    dhub_w = hub[lag:-lag, 0, 2] - rec[lag:-lag, 2]  # rotor 1 (front)
    dhub_v = hub[lag:-lag, 0, 1] - rec[lag:-lag, 1]
    dv = rec[2 * lag:, 1] - rec[:-2 * lag, 1]
    assert expect * np.corrcoef(dhub_w, dw)[0, 1] > 0.2
    assert expect * np.corrcoef(dhub_v, dv)[0, 1] > 0.2


# ---------------------------------------------------------------------------------------------
# gust
# ---------------------------------------------------------------------------------------------


def _gust(**kw):
    base = {"kind": "one_minus_cosine", "magnitude": 10.0, "direction": (-1.0, 0.0, 0.0)}
    base.update(kw)
    return pack_gust(gust_params(**base))


def test_gust_profile_at_knots_and_window():
    gp = _gust()
    knots = {0.0: 0.0, 1.999: 0.0, 2.0: 0.0, 3.0: 5.0, 4.0: 10.0, 5.0: 10.0, 6.0: 10.0, 7.0: 5.0,
             8.0: 0.0, 9.0: 0.0, 10.0: 0.0}
    for t, v in knots.items():
        assert gust_speed(t, gp) == pytest.approx(v, abs=1e-12), t
    t = np.linspace(0.0, 10.0, 10001)
    vg = np.array([gust_speed(ti, gp) for ti in t])
    nonzero = t[vg > 1e-9]
    assert nonzero.min() == pytest.approx(2.0, abs=2e-3)
    assert nonzero.max() == pytest.approx(8.0, abs=2e-3)
    assert vg.max() == pytest.approx(10.0)


def test_gust_is_continuously_differentiable_at_the_joins():
    gp = _gust(start=1.0, rise=0.5, hold=1.5, fall=3.0)
    h = 1e-6
    for knot in (1.0, 1.5, 3.0, 6.0):
        left = (gust_speed(knot - h, gp) - gust_speed(knot - 2 * h, gp)) / h
        right = (gust_speed(knot + 2 * h, gp) - gust_speed(knot + h, gp)) / h
        assert abs(gust_speed(knot + h, gp) - gust_speed(knot - h, gp)) < 1e-9
        # one-sided slopes are O(V_m π²/rise² · h) ≈ 4e-4 here; a kink would give ~V_m/rise = 20
        assert left == pytest.approx(0.0, abs=1e-2) and right == pytest.approx(0.0, abs=1e-2)
    # mid-rise slope of (V_m/2)(1 − cos(πτ/rise)) is V_m π/(2 rise)
    slope = (gust_speed(1.25 + h, gp) - gust_speed(1.25 - h, gp)) / (2 * h)
    assert slope == pytest.approx(10.0 * math.pi / (2 * 0.5), rel=1e-6)


def test_gust_vector_is_magnitude_times_normalised_direction():
    gp = _gust(magnitude=5.0 * math.sqrt(3.0), direction=(-1.0, -1.0, 1.0))
    out = np.empty(3)
    ret = gust_velocity_earth(5.0, gp, out)
    np.testing.assert_allclose(out, [-5.0, -5.0, 5.0], rtol=1e-12)
    assert ret is out or np.shares_memory(ret, out)
    gust_velocity_earth(1.0, gp, out)
    np.testing.assert_array_equal(out, 0.0)


def test_no_gust_kind_gives_zero():
    gp = pack_gust(gust_params(kind="none", magnitude=10.0))
    assert all(gust_speed(t, gp) == 0.0 for t in (0.0, 3.0, 5.0, 7.0))


# ---------------------------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------------------------


def test_zero_gust_direction_is_rejected():
    with pytest.raises(ConfigError, match="gust.direction"):
        gust_params(kind="one_minus_cosine", magnitude=5.0, direction=(0.0, 0.0, 0.0))


@pytest.mark.parametrize("field,value", [("rise", 0.0), ("fall", -1.0), ("hold", -0.1),
                                         ("start", -2.0), ("magnitude", -1.0),
                                         ("magnitude", math.nan), ("kind", "sine"),
                                         ("direction", (1.0, 0.0))])
def test_bad_gust_fields_name_field_and_value(field, value):
    kw = {"kind": "one_minus_cosine", "magnitude": 5.0, field: value}
    with pytest.raises(ConfigError, match=f"gust.{field}"):
        gust_params(**kw)


@given(st.floats(allow_nan=True, allow_infinity=True))
def test_altitude_validator_accepts_exactly_the_low_altitude_range_from_half_a_metre(h):
    if math.isfinite(h) and 0.5 <= h <= 304.8:
        assert turbulence_params(altitude=h).altitude == h
    else:
        with pytest.raises(ConfigError, match=r"turbulence.altitude = .* allowed range \[0.5"):
            turbulence_params(altitude=h)


@pytest.mark.parametrize("kw,field", [({"level": "extreme"}, "level"),
                                      ({"wingspan": 0.0}, "wingspan"),
                                      ({"min_airspeed": -1.0}, "min_airspeed"),
                                      ({"scale_length_override": 0.0}, "scale_length_override"),
                                      ({"angular_signs": "-q-r"}, "angular_signs"),
                                      ({"level": "none", "w20_kt": 10.0}, "w20_kt"),
                                      ({"w20_kt": -5.0}, "w20_kt")])
def test_bad_turbulence_fields_name_field(kw, field):
    with pytest.raises(ConfigError, match=f"turbulence.{field}"):
        turbulence_params(**kw)


def test_noise_arguments_are_validated():
    with pytest.raises(ConfigError, match="seed"):
        turbulence_noise(-1, "a", 10)
    with pytest.raises(ConfigError, match="scenario_id"):
        turbulence_noise(1, "", 10)
    with pytest.raises(ConfigError, match="n_steps"):
        turbulence_noise(1, "a", -3)


def test_from_config_reads_the_hydra_groups():
    from hexfdi.config import GustConfig, TurbulenceConfig

    tp = TurbulenceParams.from_config(TurbulenceConfig(level="light", w20_kt=15.0))
    assert tp.level == "light" and dryden_intensities(tp).sigma_w == pytest.approx(0.7717, 1e-3)
    gp = GustParams.from_config(GustConfig(kind="one_minus_cosine", magnitude=10.0,
                                           direction=[0.0, 0.0, -2.0]))
    np.testing.assert_allclose(gp.unit_direction(), [0.0, 0.0, -1.0])
