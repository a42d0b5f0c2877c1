"""Flexible booms: Ritz Euler–Bernoulli cantilevers with tip mass, exact ZOH propagation, strain.

Physics: physics-reference §3, seed paper Eqs. 3–5 and Appendix A (Eqs. 10–11), mission.md §1.
Size (≈590 lines, one concern): the Ritz discretisation and the kernels that read its modal
table (the column layout MC_*) belong together; most of it is the derivation in docstrings.

Public API (the time loop, loop.py, calls the njit kernels directly)::

    bp   = BoomParams.from_config(sim.boom, sim.vehicle)
    pack = pack_boom(bp, dt)                      # BoomPack of float64 arrays (see below)

    boom_generalised_forces(loads6, f_cg, omega, omega_dot, pack.geom, pack.modal, out_Q)  # @njit
    boom_step(x_boom, Q, pack.Phi, pack.Gam, out_x)                                        # @njit
    boom_accel(x_boom, Q, pack.modal, out_etadd)                                           # @njit
    boom_rhs(x_boom, Q, pack.modal, out_dx)                                                # @njit
    root_strain(x_boom, pack.modal, out_eps_out, out_eps_in)                               # @njit
    tip_kinematics(x_boom, pack.geom, pack.modal, out_disp, out_vel)                       # @njit
    tip_specific_force(x_boom, etadd, f_cg, omega, omega_dot, pack.geom, pack.modal, out)  # @njit
    hub_reaction(x_boom, etadd, loads6, f_cg, omega, omega_dot, pack.geom, pack.modal,
                 out_F, out_M)                                                             # @njit

Arrays (all float64, C-contiguous; nothing is allocated inside the kernels):
    x_boom     (8·n,) boom states of the n booms, boom-major, 8 per boom (paper Eq. 5):
               [η_w1 η_w2 η_v1 η_v2 η̇_w1 η̇_w2 η̇_v1 η̇_v2] — the booms' slice of the
               simulation state (96:144 for the hexacopter).
               Modes are normalised to unit tip deflection, so η is in metres and the tip
               deflection of boom b is η_w1 + η_w2 (out-of-plane, +body z = down) and η_v1 + η_v2
               (in-plane, along e_v = (−sin β, cos β, 0)).
    Q          (4·n,) generalised (modal) forces, N, boom-major [Q_w1 Q_w2 Q_v1 Q_v2].
    loads6     (n, ≥6) rotor loads on the boom tips, body axes, per rotor: Fx Fy Fz Mx My Mz
               (N, N m, moment about the hub, Mz including the reaction torque s_i·Q_i); exactly
               the first six columns of ``rotor.rotors_step``'s ``out_loads6``.
    f_cg       (3,) specific force at the CG, body axes: a_CG − g_b (a_CG = u̇v̇ẇ + ω×V), m/s².
               Level hover: (0, 0, −g). Pass zeros to switch the boom/tip weight off.
    omega      (3,) body rates p q r, rad/s;  omega_dot (3,) ṗ q̇ ṙ, rad/s².
    Phi        (4, 2, 2) per direction-mode k = (w1, w2, v1, v2): exp(A_k dt) on (η_k, η̇_k).
    Gam        (4, 2) per k: ZOH input vector ∫_0^dt exp(A_k s) ds · (0, 1/m_k).
    etadd      (4·n,) modal accelerations η̈ (from ``boom_accel``).

``boom_step`` advances all booms × 2 directions × 2 modes by one step dt *exactly* for loads Q
held constant over the step (zero-order hold): x_{k+1} = Φ x_k + Γ Q_k. ``out_x`` may be
``x_boom`` itself (in-place update). Pass the loads at the step start, or (better, second order
for smooth loads) their mean over the step, e.g. the RK4-weighted mean of the stage loads.

Conventions: boom i at azimuth β_i = (i−1)·60° (docs/architecture.md); boom frame e1 = e_boom =
(cos β, sin β, 0), e2 = e_v = (−sin β, cos β, 0), e3 = body z; (e1, e2, e3) is right-handed.
The gauges sit on the top face (out-of-plane, fibre at −a/2 along e3) and on the −e_v face
(in-plane), so ε = +(a/2) w″ and ε = +(b/2) v″ (paper Eq. 10): thrust (−e3) ⇒ negative strain.

Two-way coupling: the rigid-body model already carries the boom and tip masses at their undeformed
positions; ``hub_reaction`` returns only the *flexible* correction (elastic inertia of the booms
and tips, and the moment of the rotor loads and the weight about the deflected positions).
Measured (tests/sim/test_boom.py, dt = 2 ms, hover thrust 5 N ± 20 % at 0.5–5 Hz, rates 0.5 rad/s,
ω̇ 15 rad/s²): once settled, |ΔF| < 1.4e-3 T and |ΔM| < 1.5e-3 T·R_arm; the quasi-static part
alone (deflected positions, no elastic inertia) stays below 1e-4 T·R_arm. But a thrust change
within one step (fault onset, rotor stop) makes the boom ring at 93 Hz and the hub feels a
reaction up to (I0/m)₁·ΔT ≈ 1.1 ΔT, decaying in 1/(ζω₁) ≈ 85 ms; its 0.1 s means stay below
1 % of T. So one-way coupling is accurate for the mean response but drops that ringing; prefer
``boom.coupling = two_way`` (the correction is a few dozen flops per step).

Step size: the booms take the global step (dt = 4 ms by default, sim/numerics=fast; 2 ms with
sim/numerics=reference) although ω₂·dt = 38 (19 at 2 ms; f₂ = 1.49 kHz).
The propagation is exact for held loads, and |eig Φ| = exp(−ζω dt) < 1
for every dt, so it is unconditionally stable; the only error is the load hold. Measured
(benchmarks/bench_boom.py; tests/sim/test_boom.py::test_half_step_run_changes_root_strain_...):
against a 1 ms run, the root strain differs by 0.15 % of the signal with loads held from the step
start and by 0.03 % with the Simpson (RK4-stage) mean of the loads, for hover thrust ± 20 % with
content up to 5 Hz (timings: docs/architecture.md "Simulator timings"). The default step is 4 ms
(sim/numerics=fast, issue 19); what the whole model's 4 ms step changes in the 10 Hz strain is
measured against RK4 in docs/timings.md (benchmarks/bench_numerics.py).

Neglected: Coriolis 2ω×u̇ and the ω̇×u, ω×(ω×u) terms in the boom loads (u̇ ≤ 0.05 m/s even while
ringing after a thrust step, i.e. ≤ 0.2 m/s² at |ω| = 2 rad/s against the ≈ 30 m/s² elastic
inertia it rides on; ω²u < 1e-4 g), centrifugal stiffening (axial M_t r²R_arm ≈ 0.1 N at
r = 2 rad/s against EI/L² = 2600 N), rotor gyroscopic coupling with the tip slope rate (zero in
steady flight; the body-rate gyroscopic moment belongs to the rotor hub moment in loads6),
torsion and axial motion.
The Ritz root curvature under a *distributed* load is 5/6 of the exact one (the exact static
shape is quartic, outside span(ξ², ξ³)). The boom's own weight relieves the hover root strain by
m′gL²/2·(a/2)/EI = 2.94 µε exactly, the Ritz model by 2.45 µε, so the Ritz hover strain is
0.49 µε more negative than the exact Euler–Bernoulli value (−26.45 vs −25.96 µε at 2 kg, a
common offset on all six gauges; tested). Tip-force and tip-moment loads are exact in statics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.linalg as sla
from numba import njit

from hexfdi.config import ConfigError
from hexfdi.sim.layout import VehicleLayout, hexacopter_layout

N_MODES = 2  # Ritz modes per direction (paper Eq. 3)
N_DM = 2 * N_MODES  # direction-modes per boom: w1, w2, v1, v2
N_STATES_PER_BOOM = 2 * N_DM  # paper Eq. 5


def n_boom_states(n_booms: int) -> int:
    """Length of the boom state vector of ``n_booms`` booms (8 per boom)."""
    return n_booms * N_STATES_PER_BOOM

# Columns of pack.modal (one row per direction-mode k = w1, w2, v1, v2).
MC_MASS = 0  # modal mass m_k, kg
MC_OMEGA = 1  # natural frequency ω_k, rad/s
MC_ZETA = 2  # modal damping ratio ζ_k
MC_PHI_TIP = 3  # φ_k(1) (= 1 by normalisation)
MC_SLOPE_TIP = 4  # φ_k′(1)/L, 1/m: tip slope per metre of η
MC_I0 = 5  # m′L∫φ_k dξ + M_t φ_k(1), kg: participation of a uniform base acceleration
MC_I1 = 6  # m′L∫ξ φ_k dξ + M_t φ_k(1), kg: participation of a linearly varying one
MC_STRAIN = 7  # (a/2 or b/2)·φ_k″(0)/L², 1/m: root strain per metre of η (paper Eq. 10)
MC_JT = 8  # tip rotary inertia J_t, kg m²
MC_LENGTH = 9  # L, m
N_MC = 10

# Rows of pack.geom[b] (body axes).
G_ROOT = 0  # boom root position relative to the CG, m
G_E1 = 1  # boom axis e_boom
G_E2 = 2  # in-plane deflection direction e_v
G_E3 = 3  # out-of-plane deflection direction (body z, down)


@dataclass(frozen=True)
class BoomParams:
    """One boom (all are equal): paper Table 5 plus our [E] tip mass (physics-reference §1.2).

    Built from the configuration by :meth:`from_config`; the fields have no defaults and no
    range checks of their own: defaults, units and ranges are declared once, in
    ``hexfdi.config.BoomConfig`` and ``VehicleConfig``, and checked by the config validator
    (tests/test_config_params.py pins both).
    r_root: hub radius where the boom root (and the gauge) sits, = R_arm − L (physics-ref §1.2).
    plane_offset: d, the boom/rotor plane lies d *above* the CG (root at z_body = −d).
    """

    length: float  # m, L (Table 5)
    outer: float  # m, a = b, outer side of the hollow square (Table 5)
    inner: float  # m, inner side (Table 5)
    EI: float  # N m², both bending directions (Table 5)
    density: float  # kg/m³
    tip_mass: float  # kg, motor + rotor + mount, M_t [E]
    tip_rotary_inertia: float  # kg m², J_t about the bending axes
    damping_ratio: float  # modal ζ of every mode [E]
    r_root: float  # m
    plane_offset: float  # m, d [E]

    @property
    def area(self) -> float:
        """Cross-section area of the hollow square, m²."""
        return self.outer**2 - self.inner**2

    @property
    def second_moment(self) -> float:
        """Geometric I of the section, m⁴ (only a consistency figure: EI is taken from Table 5)."""
        return (self.outer**4 - self.inner**4) / 12.0

    @property
    def mass_per_length(self) -> float:
        """m′ = ρA, kg/m."""
        return self.density * self.area

    @classmethod
    def from_config(cls, boom, vehicle) -> BoomParams:
        """From ``sim.boom`` (``hexfdi.config.BoomConfig``) and ``sim.vehicle`` (R_arm = half
        the hub-to-hub diameter, d = ``boom_plane_offset``), both validated by hexfdi.config."""
        return cls(length=boom.length, outer=boom.outer, inner=boom.inner, EI=boom.EI,
                   density=boom.density, tip_mass=boom.tip_mass,
                   tip_rotary_inertia=boom.tip_rotary_inertia, damping_ratio=boom.damping_ratio,
                   r_root=vehicle.hub_to_hub / 2.0 - boom.length,
                   plane_offset=vehicle.boom_plane_offset)


# ------------------------------------------------------------------------------------------------
# Ritz discretisation and eigen-analysis (Python side, once per configuration)
# ------------------------------------------------------------------------------------------------

# Basis ψ_1 = ξ², ψ_2 = ξ³ satisfies φ(0) = φ′(0) = 0 (paper Eq. 4).
_BASIS_POW = np.array([2.0, 3.0])


def ritz_matrices(p: BoomParams) -> tuple[np.ndarray, np.ndarray]:
    """Mass and stiffness matrices in the basis (ξ², ξ³), coordinates in metres (ref §3.1)."""
    mL = p.mass_per_length * p.length
    L = p.length
    # ∫ξ^(i+j) dξ, tip point mass ψ_i(1)ψ_j(1) = 1, tip rotary inertia ψ_i′(1)ψ_j′(1)/L²
    M = (mL * np.array([[1 / 5, 1 / 6], [1 / 6, 1 / 7]])
         + p.tip_mass * np.ones((2, 2))
         + p.tip_rotary_inertia / L**2 * np.array([[4.0, 6.0], [6.0, 9.0]]))
    # EI/L³ ∫ψ_i″ψ_j″ dξ with ψ″ = (2, 6ξ)
    K = p.EI / L**3 * np.array([[4.0, 6.0], [6.0, 12.0]])
    return M, K


@dataclass(frozen=True)
class RitzModes:
    """Eigen-analysis in vacuum of the 2-term Ritz model (ref §3.1, paper §II)."""

    coeffs: np.ndarray  # (2, 2): column i = coefficients of mode i on (ξ², ξ³), φ_i(1) = 1
    omega: np.ndarray  # (2,) rad/s, ascending
    modal_mass: np.ndarray  # (2,) kg, φ_iᵀ M φ_i
    M: np.ndarray  # (2, 2) physical Ritz mass matrix
    K: np.ndarray  # (2, 2) physical Ritz stiffness matrix
    M_modal: np.ndarray  # (2, 2) Ψᵀ M Ψ (diagonal to round-off)
    K_modal: np.ndarray  # (2, 2) Ψᵀ K Ψ
    C_modal: np.ndarray  # (2, 2) diag(2 ζ ω_i m_i)

    @property
    def freq_hz(self) -> np.ndarray:
        return self.omega / (2.0 * np.pi)


def ritz_modes(p: BoomParams) -> RitzModes:
    """Solve K ψ = ω² M ψ; normalise each mode to unit tip deflection (η = tip deflection, m)."""
    M, K = ritz_matrices(p)
    lam, V = sla.eigh(K, M)
    V = V / V.sum(axis=0)  # φ_i(1) = Σ coefficients = 1
    M_modal = V.T @ M @ V
    K_modal = V.T @ K @ V
    m = np.diag(M_modal).copy()
    omega = np.sqrt(lam)
    C_modal = np.diag(2.0 * p.damping_ratio * omega * m)
    return RitzModes(V, omega, m, M, K, M_modal, K_modal, C_modal)


def phi(coeffs: np.ndarray, xi: np.ndarray | float) -> np.ndarray:
    """Mode shapes φ(ξ); coeffs (2,) or (2, n) on (ξ², ξ³)."""
    xi = np.asarray(xi, dtype=float)
    return np.multiply.outer(xi**2, coeffs[0]) + np.multiply.outer(xi**3, coeffs[1])


def dphi(coeffs: np.ndarray, xi: np.ndarray | float) -> np.ndarray:
    """dφ/dξ."""
    xi = np.asarray(xi, dtype=float)
    return np.multiply.outer(2.0 * xi, coeffs[0]) + np.multiply.outer(3.0 * xi**2, coeffs[1])


def ddphi(coeffs: np.ndarray, xi: np.ndarray | float) -> np.ndarray:
    """d²φ/dξ²."""
    xi = np.asarray(xi, dtype=float)
    return np.multiply.outer(np.full_like(xi, 2.0), coeffs[0]) + np.multiply.outer(6.0 * xi,
                                                                                  coeffs[1])


def boom_geometry(p: BoomParams, layout: VehicleLayout | None = None) -> np.ndarray:
    """(n, 4, 3): root position, e1, e2, e3 per boom in body axes (docs/architecture.md), boom b
    along the layout's β_b (default: the hexacopter's b·60°)."""
    layout = hexacopter_layout() if layout is None else layout
    geom = np.zeros((layout.n_booms, 4, 3))
    for b in range(layout.n_booms):
        beta = layout.boom_azimuths[b]
        c, s = np.cos(beta), np.sin(beta)
        geom[b, G_ROOT] = (p.r_root * c, p.r_root * s, -p.plane_offset)
        geom[b, G_E1] = (c, s, 0.0)
        geom[b, G_E2] = (-s, c, 0.0)
        geom[b, G_E3] = (0.0, 0.0, 1.0)
    return geom


def modal_table(p: BoomParams, modes: RitzModes | None = None) -> np.ndarray:
    """(4, N_MC) per direction-mode constants for the njit kernels (columns MC_*)."""
    modes = ritz_modes(p) if modes is None else modes
    L, mL = p.length, p.mass_per_length * p.length
    V = modes.coeffs
    int_phi = V[0] / 3.0 + V[1] / 4.0  # ∫φ dξ
    int_xi_phi = V[0] / 4.0 + V[1] / 5.0  # ∫ξ φ dξ
    tab = np.zeros((N_DM, N_MC))
    half_depth = (p.outer / 2.0, p.outer / 2.0)  # a/2 out-of-plane, b/2 in-plane (square: a = b)
    for d in range(2):
        for i in range(N_MODES):
            k = d * N_MODES + i
            tab[k, MC_MASS] = modes.modal_mass[i]
            tab[k, MC_OMEGA] = modes.omega[i]
            tab[k, MC_ZETA] = p.damping_ratio
            tab[k, MC_PHI_TIP] = V[0, i] + V[1, i]
            tab[k, MC_SLOPE_TIP] = (2.0 * V[0, i] + 3.0 * V[1, i]) / L
            tab[k, MC_I0] = mL * int_phi[i] + p.tip_mass * tab[k, MC_PHI_TIP]
            tab[k, MC_I1] = mL * int_xi_phi[i] + p.tip_mass * tab[k, MC_PHI_TIP]
            tab[k, MC_STRAIN] = half_depth[d] * 2.0 * V[0, i] / L**2  # φ″(0) = 2 c_ξ²
            tab[k, MC_JT] = p.tip_rotary_inertia
            tab[k, MC_LENGTH] = L
    return tab


def discretise(modal: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation of m η̈ + 2ζωm η̇ + mω² η = Q per direction-mode.

    Returns Phi (4, 2, 2) = exp(A dt) and Gam (4, 2) = ∫_0^dt exp(A s) ds B, from the matrix
    exponential of the augmented system [[A, B], [0, 0]]·dt (Van Loan), so any dt is exact.
    """
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0.0):
        raise ConfigError(f"integrator.dt = {dt!r} is outside the allowed range (0, inf) s")
    Phi = np.zeros((modal.shape[0], 2, 2))
    Gam = np.zeros((modal.shape[0], 2))
    for k in range(modal.shape[0]):
        m, w, z = modal[k, MC_MASS], modal[k, MC_OMEGA], modal[k, MC_ZETA]
        aug = np.zeros((3, 3))
        aug[0, 1] = 1.0
        aug[1, 0] = -w * w
        aug[1, 1] = -2.0 * z * w
        aug[1, 2] = 1.0 / m
        E = sla.expm(aug * dt)
        Phi[k] = E[:2, :2]
        Gam[k] = E[:2, 2]
    return Phi, Gam


class BoomPack(NamedTuple):
    """Everything the njit kernels need, as plain float64 arrays."""

    geom: np.ndarray  # (n_booms, 4, 3)
    modal: np.ndarray  # (4, N_MC)
    Phi: np.ndarray  # (4, 2, 2)
    Gam: np.ndarray  # (4, 2)
    dt: float


def pack_boom(p: BoomParams, dt: float, layout: VehicleLayout | None = None) -> BoomPack:
    """Python-side packing of the boom model for a global step dt (s), one boom per entry of
    the layout's ``boom_azimuths`` (default: the hexacopter)."""
    modal = modal_table(p)
    Phi, Gam = discretise(modal, dt)
    return BoomPack(np.ascontiguousarray(boom_geometry(p, layout)), modal, Phi, Gam, float(dt))


def static_modal_response(Q: np.ndarray, modal: np.ndarray) -> np.ndarray:
    """Static deflection η = Q/(m ω²) (n_booms, 4) for a (4·n_booms,) force vector (tests,
    initialisation)."""
    k = modal[:, MC_MASS] * modal[:, MC_OMEGA] ** 2
    return np.asarray(Q).reshape(-1, N_DM) / k


def initial_state(Q: np.ndarray, modal: np.ndarray) -> np.ndarray:
    """(8·n_booms,) boom state at static equilibrium under loads Q (trim initialisation, no
    transient)."""
    n_booms = np.asarray(Q).size // N_DM
    x = np.zeros(n_boom_states(n_booms))
    x.reshape(n_booms, N_STATES_PER_BOOM)[:, :N_DM] = static_modal_response(Q, modal)
    return x


# ------------------------------------------------------------------------------------------------
# njit kernels (hot loop)
# ------------------------------------------------------------------------------------------------


@njit(cache=True)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


_ZERO3 = np.zeros(3)


@njit(cache=True)
def _base_accel(r0, r1, r2, f_cg, omega, omega_dot):
    """Specific force of a body-fixed point r: f_cg + ω̇×r + ω×(ω×r) (ref §3.2)."""
    p, q, rr = omega[0], omega[1], omega[2]
    c0, c1, c2 = _cross(p, q, rr, r0, r1, r2)
    cc0, cc1, cc2 = _cross(p, q, rr, c0, c1, c2)
    d0, d1, d2 = _cross(omega_dot[0], omega_dot[1], omega_dot[2], r0, r1, r2)
    return f_cg[0] + d0 + cc0, f_cg[1] + d1 + cc1, f_cg[2] + d2 + cc2


@njit(cache=True)
def boom_generalised_forces(loads6, f_cg, omega, omega_dot, geom, modal, out_Q):
    """Modal forces (4·n_booms,) from rotor tip loads and base excitation (ref §3.2; virtual work).

    Q_k = φ_k(1) F·n_d + (φ_k′(1)/L)(M − J_t ω̇)·m_d − (I0_k A0 + I1_k A1)·n_d, with n_w = e3,
    n_v = e2, m_w = −e2 (a moment about +e2 rotates the section by −w′), m_v = +e3, and
    A(ξ) = A0 + ξ A1 the specific force of the undeformed boom point r_root + ξ L e1.
    """
    L = modal[0, MC_LENGTH]
    for b in range(geom.shape[0]):
        g = geom[b]
        # A0 at the root, A1 = (ω̇×e1 + ω×(ω×e1)) L, linear in ξ along the boom
        A00, A01, A02 = _base_accel(g[0, 0], g[0, 1], g[0, 2], f_cg, omega, omega_dot)
        # (ω̇×e1 + ω×(ω×e1)) L: the body-point term of _base_accel without f_cg
        A10, A11, A12 = _base_accel(g[1, 0] * L, g[1, 1] * L, g[1, 2] * L, _ZERO3, omega,
                                    omega_dot)
        F0, F1, F2 = loads6[b, 0], loads6[b, 1], loads6[b, 2]
        for k in range(N_DM):
            jt = modal[k, MC_JT]
            M0 = loads6[b, 3] - jt * omega_dot[0]
            M1 = loads6[b, 4] - jt * omega_dot[1]
            M2 = loads6[b, 5] - jt * omega_dot[2]
            if k < N_MODES:  # out-of-plane w along e3; tip moment through −e2
                n = g[3]
                mproj = -(M0 * g[2, 0] + M1 * g[2, 1] + M2 * g[2, 2])
            else:  # in-plane v along e2; tip moment through +e3
                n = g[2]
                mproj = M0 * g[3, 0] + M1 * g[3, 1] + M2 * g[3, 2]
            Fn = F0 * n[0] + F1 * n[1] + F2 * n[2]
            A0n = A00 * n[0] + A01 * n[1] + A02 * n[2]
            A1n = A10 * n[0] + A11 * n[1] + A12 * n[2]
            out_Q[N_DM * b + k] = (modal[k, MC_PHI_TIP] * Fn + modal[k, MC_SLOPE_TIP] * mproj
                                   - modal[k, MC_I0] * A0n - modal[k, MC_I1] * A1n)


@njit(cache=True)
def boom_step(x_boom, Q, Phi, Gam, out_x):
    """x_{k+1} = Φ x_k + Γ Q_k for every boom × 4 direction-modes (exact for Q held over dt)."""
    for b in range(Q.shape[0] // N_DM):
        base = N_STATES_PER_BOOM * b
        for k in range(N_DM):
            eta = x_boom[base + k]
            rate = x_boom[base + N_DM + k]
            qk = Q[N_DM * b + k]
            out_x[base + k] = Phi[k, 0, 0] * eta + Phi[k, 0, 1] * rate + Gam[k, 0] * qk
            out_x[base + N_DM + k] = Phi[k, 1, 0] * eta + Phi[k, 1, 1] * rate + Gam[k, 1] * qk


@njit(cache=True)
def boom_accel(x_boom, Q, modal, out_etadd):
    """η̈ = Q/m − 2ζω η̇ − ω² η per direction-mode (modal equations, diagonal M, C, K)."""
    for b in range(Q.shape[0] // N_DM):
        for k in range(N_DM):
            out_etadd[N_DM * b + k] = _modal_accel(x_boom, Q, modal, b, k)


@njit(cache=True, inline="always")
def _modal_accel(x_boom, Q, modal, b, k):
    """η̈ of direction-mode k of boom b (``boom_accel``)."""
    base = N_STATES_PER_BOOM * b
    w = modal[k, MC_OMEGA]
    return (Q[N_DM * b + k] / modal[k, MC_MASS]
            - 2.0 * modal[k, MC_ZETA] * w * x_boom[base + N_DM + k] - w * w * x_boom[base + k])


@njit(cache=True)
def boom_rhs(x_boom, Q, modal, out_dx):
    """Continuous-time derivative of the (8·n_booms,) boom state (explicit integrators, tests)."""
    for b in range(Q.shape[0] // N_DM):
        base = N_STATES_PER_BOOM * b
        for k in range(N_DM):
            out_dx[base + k] = x_boom[base + N_DM + k]
            out_dx[base + N_DM + k] = _modal_accel(x_boom, Q, modal, b, k)


@njit(cache=True)
def root_strain(x_boom, modal, out_eps_out, out_eps_in):
    """Root strains ε = Σ φ_i″(0) η_i (a/2)/L² (out-of-plane) and (b/2)/L² (in-plane), Eq. 10."""
    for b in range(out_eps_out.shape[0]):
        base = N_STATES_PER_BOOM * b
        eo = 0.0
        ei = 0.0
        for i in range(N_MODES):
            eo += modal[i, MC_STRAIN] * x_boom[base + i]
            ei += modal[N_MODES + i, MC_STRAIN] * x_boom[base + N_MODES + i]
        out_eps_out[b] = eo
        out_eps_in[b] = ei


@njit(cache=True)
def tip_kinematics(x_boom, geom, modal, out_disp, out_vel):
    """Elastic tip displacement and velocity (n_booms, 3) relative to the undeformed tip, body
    axes.

    The rotor sits on the deflected tip: add out_disp to the hub position and out_vel to the hub
    velocity relative to the air before calling the rotor routines.
    """
    for b in range(geom.shape[0]):
        base = N_STATES_PER_BOOM * b
        w = 0.0
        wd = 0.0
        v = 0.0
        vd = 0.0
        for i in range(N_MODES):
            w += modal[i, MC_PHI_TIP] * x_boom[base + i]
            wd += modal[i, MC_PHI_TIP] * x_boom[base + N_DM + i]
            v += modal[N_MODES + i, MC_PHI_TIP] * x_boom[base + N_MODES + i]
            vd += modal[N_MODES + i, MC_PHI_TIP] * x_boom[base + N_DM + N_MODES + i]
        for j in range(3):
            out_disp[b, j] = w * geom[b, G_E3, j] + v * geom[b, G_E2, j]
            out_vel[b, j] = wd * geom[b, G_E3, j] + vd * geom[b, G_E2, j]


@njit(cache=True)
def tip_specific_force(x_boom, etadd, f_cg, omega, omega_dot, geom, modal, out):
    """Boom-tip accelerometer (n_booms, 3), body axes: paper Eq. 11 completed with the CG term.

    f_tip = f_cg + ω̇×r + ω×(ω×r) + 2 ω×ṙ_el + r̈_el, r = r_root + L e1 + u_el (deflected tip),
    ṙ_el, r̈_el the elastic tip velocity and acceleration (Σ φ_i(1) η̇_i, Σ φ_i(1) η̈_i).
    """
    L = modal[0, MC_LENGTH]
    p, q, r = omega[0], omega[1], omega[2]
    for b in range(geom.shape[0]):
        base = N_STATES_PER_BOOM * b
        w = 0.0
        wd = 0.0
        wdd = 0.0
        v = 0.0
        vd = 0.0
        vdd = 0.0
        for i in range(N_MODES):
            kv = N_MODES + i
            w += modal[i, MC_PHI_TIP] * x_boom[base + i]
            wd += modal[i, MC_PHI_TIP] * x_boom[base + N_DM + i]
            wdd += modal[i, MC_PHI_TIP] * etadd[N_DM * b + i]
            v += modal[kv, MC_PHI_TIP] * x_boom[base + kv]
            vd += modal[kv, MC_PHI_TIP] * x_boom[base + N_DM + kv]
            vdd += modal[kv, MC_PHI_TIP] * etadd[N_DM * b + kv]
        g = geom[b]
        r0 = g[0, 0] + L * g[1, 0] + w * g[3, 0] + v * g[2, 0]
        r1 = g[0, 1] + L * g[1, 1] + w * g[3, 1] + v * g[2, 1]
        r2 = g[0, 2] + L * g[1, 2] + w * g[3, 2] + v * g[2, 2]
        a0, a1, a2 = _base_accel(r0, r1, r2, f_cg, omega, omega_dot)
        u0 = wd * g[3, 0] + vd * g[2, 0]
        u1 = wd * g[3, 1] + vd * g[2, 1]
        u2 = wd * g[3, 2] + vd * g[2, 2]
        c0, c1, c2 = _cross(p, q, r, u0, u1, u2)
        out[b, 0] = a0 + 2.0 * c0 + wdd * g[3, 0] + vdd * g[2, 0]
        out[b, 1] = a1 + 2.0 * c1 + wdd * g[3, 1] + vdd * g[2, 1]
        out[b, 2] = a2 + 2.0 * c2 + wdd * g[3, 2] + vdd * g[2, 2]


@njit(cache=True)
def hub_reaction(x_boom, etadd, loads6, f_cg, omega, omega_dot, geom, modal, out_F, out_M):
    """Flexible correction (3,), (3,) to the rigid-body force and moment about the CG.

    The rigid model carries the booms and tips at their undeformed places; flexibility adds
    ΔF = −Σ∫dm ü and ΔM = Σ[u_tip×F_tip − ∫u×f dm − ∫r0×ü dm] (D'Alembert, first order in u),
    with ∫ dm φ_k f = I0_k A0 + I1_k A1 and ∫ dm r0 φ_k = r_root I0_k + L e1 I1_k.
    """
    L = modal[0, MC_LENGTH]
    for j in range(3):
        out_F[j] = 0.0
        out_M[j] = 0.0
    for b in range(geom.shape[0]):
        g = geom[b]
        base = N_STATES_PER_BOOM * b
        A00, A01, A02 = _base_accel(g[0, 0], g[0, 1], g[0, 2], f_cg, omega, omega_dot)
        # (ω̇×e1 + ω×(ω×e1)) L: the body-point term of _base_accel without f_cg
        e10, e11, e12 = g[1, 0] * L, g[1, 1] * L, g[1, 2] * L
        A10, A11, A12 = _base_accel(e10, e11, e12, _ZERO3, omega, omega_dot)
        ut0 = 0.0
        ut1 = 0.0
        ut2 = 0.0
        for k in range(N_DM):
            n = g[3] if k < N_MODES else g[2]
            eta = x_boom[base + k]
            acc = etadd[N_DM * b + k]
            i0 = modal[k, MC_I0]
            i1 = modal[k, MC_I1]
            # elastic inertia force −(∫dm φ_k) η̈_k n and its moment about the CG
            f0, f1, f2 = -i0 * acc * n[0], -i0 * acc * n[1], -i0 * acc * n[2]
            out_F[0] += f0
            out_F[1] += f1
            out_F[2] += f2
            m0, m1, m2 = _cross(g[0, 0], g[0, 1], g[0, 2], f0, f1, f2)
            l0, l1, l2 = _cross(e10, e11, e12, -i1 * acc * n[0], -i1 * acc * n[1],
                                -i1 * acc * n[2])
            # −∫u×f dm: weight/inertia of the deflected mass
            s0 = i0 * A00 + i1 * A10
            s1 = i0 * A01 + i1 * A11
            s2 = i0 * A02 + i1 * A12
            h0, h1, h2 = _cross(eta * n[0], eta * n[1], eta * n[2], s0, s1, s2)
            out_M[0] += m0 + l0 - h0
            out_M[1] += m1 + l1 - h1
            out_M[2] += m2 + l2 - h2
            ph = modal[k, MC_PHI_TIP] * eta
            ut0 += ph * n[0]
            ut1 += ph * n[1]
            ut2 += ph * n[2]
        t0, t1, t2 = _cross(ut0, ut1, ut2, loads6[b, 0], loads6[b, 1], loads6[b, 2])
        out_M[0] += t0
        out_M[1] += t1
        out_M[2] += t2
