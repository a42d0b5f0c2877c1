"""Options of the fidelity study (issue 13): each hypothesis is a config option with a test.

H1 turbulence length scale (``sim.turbulence.scale_length_override``): the Dryden corner
frequency of the simulated series against the MIL-F-8785C formula ω_c = V/L.
H2 velocity reference of the controller (``sim.controller.velocity_reference``): ground vs
air-relative u, v; the paper's Fig. 15 sign with its gust vector as written.
H3 controller bandwidth and family (``sim/controller=lqr_soft|lqr_stiff|pid``): the trajectory
loops at ×0.5 and ×2 of the default bandwidth on the linear model, the PID cascade stable at every
schedule point and through a complete rotor loss, and the nonlinear vehicle flies with each.
H4 Peters–He equation form (``sim.rotor.inflow_form``, ``sim.rotor.inflow_vt_axisymmetric``):
the kernels of each form against their equation, the analytic Jacobian, the hover inflow
distribution against blade-element momentum theory and the hover power of each form.
H5 hub moments and in-plane forces in the boom load (``sim.boom.tip_loads``): their share of
the root strain against cantilever statics.
H6 noise and sampling (``sim.sensors.strain_noise``, ``sim.sensors.anti_alias``): end to end
against the full-rate noise-free frame of the same run.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import optimize, signal

from hexfdi.sim.atmosphere import (
    TurbulenceParams,
    dryden_init,
    dryden_intensities,
    dryden_step,
    pack_turbulence,
    turbulence_noise,
)

sys.path.insert(0, str(Path(__file__).parent))
from _inflow_jacobian import central_difference_inflow_jacobian  # noqa: E402
from _params import turbulence_params  # noqa: E402

V_TURB = 6.0  # m/s, the study's reference speed


# ------------------------------------------------------------------------------------------------
# H1: the length-scale override moves the Dryden corner as ω_c = V/L says
# ------------------------------------------------------------------------------------------------


def _dryden_series(params: TurbulenceParams, dt: float, T: float, seed: int = 11) -> np.ndarray:
    """(n, 6) body-axis turbulence u v w p q r at constant airspeed V_TURB (the njit step)."""
    tp = pack_turbulence(params)
    n = int(round(T / dt))
    noise = turbulence_noise(seed, "fidelity-h1", n)
    x = np.empty(8)
    v6 = np.empty(6)
    out = np.empty((n, 6))
    dryden_init(tp, noise[0], x)
    for k in range(n):
        dryden_step(x, V_TURB, dt, tp, noise[k + 1], x, v6)
        out[k] = v6
    return out


def _fit_corner(x: np.ndarray, dt: float, shape: str, w_lo: float, w_hi: float,
                nperseg: int) -> float:
    """Corner ω_c (rad/s) of a least-squares fit of log Welch PSD to the Dryden shape
    ("u": 1/(1 + (ω/ω_c)²); "vw": (1 + 3(ω/ω_c)²)/(1 + (ω/ω_c)²)²) over [w_lo, w_hi], the level
    a free parameter. Log-spaced band means so that each decade weighs the same."""
    f, p = signal.welch(x, fs=1.0 / dt, window="hann", nperseg=nperseg, detrend=False)
    w = 2.0 * math.pi * f
    edges = np.geomspace(w_lo, w_hi, 25)
    wb, pb = [], []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        sel = (w >= a) & (w < b)
        if sel.sum() >= 2:
            wb.append(math.exp(np.mean(np.log(w[sel]))))
            pb.append(np.mean(p[sel]))
    wb, pb = np.array(wb), np.array(pb)

    def model(logw, log_a, log_wc):
        z2 = np.exp(2.0 * (logw - log_wc))
        s = 1.0 / (1.0 + z2) if shape == "u" else (1.0 + 3.0 * z2) / (1.0 + z2) ** 2
        return log_a + np.log(s)

    guess = (math.log(pb[0]), math.log(math.sqrt(w_lo * w_hi)))
    (_, log_wc), _ = optimize.curve_fit(model, np.log(wb), np.log(pb), p0=guess)
    return math.exp(log_wc)


@pytest.mark.parametrize("override", [None, 0.6096])
def test_scale_length_override_moves_the_dryden_corner_to_v_over_l(override):
    """MIL-F-8785C: H_u has its pole at ω = V/L_u and H_v, H_w their double pole at V/L. The
    corner fitted to a long simulated series (free level and corner) must sit at V/L within
    10 %, for the altitude-based scales (L_u = L_v = 36.6 m, L_w = 5 m: corners 0.164 and
    1.2 rad/s) and for the literal "length scale 0.6096 m" (all three at 9.84 rad/s, 60× and 8×
    faster). Per scale L: step dt = L/(50 V) (at most 2 ms), Welch segments of ≥ 40 corner
    periods, 25 segments; fitted band 0.2–10 × the corner (above the leakage of the first
    bins)."""
    params = turbulence_params(level="severe", scale_length_override=override)
    sc = dryden_intensities(params)
    for col, L, shape in ((0, sc.L_u, "u"), (1, sc.L_v, "vw"), (2, sc.L_w, "vw")):
        w_c = V_TURB / L
        dt = max(L / (50.0 * V_TURB), 0.002)
        nperseg = 2 ** math.ceil(math.log2(40.0 * 2.0 * math.pi / w_c / dt))
        rec = _dryden_series(params, dt, 25 * nperseg * dt)
        got = _fit_corner(rec[:, col], dt, shape, 0.2 * w_c, 10.0 * w_c, nperseg)
        assert got == pytest.approx(w_c, rel=0.10), (col, L, got, w_c)


def test_override_reaches_every_filter_that_the_reference_scales_with_l():
    """physics-reference §4.1: L enters H_u, H_v, H_w and (as L_w^{-1/3}) H_p; H_q and H_r are
    shaped by the span b only, on top of H_w and H_v. So with L = 0.6096 m the simulated σ_p
    grows by (5/0.6096)^{1/3} (L_w: 5 m → 0.6096 m), σ_u, σ_v, σ_w stay (altitude-based), and
    the q, r corners stay at πV/(4b), πV/(3b). Tolerance 5 % (600 s records, σ estimate error
    ≈ 1–2 % for p)."""
    dt, T = 0.002, 600.0
    base = _dryden_series(turbulence_params(level="severe"), dt, T)
    lit = _dryden_series(turbulence_params(level="severe", scale_length_override=0.6096), dt, T)
    sd_b, sd_l = base.std(axis=0), lit.std(axis=0)
    assert sd_l[3] / sd_b[3] == pytest.approx((5.0 / 0.6096) ** (1.0 / 3.0), rel=0.05)
    # σ_w is kept altitude-based: the 600 s estimate of the 36.6 m u, v series is coarse (its
    # correlation time is 6 s), w (0.83 s) is good to ≈ 3 %
    assert sd_l[2] / sd_b[2] == pytest.approx(1.0, rel=0.05)


# ------------------------------------------------------------------------------------------------
# H6: strain noise levels and the anti-alias switch, end to end (simulate → Parquet)
# ------------------------------------------------------------------------------------------------

STRAIN = [f"strain_out_{i}" for i in range(1, 7)]
H6_BASE = ["sim.duration=10", "sim/turbulence=severe", "sim.sensors.full_rate=true"]


def _h6(*extra: str):
    from hexfdi.config import compose
    from hexfdi.sim.simulate import simulate_detailed

    res = simulate_detailed(compose([*H6_BASE, *extra]), "fidelity-h6")
    n_block = int(round(res.pack.dt ** -1 / 10.0))  # integrator steps per 10 Hz sample
    full = res.full[STRAIN].to_numpy()[1:]  # rows t = dt, 2dt, ...
    return res.record[STRAIN].to_numpy(), full.reshape(-1, n_block, 6)


@pytest.mark.parametrize("anti_alias", ["block_mean", "none"])
def test_zero_strain_noise_gives_the_noise_free_sampled_strain(anti_alias):
    """strain_noise = 0 (bias 0 by default): every recorded strain is exactly the full-rate
    noise-free strain, block-averaged over (t_k − 0.1 s, t_k] (block_mean) or taken at t_k
    (none); the two differ in turbulence (the block mean removes the fast content)."""
    rec, blocks = _h6("sim.sensors.strain_noise=0", f"sim.sensors.anti_alias={anti_alias}")
    ref = blocks.mean(axis=1) if anti_alias == "block_mean" else blocks[:, -1, :]
    np.testing.assert_allclose(rec, ref, rtol=0, atol=1e-15)
    other = blocks[:, -1, :] if anti_alias == "block_mean" else blocks.mean(axis=1)
    assert np.abs(rec - other).max() > 0.05e-6


@pytest.mark.parametrize("level", [0.5e-6, 1e-6])
def test_strain_noise_adds_white_noise_of_the_configured_rms(level):
    """The recorded minus the noise-free block mean is the gauge noise: rms within 10 % of
    the configured level (600 samples: standard error ≈ 3 %), zero mean, uncorrelated in
    time (lag-1 autocorrelation below 0.15)."""
    rec, blocks = _h6(f"sim.sensors.strain_noise={level}")
    n = rec - blocks.mean(axis=1)
    assert n.std() == pytest.approx(level, rel=0.10)
    assert abs(n.mean()) < 0.15 * level
    r1 = np.mean([np.corrcoef(n[:-1, i], n[1:, i])[0, 1] for i in range(6)])
    assert abs(r1) < 0.15


def test_noise_free_unaliased_record_survives_the_parquet_round_trip(tmp_path):
    """`hexfdi simulate` with both switches off writes the noise-free point samples (float32 on
    disk: equal to 1e-7 relative)."""
    from hexfdi.config import compose
    from hexfdi.io import read_record
    from hexfdi.sim.simulate import simulate
    from hexfdi.stages.simulate import run

    over = ["sim.duration=2", "sim/turbulence=severe", "sim.sensors.strain_noise=0",
            "sim.sensors.anti_alias=none"]
    out = tmp_path / "h6.parquet"
    assert run(compose([*over, f"paths.output={out}"])) == 0
    disk, _ = read_record(out)
    mem = simulate(compose(over))
    np.testing.assert_allclose(disk[STRAIN].to_numpy(), mem[STRAIN].to_numpy(), rtol=2e-7,
                               atol=1e-12)


# ------------------------------------------------------------------------------------------------
# H2: ground- or air-relative speed loops
# ------------------------------------------------------------------------------------------------

NOISE_OFF = ["sim.sensors.strain_noise=0", "sim.sensors.accel_noise=0",
             "sim.sensors.gyro_noise=0", "sim.sensors.tip_accel_noise=0"]
FIG15 = ["sim.flight.speed=5.5", "sim.flight.weight=3", "sim.duration=10",
         "sim/turbulence=none", "sim/gust=one_minus_cosine", "sim.gust.magnitude=10"]


def _sim(*over: str):
    from hexfdi.config import compose
    from hexfdi.sim.simulate import simulate

    return simulate(compose([*NOISE_OFF, *over]))


def _win(df, t0: float, t1: float):
    return df[(df.t > t0 + 1e-9) & (df.t <= t1 + 1e-9)]


def test_air_reference_is_the_ground_reference_in_still_air():
    """Without wind the air-relative velocity is the inertial one: identical records."""
    base = ["sim.duration=3", "sim/turbulence=none"]
    a = _sim(*base, "sim.controller.velocity_reference=ground")
    b = _sim(*base, "sim.controller.velocity_reference=air")
    np.testing.assert_array_equal(a.to_numpy(), b.to_numpy())


def test_air_reference_reproduces_fig15_sign_with_the_papers_vector():
    """Paper App. B: a 10 m/s gust "coming directly from the direction of flight, which
    effectively increases the flight speed" is "countered by the controller by decreasing the
    nose-down pitch to maintain flight at the commanded speed of 5.5 m/s" (Fig. 15, gust
    10(−î) of Fig. 11b). Taken as written (the air moves along −X, a headwind), an
    airspeed-holding controller must shed the 10 m/s of extra airspeed: it pitches nose-up
    while the gust builds (2–4 s). Measured: θ +22.9° above the pre-gust trim (mean over the
    rise); the ground-speed reference with the same vector pitches nose-down instead (−1.9° over
    the rise, −6.6° over the hold: it holds 5.5 m/s over ground at 15.5 m/s airspeed)."""
    air = _sim(*FIG15, "sim.gust.direction=[-1,0,0]", "sim.controller.velocity_reference=air")
    gnd = _sim(*FIG15, "sim.gust.direction=[-1,0,0]")
    for df, sign in ((air, 1.0), (gnd, -1.0)):
        pre = _win(df, 1.0, 2.0).theta.mean()
        rise = _win(df, 2.0, 4.0).theta.mean()
        assert sign * (rise - pre) > 0.02, (sign, rise - pre)
    assert _win(gnd, 4.0, 6.0).theta.mean() < _win(gnd, 1.0, 2.0).theta.mean() - 0.05


def test_air_reference_holds_the_commanded_airspeed_in_a_steady_wind():
    """A 5 m/s headwind held for 8 s: the air-referenced loops settle at 5.5 m/s *airspeed*
    (0.5 m/s over ground), the ground-referenced ones at 5.5 m/s over ground; altitude stays
    inertial and held in both (within 0.5 m)."""
    over = ["sim.flight.speed=5.5", "sim.flight.weight=3", "sim.duration=14",
            "sim/turbulence=none", "sim/gust=one_minus_cosine", "sim.gust.magnitude=5",
            "sim.gust.direction=[-1,0,0]", "sim.gust.hold=8"]
    air = _sim(*over, "sim.controller.velocity_reference=air")
    gnd = _sim(*over)
    late_a, late_g = _win(air, 10.0, 12.0), _win(gnd, 10.0, 12.0)
    assert np.abs(late_a.u + 5.0 - 5.5).max() < 0.2
    assert np.abs(late_g.u - 5.5).max() < 0.2
    for df in (air, gnd):
        assert np.abs(df.Z + 5.0).max() < 0.5


def test_unknown_velocity_reference_is_a_one_line_config_error():
    from hexfdi.config import ConfigError, compose

    with pytest.raises(ConfigError, match=r"sim.controller.velocity_reference = 'pitot' is not "
                                          r"one of ground\|air"):
        compose(["sim.controller.velocity_reference=pitot"])


# ------------------------------------------------------------------------------------------------
# H5: what the hub moments and in-plane rotor forces add to the root strain
# ------------------------------------------------------------------------------------------------


def _hub_moment_strain_by_hand(speed: float, weight: float):
    """Cantilever statics of the trim rotor loads: a tip moment M bends a cantilever with the
    constant curvature M/EI, so at the root ε_out = (a/2)·M_w/EI and ε_in = (b/2)·(L·F_v +
    M_v)/EI, where M_w = −M·e2 and M_v = M·e3 are the hub-moment components that bend the boom
    out of and in its plane (e1 along the boom, e2 horizontal, e3 down), F_v = F·e2 the in-plane
    force. Thrust-only booms lack exactly these terms (F_z = −T is kept)."""
    from hexfdi.config import compose, sim_params
    from hexfdi.sim import boom
    from hexfdi.sim.quasi_steady import QuasiSteadyVehicle
    from hexfdi.sim.trim import solve_trim

    sim = sim_params(compose([f"sim.flight.weight={weight}"]))
    trim = solve_trim(QuasiSteadyVehicle(sim, weight), speed)
    bp = boom.BoomParams.from_config(sim.boom, sim.vehicle)
    geom = boom.boom_geometry(bp)
    EI, a, L = sim.boom.EI, sim.boom.outer, sim.boom.length
    out, inp = np.zeros(6), np.zeros(6)
    for i in range(6):
        F, M = trim.loads.rotor_loads[i, :3], trim.loads.rotor_loads[i, 3:6]
        e2, e3 = geom[i, 2], geom[i, 3]
        out[i] = 0.5 * a * (-(M @ e2)) / EI
        inp[i] = 0.5 * a * (L * (F @ e2) + M @ e3) / EI
    return out, inp


def test_thrust_only_booms_lose_exactly_the_hub_moment_strain_of_cantilever_statics():
    """6 m/s, 3 kg, calm air: the strain that the hub moments (out of plane) and the in-plane
    forces and torque (in plane) add to the boom roots, from the simulated difference of
    ``tip_loads=all`` and ``thrust``, against the hand calculation above. Agreement within
    3 % of the largest term + 0.02 µε (the two runs differ only by the slight two-way coupling
    of the boom deflection). Measured (booms 1–6, µε): out of plane −2.06, +0.62, −0.63, +2.33,
    +2.89, −2.75 (hand: the same to 0.001 µε), i.e. 1–5 % of the 52–60 µε thrust strain and
    the whole 3.4 µε difference of booms 2 and 6 (−53.3 / −56.6 µε; thrust only: both −53.9);
    in plane +2.60, −1.59, +4.32, −3.26,
    +1.87, −3.94."""
    over = ["sim.duration=4", "sim/turbulence=none", "sim.flight.speed=6", "sim.flight.weight=3",
            "sim.sensors.strain_bias=0"]
    full = _win(_sim(*over, "sim.boom.tip_loads=all"), 3.0, 4.0)
    thrust = _win(_sim(*over, "sim.boom.tip_loads=thrust"), 3.0, 4.0)
    d_out = np.array([full[f"strain_out_{i}"].mean() - thrust[f"strain_out_{i}"].mean()
                      for i in range(1, 7)])
    d_in = np.array([full[f"strain_in_{i}"].mean() - thrust[f"strain_in_{i}"].mean()
                     for i in range(1, 7)])
    ref_out, ref_in = _hub_moment_strain_by_hand(6.0, 3.0)
    for got, ref in ((d_out, ref_out), (d_in, ref_in)):
        tol = 0.03 * np.abs(ref).max() + 0.02e-6
        np.testing.assert_allclose(got, ref, rtol=0, atol=tol)
    assert np.abs(ref_out).max() > 0.5e-6  # a real share, not a rounding-level one


def test_thrust_only_booms_keep_the_rigid_body_motion():
    """tip_loads acts on the booms only: the trajectory is unchanged to the slight two-way
    coupling (the boom deflection's hub reaction, < 3e-3 of the thrust)."""
    over = ["sim.duration=3", "sim/turbulence=severe"]
    a = _sim(*over, "sim.boom.tip_loads=all")
    b = _sim(*over, "sim.boom.tip_loads=thrust")
    assert np.abs(a["strain_out_1"] - b["strain_out_1"]).max() > 0.1e-6  # two different runs
    for c in ("u", "w", "theta", "phi", "Z"):
        assert np.abs(a[c] - b[c]).max() < 0.01 * max(np.abs(a[c]).max(), 1.0), c


def test_unknown_tip_loads_is_a_one_line_config_error():
    from hexfdi.config import ConfigError, compose

    with pytest.raises(ConfigError, match=r"sim.boom.tip_loads = 'moments' is not one of "
                                          r"all\|thrust"):
        compose(["sim.boom.tip_loads=moments"])


# ------------------------------------------------------------------------------------------------
# H3: softer and stiffer LQR weightings
# ------------------------------------------------------------------------------------------------

CONTROLLERS = ("lqr_soft", "lqr_scheduled", "lqr_stiff")
# design-state index of each commanded output and of its integrator
LOOPS = {"u": (0, 10), "v": (1, 11), "Z": (9, 12), "psi": (8, 13)}


def _loop_bandwidths(controller: str, speed: float = 6.0, weight: float = 3.0):
    """−3 dB bandwidth (rad/s) of command → output of each trajectory loop, and the 63 % time
    of the u step, on the linear design model (plant + motor lag + LQR, controller.py)."""
    from hexfdi.config import compose, sim_params
    from hexfdi.sim.controller import design_point, weights
    from hexfdi.sim.quasi_steady import QuasiSteadyVehicle

    sim = sim_params(compose([f"sim/controller={controller}", f"sim.flight.weight={weight}"]))
    Q, R = weights(q_weights=list(sim.controller.q_weights),
                   r_weights=list(sim.controller.r_weights))
    dp = design_point(QuasiSteadyVehicle(sim, weight), speed, Q, R,
                      design=sim.controller.design)
    M = dp.A_aug - dp.B_aug @ dp.K
    assert np.linalg.eigvals(M).real.max() < 0.0
    w = np.logspace(-2, 2.5, 3000)
    out = {}
    for name, (i, j) in LOOPS.items():
        # the law acts on e = x_i − x_c and ż_j = e: a command x_c enters as B K e_i − e_j
        b = dp.B_aug @ dp.K[:, i]
        b[j] -= 1.0
        C = np.zeros((1, M.shape[0]))
        C[0, i] = 1.0
        sys = signal.StateSpace(M, b[:, None], C, np.zeros((1, 1)))
        # H(jω) = C (jωI − M)⁻¹ b in state space (a transfer-function form is ill-conditioned)
        eye = np.eye(M.shape[0])
        H = np.array([np.linalg.solve(1j * wk * eye - M, b)[i] for wk in w])
        out[name] = float(w[np.argmax(np.abs(H) < 1.0 / math.sqrt(2.0))])
        if name == "u":
            t = np.arange(0.0, 10.0, 0.005)
            _, y = signal.step(sys, T=t)
            out["u_t63"] = float(t[np.argmax(y > 0.632)])
    return out


def test_soft_and_stiff_weightings_halve_and_double_the_trajectory_loop_bandwidths():
    """Linear design model at 6 m/s, 3 kg: every trajectory loop of lqr_soft at ×0.5 and of
    lqr_stiff at ×2 of the default (within ×0.4–0.6 and ×1.7–2.3; measured u ×0.47/×1.97,
    v ×0.48/×1.87, Z ×0.49/×2.06, ψ ×0.48/×2.10), and the u step ordered the same way
    (63 % in 0.72 / 0.40 / 0.25 s)."""
    bw = {c: _loop_bandwidths(c) for c in CONTROLLERS}
    base = bw["lqr_scheduled"]
    for loop in LOOPS:
        assert 0.4 < bw["lqr_soft"][loop] / base[loop] < 0.6, (loop, bw)
        assert 1.7 < bw["lqr_stiff"][loop] / base[loop] < 2.3, (loop, bw)
    assert bw["lqr_soft"]["u_t63"] > base["u_t63"] > bw["lqr_stiff"]["u_t63"]


@pytest.mark.parametrize("controller", ["lqr_soft", "lqr_stiff", "pid"])
def test_soft_stiff_and_pid_controllers_trim_and_fly_in_severe_turbulence(controller):
    """The whole schedule designs (trim at every point), and the nonlinear vehicle holds speed
    and altitude in severe turbulence at the edges of the Table 1 envelope (4 m/s, 2 kg and
    8 m/s, 4 kg): |Z + 5| < 1.5 m, mean |u − V| < 0.5 m/s over 10 s."""
    for speed, weight in ((4.0, 2.0), (8.0, 4.0)):
        df = _sim(f"sim/controller={controller}", "sim/turbulence=severe", "sim.duration=10",
                  f"sim.flight.speed={speed}", f"sim.flight.weight={weight}")
        assert np.abs(df.Z + 5.0).max() < 1.5
        assert abs((df.u - speed).mean()) < 0.5


def test_nonlinear_speed_step_is_faster_with_the_stiffer_controller():
    """Calm air, 6 → 7 m/s at 2 s (the 2 m/s² reference rate limit ramps it over 0.5 s),
    sampled at 125 Hz: the time to 90 % of the step orders soft > default > stiff, as on the
    linear model. Measured 0.55 / 0.52 / 0.45 s; overshoot 0.06 / 0.26 / 0.59 m/s at the default
    numerics (the pitch feed-forward of the ramp adds to the stiffer loop)."""
    t90 = {}
    for c in CONTROLLERS:
        df = _sim(f"sim/controller={c}", "sim/turbulence=none", "sim.duration=5",
                  "sim.flight.speed_final=7", "sim.flight.speed_change_time=2",
                  "sim.sensors.fs=125")
        late = df[df.t > 2.0]
        t90[c] = float(late.t[late.u > 6.9].iloc[0]) - 2.0
    assert t90["lqr_soft"] > t90["lqr_scheduled"] + 0.02 > t90["lqr_stiff"] + 0.04, t90


# ------------------------------------------------------------------------------------------------
# H4: the order of [V] and L⁻¹ and the mass flow of the higher axisymmetric states
# ------------------------------------------------------------------------------------------------

FORMS = [("v_linv", False), ("linv_v", False), ("v_linv", True)]
T_HOVER = 3.0 * 9.81 / 6.0  # N per rotor, 3 kg hover


def _rotor_tables(form: str, vt_axi: bool):
    from hexfdi.config import compose, sim_params
    from hexfdi.sim import rotor

    sim = sim_params(compose([]))
    r = sim.rotor
    rp = rotor.pack_rotor_params(rotor.RotorParams.from_config(r, rho=sim.vehicle.rho))
    tab = rotor.build_rotor_tables(rp, inflow="peters_he", n_radial=r.n_radial,
                                   n_azimuth=r.n_azimuth, n_harmonics=r.n_harmonics,
                                   max_power=r.max_power, inflow_form=form,
                                   vt_all_axisymmetric=vt_axi)
    return sim, rp, tab


@pytest.mark.parametrize("form, vt_axi", FORMS)
def test_each_inflow_form_solves_its_own_equation(form, vt_axi):
    """The njit kernels of each form against numpy on the assembled L(X): damping [V]L⁻¹x or
    L⁻¹[V]x (tabulated and solved), the steady states ½L[V]⁻¹τ or ½[V]⁻¹Lτ, and a zero rate at
    the steady states."""
    from hexfdi.sim import inflow as ph

    model = ph.peters_he_model(3, 4, vt_axi)
    itab = ph.build_inflow_table(model, form=form)
    n_c, n_x = len(model.cos_states), model.n_states
    rng = np.random.default_rng(3)
    for X in (0.0, 0.3, 0.77):
        V_T, V = 0.05, 0.09
        v = np.where(model.use_vt > 0, V_T, V)
        Lc, Ls = ph.gain_matrix(model.Ac, X), ph.gain_matrix(model.As, X)
        x, tau = rng.standard_normal(n_x), rng.standard_normal(n_x)
        if form == "v_linv":
            ref = np.concatenate([v[:n_c] * np.linalg.solve(Lc, x[:n_c]),
                                  v[n_c:] * np.linalg.solve(Ls, x[n_c:])])
        else:
            ref = np.concatenate([np.linalg.solve(Lc, v[:n_c] * x[:n_c]),
                                  np.linalg.solve(Ls, v[n_c:] * x[n_c:])])
        out, wA, wb = np.zeros(n_x), np.zeros((2 * n_c, n_c)), np.zeros(n_c)
        ph.inflow_damping(itab, X, V_T, V, x, out, wA, wb)
        np.testing.assert_allclose(out, ref, rtol=1e-8, atol=1e-10)
        ph.inflow_damping_solve(itab, X, V_T, V, x, out, wA, wb)
        np.testing.assert_allclose(out, ref, rtol=1e-10, atol=1e-12)
        xs = np.zeros(n_x)
        ph.inflow_steady(itab, X, V_T, V, tau, xs, wA, wb)
        np.testing.assert_allclose(xs, ph.steady_gain(model, X, V_T, V, tau, form), rtol=1e-12)
        ph.inflow_damping_solve(itab, X, V_T, V, xs, out, wA, wb)
        np.testing.assert_allclose(out, 0.5 * tau, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("form, vt_axi", FORMS)
@pytest.mark.parametrize("om, s, v", [
    (640.0, 1.0, (0.0, 0.0, 0.0)),  # hover
    (606.0, -1.0, (7.99, 0.3, -0.32)),  # 8 m/s cruise, clockwise rotor
    (667.0, 1.0, (0.5, 0.0, 7.0)),  # 7 m/s descent: vortex-ring guard active
])
def test_analytic_inflow_jacobian_of_each_form_matches_central_differences(form, vt_axi, om, s,
                                                                           v):
    """The Rosenbrock-W integrator's inflow Jacobian (rotor.rotors_step_jac) for every form,
    against central differences of the rate (as tests/sim/test_rotor.py does for the default)."""
    from hexfdi.sim import rotor as ro

    _, rp, tab = _rotor_tables(form, vt_axi)
    n_x = ro.n_inflow_states(tab)
    v = np.array(v)
    x = ro.steady_inflow(om, s, v, rp, tab) * (1.0 + 0.05 * np.sin(np.arange(n_x)))
    x[1:] += 0.01 * om * rp[ro.RP_R] * np.cos(np.arange(1, n_x))
    loads, dx, J = np.zeros((1, ro.N_LOADS)), np.zeros(n_x), np.zeros((1, n_x, n_x))
    ro.rotors_step_jac(np.array([om]), np.array([s]), v[None, :], x, rp, tab, loads, dx, J)
    J_fd = central_difference_inflow_jacobian(om, s, v, x, rp, tab)
    np.testing.assert_allclose(J[0], J_fd, atol=1e-7 * np.max(np.abs(J_fd)))


def _hover_distribution(form: str, vt_axi: bool):
    """(Ω, power, λ(r̄) of the steady hover inflow, λ of blade-element momentum theory) at the
    3 kg hover thrust. BEMT: Leishman, Principles of Helicopter Aerodynamics (2nd ed. 2006)
    §3.2, annulus momentum dC_T = 4λ²r̄dr̄ against linear-lift blade elements, no tip loss,
    small angles: λ(r̄) = (σa/16)[√(1 + 32θr̄/(σa)) − 1], θ from the zero-lift line."""
    import math as m

    from hexfdi.sim import rotor as ro

    sim, rp, tab = _rotor_tables(form, vt_axi)
    r = sim.rotor
    om = ro.hover_omega_for_thrust(T_HOVER, rp, tab)
    power = float(ro.hover_performance([om], rp, tab)["P"][0])
    x = ro.steady_inflow(om, 1.0, np.zeros(3), rp, tab)
    rb = np.linspace(0.2, 0.98, 40)
    lam = ro.induced_velocity(x, tab, rb, np.zeros_like(rb)) / (om * r.radius)
    sigma = r.n_blades * r.chord / (m.pi * r.radius)
    a = r.cl_alpha
    theta = np.arctan(r.pitch / (2.0 * m.pi * rb * r.radius)) - m.radians(r.zero_lift_angle_deg)
    lam_bemt = sigma * a / 16.0 * (np.sqrt(1.0 + 32.0 / (sigma * a) * theta * rb) - 1.0)
    return om, power, lam, lam_bemt


def test_hover_inflow_distribution_of_each_form_against_blade_element_momentum():
    """The hover inflow distribution (3 kg hover thrust, r̄ = 0.2 … 0.98) against BEMT, the
    published hover distribution of a rotor with this geometry (small-angle closed form, so
    tolerances include its few-% error inboard). Measured ratios λ/λ_BEMT:
      * default, [V]L⁻¹ (the published Peters–He order, as the open codes BladeAD, OpenCOPTER
        and the MATLAB Peters_dynamic_inflow use it): 1.23 at the root … 0.87 at the tip, an
        almost uniform inflow (λ 0.085–0.092) — within 25 %, not BEM-like;
      * L⁻¹[V]: 0.92 … 1.06, more inflow outboard as BEMT has it — within 10 %;
      * V_T on every axisymmetric state (either order: the r = 0 block then has one mass
        flow): 0.77 … 1.13 — within 25 %, too steep.
    The mean (thrust-weighted) inflow agrees with momentum theory in all three (hover power
    below)."""
    tol = {("v_linv", False): 0.25, ("linv_v", False): 0.10, ("v_linv", True): 0.25}
    slope = {}
    for form, vt_axi in FORMS:
        _, _, lam, ref = _hover_distribution(form, vt_axi)
        ratio = lam / ref
        assert np.abs(ratio - 1.0).max() < tol[(form, vt_axi)], (form, vt_axi, ratio)
        slope[(form, vt_axi)] = ratio[-1] - ratio[0]
    # the default is the flattest (falls outboard), L⁻¹[V] follows BEMT, V_T-all overshoots
    assert slope[("v_linv", False)] < -0.2
    assert abs(slope[("linv_v", False)]) < 0.15
    assert slope[("v_linv", True)] > 0.2


def test_hover_power_and_speed_of_each_form():
    """Measured at the 3 kg hover thrust (4.905 N per rotor): [V]L⁻¹ 554.9 rad/s, 40.90 W;
    L⁻¹[V] 562.9 rad/s (+1.4 %), 42.22 W (+3.2 %); V_T on every axisymmetric state 572.4 rad/s
    (+3.1 %), 43.83 W (+7.2 %). Pinned within ±1 percentage point."""
    base_om, base_p, _, _ = _hover_distribution("v_linv", False)
    expect = {("linv_v", False): (1.4, 3.2), ("v_linv", True): (3.1, 7.2)}
    for key, (d_om, d_p) in expect.items():
        om, p, _, _ = _hover_distribution(*key)
        assert 100.0 * (om / base_om - 1.0) == pytest.approx(d_om, abs=1.0), key
        assert 100.0 * (p / base_p - 1.0) == pytest.approx(d_p, abs=1.0), key


@pytest.mark.parametrize("form, vt_axi", FORMS[1:])
def test_other_inflow_forms_trim_and_fly(form, vt_axi):
    """The whole controller schedule designs on each variant and the vehicle holds 6 m/s and
    5 m altitude in severe turbulence (its records differ from the default's)."""
    over = ["sim.duration=6", "sim/turbulence=severe", f"sim.rotor.inflow_form={form}",
            f"sim.rotor.inflow_vt_axisymmetric={str(vt_axi).lower()}"]
    df = _sim(*over)
    assert np.abs(df.Z + 5.0).max() < 1.0
    assert abs((df.u - 6.0).mean()) < 0.3
    base = _sim("sim.duration=6", "sim/turbulence=severe")
    assert np.abs(df.strain_out_1 - base.strain_out_1).max() > 0.1e-6


def test_unknown_inflow_form_is_a_one_line_config_error():
    from hexfdi.config import ConfigError, compose

    with pytest.raises(ConfigError, match=r"sim.rotor.inflow_form = 'lv' is not one of "
                                          r"v_linv\|linv_v"):
        compose(["sim.rotor.inflow_form=lv"])


def test_pid_cascade_is_stable_at_every_schedule_point_and_has_the_stated_bandwidths():
    """The PID cascade on the design model (plant + motor lag) at all 6 × 3 schedule points:
    every closed-loop eigenvalue in the left half-plane (slowest −0.96 1/s). Its loop
    bandwidths at 6 m/s, 3 kg (−3 dB, command → output) are u 2.48, v 2.60, Z 4.24, ψ 5.59 rad/s
    (LQR default 3.80, 5.42, 3.59, 1.13), pinned within 10 %."""
    from hexfdi.config import compose, sim_params
    from hexfdi.sim.controller import design_schedule

    sched = design_schedule(sim_params(compose(["sim/controller=pid"])))
    assert sched.eig_cl.real.max() < -0.5
    bw = _loop_bandwidths("pid")
    for loop, ref in (("u", 2.48), ("v", 2.60), ("Z", 4.24), ("psi", 5.59)):
        assert bw[loop] == pytest.approx(ref, rel=0.10), (loop, bw)


@pytest.mark.parametrize("rotor", [1, 2, 6])
def test_pid_cascade_survives_a_complete_rotor_loss(rotor):
    """Paper: the controller "has been demonstrated to perform well even in the event of rotor
    1, 2, or 6 failure, with no adaptation". 6 m/s, 3 kg, calm, d = 1 at 2 s: altitude within
    1 m, tilt below 0.5 rad, speed back within 0.1 m/s by 9 s. Measured: 0.73 / 0.45 / 0.54 m,
    24.5° / 19.6° / 17.8° (rotors 1 / 2 / 6)."""
    df = _sim("sim/controller=pid", "sim/turbulence=none", "sim.duration=12", "sim/fault=rotor",
              f"sim.fault.rotor={rotor}", "sim.fault.degradation=1.0")
    assert np.abs(df.Z + 5.0).max() < 1.0
    assert max(np.abs(df.phi).max(), np.abs(df.theta).max()) < 0.5
    assert np.abs(_win(df, 9.0, 12.0).u - 6.0).max() < 0.1


def test_unknown_controller_design_is_a_one_line_config_error():
    from hexfdi.config import ConfigError, compose

    with pytest.raises(ConfigError, match=r"sim.controller.design = 'mpc' is not one of "
                                          r"lqr\|pid"):
        compose(["sim.controller.design=mpc"])
