"""Blade element theory for a rigid, fixed-pitch, variable-speed rotor (physics-reference §2.1).

Public API (dynamics.py and quasi_steady.py call the njit kernels directly)::

Size (≈960 lines, one concern): the BET kernels, their analytic inflow Jacobian and the table
builders they read share private table offsets and must change together.

    rp  = pack_rotor_params(RotorParams.from_config(cfg.sim.rotor, rho=cfg.sim.vehicle.rho))
    tab = build_rotor_tables(rp, inflow="peters_he", n_radial=8, n_azimuth=12,
                             n_harmonics=3, max_power=4)      # float64[:] (flat, self-describing)
    n_x = n_inflow_states(tab)        # 13 for Peters–He 3×4, 3 for Pitt–Peters

    rotor_step(omega, s, v_hub_b, x_inflow, rp, tab, out_loads, out_dx)        # @njit, one rotor
    rotors_step(omega6, s6, v_hub_b6, x_flat, rp, tab, out_loads6, out_dx_flat)  # @njit, n rotors
    rotors_step_jac(omega6, s6, v_hub_b6, x_flat, rp, tab, out_loads6, out_dx_flat, out_J)
                                      # @njit, plus ∂(dx_i/dt)/∂x_i, out_J (n, n_x, n_x), 1/s

Arguments of ``rotor_step`` (all float64, nothing allocated but two small work arrays):
    omega      rotor speed Ω, rad/s, ≥ 0 (magnitude). Ω < OMEGA_STOPPED (1 rad/s): stopped rotor,
               zero loads and zero inflow derivative (states frozen; physics-reference §2.1 item 9).
    s          spin sense: +1 counter-clockwise seen from above, −1 clockwise (sign of s is used).
    v_hub_b    (3,) velocity of the hub relative to the air, body axes (x fwd, y right, z down),
               m/s. The disk normal (thrust direction) is −z_body; rotor plane ∥ body x–y plane.
    x_inflow   (n_x,) inflow states, *dimensional* (m/s): v_k = Ω R α_k, hub-fixed azimuth frame
               (ψ_h from the body −x axis, positive in the spin sense). Order for 3×4 Peters–He:
               cosine (r,j) = (0,1)(0,3)(0,5)(1,2)(1,4)(2,3)(2,5)(3,4), then sine (1,2)(1,4)(2,3)
               (2,5)(3,4). Dimensional states keep the induced velocity continuous when Ω changes
               (variable-speed rotor) and stay meaningful when a rotor stops. The hub frame keeps
               the states fixed when the relative wind turns; L(χ) is applied in the wind frame.
    out_loads  (8,) written: Fx, Fy, Fz, Mx, My, Mz (N, N·m; body axes, at the hub; Mz = s·Q is
               the reaction torque, N = Σ s_i Q_i), then T (N, thrust, positive up), Q (N·m,
               aerodynamic torque, positive = absorbs shaft power). Moments of the hub forces about
               the CG (r_i × F) are the caller's.
    out_dx     (n_x,) written: d x_inflow / dt in m/s² (physical time).

``rotors_step``: omega6 (n,), s6 (n,), v_hub_b6 (n,3), x_flat (n·n_x,) rotor-major (e.g.
state[18:96]), out_loads6 (n,8), out_dx_flat (n·n_x,).

Integration step: the fastest Peters–He 3×4 inflow eigenvalue is |λ| ≈ 1500–2400 s⁻¹ (2–4 kg hover,
8 m/s, ±10 m/s vertical gusts; ≈ 160 s⁻¹ per m/s of ΩR·V_T + |v|). Explicit RK4 is stable for
|λ|·dt ≤ 2.78, so it needs dt ≤ 1 ms (dt = 2 ms is unstable). Pitt–Peters: |λ| ≤ 830 s⁻¹. The
coupled model therefore integrates the inflow linearly implicitly with ``rotors_step_jac``'s
analytic Jacobian (integrators.py, Rosenbrock-W); it matches central differences to 1e-8 relative.

Quadrature layout: element-major tables (e = k_ψ·n_r + i) hold r̄, θ, chord·Gauss weight, sinψ,
cosψ and the wind-frame inflow basis Φ_k(e) = φ_k(r̄_i)·T_k(ψ), so the induced inflow is λ = Φᵀα,
the element loop is one vectorisable pass and τ_k ∝ Σ_e Φ_k(e) dF_z(e). Measured against a dense
24×48 grid at 8 m/s (benchmarks/bench_rotor.py): the default 8×8 (sim/numerics=fast) is within
0.03 % in T and Q and 0.3 % in the hub moment, as is 8×12 (sim/numerics=reference).

No ``fastmath`` (reassociation, FMA contraction): records must be bit-identical across
machines (issue 18; timings in docs/architecture.md "Simulator timings"). Every element loop
reads the tables through
contiguous views indexed by range(), which lets numba drop its negative-index wrap-around so LLVM
vectorises the 96-long loops (``_inflow_field``, the BET pass, the Jacobian's azimuth sums;
results equal the flat-index loops to round-off, 2e-16 in the loads, tests/sim/test_rotor.py).
``_load_projection`` sums its 13 projections side by side in scalar accumulators over an
element-major copy of the basis instead (bit-identical to the flat sums, 2.2× faster; issue
19). A separable λ = λ_c + Σ_q T_q(ψ_j) C_q(r̄_i) over the 7 distinct trig
functions (instead of 13 states per element) was measured slower (8.7 µs): its 8-long radial
loops do not vectorise. Per rotor and evaluation (benchmarks/bench_profile.py, issue 19, one
core at load 6–9): element pass 0.40 µs (vectorised over the 96 elements), disk sums 0.15 µs
(7 sums in element order, latency-bound), λ field 0.20 µs, τ projection 0.26 µs, [V]L⁻¹α
0.11 µs, flow parameters 0.03 µs.

Python-side helpers: ``steady_inflow(omega, s, v_hub_b, rp, tab)`` → equilibrium states (trim and
initialisation), ``hover_performance(omegas, rp, tab)``, ``hover_omega_for_thrust(T, rp, tab)``,
``rotor_loads`` (allocating wrapper), ``flow_state`` (V_T, V, χ, τ diagnostics),
``induced_velocity`` and ``disk_mean_induced_velocity``.

Numba caching: ``cache=True`` does not notice edits in *called* modules (inflow.py) by itself;
hexfdi/__init__.py keys the cache folder by the hash of the modules that hold kernels, so any
edit of them recompiles. No ``fastmath``: reassociation and FMA contraction made the records
depend on the compiling CPU and differ between a fresh compile and the cache (issue 18).
The wrappers pass ``mode`` as ``np.int64(...)``: a bare literal makes numba compile
``_rotor_core`` once per literal value (it was compiled 3 times, for modes 0, 1 and 3); one
compile for all modes cut ``hexfdi compile`` from 58 to 52 s of CPU (issue 19,
tests/sim/test_specialisations.py), the records bit-identical. The blocked sums of issue 19
(``_load_projection``, inflow.inflow_damping, integrators._stage_product) then added more than
that back: 65 s (median of 2 cold compiles, load 4–6), for a 1.23× faster time loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from hexfdi.sim import inflow as _inflow
from hexfdi.sim.inflow import flow_parameters, inflow_damping, inflow_steady

try:  # the project's error type when it exists (a ValueError subclass)
    from hexfdi.config import ConfigError as _ParamError
except Exception:  # pragma: no cover - config module absent
    _ParamError = ValueError

OMEGA_STOPPED = 1.0  # rad/s; below this the rotor is treated as stopped (failed): no loads
N_LOADS = 8  # Fx Fy Fz Mx My Mz T Q
JAC_CUSP = 5e-3  # |λ_c + λ_m| below which the inflow Jacobian takes the secant across the cusp

# ---- packed rotor parameters rp (float64) ------------------------------------------------------
RP_R, RP_C, RP_XC, RP_PITCH, RP_A0L, RP_CLA, RP_CD0, RP_CD2, RP_CLMAX, RP_NB, RP_RHO = range(11)
N_RP = 11

# ---- rotor table header ------------------------------------------------------------------------
_T_NR, _T_NPSI, _T_NX, _T_MM, _T_OFF_R, _T_OFF_W, _T_OFF_TH, _T_OFF_CH = 0, 1, 2, 3, 4, 5, 6, 7
_T_OFF_COS, _T_OFF_SIN, _T_OFF_PHI, _T_OFF_ITAB, _T_R, _T_XC, _T_NC, _T_NS = range(8, 16)
# element-major tables, e = k_ψ·n_r + i: r̄, θ, chord·w, sinψ, cosψ, and the wind-frame inflow
# basis Φ_k(e) = φ_k(r̄_i)·T_k(ψ) (T = cos mψ | sin mψ), so λ = Φᵀα and τ ∝ Φ dF_z
_T_OFF_ER, _T_OFF_ETH, _T_OFF_ECW, _T_OFF_ES, _T_OFF_EC, _T_OFF_EPHI = range(16, 22)
# inflow-Jacobian tables: products T_a(ψ)T_b(ψ) of the distinct trig functions (pair-major,
# n_pair × n_psi), and per state pair (k, l): the pair index and φ_k(r̄_i)φ_l(r̄_i) (n_r values)
_T_OFF_TT, _T_OFF_PAIR, _T_OFF_PP, _T_NPAIR = 22, 23, 24, 25
# the element basis again, element-major and zero-padded to whole blocks of _PROJ_BLOCK states:
# Φ_k(e) at [e, k] (n_e × n_blocks·_PROJ_BLOCK), read by ``_load_projection``
_T_OFF_EPHIT = 26
_T_HEADER = 27
# states ``_load_projection`` sums per pass over the elements, each in its own scalar
# accumulator (13 = Peters–He 3×4; 16 accumulators spilled registers on AVX2: 388 ns per rotor)
_PROJ_BLOCK = 13


@dataclass(frozen=True)
class RotorParams:
    """Fixed-pitch rotor geometry and aerodynamics for the kernels (physics-reference §1.2).

    Built from the configuration by :meth:`from_config`; the fields have no defaults and no
    range checks of their own: the defaults, units and ranges are declared once, in
    ``hexfdi.config.RotorConfig`` (and ``VehicleConfig.rho``), and checked by the config
    validator (tests/test_config_params.py pins both).
    """

    radius: float  # m
    chord: float  # m, constant
    root_cutout: float  # fraction of R
    pitch: float  # m, geometric pitch: θ(r) = atan(p / 2πr)
    zero_lift_angle_deg: float  # camber: α is measured from the zero-lift line
    cl_alpha: float  # 1/rad
    cd0: float
    cd2: float  # 1/rad², c_d = cd0 + cd2 α²
    cl_max: float  # |c_l| ≤ cl_max
    n_blades: int
    rho: float  # kg/m³, air density

    @classmethod
    def from_config(cls, rotor_cfg, rho: float) -> RotorParams:
        """From ``sim.rotor`` (``hexfdi.config.RotorConfig``, fields of the same names) and the
        air density ``sim.vehicle.rho``, both validated by hexfdi.config."""
        return cls(
            radius=float(rotor_cfg.radius), chord=float(rotor_cfg.chord),
            root_cutout=float(rotor_cfg.root_cutout), pitch=float(rotor_cfg.pitch),
            zero_lift_angle_deg=float(rotor_cfg.zero_lift_angle_deg),
            cl_alpha=float(rotor_cfg.cl_alpha), cd0=float(rotor_cfg.cd0),
            cd2=float(rotor_cfg.cd2), cl_max=float(rotor_cfg.cl_max),
            n_blades=int(rotor_cfg.n_blades), rho=float(rho),
        )

    @property
    def disk_area(self) -> float:
        return math.pi * self.radius**2

    @property
    def solidity(self) -> float:
        return self.n_blades * self.chord / (math.pi * self.radius)


def pack_rotor_params(p: RotorParams) -> np.ndarray:
    """RotorParams → float64[N_RP] read by the njit kernels (indices RP_*)."""
    rp = np.zeros(N_RP)
    rp[RP_R], rp[RP_C], rp[RP_XC], rp[RP_PITCH] = p.radius, p.chord, p.root_cutout, p.pitch
    rp[RP_A0L] = math.radians(p.zero_lift_angle_deg)
    rp[RP_CLA], rp[RP_CD0], rp[RP_CD2], rp[RP_CLMAX] = p.cl_alpha, p.cd0, p.cd2, p.cl_max
    rp[RP_NB], rp[RP_RHO] = p.n_blades, p.rho
    return rp


def build_rotor_tables(
    rp: np.ndarray,
    inflow: str = "peters_he",
    n_radial: int = 8,
    n_azimuth: int = 12,
    n_harmonics: int = 3,
    max_power: int = 4,
    inflow_form: str = "v_linv",
    vt_all_axisymmetric: bool = False,
) -> np.ndarray:
    """Constant tables for ``rotor_step``: Gauss points on [x_c, 1] (chord, zero-lift-line pitch
    at each), cos/sin(mψ) at the azimuth stations, inflow shape functions at the Gauss points and
    the packed inflow table (``inflow.build_inflow_table``; ``inflow_form`` and
    ``vt_all_axisymmetric`` select the Peters–He damping variant, inflow.INFLOW_FORMS). Rebuild
    when the geometry in rp changes.
    """
    if not 2 <= n_radial <= 64:
        raise _ParamError(f"rotor.n_radial = {n_radial} outside [2, 64]")
    if not 4 <= n_azimuth <= 360:
        raise _ParamError(f"rotor.n_azimuth = {n_azimuth} outside [4, 360]")
    model = _inflow.make_inflow_model(inflow, n_harmonics, max_power, vt_all_axisymmetric)
    itab = _inflow.build_inflow_table(model, form=inflow_form)
    x_c = rp[RP_XC]
    g, gw = np.polynomial.legendre.leggauss(n_radial)
    rbar = x_c + 0.5 * (1.0 - x_c) * (g + 1.0)
    w = 0.5 * (1.0 - x_c) * gw
    # θ from the zero-lift line: geometric helix angle of the pitch minus α_0L (§1.2 twist)
    theta = np.arctan(rp[RP_PITCH] / (2.0 * math.pi * rbar * rp[RP_R])) - rp[RP_A0L]
    chord = np.full(n_radial, rp[RP_C])
    m_max = max(1, int(np.max(model.harmonic)))
    psi = 2.0 * math.pi * np.arange(n_azimuth) / n_azimuth
    mm = np.arange(m_max + 1)
    cos_t = np.cos(np.outer(psi, mm))
    sin_t = np.sin(np.outer(psi, mm))
    phi = np.array([np.polynomial.polynomial.polyval(rbar, c) for c in model.poly])
    n_c = len(model.cos_states)
    e_r = np.tile(rbar, n_azimuth)
    e_th = np.tile(theta, n_azimuth)
    e_cw = np.tile(chord * w, n_azimuth)
    e_s = np.repeat(np.sin(psi), n_radial)
    e_c = np.repeat(np.cos(psi), n_radial)
    trig = [np.cos(model.harmonic[k] * psi) if k < n_c else np.sin(model.harmonic[k] * psi)
            for k in range(model.n_states)]
    e_phi = np.array([np.outer(trig[k], phi[k]).ravel() for k in range(model.n_states)])
    # distinct trig functions (m, cos|sin) of the states and their pairwise products
    kinds = sorted({(int(model.harmonic[k]), k >= n_c) for k in range(model.n_states)})
    fun = {kd: (np.sin(kd[0] * psi) if kd[1] else np.cos(kd[0] * psi)) for kd in kinds}
    pairs = [(a, b) for ia, a in enumerate(kinds) for b in kinds[ia:]]
    tt = np.array([fun[a] * fun[b] for a, b in pairs])
    kind_of = [(int(model.harmonic[k]), k >= n_c) for k in range(model.n_states)]
    pair_idx = np.array([[pairs.index(tuple(sorted((kind_of[k], kind_of[l]))))
                          for l in range(model.n_states)] for k in range(model.n_states)], float)
    pp = np.array([[phi[k] * phi[l] for l in range(model.n_states)]
                   for k in range(model.n_states)])
    n_w = _PROJ_BLOCK * -(-model.n_states // _PROJ_BLOCK)
    e_phi_t = np.zeros((n_azimuth * n_radial, n_w))
    e_phi_t[:, :model.n_states] = e_phi.T
    sections = [rbar, w, theta, chord, cos_t.ravel(), sin_t.ravel(), phi.ravel(), itab,
                e_r, e_th, e_cw, e_s, e_c, e_phi.ravel(), tt.ravel(), pair_idx.ravel(),
                pp.ravel(), e_phi_t.ravel()]
    head = np.zeros(_T_HEADER)
    head[_T_NR], head[_T_NPSI] = n_radial, n_azimuth
    head[_T_NX], head[_T_MM] = model.n_states, m_max
    pos = _T_HEADER
    for key, sec in zip(
        (_T_OFF_R, _T_OFF_W, _T_OFF_TH, _T_OFF_CH, _T_OFF_COS, _T_OFF_SIN, _T_OFF_PHI, _T_OFF_ITAB,
         _T_OFF_ER, _T_OFF_ETH, _T_OFF_ECW, _T_OFF_ES, _T_OFF_EC, _T_OFF_EPHI, _T_OFF_TT,
         _T_OFF_PAIR, _T_OFF_PP, _T_OFF_EPHIT),
        sections, strict=True,
    ):
        head[key] = pos
        pos += sec.size
    head[_T_R], head[_T_XC] = rp[RP_R], x_c
    head[_T_NC], head[_T_NS] = len(model.cos_states), len(model.sin_states)
    head[_T_NPAIR] = len(pairs)
    return np.concatenate([head] + sections)


# atan(a) ≈ a·P(a²) on [0, 1], least-squares fit, max error 1.1e-9 rad (tests/sim/test_rotor.py)
_ATAN_P = (
    0.9999999778933345, -0.3333316437827049, 0.19996155277067412, -0.14244970614927202,
    0.10868251660084785, -0.08188923600839285, 0.054645987083880694, -0.028141419555042554,
    0.009392662446355327, -0.001472528654368003,
)


@njit(cache=True, inline="always")
def _cos_sin_multiple(c1, s1, m):
    """(cos mδ, sin mδ) from (cos δ, sin δ) by De Moivre (m ≤ 8: cheaper than cos/sin)."""
    cm = 1.0
    sm = 0.0
    for _ in range(m):
        t = cm * c1 - sm * s1
        sm = sm * c1 + cm * s1
        cm = t
    return cm, sm


@njit(cache=True, inline="always")
def fast_atan2(y, x):
    """atan2(y, x) to ~1e-9 rad, several times cheaper than libm (the BET's hot spot).

    Branch-free (selects only), so the BET element loop vectorises over the radial stations."""
    ax = abs(x)
    ay = abs(y)
    swap = ay > ax
    mx = ay if swap else ax
    mn = ax if swap else ay
    a = mn / (mx if mx > 0.0 else 1.0)
    t = a * a
    p = _ATAN_P[9]
    p = p * t + _ATAN_P[8]
    p = p * t + _ATAN_P[7]
    p = p * t + _ATAN_P[6]
    p = p * t + _ATAN_P[5]
    p = p * t + _ATAN_P[4]
    p = p * t + _ATAN_P[3]
    p = p * t + _ATAN_P[2]
    p = p * t + _ATAN_P[1]
    p = p * t + _ATAN_P[0]
    r = a * p
    r = 0.5 * math.pi - r if swap else r
    r = math.pi - r if x < 0.0 else r
    return -r if y < 0.0 else r


@njit(cache=True)
def n_inflow_states(tab):
    """Number of inflow states per rotor encoded in ``tab`` (13 for Peters–He 3×4)."""
    return int(tab[_T_NX])


@njit(cache=True)
def _alloc_work(tab):
    n_r = int(tab[_T_NR])
    n_x = int(tab[_T_NX])
    n_c = int(tab[_T_NC])
    n_psi = int(tab[_T_NPSI])
    # layout: xw, dxw, tau [3·n_x] | b [n_c] | λ_i, dF_z and ∂dF_z/∂U_P at every element
    w1 = np.empty(3 * n_x + n_c + 3 * n_psi * n_r)
    wA = np.empty((2 * n_c, n_c))  # (n_c, n_c) matrix work; flat ≥ n_c² + n_s² for L⁻¹
    return w1, wA


@njit(cache=True)
def _alloc_jac_work(tab):
    """Work for the inflow Jacobian: ∂τ/∂α and ∂D/∂α (n_x² each) and the azimuth sums S_ab(r̄_i)
    (n_pair × n_r); L⁻¹ and dL⁻¹/dX of both blocks (wB, flat); wC is spare (3, n_c)."""
    n_r = int(tab[_T_NR])
    n_x = int(tab[_T_NX])
    n_c = int(tab[_T_NC])
    wJ = np.empty(2 * n_x * n_x + int(tab[_T_NPAIR]) * n_r)
    wB = np.empty((2, 2 * n_c, n_c))  # flat: L⁻¹ and dL⁻¹/dX of both blocks
    wC = np.empty((3, max(n_c, 1)))
    return wJ, wB, wC




@njit(cache=True)
def _inflow_field(tab, xw, lambda_c, lam_e):
    """λ(e) = λ_c + Σ_k Φ_k(e) α_k at every element (wind frame, element-major e = j·n_r + i).

    The element basis Φ (n_x × n_e) is read through a contiguous 2-D view: indices from range()
    are provably non-negative, so numba drops the negative-index wrap-around and LLVM vectorises
    the 96-long loops (measured 2.6× faster than flat ``tab[o + e]`` indexing). A separable sum
    λ = λ_c + Σ_q T_q(ψ_j) C_q(r̄_i) (7 distinct trig functions instead of 13 states) was also
    measured: its 8-long radial loops do not vectorise and the 6-rotor call got slower (8.7 µs
    vs 7.4 µs), so the dense product is kept."""
    n_x = int(tab[_T_NX])
    n_e = int(tab[_T_NR]) * int(tab[_T_NPSI])
    o = int(tab[_T_OFF_EPHI])
    Phi = tab[o:o + n_x * n_e].reshape((n_x, n_e))
    lam = lam_e[:n_e]
    for e in range(n_e):
        lam[e] = lambda_c
    for k in range(n_x):
        xk = xw[k]
        for e in range(n_e):
            lam[e] += Phi[k, e] * xk


@njit(cache=True)
def _load_projection(tab, dfz_e, out):
    """out_k = Σ_e Φ_k(e) dF_z(e) (k = 0 … n_x−1), the load projections before the p_k·tscale
    factor.

    Each out_k is one sum in element order from 0.0 (without fastmath a sum is a dependency
    chain; the order is what keeps the bits). The chains of _PROJ_BLOCK states run side by side
    in scalar accumulators, which LLVM keeps in registers, over the element-major basis
    (``_T_OFF_EPHIT``): 259 ns per rotor against 580 ns for the previous k-innermost loop over
    the state-major basis, whose n_x partial sums went through memory at every element
    (issue 19, benchmarks/bench_profile.py; bit-identical, tests/sim/test_rotor.py)."""
    n_x = int(tab[_T_NX])
    n_e = int(tab[_T_NR]) * int(tab[_T_NPSI])
    n_w = _PROJ_BLOCK * ((n_x + _PROJ_BLOCK - 1) // _PROJ_BLOCK)
    o = int(tab[_T_OFF_EPHIT])
    PT = tab[o:o + n_e * n_w].reshape((n_e, n_w))
    d = dfz_e[:n_e]
    for k0 in range(0, n_x, _PROJ_BLOCK):
        a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = a8 = a9 = a10 = a11 = a12 = 0.0
        for e in range(n_e):
            de = d[e]
            r = PT[e, k0:k0 + _PROJ_BLOCK]
            a0 += r[0] * de
            a1 += r[1] * de
            a2 += r[2] * de
            a3 += r[3] * de
            a4 += r[4] * de
            a5 += r[5] * de
            a6 += r[6] * de
            a7 += r[7] * de
            a8 += r[8] * de
            a9 += r[9] * de
            a10 += r[10] * de
            a11 += r[11] * de
            a12 += r[12] * de
        acc = (a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12)
        for j in range(min(_PROJ_BLOCK, n_x - k0)):
            out[k0 + j] = acc[j]


@njit(cache=True)
def _inflow_jacobian(omega, mu, lambda_c, lambda_m, V_T, V, X, xw, g_e, tscale, cd_, sd_, tab,
                     itab, out_J, wJ, wB, wC):
    """∂(dx/dt)/∂x of one rotor (1/s, hub frame), analytic in the BET quadrature:
    dα/dτ = K⁻¹(½τ(α) − [V]L⁻¹α) (§2.2) gives J_α = K⁻¹(½ ∂τ/∂α − ∂D/∂α) with
    ∂τ_k/∂α_l = p_k·tscale·Σ_e Φ_k(e) ∂dF_z/∂U_P(e) Φ_l(e) (∂U_P/∂α_l = Φ_l, element basis of
    ``build_rotor_tables``, summed separably in ψ then r̄) and ∂D/∂α from
    ``inflow.damping_jacobian``; dimensional x = ΩR Pᵀα (P: hub → wind rotation) gives
    J_x = Ω Pᵀ J_α P."""
    n_x = int(tab[_T_NX])
    n_r = int(tab[_T_NR])
    n_psi = int(tab[_T_NPSI])
    n_c = int(tab[_T_NC])
    n_s = int(tab[_T_NS])
    n_c0 = n_c - n_s
    o_harm = int(itab[_inflow._H_OFF_M])
    o_proj = int(itab[_inflow._H_OFF_PROJ])
    o_K = int(itab[_inflow._H_OFF_K])
    n_pair = int(tab[_T_NPAIR])
    o_tt = int(tab[_T_OFF_TT])
    o_pair = int(tab[_T_OFF_PAIR])
    o_pp = int(tab[_T_OFF_PP])
    dtau = wJ[0:n_x * n_x].reshape((n_x, n_x))
    dD = wJ[n_x * n_x:2 * n_x * n_x].reshape((n_x, n_x))
    S = wJ[2 * n_x * n_x:2 * n_x * n_x + n_pair * n_r]
    # ∂τ_k/∂α_l = p_k·tscale·Σ_e Φ_k(e) ∂dF_z/∂U_P(e) Φ_l(e), Φ_k(e) = φ_k(r̄_i)T_k(ψ): with
    # S_ab(i) = Σ_ψ T_a T_b ∂dF_z/∂U_P, = p_k·tscale·Σ_i φ_k φ_l S_(t_k t_l)(i)
    # (2-D views: range() indices are non-negative, so the loops vectorise)
    S2 = S.reshape((n_pair, n_r))
    TT = tab[o_tt:o_tt + n_pair * n_psi].reshape((n_pair, n_psi))
    G2 = g_e[:n_psi * n_r].reshape((n_psi, n_r))
    PP = tab[o_pp:o_pp + n_x * n_x * n_r].reshape((n_x * n_x, n_r))
    for q in range(n_pair):
        Sq = S2[q]
        for i in range(n_r):
            Sq[i] = 0.0
        for kp in range(n_psi):
            tt = TT[q, kp]
            Gk = G2[kp]
            for i in range(n_r):
                Sq[i] += tt * Gk[i]
    for k in range(n_x):
        for l in range(k, n_x):
            Sq = S2[int(tab[o_pair + k * n_x + l])]
            Pkl = PP[k * n_x + l]
            acc = 0.0
            for i in range(n_r):
                acc += Pkl[i] * Sq[i]
            dtau[k, l] = itab[o_proj + k] * tscale * acc
            dtau[l, k] = itab[o_proj + l] * tscale * acc
    # flow-parameter sensitivities to λ_m (central differences of the guarded closed form).
    # At λ = λ_c + λ_m = 0 (wake in the disk plane) X = μ/(|λ| + V_T) has a cusp (dX/dλ_m
    # jumps from −1/μ to +1/μ). A tiny step straddling it gave a Jacobian with eigenvalues up
    # to +800 1/s, and the Rosenbrock-W step diverged (test-fault-r2-d100-v4.5-m2.5 at 14.7 s,
    # rotor 4 refreshed at λ = 2e-7), while the one-sided Jacobians on either side are stable
    # (max Re λ −121 / −177 1/s there). A W-method keeps its order for any W, so within
    # ±JAC_CUSP the secant across the cusp is used (max Re λ −146 1/s at that state).
    dl = 1e-6 * (abs(lambda_m) + abs(lambda_c) + mu + 1e-6)
    if abs(lambda_c + lambda_m) < JAC_CUSP:
        dl = JAC_CUSP
    VTp, Vp, Xp = flow_parameters(itab, mu, lambda_c, lambda_m + dl)
    VTm, Vm, Xm = flow_parameters(itab, mu, lambda_c, lambda_m - dl)
    inv2 = 0.5 / dl
    _inflow.damping_jacobian(itab, X, V_T, V, (VTp - VTm) * inv2, (Vp - Vm) * inv2,
                             (Xp - Xm) * inv2, xw, dD, wB.reshape(-1))
    for k in range(n_x):
        f = omega / itab[o_K + k]
        for l in range(n_x):
            out_J[k, l] = f * (0.5 * dtau[k, l] - dD[k, l])
    # J_x = Pᵀ J P: rotate the columns, then the rows, of each (cos, sin) pair of one (r, j)
    for i in range(n_s):
        kc = n_c0 + i
        ks = n_c + i
        m = int(itab[o_harm + kc])
        cm, sm = _cos_sin_multiple(cd_, sd_, m)
        for r in range(n_x):
            a_ = out_J[r, kc]
            b_ = out_J[r, ks]
            out_J[r, kc] = a_ * cm + b_ * sm
            out_J[r, ks] = -a_ * sm + b_ * cm
        for c in range(n_x):
            a_ = out_J[kc, c]
            b_ = out_J[ks, c]
            out_J[kc, c] = cm * a_ + sm * b_
            out_J[ks, c] = -sm * a_ + cm * b_


@njit(cache=True)
def _rotor_core(omega6, s6, v6, x_all, rp, tab, L_all, out_all, mode, w1, wA, J_all, wJ, wB,
                wC):
    """BET loads + inflow of rotors i = 0 … n−1 (omega6 (n,), s6 (n,), v6 (n, 3), states x_all
    (n·n_x,) rotor-major, loads L_all (n, 8), out_all (n·n_x,)); one call for all rotors keeps
    the call overhead (≈ 0.14 µs) out of the per-rotor cost. mode 0: out = dx/dt (m/s²);
    mode 1: out = steady states (m/s), both in the hub-fixed frame (module docstring). mode 2
    (diagnostics): out = τ in the wind frame, L[:6] = (V_T, V, X, μ, λ_c, λ_m). mode 3: as mode 0
    plus the inflow Jacobian J_all[i] = ∂(dx_i/dt)/∂x_i (1/s, hub frame; ``_inflow_jacobian``)."""
    n_x = int(tab[_T_NX])
    jac = mode == 3
    for ir in range(omega6.shape[0]):
        omega = omega6[ir]
        s = s6[ir]
        vx = v6[ir, 0]
        vy = v6[ir, 1]
        vz = v6[ir, 2]
        xo = ir * n_x
        if omega < OMEGA_STOPPED:
            for i in range(N_LOADS):
                L_all[ir, i] = 0.0
            for i in range(n_x):
                out_all[xo + i] = x_all[xo + i] if mode == 1 else 0.0
            if jac:
                for i in range(n_x):
                    for c in range(n_x):
                        J_all[ir, i, c] = 0.0
            continue
        sgn = 1.0 if s >= 0.0 else -1.0
        n_r = int(tab[_T_NR])
        n_psi = int(tab[_T_NPSI])
        n_c = int(tab[_T_NC])
        n_s = int(tab[_T_NS])
        n_c0 = n_c - n_s  # axisymmetric (r = 0) cosine states come first
        itab = tab[int(tab[_T_OFF_ITAB]):]
        o_harm = int(itab[_inflow._H_OFF_M])
        o_proj = int(itab[_inflow._H_OFF_PROJ])
        o_K = int(itab[_inflow._H_OFF_K])

        R = rp[RP_R]
        OR = omega * R
        cla = rp[RP_CLA]
        cd0 = rp[RP_CD0]
        cd2 = rp[RP_CD2]
        clmax = rp[RP_CLMAX]

        # §2.1 step 2: advance ratio, wind azimuth β_w, axial inflow λ_c (positive down through
        # the disk)
        vxy = math.sqrt(vx * vx + vy * vy)
        mu = vxy / OR
        if vxy > 1e-12:
            cb = vx / vxy
            sb = vy / vxy
        else:
            cb = 1.0
            sb = 0.0
        lambda_c = -vz / OR

        # work views
        xw = w1[0:n_x]
        dxw = w1[n_x:2 * n_x]
        tau = w1[2 * n_x:3 * n_x]
        wb = w1[3 * n_x:3 * n_x + n_c]
        o_e = 3 * n_x + n_c
        lam_e = w1[o_e:o_e + n_psi * n_r]
        dfz_e = w1[o_e + n_psi * n_r:o_e + 2 * n_psi * n_r]
        g_e = w1[o_e + 2 * n_psi * n_r:o_e + 3 * n_psi * n_r]

        # hub frame → wind frame: ψ_w = ψ_h + δ, δ = s·β_w; non-dimensional α = v/(ΩR)
        inv_OR = 1.0 / OR
        for k in range(n_c0):
            xw[k] = x_all[xo + k] * inv_OR
        cd_ = cb
        sd_ = sgn * sb
        for i in range(n_s):
            kc = n_c0 + i
            ks = n_c + i
            m = int(itab[o_harm + kc])
            cm, sm = _cos_sin_multiple(cd_, sd_, m)
            a_b = x_all[xo + kc] * inv_OR
            b_b = x_all[xo + ks] * inv_OR
            xw[kc] = cm * a_b - sm * b_b
            xw[ks] = sm * a_b + cm * b_b

        lambda_m = itab[_inflow._H_LAMM] * xw[0]
        V_T, V, X = flow_parameters(itab, mu, lambda_c, lambda_m)

        # induced inflow at every element: λ_i(e) = Σ_k Φ_k(e) α_k (wind frame)
        n_e = n_psi * n_r
        o_er = int(tab[_T_OFF_ER])
        o_eth = int(tab[_T_OFF_ETH])
        o_ecw = int(tab[_T_OFF_ECW])
        o_es = int(tab[_T_OFF_ES])
        o_ec = int(tab[_T_OFF_EC])
        # contiguous views: indices from range() are provably non-negative, so the element loops
        # vectorise (flat tab[o + e] indexing with a run-time offset does not)
        e_r = tab[o_er:o_er + n_e]
        e_th = tab[o_eth:o_eth + n_e]
        e_cw = tab[o_ecw:o_ecw + n_e]
        e_s = tab[o_es:o_es + n_e]
        e_c = tab[o_ec:o_ec + n_e]
        _inflow_field(tab, xw, lambda_c, lam_e)

        # §2.1 steps 4–7 at every element (one vectorisable loop): element velocities, inflow angle,
        # angle of attack, section loads; dF_x goes to g_e (overwritten by the Jacobian pass)
        dfx_e = g_e
        for e in range(n_e):
            rb = e_r[e]
            spsi = e_s[e]
            cpsi = e_c[e]
            U_T = rb + mu * spsi
            U_P = lam_e[e]
            alpha = e_th[e] - fast_atan2(U_P, U_T)
            cl = min(max(cla * alpha, -clmax), clmax)
            cdr = cd0 + cd2 * alpha * alpha
            U = math.sqrt(U_T * U_T + U_P * U_P)
            qc = U * e_cw[e]
            dfz = qc * (cl * U_T - cdr * U_P)  # dL cosφ − dD sinφ (½ρ(ΩR)²R applied below)
            dfx = qc * (cl * U_P + cdr * U_T)  # dL sinφ + dD cosφ
            dfz_e[e] = dfz
            dfx_e[e] = dfx
        # the disk sums, in element order (a separate pass: without fastmath a loop with
        # reductions does not vectorise, the element pass above does; same sums, same bits)
        Fz = 0.0
        Fx = 0.0
        rFx = 0.0
        H = 0.0
        Yf = 0.0
        rFz_s = 0.0
        rFz_c = 0.0
        for e in range(n_e):
            rb = e_r[e]
            spsi = e_s[e]
            cpsi = e_c[e]
            dfz = dfz_e[e]
            dfx = dfx_e[e]
            Fz += dfz
            Fx += dfx
            rFx += rb * dfx
            H += dfx * spsi  # §2.1 step 7: H = Σ dF_x sinψ (downstream positive)
            Yf -= dfx * cpsi  # Y = −Σ dF_x cosψ
            rFz_s += rb * dfz * spsi
            rFz_c += rb * dfz * cpsi
        if jac:
            for e in range(n_e):
                # ∂dF_z/∂U_P: dα/dU_P = −U_T/U², dU/dU_P = U_P/U; the clipped c_l is flat
                rb = e_r[e]
                U_T = rb + mu * e_s[e]
                U_P = lam_e[e]
                alpha = e_th[e] - fast_atan2(U_P, U_T)
                cl = cla * alpha
                dcl = cla
                if cl >= clmax or cl <= -clmax:
                    cl = min(max(cl, -clmax), clmax)
                    dcl = 0.0
                cdr = cd0 + cd2 * alpha * alpha
                U = math.sqrt(U_T * U_T + U_P * U_P)
                da = -U_T / (U * U)
                g_e[e] = e_cw[e] * ((U_P / U) * (cl * U_T - cdr * U_P)
                                           + U * (dcl * da * U_T - 2.0 * cd2 * alpha * da * U_P
                                                  - cdr))

        # dimensional scale: ½ρ(ΩR)²·R·N_b/N_ψ (chord is dimensional inside qc)
        F0 = 0.5 * rp[RP_RHO] * OR * OR * R * rp[RP_NB] / n_psi
        T = F0 * Fz
        Q = F0 * R * rFx
        Hd = F0 * H
        Yd = F0 * Yf
        Mx_w = -sgn * F0 * R * rFz_s  # roll, blade point (−r cosψ, s r sinψ) in wind axes
        My_w = -F0 * R * rFz_c  # pitch, nose-up positive
        Fx_w = -Hd
        Fy_w = sgn * Yd
        L_all[ir, 0] = cb * Fx_w - sb * Fy_w
        L_all[ir, 1] = sb * Fx_w + cb * Fy_w
        L_all[ir, 2] = -T
        L_all[ir, 3] = cb * Mx_w - sb * My_w
        L_all[ir, 4] = sb * Mx_w + cb * My_w
        L_all[ir, 5] = sgn * Q  # reaction torque on the body, N = Σ s_i Q_i
        L_all[ir, 6] = T
        L_all[ir, 7] = Q

        # §2.2 load projections τ_k = p_k·tscale·Σ_e Φ_k(e) dF_z(e) (azimuth average:
        # Σ_q → N_b/N_ψ Σ_ψ; L̂ = L/(ρΩ²R³); the Gauss weight is already inside dF_z)
        tscale = 0.5 * rp[RP_NB] / (n_psi * R)
        _load_projection(tab, dfz_e, tau)
        for k in range(n_x):
            tau[k] *= itab[o_proj + k] * tscale

        if mode == 2:  # diagnostics: τ (wind frame) and the flow parameters
            for k in range(n_x):
                out_all[xo + k] = tau[k]
            L_all[ir, 0] = V_T
            L_all[ir, 1] = V
            L_all[ir, 2] = X
            L_all[ir, 3] = mu
            L_all[ir, 4] = lambda_c
            L_all[ir, 5] = lambda_m
            continue
        if mode == 0 or jac:
            # K α' + [V]L⁻¹α = ½τ ; dimensional: dv/dt = Ω·ΩR·α'
            inflow_damping(itab, X, V_T, V, xw, dxw, wA, wb)
            scale = omega * OR
            for k in range(n_x):
                dxw[k] = scale * (0.5 * tau[k] - dxw[k]) / itab[o_K + k]
            if jac:
                _inflow_jacobian(omega, mu, lambda_c, lambda_m, V_T, V, X, xw, g_e, tscale, cd_,
                                 sd_, tab, itab, J_all[ir], wJ, wB, wC)
        else:
            inflow_steady(itab, X, V_T, V, tau, dxw, wA, wb)
            for k in range(n_x):
                dxw[k] *= OR

        # wind frame → hub frame
        for k in range(n_c0):
            out_all[xo + k] = dxw[k]
        for i in range(n_s):
            kc = n_c0 + i
            ks = n_c + i
            m = int(itab[o_harm + kc])
            cm, sm = _cos_sin_multiple(cd_, sd_, m)
            a_w = dxw[kc]
            b_w = dxw[ks]
            out_all[xo + kc] = cm * a_w + sm * b_w
            out_all[xo + ks] = -sm * a_w + cm * b_w


@njit(cache=True)
def _rotor_single(omega, s, v_hub_b, x_inflow, rp, tab, out_loads, out_x, mode):
    """``_rotor_core`` for one rotor (mode 0: derivative, 1: steady target, 2: diagnostics)."""
    w1, wA = _alloc_work(tab)
    d3 = wA.reshape((1,) + wA.shape)  # placeholders for the Jacobian arguments
    om1 = np.empty(1)
    om1[0] = omega
    s1 = np.empty(1)
    s1[0] = s
    _rotor_core(om1, s1, v_hub_b.reshape((1, 3)), x_inflow, rp, tab,
                out_loads.reshape((1, N_LOADS)), out_x, mode, w1, wA, d3, w1, d3, wA)


@njit(cache=True)
def rotor_step(omega, s, v_hub_b, x_inflow, rp, tab, out_loads, out_dx):
    """One rotor: loads (out_loads[8]) and inflow derivative (out_dx, m/s²); see module doc."""
    _rotor_single(omega, s, v_hub_b, x_inflow, rp, tab, out_loads, out_dx, np.int64(0))


@njit(cache=True)
def rotors_step(omega, s, v_hub_b, x_inflow, rp, tab, out_loads, out_dx):
    """All rotors: omega (n,), s (n,), v_hub_b (n,3), x_inflow (n·n_x,) rotor-major,
    out_loads (n,8), out_dx (n·n_x,). Work arrays are allocated once per call."""
    w1, wA = _alloc_work(tab)
    d3 = wA.reshape((1,) + wA.shape)  # placeholders for the Jacobian arguments (mode 0)
    _rotor_core(omega, s, v_hub_b, x_inflow, rp, tab, out_loads, out_dx, np.int64(0), w1, wA,
                d3, w1, d3, wA)


@njit(cache=True)
def rotors_step_jac(omega, s, v_hub_b, x_inflow, rp, tab, out_loads, out_dx, out_J):
    """``rotors_step`` plus the inflow Jacobian of every rotor, out_J (n, n_x, n_x):
    out_J[i] = ∂(dx_i/dt)/∂x_i (1/s, hub frame; zero for a stopped rotor)."""
    w1, wA = _alloc_work(tab)
    wJ, wB, wC = _alloc_jac_work(tab)
    _rotor_core(omega, s, v_hub_b, x_inflow, rp, tab, out_loads, out_dx, np.int64(3), w1, wA,
                out_J, wJ, wB, wC)


@njit(cache=True)
def rotor_steady_target(omega, s, v_hub_b, x_inflow, rp, tab, out_loads, out_x):
    """Loads at x_inflow and the steady states ½L[V]⁻¹τ(x_inflow) (m/s, hub frame)."""
    _rotor_single(omega, s, v_hub_b, x_inflow, rp, tab, out_loads, out_x, np.int64(1))


# ================================================================================================
# Python-side helpers (trim, initialisation, performance tables)
# ================================================================================================


def steady_inflow(
    omega: float,
    s: float,
    v_hub_b,
    rp: np.ndarray,
    tab: np.ndarray,
    relax: float = 0.5,
    tol: float = 1e-10,
    max_iter: int = 300,
    x0=None,
) -> np.ndarray:
    """Equilibrium inflow states (m/s, hub frame): fixed point x ← (1−w)x + w·½L[V]⁻¹τ(x) with
    under-relaxation w = ``relax`` (physics-reference §2.2 simplifications), finished by a Powell
    hybrid root solve if ``max_iter`` iterations do not reach ``tol`` (relative to ΩR).
    Raises RuntimeError if neither converges."""
    n_x = int(tab[_T_NX])
    v = np.ascontiguousarray(v_hub_b, dtype=float)
    if omega < OMEGA_STOPPED:
        return np.zeros(n_x) if x0 is None else np.array(x0, dtype=float)
    OR = omega * rp[RP_R]
    x = np.zeros(n_x)
    if x0 is None:
        x[0] = 0.06 * OR / tab[int(tab[_T_OFF_ITAB]) + _inflow._H_LAMM]  # λ_m ≈ 0.06 start
    else:
        x[:] = x0
    loads = np.zeros(N_LOADS)
    target = np.zeros(n_x)

    def residual(xx):
        rotor_steady_target(omega, s, v, xx, rp, tab, loads, target)
        return (target - xx) / OR

    w = relax
    err = np.inf
    for _ in range(max_iter):
        r = residual(x)
        err = float(np.max(np.abs(r)))
        if not np.isfinite(err):
            break
        if err < tol:
            return x + r * OR
        x = x + w * r * OR
    # the fixed point can cycle in the vortex-ring band, where the steady map has a gain above 1;
    # the dynamic model is damped there (V ≥ V_T), so finish with damped Newton on dx/dt = 0
    x = _newton_on_rate(omega, s, v, x if np.all(np.isfinite(x)) else np.zeros(n_x), rp, tab)
    r = residual(x)
    err = float(np.max(np.abs(r)))
    if np.isfinite(err) and err < max(tol, 1e-9):
        return x + r * OR
    # last resort: march the (stable) dynamic wake in pseudo-time, then polish with Newton
    x = _march_to_steady(omega, s, v, np.zeros(n_x) if x0 is None else np.array(x0, float), rp,
                         tab)
    x = _newton_on_rate(omega, s, v, x, rp, tab)
    r = residual(x)
    err = float(np.max(np.abs(r)))
    if np.isfinite(err) and err < max(tol, 1e-9):
        return x + r * OR
    raise RuntimeError(
        f"steady_inflow: no convergence (omega={omega}, v_hub_b={v.tolist()}, "
        f"last residual {err:.2e} of ΩR)"
    )


def _march_to_steady(omega, s, v, x, rp, tab, t_end=1.0):
    """RK4 in physical time at a step inside the stability limit of the fastest inflow mode
    (|λ|max ≈ 160 s⁻¹ per m/s of ΩR·V_T + |v|, measured)."""
    OR = omega * rp[RP_R]
    dt = 1.0 / (200.0 * (0.1 * OR + float(np.linalg.norm(v))))
    if x[0] == 0.0:
        x = x.copy()
        x[0] = 0.06 * OR / tab[int(tab[_T_OFF_ITAB]) + _inflow._H_LAMM]
    loads = np.zeros(N_LOADS)
    k1, k2, k3, k4 = (np.zeros(x.size) for _ in range(4))
    for _ in range(int(t_end / dt)):
        rotor_step(omega, s, v, x, rp, tab, loads, k1)
        rotor_step(omega, s, v, x + 0.5 * dt * k1, rp, tab, loads, k2)
        rotor_step(omega, s, v, x + 0.5 * dt * k2, rp, tab, loads, k3)
        rotor_step(omega, s, v, x + dt * k3, rp, tab, loads, k4)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        if float(np.max(np.abs(k1))) < 1e-9 * omega * OR:
            break
    return x


def _newton_on_rate(omega, s, v, x, rp, tab, max_iter=60):
    """Damped Newton on f(x) = dx/dt (finite-difference Jacobian, backtracking on |f|)."""
    n_x = x.size
    loads = np.zeros(N_LOADS)
    f = np.zeros(n_x)
    OR = omega * rp[RP_R]

    def rate(xx):
        out = np.zeros(n_x)
        rotor_step(omega, s, v, xx, rp, tab, loads, out)
        return out

    f = rate(x)
    J = np.zeros((n_x, n_x))
    for _ in range(max_iter):
        nf = float(np.max(np.abs(f)))
        if nf < 1e-12 * omega * OR:
            break
        h = 1e-7 * OR
        for k in range(n_x):
            xp = x.copy()
            xp[k] += h
            J[:, k] = (rate(xp) - f) / h
        try:
            dx = np.linalg.solve(J, -f)
        except np.linalg.LinAlgError:
            break
        step = 1.0
        while step > 1e-4:
            xn = x + step * dx
            fn = rate(xn)
            if np.all(np.isfinite(fn)) and float(np.max(np.abs(fn))) < nf:
                break
            step *= 0.5
        else:
            break
        x, f = xn, fn
    return x


def flow_state(omega, s, v_hub_b, x_inflow, rp, tab) -> dict[str, object]:
    """Diagnostics at one operating point: V_T, V, X = tan(χ/2), μ, λ_c, λ_m and the load
    projections τ (wind frame, §2.2) that drive the inflow."""
    out = np.zeros(N_LOADS)
    tau = np.zeros(int(tab[_T_NX]))
    _rotor_single(float(omega), float(s), np.ascontiguousarray(v_hub_b, dtype=float),
                  np.ascontiguousarray(x_inflow, dtype=float), rp, tab, out, tau, 2)
    keys = ("V_T", "V", "X", "mu", "lambda_c", "lambda_m")
    d: dict[str, object] = {k: float(out[i]) for i, k in enumerate(keys)}
    d["tau"] = tau
    return d


def induced_velocity(x_inflow, tab, rbar, psi_h) -> np.ndarray:
    """Induced velocity (m/s, positive down through the disk) at r̄ and hub-frame azimuth ψ_h
    (rad, from the body −x axis in the spin sense), from the states (hub frame)."""
    itab = tab[int(tab[_T_OFF_ITAB]):]
    n_x = int(itab[_inflow._H_NX])
    n_c = int(itab[_inflow._H_NC])
    n_poly = int(itab[_inflow._H_NPOLY])
    o_poly = int(itab[_inflow._H_OFF_POLY])
    o_m = int(itab[_inflow._H_OFF_M])
    poly = itab[o_poly:o_poly + n_x * n_poly].reshape(n_x, n_poly)
    rbar, psi_h = np.broadcast_arrays(np.asarray(rbar, float), np.asarray(psi_h, float))
    out = np.zeros(rbar.shape)
    for k in range(n_x):
        m = itab[o_m + k]
        trig = np.cos(m * psi_h) if k < n_c else np.sin(m * psi_h)
        out += x_inflow[k] * np.polynomial.polynomial.polyval(rbar, poly[k]) * trig
    return out


def rotor_loads(omega, s, v_hub_b, x_inflow, rp, tab):
    """(loads[8], dx/dt) for one rotor, allocating; convenience wrapper of ``rotor_step``."""
    loads = np.zeros(N_LOADS)
    dx = np.zeros(int(tab[_T_NX]))
    rotor_step(float(omega), float(s), np.ascontiguousarray(v_hub_b, dtype=float),
               np.ascontiguousarray(x_inflow, dtype=float), rp, tab, loads, dx)
    return loads, dx


def disk_mean_induced_velocity(x_inflow, tab) -> float:
    """Area-weighted mean of the induced velocity over the whole disk (m/s), ∫∫ v dA / A."""
    itab = tab[int(tab[_T_OFF_ITAB]):]
    n_x = int(itab[_inflow._H_NX])
    n_poly = int(itab[_inflow._H_NPOLY])
    o_poly = int(itab[_inflow._H_OFF_POLY])
    o_m = int(itab[_inflow._H_OFF_M])
    poly = itab[o_poly:o_poly + n_x * n_poly].reshape(n_x, n_poly)
    q = np.arange(n_poly)
    total = 0.0
    n_c = int(itab[_inflow._H_NC])
    for k in range(n_c):
        if itab[o_m + k] == 0.0:  # only axisymmetric modes have a non-zero disk mean
            total += x_inflow[k] * float(np.sum(2.0 * poly[k] / (q + 2.0)))
    return total


def hover_performance(omegas, rp: np.ndarray, tab: np.ndarray) -> dict[str, np.ndarray]:
    """Static (hover) performance vs Ω with the steady inflow: thrust T (N), torque Q (N·m),
    power P = QΩ (W), helicopter C_T, C_P, propeller CT = T/(ρn²D⁴), CP = P/(ρn³D⁵), figure of
    merit FM = C_T^1.5/(√2 C_P), disk-mean induced velocity v_mean and momentum v_h = √(T/2ρA)."""
    omegas = np.atleast_1d(np.asarray(omegas, dtype=float))
    R, rho = rp[RP_R], rp[RP_RHO]
    A = math.pi * R * R
    keys = ("T", "Q", "P", "C_T", "C_P", "CT_prop", "CP_prop", "FM", "v_mean", "v_h")
    out = {k: np.zeros(omegas.size) for k in keys}
    x0 = None
    for i, om in enumerate(omegas):
        x = steady_inflow(om, 1.0, np.zeros(3), rp, tab, x0=x0)
        x0 = x
        loads, _ = rotor_loads(om, 1.0, np.zeros(3), x, rp, tab)
        T, Q = loads[6], loads[7]
        n = om / (2.0 * math.pi)
        D = 2.0 * R
        C_T = T / (rho * A * (om * R) ** 2)
        C_P = Q * om / (rho * A * (om * R) ** 3)
        out["T"][i], out["Q"][i], out["P"][i] = T, Q, Q * om
        out["C_T"][i], out["C_P"][i] = C_T, C_P
        out["CT_prop"][i] = T / (rho * n**2 * D**4)
        out["CP_prop"][i] = Q * om / (rho * n**3 * D**5)
        out["FM"][i] = C_T**1.5 / (math.sqrt(2.0) * C_P) if C_P > 0 else float("nan")
        out["v_mean"][i] = disk_mean_induced_velocity(x, tab)
        out["v_h"][i] = math.sqrt(max(T, 0.0) / (2.0 * rho * A))
    return out


def hover_omega_for_thrust(thrust: float, rp: np.ndarray, tab: np.ndarray,
                           lo: float = 100.0, hi: float = 1500.0) -> float:
    """Ω (rad/s) at which the hover thrust equals ``thrust`` (N), by bisection on the steady BET."""
    def f(om):
        return hover_performance([om], rp, tab)["T"][0] - thrust

    flo, fhi = f(lo), f(hi)
    if flo * fhi > 0:
        raise ValueError(f"thrust = {thrust} N not reachable for Ω in [{lo}, {hi}] rad/s")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if fm * flo <= 0:
            hi = mid
        else:
            lo, flo = mid, fm
        if hi - lo < 1e-6:
            break
    return 0.5 * (lo + hi)
