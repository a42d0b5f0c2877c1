"""Dryden continuous turbulence (exact ZOH / Van Loan discretisation) and the 1-cosine gust.

Size (≈650 lines, one concern): the Dryden filter, its exact discretisation and its tests' reference
moments share the parameter layout I_*; the 1-cosine gust is 90 lines of it.

Public API (the time loop, loop.py, and dynamics.py call the njit kernels directly)::

    tp    = pack_turbulence(TurbulenceParams.from_config(sim.turbulence))  # float64[N_TURB_PARAMS]
    noise = turbulence_noise(seed, scenario_id, n_steps)        # float64[n_steps + 1, N_NOISE]
    x     = np.empty(N_TURB_STATES); vel6 = np.empty(6)
    dryden_init(tp, noise[0], x)                 # @njit: stationary start (no warm-up)
    dryden_output(x, tp, vel6)                   # @njit: (u v w p q r) at t_0
    for k in range(n_steps):                     # vel6 is the turbulence over step k
        dryden_step(x, V_k, dt, tp, noise[k + 1], x, vel6)   # @njit: advance to t_{k+1}
    hub_turbulence(vel6, r_hub, out_hub)         # @njit: (6,3) air velocity at each hub, body axes

    gp = pack_gust(GustParams.from_config(sim.gust))
    gust_velocity_earth(t, gp, out3)             # @njit: writes and returns (3,) earth axes, m/s
    gust_speed(t, gp)                            # @njit: scalar profile V_g(t), m/s

njit signatures (float64 C-contiguous arrays, no allocation of outputs, no Python objects):
    dryden_init(params_arr[N_TURB_PARAMS], noise_row[N_NOISE], out_x[N_TURB_STATES]) -> None
    dryden_step(x_turb[8], V, dt, params_arr, noise_row[8], out_x[8], out_vel6[6]) -> None
        V = airspeed (m/s; floored at ``min_airspeed`` inside), dt (s) > 0. ``out_x`` may be
        ``x_turb`` (in place). ``out_vel6`` = (u, v, w, p, q, r) at the *new* state, body axes,
        m/s and rad/s: the velocity of the air (wind) and the angular rate of the air field.
    dryden_output(x_turb[8], params_arr, out_vel6[6]) -> None
    dryden_transition(V, dt, params_arr, out_phi[8, 8], out_f[8, 8]) -> None
        the exact transition x_{k+1} = Φ x_k + F n_k (F Fᵀ = Q_d) used by dryden_step (tests,
        diagnostics).
    hub_turbulence(vel6[6], r_hub[6, 3], out[6, 3]) -> None        v_hub = v_cg + ω_turb × r_hub
    gust_speed(t, gust_arr[N_GUST_PARAMS]) -> float
    gust_velocity_earth(t, gust_arr, out3[3]) -> out3

State and noise layout (N_TURB_STATES = N_NOISE = 8):
    x = [u, a_v1, a_v2, x_r, a_w1, a_w2, x_q, p];  noise row = [n_u, n_v(3), n_w(3), n_p].
    The (v, r) and (w, q) blocks are 3-state systems; the exact discrete noise of a 3-state block is
    a 3-vector with covariance Q_d (one scalar per filter cannot reproduce Q_d), so each block
    consumes 3 unit normals per step. u and p consume one each ("independent seeds for u, v, w
    and p", physics-reference §4.1; q and r derive from w and v).

Model and interpretation decisions
----------------------------------
* Forms: MIL-F-8785C / MATLAB "Dryden Wind Turbulence Model (Continuous)" (physics-reference §4.1):
  H_u = σ_u √(2L_u/πV)/(1 + (L_u/V)s); H_v,w = σ √(L/πV)(1 + √3(L/V)s)/(1 + (L/V)s)²;
  H_p = σ_w √(0.8/V)(π/4b)^{1/6}/(L_w^{1/3}(1 + (4b/πV)s)); H_q = ∓(s/V)/(1 + (4b/πV)s)·H_w;
  H_r = ±(s/V)/(1 + (3b/πV)s)·H_v. They satisfy ∫₀^∞|H(jω)|² dω = σ², i.e. unit-σ² output for
  white noise of two-sided PSD π (autocorrelation π δ(τ)).
* "Length scale 0.6096 m" of the paper = the MATLAB block's wingspan b, which shapes p, q, r. The
  linear scales follow from the altitude (low altitude, h in ft): L_w = h, L_u = L_v =
  h/(0.177 + 0.000823h)^1.2; σ_w = 0.1·W20, σ_u = σ_v = σ_w/(0.177 + 0.000823h)^0.4. At h = 5 m:
  L_w = 5.0 m, L_u = L_v = 36.6 m. ``scale_length_override`` (m) replaces L_u = L_v = L_w (the
  other reading, peers.md §4.4; then also used in H_p); σ stays altitude-based. Default None.
* Sign variant ``angular_signs="-q+r"`` (default): q = −(s/V)/(1 + (4b/πV)s)·w and
  r = +(s/V)/(1 + (3b/πV)s)·v. Why: for a frozen field flown through at speed V, ∂w/∂x = ẇ/V and
  ∂v/∂x = v̇/V, and the hub formula v_hub = v_cg + ω × r gives w_hub = w − q·x_hub + p·y_hub and
  v_hub = v + r·x_hub − p·z_hub; matching the first-order Taylor expansion of the field
  (w_hub = w + x_hub ∂w/∂x + y_hub ∂w/∂y, v_hub = v + x_hub ∂v/∂x) needs q = −∂w/∂x, r = +∂v/∂x,
  p = ∂w/∂y. So "−q +r" is the variant under which ω_turb × r_hub reproduces the spatial gradient
  across the rotor positions. MATLAB's other variants "+q-r" and "+q+r" are selectable.
* Frozen field in space: with ξ = V t every filter is V-independent (time constants ∝ 1/V, gains
  ∝ V^{-1/2}, noise intensity ∝ V). So the transition over a step depends only on the distance
  s = V dt, and the stationary covariance P∞ does not depend on V at all. Consequences: (i) the
  exact discrete noise covariance is Q_d = P∞ − Φ P∞ Φᵀ (= Van Loan's ∫₀^dt e^{Aτ}BqBᵀe^{Aᵀτ}dτ
  for a stable A), (ii) the process stays exactly stationary (variance σ²) while V varies from step
  to step (V held over each step), (iii) the state is drawn from N(0, P∞) at t = 0, so there is no
  warm-up transient.
* Φ(s) in closed form: u, p are first-order (Φ = e^{−s/L}, F = σ√(1 − e^{−2s/L})); for v, w the
  2×2 companion block is a Jordan pair, exp = e^{−s/L}(I + (s/L)N) with N² = 0; the r (q) lag row
  uses φ-functions evaluated with non-positive arguments, so the near-coincident poles
  (L_v ≈ 3b/π under the override) cause no cancellation. F comes from a pivoted, semi-definite
  Cholesky of Q_d (Q_d is nearly rank one at small s). No tabulation over V. For scale: the
  simpler ZOH-held scalar noise N(0,1)·√(π/dt) (4 normals/step) is low by 0.02 % (q, default
  scales) to 0.5 % (q, 0.6096 m override) at dt = 10 ms; the exact form removes even that.
* V is the airspeed; MATLAB's block uses it as such. Recommended for the caller: the norm of the
  body velocity relative to the mean (gust) wind, *without* the turbulence itself (no algebraic
  loop); floored at ``min_airspeed`` (1 m/s, hover). Altitude is held at 5 m (fixed σ, L) as in
  the paper. Outputs are body-axis components (the filters are applied in body axes; at the
  level, ψ = 0 flight of the study the heading and body frames differ by the small trim angles).
* Turbulence at the rotors: v_hub = v_cg + ω_turb × r_hub; no angular turbulence on the fuselage.
* Gust: V_g(t) = 0 before start; (V_m/2)(1 − cos(π(t − t0)/rise)); V_m over hold;
  (V_m/2)(1 + cos(π(t − t1)/fall)); 0 after (physics-reference §4.2). C¹ at every knot. Vector gust
  V_g(t)·e with e the normalised direction in earth (NED) axes; the caller rotates it to body
  axes and adds it to every hub together with the turbulence.
* Seeds: ``scenario_seed_sequence(seed, scenario_id, stream)`` =
  SeedSequence(seed, spawn_key=(sha256(scenario_id)[:8], sha256(stream)[:8])); same seed and id ⇒
  bit-identical noise; different ids (or streams, e.g. "sensors") ⇒ independent streams.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

try:  # the project's config error type; plain ValueError subclass if config is unavailable
    from hexfdi.config import ConfigError
except ImportError:  # pragma: no cover - only when hexfdi.config is absent or mid-import

    class ConfigError(ValueError):
        """A configuration value outside its allowed range."""


KT = 1852.0 / 3600.0  # m/s per knot
FT = 0.3048  # m per foot
LOW_ALTITUDE_LIMIT = 1000.0 * FT  # m, MIL-F-8785C low-altitude model holds below 1000 ft
W20_KT = {"none": 0.0, "light": 15.0, "moderate": 30.0, "severe": 45.0}
SIGN_VARIANTS = {"-q+r": (-1.0, 1.0), "+q-r": (1.0, -1.0), "+q+r": (1.0, 1.0)}
SQRT3 = math.sqrt(3.0)

N_TURB_STATES = 8
N_NOISE = 8

# params_arr layout (float64[N_TURB_PARAMS]); P∞ blocks are stored row-major 3×3.
I_ENABLED, I_ANGULAR, I_VMIN = 0, 1, 2
I_SIG_U, I_L_U = 3, 4
I_G_V, I_L_V, I_LR, I_SIGN_R = 5, 6, 7, 8
I_G_W, I_L_W, I_LQ, I_SIGN_Q = 9, 10, 11, 12
I_SIG_P, I_LP = 13, 14
I_TOL = 15
I_PV, I_PW = 16, 25  # stationary covariance of (a_v1, a_v2, x_r) and (a_w1, a_w2, x_q)
I_FV, I_FW = 34, 43  # semi-definite Cholesky factors of those (initial draw)
N_TURB_PARAMS = 52

# gust_arr layout
G_KIND, G_VM, G_EX, G_EY, G_EZ, G_T0, G_RISE, G_HOLD, G_FALL = range(9)
N_GUST_PARAMS = 9
GUST_KINDS = {"none": 0.0, "one_minus_cosine": 1.0}


# --------------------------------------------------------------------------------------------
# Turbulence parameters
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TurbulenceParams:
    """Dryden turbulence settings (MIL-F-8785C low altitude, physics-reference §4.1).

    ``w20_kt`` None: W20 from ``level`` (light 15, moderate 30, severe 45 kt, ``W20_KT``); set:
    it replaces the table value. Built from ``sim.turbulence`` by :meth:`from_config`; the
    fields have no defaults and no range checks of their own (declared once, in
    ``hexfdi.config.TurbulenceConfig``, and checked by the config validator).
    """

    level: str
    w20_kt: float | None
    altitude: float  # m
    wingspan: float  # m, b (the study's "length scale", hub-to-hub distance)
    min_airspeed: float  # m/s, floor of V in the filters (hover)
    scale_length_override: float | None  # m, replaces L_u = L_v = L_w
    angular: bool  # p, q, r on/off
    angular_signs: str

    @classmethod
    def from_config(cls, cfg) -> TurbulenceParams:
        """From ``sim.turbulence`` (hexfdi.config.TurbulenceConfig, validated)."""
        override = cfg.scale_length_override
        return cls(
            level=str(cfg.level),
            w20_kt=None if cfg.w20_kt is None else float(cfg.w20_kt),
            altitude=float(cfg.altitude),
            wingspan=float(cfg.wingspan),
            min_airspeed=float(cfg.min_airspeed),
            scale_length_override=None if override is None else float(override),
            angular=bool(cfg.angular),
            angular_signs=str(cfg.angular_signs),
        )


@dataclass(frozen=True)
class DrydenScales:
    """Intensities (m/s, rad/s) and scale lengths (m) of the Dryden filters."""

    sigma_u: float
    sigma_v: float
    sigma_w: float
    L_u: float
    L_v: float
    L_w: float
    sigma_p: float  # rms roll-rate turbulence (V-independent)
    w20: float  # m/s


def dryden_intensities(params: TurbulenceParams) -> DrydenScales:
    """σ_u, σ_v, σ_w, L_u, L_v, L_w (MIL-F-8785C low altitude) and σ_p."""
    w20 = (W20_KT[params.level] if params.w20_kt is None else float(params.w20_kt)) * KT
    h_ft = params.altitude / FT
    c = 0.177 + 0.000823 * h_ft  # MIL-F-8785C low altitude, h in ft
    L_w = params.altitude  # L_w = h
    L_u = L_v = (h_ft / c**1.2) * FT
    sigma_w = 0.1 * w20
    sigma_u = sigma_v = sigma_w / c**0.4
    if params.scale_length_override is not None:
        L_u = L_v = L_w = float(params.scale_length_override)
    b = params.wingspan
    # ∫₀^∞|H_p|² dω = K_p² π/(2T_p) with K_p = σ_w√(0.8/V)(π/4b)^{1/6}/L_w^{1/3}, T_p = 4b/(πV)
    sigma_p = sigma_w * math.sqrt(0.1 * math.pi**2 * (math.pi / (4.0 * b)) ** (1.0 / 3.0)
                                  / (b * L_w ** (2.0 / 3.0)))
    return DrydenScales(sigma_u, sigma_v, sigma_w, L_u, L_v, L_w, sigma_p, w20)


def _block_matrices(L: float, G: float, ell: float) -> tuple[np.ndarray, np.ndarray]:
    """Spatial (per metre) A₁, B₁ of a 3-state (v, r) or (w, q) block; noise intensity π."""
    # (1 + L s̃)² z = ñ with a1 = z, a2 = L z'; x_lag' = (G(a1 + √3 a2) − x_lag)/ell
    A = np.array([[0.0, 1.0 / L, 0.0],
                  [-1.0 / L, -2.0 / L, 0.0],
                  [G / ell, SQRT3 * G / ell, -1.0 / ell]])
    B = np.array([0.0, 1.0 / L, 0.0])
    return A, B


def _stationary_cov(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    from scipy.linalg import solve_continuous_lyapunov

    P = solve_continuous_lyapunov(A, -math.pi * np.outer(B, B))
    return 0.5 * (P + P.T)


def pack_turbulence(params: TurbulenceParams) -> np.ndarray:
    """Flat float64 array for the njit kernels (layout: the I_* constants of this module)."""
    sc = dryden_intensities(params)
    b = params.wingspan
    sign_q, sign_r = SIGN_VARIANTS[params.angular_signs]
    arr = np.zeros(N_TURB_PARAMS)
    enabled = sc.sigma_w > 0.0
    arr[I_ENABLED] = 1.0 if enabled else 0.0
    arr[I_ANGULAR] = 1.0 if params.angular else 0.0
    arr[I_VMIN] = params.min_airspeed
    arr[I_SIG_U], arr[I_L_U] = sc.sigma_u, sc.L_u
    G_v = sc.sigma_v * math.sqrt(sc.L_v / math.pi)  # spatial gain of H_v
    G_w = sc.sigma_w * math.sqrt(sc.L_w / math.pi)
    l_r, l_q = 3.0 * b / math.pi, 4.0 * b / math.pi  # T_r·V, T_q·V
    arr[I_G_V], arr[I_L_V], arr[I_LR], arr[I_SIGN_R] = G_v, sc.L_v, l_r, sign_r
    arr[I_G_W], arr[I_L_W], arr[I_LQ], arr[I_SIGN_Q] = G_w, sc.L_w, l_q, sign_q
    arr[I_SIG_P], arr[I_LP] = sc.sigma_p, 4.0 * b / math.pi
    P_v = _stationary_cov(*_block_matrices(sc.L_v, G_v, l_r))
    P_w = _stationary_cov(*_block_matrices(sc.L_w, G_w, l_q))
    scale = max(P_v.max(), P_w.max(), sc.sigma_u**2, sc.sigma_p**2, 1e-300)
    arr[I_TOL] = 64.0 * np.finfo(float).eps * scale  # round-off floor of Q_d = P∞ − ΦP∞Φᵀ
    arr[I_PV:I_PV + 9] = P_v.ravel()
    arr[I_PW:I_PW + 9] = P_w.ravel()
    F = np.zeros((3, 3))
    _psd_factor3(P_v.copy(), arr[I_TOL], F)
    arr[I_FV:I_FV + 9] = F.ravel()
    _psd_factor3(P_w.copy(), arr[I_TOL], F)
    arr[I_FW:I_FW + 9] = F.ravel()
    return arr


# --------------------------------------------------------------------------------------------
# Seeds and noise
# --------------------------------------------------------------------------------------------


def _stable_key(text: str) -> int:
    """64-bit integer from sha256(text): stable across runs, platforms and Python versions."""
    return int.from_bytes(hashlib.sha256(text.encode("utf-8")).digest()[:8], "big")


def scenario_seed_sequence(seed: int, scenario_id: str, stream: str) -> np.random.SeedSequence:
    """SeedSequence of one random stream of one scenario (turbulence, sensors, ...)."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ConfigError(f"seed = {seed!r} is outside the allowed range [0, inf) (integer)")
    if not isinstance(scenario_id, str) or not scenario_id:
        raise ConfigError(f"scenario_id = {scenario_id!r} must be a non-empty string")
    if not isinstance(stream, str) or not stream:
        raise ConfigError(f"stream = {stream!r} must be a non-empty string")
    return np.random.SeedSequence(int(seed),
                                  spawn_key=(_stable_key(scenario_id), _stable_key(stream)))


def turbulence_noise(seed: int, scenario_id: str, n_steps: int,
                     stream: str = "turbulence") -> np.ndarray:
    """Unit normals for a whole record: row 0 for dryden_init, row k + 1 for step k."""
    if isinstance(n_steps, bool) or not isinstance(n_steps, int | np.integer) or n_steps < 0:
        raise ConfigError(f"n_steps = {n_steps!r} is outside the allowed range [0, inf) (integer)")
    rng = np.random.default_rng(scenario_seed_sequence(seed, scenario_id, stream))
    return rng.standard_normal((int(n_steps) + 1, N_NOISE))


# --------------------------------------------------------------------------------------------
# njit kernels: Dryden filters
# --------------------------------------------------------------------------------------------


@njit(cache=True)
def _phi1(z):
    # φ₁(z) = ∫₀¹ e^{zθ} dθ = (e^z − 1)/z; expm1 keeps it accurate near 0
    if z == 0.0:
        return 1.0
    return math.expm1(z) / z


@njit(cache=True)
def _phi2(z):
    # φ₂(z) = ∫₀¹ θ e^{zθ} dθ = (e^z(z − 1) + 1)/z²; series Σ z^k/(k!(k + 2)) near 0
    if abs(z) < 1.0:
        term = 1.0
        acc = 0.5
        for k in range(1, 24):
            term *= z / k
            acc += term / (k + 2)
            if abs(term) < 1e-17:  # |z| < 1: remainder below round-off of acc ≥ 1/3
                break
        return acc
    return (math.exp(z) * (z - 1.0) + 1.0) / (z * z)


@njit(cache=True)
def _psd_factor3(Q, tol, F):
    """F with F Fᵀ = Q (3×3, symmetric PSD) by diagonally pivoted Cholesky; pivots ≤ tol dropped.

    Q is overwritten (it holds the Schur complements). Pivoting on the largest remaining
    diagonal keeps the nearly rank-one Q_d of short steps well conditioned.
    """
    for i in range(3):
        for j in range(3):
            F[i, j] = 0.0
    used0 = used1 = used2 = False
    for k in range(3):
        jp = -1
        dmax = tol
        if not used0 and Q[0, 0] > dmax:
            dmax = Q[0, 0]
            jp = 0
        if not used1 and Q[1, 1] > dmax:
            dmax = Q[1, 1]
            jp = 1
        if not used2 and Q[2, 2] > dmax:
            dmax = Q[2, 2]
            jp = 2
        if jp < 0:
            break
        if jp == 0:
            used0 = True
        elif jp == 1:
            used1 = True
        else:
            used2 = True
        piv = math.sqrt(Q[jp, jp])
        for i in range(3):
            F[i, k] = Q[i, jp] / piv
        for i in range(3):
            for j in range(3):
                Q[i, j] -= F[i, k] * F[j, k]


@njit(cache=True)
def _block_transition(s, L, G, ell, P, tol, Phi, F, Q):
    """Exact Φ = exp(A₁ s) and F (F Fᵀ = P∞ − Φ P∞ Φᵀ) of a 3-state block over distance s.

    Phi, F, Q: (3, 3) outputs/scratch (Q is overwritten).
    """
    alpha = 1.0 / L
    beta = 1.0 / ell
    rho = alpha * s
    E = math.exp(-rho)
    # (1 + L s̃)² companion block = α(−I + N), N² = 0  ⇒  exp = e^{−αs}(I + αs N)
    Phi[0, 0] = E * (1.0 + rho)
    Phi[0, 1] = E * rho
    Phi[1, 0] = -E * rho
    Phi[1, 1] = E * (1.0 - rho)
    Phi[0, 2] = 0.0
    Phi[1, 2] = 0.0
    Phi[2, 2] = math.exp(-beta * s)
    # lag row: ∫₀^s β e^{−β(s−σ)} c e^{A σ} dσ, c = G[1, √3]; φ-functions at arguments ≤ 0
    z = (beta - alpha) * s
    if z <= 0.0:
        e0 = math.exp(-beta * s)
        I0 = beta * s * e0 * _phi1(z)
        I1 = alpha * beta * s * s * e0 * _phi2(z)
    else:
        I0 = beta * s * E * _phi1(-z)
        I1 = alpha * beta * s * s * E * (_phi1(-z) - _phi2(-z))
    Phi[2, 0] = G * (I0 + (1.0 - SQRT3) * I1)
    Phi[2, 1] = G * (SQRT3 * I0 + (1.0 - SQRT3) * I1)
    # Q_d = P∞ − Φ P∞ Φᵀ (Van Loan integral for stable A; P∞ is V-independent)
    for i in range(3):
        for j in range(i, 3):
            acc = 0.0
            for m in range(3):
                pm = 0.0
                for n in range(3):
                    pm += P[m, n] * Phi[j, n]
                acc += Phi[i, m] * pm
            Q[i, j] = P[i, j] - acc
            Q[j, i] = Q[i, j]
    _psd_factor3(Q, tol, F)


@njit(cache=True)
def dryden_output(x_turb, params_arr, out_vel6):
    """(u, v, w, p, q, r) in body axes (m/s, rad/s) from the filter state."""
    if params_arr[I_ENABLED] == 0.0:
        for i in range(6):
            out_vel6[i] = 0.0
        return
    v = params_arr[I_G_V] * (x_turb[1] + SQRT3 * x_turb[2])  # (1 + √3 L s̃) numerator
    w = params_arr[I_G_W] * (x_turb[4] + SQRT3 * x_turb[5])
    out_vel6[0] = x_turb[0]
    out_vel6[1] = v
    out_vel6[2] = w
    if params_arr[I_ANGULAR] != 0.0:
        out_vel6[3] = x_turb[7]
        # s̃/(1 + ℓ s̃)·y = (y − lag(y))/ℓ : H_q, H_r of §4.1 with the chosen signs
        out_vel6[4] = params_arr[I_SIGN_Q] * (w - x_turb[6]) / params_arr[I_LQ]
        out_vel6[5] = params_arr[I_SIGN_R] * (v - x_turb[3]) / params_arr[I_LR]
    else:
        out_vel6[3] = 0.0
        out_vel6[4] = 0.0
        out_vel6[5] = 0.0


@njit(cache=True)
def dryden_init(params_arr, noise_row, out_x):
    """Draw the filter state from its stationary distribution N(0, P∞): no warm-up transient."""
    out_x[0] = params_arr[I_SIG_U] * noise_row[0]
    out_x[7] = params_arr[I_SIG_P] * noise_row[7]
    for i in range(3):
        av = 0.0
        aw = 0.0
        for k in range(3):
            av += params_arr[I_FV + 3 * i + k] * noise_row[1 + k]
            aw += params_arr[I_FW + 3 * i + k] * noise_row[4 + k]
        out_x[1 + i] = av
        out_x[4 + i] = aw


@njit(cache=True)
def _scalar_ou(x, s, L, sigma, n):
    # exact first-order Markov step over distance s: x' = e^{−s/L} x + σ√(1 − e^{−2s/L}) n
    return math.exp(-s / L) * x + sigma * math.sqrt(-math.expm1(-2.0 * s / L)) * n


@njit(cache=True)
def dryden_step(x_turb, V, dt, params_arr, noise_row, out_x, out_vel6):
    """Advance the Dryden filters by dt at airspeed V (held over the step), exact in law."""
    Vf = V if V > params_arr[I_VMIN] else params_arr[I_VMIN]
    s = Vf * dt  # distance flown through the frozen field
    tol = params_arr[I_TOL]
    Pv = params_arr[I_PV:I_PV + 9].reshape((3, 3))
    Pw = params_arr[I_PW:I_PW + 9].reshape((3, 3))
    work = np.empty(33)  # the only allocation: Φ, F, Q scratch and the two new block states
    Phi = work[0:9].reshape((3, 3))
    F = work[9:18].reshape((3, 3))
    Q = work[18:27].reshape((3, 3))
    xv = work[27:30]
    xw = work[30:33]
    _block_transition(s, params_arr[I_L_V], params_arr[I_G_V], params_arr[I_LR], Pv, tol, Phi, F,
                      Q)
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += Phi[i, k] * x_turb[1 + k] + F[i, k] * noise_row[1 + k]
        xv[i] = acc
    _block_transition(s, params_arr[I_L_W], params_arr[I_G_W], params_arr[I_LQ], Pw, tol, Phi, F,
                      Q)
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += Phi[i, k] * x_turb[4 + k] + F[i, k] * noise_row[4 + k]
        xw[i] = acc
    u = _scalar_ou(x_turb[0], s, params_arr[I_L_U], params_arr[I_SIG_U], noise_row[0])
    p = _scalar_ou(x_turb[7], s, params_arr[I_LP], params_arr[I_SIG_P], noise_row[7])
    out_x[0] = u
    for i in range(3):
        out_x[1 + i] = xv[i]
        out_x[4 + i] = xw[i]
    out_x[7] = p
    dryden_output(out_x, params_arr, out_vel6)


@njit(cache=True)
def dryden_transition(V, dt, params_arr, out_phi, out_f):
    """The 8×8 Φ and F of dryden_step at (V, dt): x_{k+1} = Φ x_k + F n_k."""
    Vf = V if V > params_arr[I_VMIN] else params_arr[I_VMIN]
    s = Vf * dt
    tol = params_arr[I_TOL]
    for i in range(8):
        for j in range(8):
            out_phi[i, j] = 0.0
            out_f[i, j] = 0.0
    Phi = np.empty((3, 3))
    F = np.empty((3, 3))
    Q = np.empty((3, 3))
    for blk in range(2):
        base = 1 + 3 * blk
        if blk == 0:
            P = params_arr[I_PV:I_PV + 9].reshape((3, 3))
            _block_transition(s, params_arr[I_L_V], params_arr[I_G_V], params_arr[I_LR], P,
                              tol, Phi, F, Q)
        else:
            P = params_arr[I_PW:I_PW + 9].reshape((3, 3))
            _block_transition(s, params_arr[I_L_W], params_arr[I_G_W], params_arr[I_LQ], P,
                              tol, Phi, F, Q)
        for i in range(3):
            for j in range(3):
                out_phi[base + i, base + j] = Phi[i, j]
                out_f[base + i, base + j] = F[i, j]
    out_phi[0, 0] = math.exp(-s / params_arr[I_L_U])
    out_f[0, 0] = params_arr[I_SIG_U] * math.sqrt(-math.expm1(-2.0 * s / params_arr[I_L_U]))
    out_phi[7, 7] = math.exp(-s / params_arr[I_LP])
    out_f[7, 7] = params_arr[I_SIG_P] * math.sqrt(-math.expm1(-2.0 * s / params_arr[I_LP]))


@njit(cache=True)
def hub_turbulence(vel6, r_hub, out):
    """Air velocity at each hub, body axes: v_hub = v_cg + ω_turb × r_hub (physics-ref §4.1)."""
    u, v, w, p, q, r = vel6[0], vel6[1], vel6[2], vel6[3], vel6[4], vel6[5]
    for i in range(r_hub.shape[0]):
        x, y, z = r_hub[i, 0], r_hub[i, 1], r_hub[i, 2]
        out[i, 0] = u + q * z - r * y
        out[i, 1] = v + r * x - p * z
        out[i, 2] = w + p * y - q * x


# --------------------------------------------------------------------------------------------
# 1-cosine gust
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GustParams:
    """Time-based 1-cosine gust (physics-reference §4.2); direction in earth (NED) axes.

    ``direction`` is normalised internally; with kind "none" it is ignored. Built from
    ``sim.gust`` by :meth:`from_config`; no defaults and no range checks of its own (declared
    once, in ``hexfdi.config.GustConfig``, and checked by the config validator).
    """

    kind: str
    magnitude: float  # m/s, V_m
    direction: tuple[float, float, float]
    start: float  # s
    rise: float  # s
    hold: float  # s
    fall: float  # s

    def unit_direction(self) -> np.ndarray:
        d = np.asarray(self.direction, dtype=float)
        n = np.linalg.norm(d)
        return d / n if n > 0.0 else np.zeros(3)

    @classmethod
    def from_config(cls, cfg) -> GustParams:
        """From ``sim.gust`` (hexfdi.config.GustConfig, validated)."""
        return cls(kind=str(cfg.kind), magnitude=float(cfg.magnitude),
                   direction=tuple(float(c) for c in cfg.direction),
                   start=float(cfg.start), rise=float(cfg.rise),
                   hold=float(cfg.hold), fall=float(cfg.fall))


def pack_gust(params: GustParams) -> np.ndarray:
    """Flat float64 array for gust_speed / gust_velocity_earth (layout: the G_* constants)."""
    arr = np.zeros(N_GUST_PARAMS)
    arr[G_KIND] = GUST_KINDS[params.kind]
    arr[G_VM] = params.magnitude
    arr[G_EX:G_EZ + 1] = params.unit_direction()
    arr[G_T0], arr[G_RISE], arr[G_HOLD], arr[G_FALL] = (params.start, params.rise, params.hold,
                                                        params.fall)
    return arr


def calm_gust() -> np.ndarray:
    """The packed gust of kind "none": the kernels return no gust wind, whatever the other
    entries hold (``gust_speed`` tests the kind first)."""
    return np.zeros(N_GUST_PARAMS)  # G_KIND = GUST_KINDS["none"] = 0


@njit(cache=True)
def gust_speed(t, gust_arr):
    """V_g(t) of the 1-cosine profile (physics-reference §4.2), m/s."""
    if gust_arr[G_KIND] == 0.0:
        return 0.0
    Vm = gust_arr[G_VM]
    tau = t - gust_arr[G_T0]
    if tau < 0.0:
        return 0.0
    rise = gust_arr[G_RISE]
    if tau < rise:
        return 0.5 * Vm * (1.0 - math.cos(math.pi * tau / rise))
    tau -= rise
    if tau < gust_arr[G_HOLD]:
        return Vm
    tau -= gust_arr[G_HOLD]
    fall = gust_arr[G_FALL]
    if tau < fall:
        return 0.5 * Vm * (1.0 + math.cos(math.pi * tau / fall))
    return 0.0


@njit(cache=True)
def gust_velocity_earth(t, gust_arr, out3):
    """Gust air velocity V_g(t)·e in earth (NED) axes, m/s; writes and returns out3."""
    vg = gust_speed(t, gust_arr)
    out3[0] = vg * gust_arr[G_EX]
    out3[1] = vg * gust_arr[G_EY]
    out3[2] = vg * gust_arr[G_EZ]
    return out3
