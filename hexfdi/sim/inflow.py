"""Finite-state dynamic inflow: Peters–He wake (generic M×S, default 3×4) and Pitt–Peters 3-state.

Size (≈820 lines, one concern): the wake tables, the L(χ) assembly and its solve share the
flat-table header layout (_H_*); splitting them would export those private offsets.

Physics-reference §2.2–2.3. Everything is non-dimensional on ΩR (the dimensional m/s states used by
``rotor.py`` are converted there). Time-invariant tables are built here once in pure Python and
packed into one flat float64 array (``build_inflow_table``); the time-varying pieces (the gain
matrix L(χ) assembled from powers of X = tan(χ/2), its solve, the vortex-ring-guarded flow
parameters and the state derivative) are ``@njit`` kernels over that array. L(X) depends on the
wake skew only, so the table also holds L(X)⁻¹ and dL⁻¹/dX on X = k/256 (cubic Hermite at run
time, 1e-10 relative): ``inflow_damping`` interpolates instead of assembling and solving
(``inflow_damping_solve`` is the direct reference), and ``damping_jacobian`` gives ∂([V]L⁻¹x)/∂x
for the rotor's analytic inflow Jacobian.

Conventions
-----------
* State order: cosine states (r, j) r-major, j = r+1, r+3, … with j−1 ≤ S; then sine states for
  r ≥ 1 in the same order. For (M, S) = (3, 4): cos (0,1)(0,3)(0,5)(1,2)(1,4)(2,3)(2,5)(3,4),
  sin (1,2)(1,4)(2,3)(2,5)(3,4) — 13 states.
* λ_i(r̄, ψ) = Σ φ_j^r(r̄)[α_j^r cos rψ + β_j^r sin rψ], ψ from the downstream direction in the
  spin sense (wind frame). ``rotor.py`` rotates hub-frame states into this frame.
* Equation (per block): K x' + [V] L⁻¹ x = ½ τ, ( )' = d/dτ, τ = Ωt (§2.2).
  Pitt–Peters is written in the same form with x = (λ_0, λ_c | λ_s), K = M_PP and τ = 2·(C_T, C_M |
  C_L), so one kernel serves both.
* Equation form (fidelity study H4, ``sim.rotor.inflow_form``): the default is the published
  order [V] L⁻¹ with V_T on the (0,1) state and V on all others (Peters & He; the open codes
  OpenCOPTER (Huang–Peters, "V*L_c_inv*M_c"), BladeAD (α = L [V]⁻¹ τ) and the MATLAB
  Peters_dynamic_inflow (L*inv(V_mat)*C) order it the same way). "linv_v" (L⁻¹ [V]) and
  ``vt_all_axisymmetric`` (V_T on every r = 0 state) are options. Measured in hover at the 3 kg
  thrust (tests/sim/test_fidelity.py): the default's inflow is almost uniform (λ/λ_BEMT 1.23 at
  r̄ = 0.2 … 0.87 at the tip), L⁻¹[V] follows blade-element momentum theory within 8 %
  (0.92 … 1.06), V_T-all overshoots it (0.77 … 1.13); hover power +3.2 % and +7.2 % over the
  default, rotor speed +1.4 % and +3.1 %.
* Odd-branch Γ factor: π/2 with sgn(r−m) (§2.2 caveat; Ferreira et al., TEMA 22(2) 2021). The sign
  makes the fore–aft load moment lower the mean inflow (aft loading sheds its wake away from the
  disk). The Pitt–Peters L̃ is used with the *same* sign in its (λ_0, C_M) entry, i.e.
  L̃_13 = −(15π/64)X with C_M = Σ r dF_z cosψ (aft loading positive). The reference table prints
  +(15π/64)X symmetric; that form belongs to the nose-up-positive C_M convention of Pitt & Peters
  (1981), and with this module's C_M sign it would contradict the Peters–He 3-state limit.

Vortex-ring guard (physics-reference §2.2 flow parameters, issue "Atmosphere and faults")
---------------------------------------------------------------------------------------
Momentum theory's V_T = |λ_c + λ_m| vanishes in descent at λ_c ≈ −λ_m, which makes the steady
inflow singular and the dynamic model undamped. We replace the axial part λ = λ_c + λ_m by
λ_eff = |λ_m|·G(λ_c/λ_m), where G is the steady-axial-flight V_T/λ_m implied by
  * climb (ξ = λ_c/λ_m ≥ 0): momentum theory, G = 1 + ξ (exact Peters–He value);
  * vortex-ring / turbulent-wake states: Leishman's empirical curve
    v_i/v_h = 1 + k1 x + k2 x² + k3 x³ + k4 x⁴, x = V_c/v_h, k = (−1.125, −1.372, −1.718, −0.655)
    (Leishman, Principles of Helicopter Aerodynamics, 2nd ed. 2006, §2.14; κ set to 1 so the curve
    meets ideal momentum theory at V_c = 0). On this curve λ_m V_T = λ_h² gives G = (v_h/v_i)²
    along ξ = x/(v_i/v_h);
  * windmill brake: momentum theory again, G = |1 + ξ|, joined where the empirical curve crosses it
    (x = −2).
G and G' are tabulated against ξ at build time (cubic Hermite at run time). Vortex ring needs
near-axial flow, so the empirical branch fades with edgewise flow:
λ_eff = w·|λ_m|G + (1 − w)·|λ_c + λ_m|, w = exp(−(μ/λ_m)²) (our choice, [E]). Then
V_T = sqrt(μ² + λ_eff²) and the mass-flow parameter V = d(λ_m V_T)/dλ_m at fixed (μ, λ_c), floored
at V_T so that every state keeps at least the damping of the mean inflow (the physical vortex-ring
instability, dV/dλ_m < 0, is not reproduced; the model stays bounded instead). Outside the
vortex-ring band both reduce exactly to Peters & He's V_T and V. The wake skew uses the same axial
part: χ = atan2(μ, λ_eff) ∈ [0, π/2], so X = tan(χ/2) ≤ 1 where L stays positive definite.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

# Leishman's empirical induced-velocity polynomial (vortex-ring and turbulent-wake states).
LEISHMAN_K = (-1.125, -1.372, -1.718, -0.655)

KIND_PETERS_HE = 0
KIND_PITT_PETERS = 1

# Order of the mass-flow matrix and the gain matrix in the damping term (fidelity study H4):
# "v_linv" K x' + [V] L⁻¹ x = ½τ (Peters & He; the default, module docstring) or "linv_v"
# K x' + L⁻¹ [V] x = ½τ (steady x = [V]⁻¹ L ½τ). They coincide when every state has the same
# mass flow; they differ in how V_T of the (0,1) state and V of the others are distributed.
INFLOW_FORMS = ("v_linv", "linv_v")
FORM_V_LINV, FORM_LINV_V = 0, 1

# ---- flat-table header layout (indices into the float64 table) --------------------------------
_H_KIND, _H_NX, _H_NC, _H_NS, _H_NPOW, _H_MMAX, _H_LAMM = 0, 1, 2, 3, 4, 5, 6
_H_NG, _H_XI0, _H_DXI, _H_NPOLY = 7, 8, 9, 10
_H_OFF_M, _H_OFF_K, _H_OFF_PROJ, _H_OFF_VT = 11, 12, 13, 14
_H_OFF_AC, _H_OFF_AS, _H_OFF_G, _H_OFF_POLY = 15, 16, 17, 18
_H_NLX, _H_OFF_LINV = 19, 20
_H_FORM = 21  # FORM_V_LINV (0) or FORM_LINV_V (1): the order of [V] and L⁻¹ (``INFLOW_FORMS``)
HEADER_LEN = 24
# L(X)⁻¹ is tabulated on X = k/N_LINV, k = 0 … N_LINV, with its exact X-derivative
# −L⁻¹ L_X L⁻¹ (cubic Hermite at run time: relative error 1e-10 at N = 256, h⁴ convergence;
# tests/sim/test_inflow.py), replacing an assembly and a solve per rotor call.
N_LINV = 256


# ================================================================================================
# Pure-python builders
# ================================================================================================


def double_factorial(n: int) -> int:
    """n!! with the convention (−1)!! = 0!! = 1."""
    out = 1
    while n > 1:
        out *= n
        n -= 2
    return out


def H_coef(r: int, j: int) -> float:
    """H_j^r = (j+r−1)!!(j−r−1)!! / [(j+r)!!(j−r)!!] (§2.2)."""
    return (double_factorial(j + r - 1) * double_factorial(j - r - 1)) / (
        double_factorial(j + r) * double_factorial(j - r)
    )


def shape_poly(r: int, j: int) -> np.ndarray:
    """Coefficients c_q of φ_j^r(r̄) = Σ_q c_q r̄^q (index q = power), §2.2 radial shape function."""
    c = np.zeros(j)
    scale = math.sqrt((2 * j + 1) * H_coef(r, j))
    for q in range(r, j, 2):
        num = (-1) ** ((q - r) // 2) * double_factorial(j + q)
        den = double_factorial(q - r) * double_factorial(q + r) * double_factorial(j - q - 1)
        c[q] = scale * num / den
    return c


def shape_function(r: int, j: int, rbar) -> np.ndarray:
    """φ_j^r evaluated at r̄ (array-like)."""
    return np.polynomial.polynomial.polyval(np.asarray(rbar, dtype=float), shape_poly(r, j))


def peters_he_states(M: int, S: int) -> tuple[list[tuple[int, int]], list[tuple[int, int]]]:
    """(cosine, sine) lists of (r, j): harmonics r ≤ M, radial functions with j − 1 ≤ S."""
    if M < 0 or S < 0 or S < M:
        raise ValueError(f"Peters–He truncation needs 0 ≤ M ≤ S, got M={M}, S={S}")
    cos_states = [(r, j) for r in range(M + 1) for j in range(r + 1, S + 2, 2)]
    sin_states = [(r, j) for (r, j) in cos_states if r >= 1]
    return cos_states, sin_states


def apparent_mass(r: int, j: int) -> float:
    """K_j^r = (2/π) H_j^r (§2.2)."""
    return 2.0 / math.pi * H_coef(r, j)


def gamma_coef(r: int, j: int, m: int, n: int) -> float:
    """Γ_jn^rm (§2.2): even branch closed form, odd branch with the π/2 convention."""
    if (r + m) % 2 == 0:
        sign = (-1) ** ((n + j - 2 * r) // 2)
        return (
            sign * 2.0 * math.sqrt((2 * n + 1) * (2 * j + 1))
            / (math.sqrt(H_coef(m, n) * H_coef(r, j)) * (j + n) * (j + n + 2) * ((j - n) ** 2 - 1))
        )
    if abs(j - n) == 1:
        return (
            (math.pi / 2.0) * math.copysign(1.0, r - m)
            / (math.sqrt(H_coef(m, n) * H_coef(r, j)) * math.sqrt((2 * n + 1) * (2 * j + 1)))
        )
    return 0.0


def gain_matrix_powers(
    states: list[tuple[int, int]], sine: bool
) -> np.ndarray:
    """A[p] with L(X) = Σ_p X^p A[p] for one block (§2.2 gain matrices); p = 0 … 2·max(r)."""
    n = len(states)
    m_max = max((r for r, _ in states), default=0)
    A = np.zeros((2 * m_max + 1, n, n))
    for a, (r, j) in enumerate(states):
        for b, (m, nn) in enumerate(states):
            g = gamma_coef(r, j, m, nn)
            if g == 0.0:
                continue
            l_min = min(r, m)
            if not sine and r == 0:
                A[m, a, b] += g
            else:
                sgn = (-1) ** l_min if not sine else -((-1) ** l_min)
                A[abs(m - r), a, b] += g
                A[m + r, a, b] += sgn * g
    return A


def gain_matrix(A: np.ndarray, X: float) -> np.ndarray:
    """Assemble L(X) = Σ_p X^p A[p] (Python reference for tests)."""
    return sum(X**p * A[p] for p in range(A.shape[0]))


@dataclass(frozen=True)
class InflowModel:
    """Python-side description of an inflow model (what the flat table encodes)."""

    kind: int
    cos_states: tuple[tuple[int, int], ...]
    sin_states: tuple[tuple[int, int], ...]
    K: np.ndarray  # apparent mass, all states (cos then sin)
    proj: np.ndarray  # load projection factor per state (1/(2π), 1/π; PP: 2/π)
    poly: np.ndarray  # (n_x, n_poly) radial shape polynomial coefficients
    harmonic: np.ndarray  # r per state
    use_vt: np.ndarray  # 1 where [V] uses V_T, else the mass-flow V
    Ac: np.ndarray
    As: np.ndarray

    @property
    def n_states(self) -> int:
        return len(self.cos_states) + len(self.sin_states)


def peters_he_model(M: int = 3, S: int = 4, vt_all_axisymmetric: bool = False) -> InflowModel:
    """Peters–He (M, S) model. [V] = diag(V_T for (0,1), V otherwise) unless
    ``vt_all_axisymmetric`` (then V_T for every r = 0 state, a variant some codes use)."""
    cos_s, sin_s = peters_he_states(M, S)
    allst = cos_s + sin_s
    n_poly = S + 1
    poly = np.zeros((len(allst), n_poly))
    for k, (r, j) in enumerate(allst):
        c = shape_poly(r, j)
        poly[k, : len(c)] = c
    return InflowModel(
        kind=KIND_PETERS_HE,
        cos_states=tuple(cos_s),
        sin_states=tuple(sin_s),
        K=np.array([apparent_mass(r, j) for r, j in allst]),
        proj=np.array([1.0 / (2.0 * math.pi) if r == 0 else 1.0 / math.pi for r, _ in allst]),
        poly=poly,
        harmonic=np.array([float(r) for r, _ in allst]),
        use_vt=np.array(
            [1.0 if (k == 0 or (vt_all_axisymmetric and allst[k][0] == 0)) else 0.0
             for k in range(len(allst))]
        ),
        Ac=gain_matrix_powers(cos_s, sine=False),
        As=gain_matrix_powers(sin_s, sine=True),
    )


def pitt_peters_model() -> InflowModel:
    """Pitt–Peters 3-state (§2.3) in the generic form: x = (λ_0, λ_c | λ_s), shapes 1, r̄, r̄."""
    k_x = 15.0 * math.pi / 64.0
    Ac = np.zeros((3, 2, 2))
    Ac[0] = [[0.5, 0.0], [0.0, 2.0]]
    Ac[1] = [[0.0, -k_x], [k_x, 0.0]]  # sign: see module docstring (C_M aft-positive)
    Ac[2] = [[0.0, 0.0], [0.0, -2.0]]  # 2(1 − X²)
    As = np.zeros((3, 1, 1))
    As[0, 0, 0] = 2.0
    As[2, 0, 0] = 2.0  # 2(1 + X²)
    poly = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])
    return InflowModel(
        kind=KIND_PITT_PETERS,
        cos_states=((0, 1), (1, 2)),
        sin_states=((1, 2),),
        K=np.array([8.0 / (3.0 * math.pi), 16.0 / (45.0 * math.pi), 16.0 / (45.0 * math.pi)]),
        proj=np.full(3, 2.0 / math.pi),  # ½τ = C_T = (1/π)Σ∫ L̂ dr̄, etc.
        poly=poly,
        harmonic=np.array([0.0, 1.0, 1.0]),
        use_vt=np.array([1.0, 0.0, 0.0]),
        Ac=Ac,
        As=As,
    )


def vortex_ring_guard_table(n: int = 401) -> tuple[float, float, np.ndarray]:
    """Tabulate G(ξ) = V_T/λ_m and dG/dξ on the empirical vortex-ring curve.

    Returns (ξ_0, Δξ, table) with table = [G_0 … G_{n−1}, G'_0 … G'_{n−1}] on the uniform grid
    ξ_0 … 0; ξ_0 is the windmill-brake join. See the module docstring.
    """
    k1, k2, k3, k4 = LEISHMAN_K

    def y_emp(x):
        return 1.0 + k1 * x + k2 * x**2 + k3 * x**3 + k4 * x**4

    def dy_emp(x):
        return k1 + 2 * k2 * x + 3 * k3 * x**2 + 4 * k4 * x**3

    # The empirical curve touches the windmill momentum branch y(x + y) = −1 at x = −2 (gap 7e-4,
    # no crossing): join there, with a linear-in-ξ correction (≤ 0.07 %) for exact continuity.
    x_w = -2.0
    xs = np.linspace(x_w, 0.0, 40001)
    ys = y_emp(xs)
    xi = xs / ys
    if np.any(np.diff(xi) <= 0):
        raise RuntimeError("vortex-ring guard: ξ(x) is not monotonic on the empirical curve")
    dxi_dx = (ys - xs * dy_emp(xs)) / ys**2
    G = 1.0 / ys**2
    dG = (-2.0 * dy_emp(xs) / ys**3) / dxi_dx
    corr = (abs(1.0 + xi[0]) - G[0]) / xi[0]
    G += corr * xi
    dG += corr
    xi_grid = np.linspace(xi[0], 0.0, n)
    table = np.concatenate([np.interp(xi_grid, xi, G), np.interp(xi_grid, xi, dG)])
    return float(xi_grid[0]), float(xi_grid[1] - xi_grid[0]), table


def inverse_gain_table(model: InflowModel, n: int = N_LINV) -> np.ndarray:
    """[L_c⁻¹, L_s⁻¹, dL_c⁻¹/dX, dL_s⁻¹/dX] (row-major, n_c² + n_s² + n_c² + n_s² values) at each
    X_k = k/n, k = 0 … n, flattened node-major; dL⁻¹/dX = −L⁻¹ (dL/dX) L⁻¹."""
    key = (model.kind, model.cos_states, model.sin_states, n)
    if key not in _LINV_CACHE:  # the gain matrices depend only on the state layout
        _LINV_CACHE[key] = _inverse_gain_table(model, n)
    return _LINV_CACHE[key].copy()


_LINV_CACHE: dict = {}


def _inverse_gain_table(model: InflowModel, n: int) -> np.ndarray:
    out = []
    for X in np.linspace(0.0, 1.0, n + 1):
        vals, ders = [], []
        for A in (model.Ac, model.As):
            if A.shape[1] == 0:
                continue
            Li = np.linalg.inv(gain_matrix(A, X))
            dL = sum(p * X ** (p - 1) * A[p] for p in range(1, A.shape[0]))
            vals.append(Li.ravel())
            ders.append((-Li @ dL @ Li).ravel() if A.shape[0] > 1 else np.zeros(Li.size))
        out.append(np.concatenate(vals + ders))
    return np.concatenate(out)


def build_inflow_table(model: InflowModel, n_guard: int = 401, form: str = "v_linv") -> np.ndarray:
    """Pack an ``InflowModel`` into the flat float64 table the njit kernels read; ``form`` is
    the damping order (``INFLOW_FORMS``)."""
    if form not in INFLOW_FORMS:
        raise ValueError(f"inflow form = {form!r}: allowed values are {'|'.join(INFLOW_FORMS)}")
    n_c, n_s = len(model.cos_states), len(model.sin_states)
    n_x = n_c + n_s
    n_pow = max(model.Ac.shape[0], model.As.shape[0] if n_s else 1)
    Ac = np.zeros((n_pow, n_c, n_c))
    Ac[: model.Ac.shape[0]] = model.Ac
    As = np.zeros((n_pow, n_s, n_s))
    if n_s:
        As[: model.As.shape[0]] = model.As
    xi0, dxi, G = vortex_ring_guard_table(n_guard)  # [G, G'] (2·n_guard)
    lam_m_coef = float(model.poly[0, 0])  # state 0 is the uniform mode: √3 (PH), 1 (PP)
    sections = [
        model.harmonic.astype(float),
        model.K.astype(float),
        model.proj.astype(float),
        model.use_vt.astype(float),
        Ac.ravel(),
        As.ravel(),
        G,
        model.poly.ravel(),
        inverse_gain_table(model),
    ]
    offs = []
    pos = HEADER_LEN
    for sec in sections:
        offs.append(pos)
        pos += sec.size
    head = np.zeros(HEADER_LEN)
    head[_H_KIND] = model.kind
    head[_H_NX], head[_H_NC], head[_H_NS], head[_H_NPOW] = n_x, n_c, n_s, n_pow
    head[_H_MMAX] = float(np.max(model.harmonic))
    head[_H_LAMM] = lam_m_coef
    head[_H_NG], head[_H_XI0], head[_H_DXI] = n_guard, xi0, dxi
    head[_H_NPOLY] = model.poly.shape[1]
    head[_H_NLX] = N_LINV
    head[_H_FORM] = FORM_LINV_V if form == "linv_v" else FORM_V_LINV
    (head[_H_OFF_M], head[_H_OFF_K], head[_H_OFF_PROJ], head[_H_OFF_VT], head[_H_OFF_AC],
     head[_H_OFF_AS], head[_H_OFF_G], head[_H_OFF_POLY], head[_H_OFF_LINV]) = offs
    return np.concatenate([head] + sections)


def make_inflow_model(inflow: str = "peters_he", n_harmonics: int = 3, max_power: int = 4,
                      vt_all_axisymmetric: bool = False):
    """Model by name: "peters_he" (M = n_harmonics, S = max_power; ``vt_all_axisymmetric``: V_T
    instead of V on the higher r = 0 states) or "pitt_peters"."""
    if inflow == "peters_he":
        return peters_he_model(n_harmonics, max_power, vt_all_axisymmetric)
    if inflow == "pitt_peters":
        return pitt_peters_model()
    raise ValueError(f"inflow = {inflow!r}: allowed values are 'peters_he', 'pitt_peters'")


def steady_gain(model: InflowModel, X: float, V_T: float, V: float, tau: np.ndarray,
                form: str = "v_linv") -> np.ndarray:
    """Steady states x = ½ L(X) [V]⁻¹ τ per block (§2.2 simplifications), or ½ [V]⁻¹ L(X) τ for
    ``form = "linv_v"``; Python reference."""
    n_c = len(model.cos_states)
    v = np.where(model.use_vt > 0, V_T, V)
    x = np.empty_like(tau, dtype=float)
    if form == "linv_v":
        x[:n_c] = 0.5 * (gain_matrix(model.Ac, X) @ tau[:n_c]) / v[:n_c]
        if len(model.sin_states):
            x[n_c:] = 0.5 * (gain_matrix(model.As, X) @ tau[n_c:]) / v[n_c:]
        return x
    x[:n_c] = 0.5 * gain_matrix(model.Ac, X) @ (tau[:n_c] / v[:n_c])
    if len(model.sin_states):
        x[n_c:] = 0.5 * gain_matrix(model.As, X) @ (tau[n_c:] / v[n_c:])
    return x


# ================================================================================================
# njit kernels (read the flat table)
# ================================================================================================


@njit(cache=True)
def n_states_of(itab):
    return int(itab[_H_NX])


@njit(cache=True)
def lam_m_coef_of(itab):
    return itab[_H_LAMM]


@njit(cache=True)
def guard_G(itab, xi):
    """(G, dG/dξ): G(ξ) = V_T/λ_m in steady axial flow (momentum, empirical vortex ring, windmill).

    Cubic Hermite interpolation of the tabulated G and G', so G is C¹ inside the band."""
    if xi >= 0.0:
        return 1.0 + xi, 1.0
    xi0 = itab[_H_XI0]
    if xi <= xi0:
        return -(1.0 + xi), -1.0  # windmill brake (ξ_0 < −1)
    n_g = int(itab[_H_NG])
    off = int(itab[_H_OFF_G])
    h = itab[_H_DXI]
    u = (xi - xi0) / h
    k = int(u)
    if k >= n_g - 1:
        k = n_g - 2
    t = u - k
    g0 = itab[off + k]
    g1 = itab[off + k + 1]
    d0 = itab[off + n_g + k] * h
    d1 = itab[off + n_g + k + 1] * h
    t2 = t * t
    t3 = t2 * t
    G = (2 * t3 - 3 * t2 + 1) * g0 + (t3 - 2 * t2 + t) * d0 + (-2 * t3 + 3 * t2) * g1 + (
        t3 - t2) * d1
    dG = ((6 * t2 - 6 * t) * g0 + (3 * t2 - 4 * t + 1) * d0 + (-6 * t2 + 6 * t) * g1 + (
        3 * t2 - 2 * t) * d1) / h
    return G, dG


@njit(cache=True)
def flow_parameters(itab, mu, lambda_c, lambda_m):
    """(V_T, V, X) with the vortex-ring guard (module docstring; §2.2 flow parameters)."""
    a = abs(lambda_m)
    lam = lambda_c + lambda_m
    s_lam = 1.0 if lam >= 0.0 else -1.0
    if a < 1e-9 * (abs(lambda_c) + 1e-9):
        lam_eff = abs(lam)
        dlam = s_lam
    else:
        xi = lambda_c / lambda_m
        G, dG = guard_G(itab, xi)
        s_m = 1.0 if lambda_m >= 0.0 else -1.0
        # the empirical branch fades out with edgewise flow: w = exp(−(μ/λ_m)²)
        r2 = (mu / lambda_m) ** 2
        w = math.exp(-r2) if r2 < 700.0 else 0.0
        dw = w * 2.0 * r2 / lambda_m  # dw/dλ_m
        lam_g = a * G
        lam_eff = w * lam_g + (1.0 - w) * abs(lam)
        # d(λ_eff)/dλ_m at fixed (μ, λ_c); d(|λ_m| G)/dλ_m = sgn(λ_m)(G − ξ G')
        dlam = w * s_m * (G - xi * dG) + (1.0 - w) * s_lam + dw * (lam_g - abs(lam))
    hyp = math.sqrt(mu * mu + lam_eff * lam_eff)
    V_T = hyp if hyp >= 1e-12 else 1e-12
    # V = d(λ_m V_T)/dλ_m = [V_T² + λ_m λ_eff dλ_eff/dλ_m]/V_T ; = [μ² + λ(λ+λ_m)]/V_T outside VRS
    V = (V_T * V_T + lambda_m * lam_eff * dlam) / V_T
    if V < V_T:
        V = V_T
    # X = tan(χ/2), χ = atan2(μ, λ_eff) ∈ [0, π/2]: half-angle form sin χ/(1 + cos χ)
    X = mu / (lam_eff + hyp) if hyp > 0.0 else 0.0
    return V_T, V, X


@njit(cache=True, inline="always")
def _pivot_row(A, k, n):
    """Row p ≥ k with the largest |A[p, k]| (the first of equals): partial pivoting."""
    p = k
    big = abs(A[k, k])
    for i in range(k + 1, n):
        if abs(A[i, k]) > big:
            big = abs(A[i, k])
            p = i
    return p


@njit(cache=True)
def _solve_inplace(A, b, n):
    """Solve A y = b (n×n, partial pivoting); overwrites A and b, y returned in b."""
    for k in range(n):
        p = _pivot_row(A, k, n)
        if p != k:
            for c in range(k, n):
                t = A[k, c]
                A[k, c] = A[p, c]
                A[p, c] = t
            t = b[k]
            b[k] = b[p]
            b[p] = t
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            f = A[i, k] * inv
            if f != 0.0:
                for c in range(k + 1, n):
                    A[i, c] -= f * A[k, c]
                b[i] -= f * b[k]
    for k in range(n - 1, -1, -1):
        acc = b[k]
        for c in range(k + 1, n):
            acc -= A[k, c] * b[c]
        b[k] = acc / A[k, k]


@njit(cache=True)
def _assemble(itab, off, n, n_pow, X, A):
    """A = Σ_p X^p A_p for one block stored at itab[off:]."""
    for i in range(n):
        for c in range(n):
            A[i, c] = 0.0
    xp = 1.0
    for p in range(n_pow):
        if xp != 0.0:
            base = off + p * n * n
            for i in range(n):
                for c in range(n):
                    A[i, c] += xp * itab[base + i * n + c]
        xp *= X
    return A


@njit(cache=True, inline="always")
def _hermite_interval(itab, X, nv, n):
    """Cubic Hermite interpolation of the tabulated L⁻¹ at X ∈ [0, 1] (n intervals): table
    offsets p0, p1 of the interval's end points, local t, step h and the four basis weights."""
    Xc = min(max(X, 0.0), 1.0)
    u = Xc * n
    k = min(int(u), n - 1)
    t = u - k
    h = 1.0 / n
    t2 = t * t
    t3 = t2 * t
    h00 = 2.0 * t3 - 3.0 * t2 + 1.0
    h10 = (t3 - 2.0 * t2 + t) * h
    h01 = -2.0 * t3 + 3.0 * t2
    h11 = (t3 - t2) * h
    p0 = int(itab[_H_OFF_LINV]) + k * 2 * nv
    return p0, p0 + 2 * nv, t, h, h00, h10, h01, h11


@njit(cache=True)
def inverse_gain(itab, X, out, d_out, want_d):
    """L(X)⁻¹ of both blocks from the table (cubic Hermite in X ∈ [0, 1]): out[:n_c²] cosine,
    out[n_c²:n_c²+n_s²] sine, row-major; with want_d also dL⁻¹/dX into d_out (same layout)."""
    n_c = int(itab[_H_NC])
    n_s = int(itab[_H_NS])
    nv = n_c * n_c + n_s * n_s
    n = int(itab[_H_NLX])
    p0, p1, t, h, h00, h10, h01, h11 = _hermite_interval(itab, X, nv, n)
    t2 = t * t
    for q in range(nv):
        out[q] = (h00 * itab[p0 + q] + h10 * itab[p0 + nv + q] + h01 * itab[p1 + q]
                  + h11 * itab[p1 + nv + q])
    if want_d:
        g00 = (6.0 * t2 - 6.0 * t) / h
        g10 = 3.0 * t2 - 4.0 * t + 1.0
        g01 = (-6.0 * t2 + 6.0 * t) / h
        g11 = 3.0 * t2 - 2.0 * t
        for q in range(nv):
            d_out[q] = (g00 * itab[p0 + q] + g10 * itab[p0 + nv + q] + g01 * itab[p1 + q]
                        + g11 * itab[p1 + nv + q])


@njit(cache=True)
def _damping_linv_v(itab, X, V_T, V, x, out):
    """out = L(X)⁻¹ [V] x (the "linv_v" form of ``inflow_damping``)."""
    n_c = int(itab[_H_NC])
    n_s = int(itab[_H_NS])
    off_vt = int(itab[_H_OFF_VT])
    nv = n_c * n_c + n_s * n_s
    p0, p1, _, _, h00, h10, h01, h11 = _hermite_interval(itab, X, nv, int(itab[_H_NLX]))
    for blk in range(2):
        nb = n_c if blk == 0 else n_s
        o = 0 if blk == 0 else n_c
        q0 = 0 if blk == 0 else n_c * n_c
        for i in range(nb):
            acc = 0.0
            for c in range(nb):
                q = q0 + i * nb + c
                li = (h00 * itab[p0 + q] + h10 * itab[p0 + nv + q] + h01 * itab[p1 + q]
                      + h11 * itab[p1 + nv + q])
                acc += li * (V_T if itab[off_vt + o + c] > 0.5 else V) * x[o + c]
            out[o + i] = acc


@njit(cache=True)
def inflow_damping(itab, X, V_T, V, x, out, work_A, work_b):
    """out = [V] L(X)⁻¹ x (or L(X)⁻¹ [V] x when the table's form is "linv_v"), the entries of L⁻¹
    interpolated from the table (cubic Hermite, as ``inverse_gain``). work_A (≥ n_c² + n_s²
    elements, as for the solve variant; smaller: interpolated row by row) holds the
    interpolated entries: one vectorised pass interpolates them all, then each row is one sum
    in column order from 0.0, as before, so the bits are those of the previous c-outer loop
    (107 ns per rotor against 207 ns, issue 19)."""
    n_c = int(itab[_H_NC])
    n_s = int(itab[_H_NS])
    off_vt = int(itab[_H_OFF_VT])
    if itab[_H_FORM] == FORM_LINV_V:
        _damping_linv_v(itab, X, V_T, V, x, out)
        return
    nv = n_c * n_c + n_s * n_s
    p0, p1, _, _, h00, h10, h01, h11 = _hermite_interval(itab, X, nv, int(itab[_H_NLX]))
    # contiguous views of the interval's end-point values and slopes (non-negative indices
    # from range() let the loops vectorise)
    L0 = itab[p0:p0 + nv]
    D0 = itab[p0 + nv:p0 + 2 * nv]
    L1 = itab[p1:p1 + nv]
    D1 = itab[p1 + nv:p1 + 2 * nv]
    flat = work_A.size >= nv
    if flat:
        Li = work_A.reshape(-1)[:nv]
        for q in range(nv):
            Li[q] = h00 * L0[q] + h10 * D0[q] + h01 * L1[q] + h11 * D1[q]
    for blk in range(2):
        nb = n_c if blk == 0 else n_s
        o = 0 if blk == 0 else n_c
        q0 = 0 if blk == 0 else n_c * n_c
        xb = x[o:o + nb]
        for i in range(nb):
            qi = q0 + i * nb
            acc = 0.0
            if flat:
                r = Li[qi:qi + nb]
                for c in range(nb):
                    acc += r[c] * xb[c]
            else:
                for c in range(nb):
                    q = qi + c
                    acc += (h00 * L0[q] + h10 * D0[q] + h01 * L1[q] + h11 * D1[q]) * xb[c]
            out[o + i] = acc * (V_T if itab[off_vt + o + i] > 0.5 else V)


@njit(cache=True)
def inflow_damping_solve(itab, X, V_T, V, x, out, work_A, work_b):
    """out = [V] L(X)⁻¹ x (L(X)⁻¹ [V] x for "linv_v") by assembling L(X) and solving (reference
    for the tabulated inverse). work_A ≥ (n_c, n_c)."""
    n_c = int(itab[_H_NC])
    n_s = int(itab[_H_NS])
    n_pow = int(itab[_H_NPOW])
    off_vt = int(itab[_H_OFF_VT])
    if itab[_H_FORM] == FORM_LINV_V:
        for blk in range(2):
            n = n_c if blk == 0 else n_s
            if n == 0:
                continue
            o = 0 if blk == 0 else n_c
            A = _assemble(itab, int(itab[_H_OFF_AC if blk == 0 else _H_OFF_AS]), n, n_pow, X,
                          work_A)
            for i in range(n):
                work_b[i] = (V_T if itab[off_vt + o + i] > 0.5 else V) * x[o + i]
            _solve_inplace(A, work_b, n)
            for i in range(n):
                out[o + i] = work_b[i]
        return
    A = _assemble(itab, int(itab[_H_OFF_AC]), n_c, n_pow, X, work_A)
    for i in range(n_c):
        work_b[i] = x[i]
    _solve_inplace(A, work_b, n_c)
    for i in range(n_c):
        out[i] = (V_T if itab[off_vt + i] > 0.5 else V) * work_b[i]
    if n_s > 0:
        A = _assemble(itab, int(itab[_H_OFF_AS]), n_s, n_pow, X, work_A)
        for i in range(n_s):
            work_b[i] = x[n_c + i]
        _solve_inplace(A, work_b, n_s)
        for i in range(n_s):
            out[n_c + i] = (V_T if itab[off_vt + n_c + i] > 0.5 else V) * work_b[i]


@njit(cache=True)
def inflow_steady(itab, X, V_T, V, tau, out, work_A, work_b):
    """out = ½ L(X) [V]⁻¹ τ (steady states, §2.2), or ½ [V]⁻¹ L(X) τ for the "linv_v" form."""
    n_c = int(itab[_H_NC])
    n_s = int(itab[_H_NS])
    n_pow = int(itab[_H_NPOW])
    off_vt = int(itab[_H_OFF_VT])
    if itab[_H_FORM] == FORM_LINV_V:
        for blk in range(2):
            n = n_c if blk == 0 else n_s
            if n == 0:
                continue
            o = 0 if blk == 0 else n_c
            A = _assemble(itab, int(itab[_H_OFF_AC if blk == 0 else _H_OFF_AS]), n, n_pow, X,
                          work_A)
            for i in range(n):
                acc = 0.0
                for c in range(n):
                    acc += A[i, c] * 0.5 * tau[o + c]
                out[o + i] = acc / (V_T if itab[off_vt + o + i] > 0.5 else V)
        return
    for blk in range(2):
        n = n_c if blk == 0 else n_s
        if n == 0:
            continue
        o = 0 if blk == 0 else n_c
        A = _assemble(itab, int(itab[_H_OFF_AC if blk == 0 else _H_OFF_AS]), n, n_pow, X, work_A)
        for i in range(n):
            v = V_T if itab[off_vt + o + i] > 0.5 else V
            work_b[i] = 0.5 * tau[o + i] / v
        for i in range(n):
            acc = 0.0
            for c in range(n):
                acc += A[i, c] * work_b[c]
            out[o + i] = acc


@njit(cache=True)
def inflow_rate(itab, X, V_T, V, x, tau, out, work_A, work_b):
    """out = dx/dτ = K⁻¹(½τ − [V]L⁻¹x) (§2.2 equations); non-dimensional."""
    n_x = int(itab[_H_NX])
    off_k = int(itab[_H_OFF_K])
    inflow_damping(itab, X, V_T, V, x, out, work_A, work_b)
    for i in range(n_x):
        out[i] = (0.5 * tau[i] - out[i]) / itab[off_k + i]


@njit(cache=True)
def invert_inplace(A, n, out):
    """out = A⁻¹ (n×n) by Gauss–Jordan with partial pivoting; A is overwritten."""
    for i in range(n):
        for c in range(n):
            out[i, c] = 1.0 if i == c else 0.0
    for k in range(n):
        p = _pivot_row(A, k, n)
        if p != k:
            for c in range(n):
                t = A[k, c]
                A[k, c] = A[p, c]
                A[p, c] = t
                t = out[k, c]
                out[k, c] = out[p, c]
                out[p, c] = t
        inv = 1.0 / A[k, k]
        for c in range(n):
            A[k, c] *= inv
            out[k, c] *= inv
        for i in range(n):
            if i != k:
                f = A[i, k]
                if f != 0.0:
                    for c in range(n):
                        A[i, c] -= f * A[k, c]
                        out[i, c] -= f * out[k, c]


@njit(cache=True)
def _assemble_dX(itab, off, n, n_pow, X, A):
    """A = dL/dX = Σ_p p X^(p−1) A_p for one block stored at itab[off:]."""
    for i in range(n):
        for c in range(n):
            A[i, c] = 0.0
    xp = 1.0
    for p in range(1, n_pow):
        base = off + p * n * n
        f = p * xp
        if f != 0.0:
            for i in range(n):
                for c in range(n):
                    A[i, c] += f * itab[base + i * n + c]
        xp *= X
    return A


@njit(cache=True)
def damping_jacobian(itab, X, V_T, V, dVT_dlm, dV_dlm, dX_dlm, x, out, work):
    """out = ∂([V] L(X)⁻¹ x)/∂x (n_x × n_x, non-dimensional), including the dependence of V_T, V
    and X on λ_m = c₀ x₀ (c₀ = √3 for Peters–He, 1 for Pitt–Peters) through the given
    derivatives d(·)/dλ_m: column 0 gains c₀([dV/dλ_m] L⁻¹x + [V] (dL⁻¹/dX) x · dX/dλ_m).
    L⁻¹ and dL⁻¹/dX from the table (``inverse_gain``); work ≥ 2(n_c² + n_s²) values. For the
    "linv_v" form, D = L⁻¹[V]x: ∂D/∂x = L⁻¹[V], column 0 gains
    c₀(L⁻¹[dV/dλ_m]x + (dL⁻¹/dX)[V]x · dX/dλ_m)."""
    n_x = int(itab[_H_NX])
    n_c = int(itab[_H_NC])
    n_s = int(itab[_H_NS])
    off_vt = int(itab[_H_OFF_VT])
    c0 = itab[_H_LAMM]
    nv = n_c * n_c + n_s * n_s
    Li = work[:nv]
    dLi = work[nv:2 * nv]
    inverse_gain(itab, X, Li, dLi, True)
    for i in range(n_x):
        for c in range(n_x):
            out[i, c] = 0.0
    if itab[_H_FORM] == FORM_LINV_V:
        for blk in range(2):
            n = n_c if blk == 0 else n_s
            o = 0 if blk == 0 else n_c
            q0 = 0 if blk == 0 else n_c * n_c
            for i in range(n):
                y = 0.0
                z = 0.0
                for c in range(n):
                    use_vt = itab[off_vt + o + c] > 0.5
                    v = V_T if use_vt else V
                    dv = dVT_dlm if use_vt else dV_dlm
                    li = Li[q0 + i * n + c]
                    out[o + i, o + c] = li * v
                    y += li * dv * x[o + c]
                    z += dLi[q0 + i * n + c] * v * x[o + c]
                out[o + i, 0] += c0 * (y + z * dX_dlm)
        return
    for blk in range(2):
        n = n_c if blk == 0 else n_s
        o = 0 if blk == 0 else n_c
        q0 = 0 if blk == 0 else n_c * n_c
        for i in range(n):
            use_vt = itab[off_vt + o + i] > 0.5
            v = V_T if use_vt else V
            dv = dVT_dlm if use_vt else dV_dlm
            y = 0.0
            z = 0.0
            for c in range(n):
                li = Li[q0 + i * n + c]
                out[o + i, o + c] = v * li
                y += li * x[o + c]
                z += dLi[q0 + i * n + c] * x[o + c]
            out[o + i, 0] += c0 * (dv * y + v * z * dX_dlm)
