"""Time integration of the vehicle's rigid body, motor lag and inflow: the Rosenbrock-W
tableaux and stage step, the explicit RK4 reference's stability bound, and the stiffness
estimates that choose the sub-steps.

Why these choices (sim.integrator.method, or ``pack_model(method=...)``):
The Ritz booms (ω₂ ≈ 9.4e3 rad/s) are propagated exactly (boom.py), so the integrator sees the
inflow, the motor lag (25 1/s) and the rigid body. The 3×4 Peters–He states are the stiff ones:
the inflow Jacobian has real eigenvalues down to −1.3e3 … −2.7e3 1/s (hexacopter trim at
2–4 kg … omega_max; they scale with Ω), beyond explicit RK4's stability limit |λ|h ≤ 2.785 at
h = 2 ms.
  * "rosw": the Rosenbrock-W method ROS34PW2 (Rang & Angermann 2005; 4 stages, order 3 for any
    W, L-stable, stiffly accurate) with W = blockdiag(0_(12+n_r), J_1 … J_n_r): rigid body and
    motors explicit (on those rows it is an order-3 explicit RK, real-axis stability radius
    1.99 ≫ dt·25 1/s), each rotor's 13 inflow states linearly implicit with its own analytic
    13×13 Jacobian J_i (rotor.rotors_step_jac; BET load feedback, [V]L⁻¹ and the
    λ_m-dependence of V_T, V, X included). One step per dt = 4 rotor evaluations (RK4 took
    3 × 4). J_i is refreshed every N_JAC_DEFAULT steps and whenever a rotor's effective speed
    has moved by more than JAC_OMEGA_TOL (5 %) or its hub air velocity by more than
    JAC_VHUB_TOL (1 m/s) since the last refresh (stuck to 0 for a failed rotor): a W-method
    keeps its order for any W, and on y' = λy it is stable for all hλ < 0 while W/λ ≥ 0.7,
    which the triggers keep (≈ ±15 %). (I/(hγ) − J_i)⁻¹ is formed once per refresh; the stages
    apply it. Sub-steps (``rosw_substeps``) only if the explicit rows' |λ| at trim
    (``slow_stiffness``) needs them: n_sub = 1 at dt = 2 ms. Accuracy against RK4 at
    h = 0.25 ms, stability at omega_max and in a 10 m/s vertical gust:
    tests/sim/test_integrator.py.
    sim.integrator.rosw_tableau selects the tableau (``ROSW_METHODS``): "ros34pw2",
    "ros3pw" (ROS3Pw, 3 stages) or "ros2". ROS3Pw is order 3 only for W = J + O(h); here W
    omits the inflow ↔ body coupling, so it is order 2 (its explicit rows are a 2nd-order RK,
    stability radius 2.0, n_sub = 1), A-stable with |R| = 0.33 at the inflow's |λ|h ≈ 5.4 and
    R(−∞) = −0.73 (not L-stable); it errs 4.6× more than ROS34PW2 against a fine reference at
    one step. The default numerics (conf/sim/numerics/fast.yaml, issue 19) are nevertheless
    ROS3Pw at 4 ms: what the study reads, the 10 Hz root strain, changes by an rms of at most
    0.29 σ_n against RK4 on the training cases measured, at 2.1× the speed of ROS34PW2 at 2 ms
    (sim/numerics=reference; benchmarks/bench_numerics.py, docs/timings.md).
  * "rk4": classical RK4 in n_sub equal sub-steps with |λ|max·h ≤ 2.5 (``inflow_stiffness`` at
    trim scaled to omega_max, ``rk4_substeps``): n_sub = 3 at dt = 2 ms (it diverged at 0.13 s
    without sub-steps). The reference for "rosw"; 3.5× slower.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from hexfdi.config import ConfigError
from hexfdi.sim import atmosphere, rotor
from hexfdi.sim.airframe import AP_MASS
from hexfdi.sim.dynamics import vehicle_jacobian, vehicle_rhs
from hexfdi.sim.inflow import invert_inplace
from hexfdi.sim.state import I_OMEGA, N_HUB_LOADS, N_RB, inflow_offset

if TYPE_CHECKING:
    from hexfdi.sim.quasi_steady import QuasiSteadyVehicle

# ---- Rosenbrock-W tableau (flat float64, ``rosw_tableau``) ------------------------------------
RW_S, RW_GAMMA = 0, 1
# inflow-Jacobian refresh triggers (besides every n_jac steps): relative change of a rotor's
# effective speed, change of its hub air velocity (m/s) since the last refresh (module docstring)
JAC_OMEGA_TOL = 0.05
JAC_VHUB_TOL = 1.0
N_JAC_DEFAULT = 10
RW_HEAD = 2  # then a (s×s), C (s×s), m (s), b (s), c (s)


# rows of the stage product (I/hγ − J_i)⁻¹·r summed per pass in scalar accumulators that stay in
# registers (13 = the Peters–He 3×4 states; the a0 … a12 of ``_stage_product``)
STAGE_BLOCK = 13


@njit(cache=True)
def invert_stage_matrices(J6, d, inv6, work):
    """inv6[i] = ((d·I − J_i)⁻¹)ᵀ for every rotor, d = 1/(hγ) (inflow's Gauss–Jordan with
    partial pivoting; work: (n_x, n_x)); the stages apply it as a matrix–vector product
    (``_stage_product``), which reads the inverse column by column, so it is stored transposed
    (the same numbers: a transpose only moves them)."""
    n = J6.shape[1]
    for r in range(J6.shape[0]):
        for i in range(n):
            for c in range(n):
                work[i, c] = -J6[r, i, c]
            work[i, i] += d
        M = inv6[r]
        invert_inplace(work, n, M)
        for i in range(n):
            for c in range(i + 1, n):
                t = M[i, c]
                M[i, c] = M[c, i]
                M[c, i] = t


@njit(cache=True)
def _stage_product(MT, rr, Ur):
    """Ur = M·rr for one rotor, MT = Mᵀ (n_x, n_x): each Ur[k] = Σ_c M[k, c]·rr[c] is one sum in
    column order from 0.0 (the order keeps the bits; no fastmath). Blocks of STAGE_BLOCK rows
    run their sums side by side in scalar accumulators over the contiguous rows of Mᵀ; the
    rows left over (n_x not a multiple of the block) sum through memory, k innermost. 214 ns
    per 6-rotor stage against 544 ns for k innermost on every row (issue 19)."""
    n = rr.shape[0]
    n_full = n - n % STAGE_BLOCK
    for k0 in range(0, n_full, STAGE_BLOCK):
        a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = a8 = a9 = a10 = a11 = a12 = 0.0
        for c in range(n):
            rc = rr[c]
            m = MT[c, k0:k0 + STAGE_BLOCK]
            a0 += m[0] * rc
            a1 += m[1] * rc
            a2 += m[2] * rc
            a3 += m[3] * rc
            a4 += m[4] * rc
            a5 += m[5] * rc
            a6 += m[6] * rc
            a7 += m[7] * rc
            a8 += m[8] * rc
            a9 += m[9] * rc
            a10 += m[10] * rc
            a11 += m[11] * rc
            a12 += m[12] * rc
        acc = (a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12)
        for j in range(STAGE_BLOCK):
            Ur[k0 + j] = acc[j]
    for k in range(n_full, n):
        Ur[k] = 0.0
    for c in range(n):
        rc = rr[c]
        m = MT[c]
        for k in range(n_full, n):
            Ur[k] += m[k] * rc


# no fastmath anywhere in the kernels that feed records: reassociation and contraction (FMA)
# make the rounding depend on the vector width and on which fusions LLVM finds for the CPU, so
# records would differ across machines and between a fresh compile and the cache (issue 18)
@njit(cache=True)
def rosw_substep(ts, h, wsub, y, F0, L0, fm0, U, rhs, ys, inv6, rw, vehicle, rotor_arrays,
                 omega_cmd, failed6, turb_hub, turb_cg, gust_arr, tip_vel, corr_F, corr_M,
                 w_vhub, w_om, J6, Fw, Lw, fmw, lmean, fcg_m, omb_m, omd_m):
    """One Rosenbrock-W step of length h from ts on y[:n_rk] (in place), W = blockdiag(0_(12+n_r),
    J_1..J_n_r): rigid body and motors explicit, inflow linearly implicit (Hairer & Wanner II
    §IV.7 (7.25), transformed variables u_i = Σ_j γ_ij k_j):
        (I/(hγ) − W) u_i = f(t + c_i h, y + Σ_j a_ij u_j) + Σ_j (C_ij/h) u_j,  y ← y + Σ m_j u_j.
    F0/L0/fm0: f, loads and force/moment at (ts, y) (stage 1); inv6: the transposed
    (I/(hγ) − J_i)⁻¹ of ``invert_stage_matrices``. Adds wsub·b_i-weighted stage
    means of the hub loads, specific force, body rates and angular acceleration (for the booms);
    for the explicit rows k_i = h f_i, so Σ b_i f_i is exactly the mean slope of the step."""
    ap, n_x = vehicle.params, rotor_arrays.n_x
    n_st = int(rw[RW_S])
    gam = rw[RW_GAMMA]
    o_a = RW_HEAD
    o_C = o_a + n_st * n_st
    o_m = o_C + n_st * n_st
    o_b = o_m + n_st
    o_c = o_b + n_st
    n_r = vehicle.hubs.shape[0]
    i_in = inflow_offset(n_r)
    n_rk = i_in + n_r * n_x
    hg = h * gam
    inv_h = 1.0 / h
    inv_mass = 1.0 / ap[AP_MASS]
    # loops run over contiguous views with range() indices (vectorisable: no negative-index
    # wrap-around), in the order jj → k so the inner loop is the long one
    for i in range(n_st):
        if i == 0:
            F = F0
            Lo = L0
            fmo = fm0
            for a in range(3):
                omb_m[a] += wsub * rw[o_b] * y[9 + a]
        else:
            for k in range(n_rk):
                ys[k] = y[k]
            for jj in range(i):
                cf = rw[o_a + i * n_st + jj]
                Uj = U[jj]
                for k in range(n_rk):
                    ys[k] += cf * Uj[k]
            vehicle_rhs(ts + rw[o_c + i] * h, ys, vehicle, rotor_arrays, omega_cmd, failed6,
                        turb_hub, turb_cg, gust_arr, tip_vel, corr_F, corr_M, Fw, Lw, fmw,
                        w_vhub, w_om, np.bool_(False), J6)
            F = Fw
            Lo = Lw
            fmo = fmw
            for a in range(3):
                omb_m[a] += wsub * rw[o_b + i] * ys[9 + a]
        for k in range(n_rk):
            rhs[k] = F[k]
        for jj in range(i):
            cf = rw[o_C + i * n_st + jj] * inv_h
            Uj = U[jj]
            for k in range(n_rk):
                rhs[k] += cf * Uj[k]
        Ui = U[i]
        for k in range(i_in):
            Ui[k] = hg * rhs[k]
        for r in range(n_r):
            o = i_in + r * n_x
            # Ur = (I/hγ − J_r)⁻¹·rr; inv6[r] holds the transpose (invert_stage_matrices)
            _stage_product(inv6[r], rhs[o:o + n_x], Ui[o:o + n_x])
        wb = wsub * rw[o_b + i]
        for r in range(n_r):
            for c in range(N_HUB_LOADS):
                lmean[r, c] += wb * Lo[r, c]
        for a in range(3):
            fcg_m[a] += wb * fmo[a] * inv_mass
            omd_m[a] += wb * F[9 + a]
    for jj in range(n_st):
        cf = rw[o_m + jj]
        Uj = U[jj]
        for k in range(n_rk):
            y[k] += cf * Uj[k]


RK4_STABLE_RADIUS = 2.5  # |λ|·h inside RK4's stability region near the negative real axis (2.785)


def inflow_stiffness(qs: QuasiSteadyVehicle, trim, omega_max: float) -> float:
    """Largest |λ| (1/s) of the inflow Jacobian ∂ẋ/∂x (loads feedback included) over the
    rotors at trim, scaled by omega_max/Ω_i: the inflow dynamics run on τ = Ωt, so their
    eigenvalues grow in proportion to the rotor speed at a similar loading."""
    af = qs.airframe
    x12 = trim.x12
    worst = 0.0
    loads = np.zeros(rotor.N_LOADS)
    dp, dm = np.zeros(qs.n_x), np.zeros(qs.n_x)
    for i in range(af.n_rotors):
        vh = x12[6:9] + np.cross(x12[9:12], af.hubs[i])
        om = float(trim.omega[i])
        x0 = trim.loads.inflow[i]
        J = np.empty((qs.n_x, qs.n_x))
        for k in range(qs.n_x):
            xp, xm = x0.copy(), x0.copy()
            hk = 1e-6 * max(1.0, abs(x0[k]))
            xp[k] += hk
            xm[k] -= hk
            rotor.rotor_step(om, af.spin[i], vh, xp, qs.rp, qs.tab, loads, dp)
            rotor.rotor_step(om, af.spin[i], vh, xm, qs.rp, qs.tab, loads, dm)
            J[:, k] = (dp - dm) / (2.0 * hk)
        worst = max(worst, float(np.max(np.abs(np.linalg.eigvals(J)))) * omega_max / om)
    return worst


def slow_stiffness(qs: QuasiSteadyVehicle, trim, tau_motor: float) -> float:
    """Largest |λ| (1/s) of the explicitly integrated rows (rigid body 12 + motor lag n_r) at trim:
    of their own Jacobian block A_ss (inflow frozen) and of the quasi-steady reduction
    A_ss − A_sf A_ff⁻¹ A_fs (inflow at equilibrium), by central differences of vehicle_rhs."""
    af = qs.airframe
    n_x = qs.n_x
    i_in = inflow_offset(af.n_rotors)
    n_rk = i_in + af.n_rotors * n_x
    y0 = np.zeros(n_rk)
    y0[:N_RB] = trim.x12
    y0[I_OMEGA:i_in] = trim.omega
    y0[i_in:] = trim.loads.inflow.ravel()
    gust = atmosphere.calm_gust()
    om_cmd = np.asarray(trim.omega, float).copy()
    A, _ = vehicle_jacobian(y0, om_cmd, gust, af.params, af.hubs, af.spin, qs.rp, qs.tab, n_x)
    s_, f_ = slice(0, i_in), slice(i_in, n_rk)
    A_ss = A[s_, s_]
    A_red = A_ss - A[s_, f_] @ np.linalg.solve(A[f_, f_], A[f_, s_])
    lam = max(np.max(np.abs(np.linalg.eigvals(A_ss))), np.max(np.abs(np.linalg.eigvals(A_red))))
    return float(max(lam, 1.0 / tau_motor))


def rk4_substeps(dt: float, lam_max: float) -> int:
    """RK4 sub-steps per step so that |λ|·h stays inside the stability region."""
    return max(1, math.ceil(dt * lam_max / RK4_STABLE_RADIUS))


# Rosenbrock-W methods in k-form (Hairer & Wanner II §IV.7): γ, α_ij, γ_ij (i > j), b_i.
ROSW_METHODS = {
    # ROS2 (Verwer, Spee, Blom & Hundsdorfer, SIAM J. Sci. Comput. 20(4) 1999): order 2 for any
    # W, L-stable with γ = 1 + 1/√2
    "ros2": (1.0 + 1.0 / math.sqrt(2.0),
             [[0.0, 0.0], [1.0, 0.0]],
             [[0.0, 0.0], [-2.0 * (1.0 + 1.0 / math.sqrt(2.0)), 0.0]],
             [0.5, 0.5]),
    # ROS34PW2 (Rang & Angermann, BIT 45, 2005): order 3 for any W, stiffly accurate, L-stable
    "ros34pw2": (0.435866521508459,
                 [[0.0, 0.0, 0.0, 0.0],
                  [0.87173304301691801, 0.0, 0.0, 0.0],
                  [0.84457060015369423, -0.11299064236484185, 0.0, 0.0],
                  [0.0, 0.0, 1.0, 0.0]],
                 [[0.0, 0.0, 0.0, 0.0],
                  [-0.87173304301691801, 0.0, 0.0, 0.0],
                  [-0.90338057013044082, 0.054180672388095326, 0.0, 0.0],
                  [0.24212380706095346, -1.2232505839045147, 0.54526025533510214, 0.0]],
                 [0.24212380706095346, -1.2232505839045147, 1.5452602553351020,
                  0.435866521508459]),
    # ROS3Pw (Rang & Angermann, BIT 45, 2005; PETSc TSROSWRA3PW): 3 stages, γ = (3 + √3)/6,
    # order 3 when W = J + O(h) and order 2 for an arbitrary W (α₃₂ = 0, so the explicit rows
    # are a 2nd-order RK: R(z) = 1 + z + z²/2); A-stable, R(−∞) = 1 − √3 ≈ −0.73
    "ros3pw": (0.78867513459481287,
               [[0.0, 0.0, 0.0],
                [1.5773502691896257, 0.0, 0.0],
                [0.5, 0.0, 0.0]],
               [[0.0, 0.0, 0.0],
                [-1.5773502691896257, 0.0, 0.0],
                [-0.67075317547305480, -0.17075317547305482, 0.0]],
               [0.10566243270259355, 0.049038105676657971, 0.84529946162074843]),
}
ROSW_DEFAULT = "ros34pw2"


def rosw_tableau(name: str = ROSW_DEFAULT) -> np.ndarray:
    """Flat tableau read by ``_rosw_substep``: [s, γ | a | C | m | b | c] with the transformed
    coefficients a = αΓ⁻¹, C = diag(1/γ) − Γ⁻¹, m = bΓ⁻¹ (Γ = γI + γ_ij) and the stage times
    c_i = Σ_j α_ij (HW II §IV.7)."""
    if name not in ROSW_METHODS:
        raise ConfigError(f"Rosenbrock-W method = {name!r}: allowed values are "
                          f"{sorted(ROSW_METHODS)}")
    g, alpha, gam_off, b = ROSW_METHODS[name]
    alpha, b = np.asarray(alpha, float), np.asarray(b, float)
    n = b.size
    Gam = np.asarray(gam_off, float) + g * np.eye(n)
    Gi = np.linalg.inv(Gam)
    a = np.tril(alpha @ Gi, -1)
    C = np.tril(np.diag(np.diag(Gi)) - Gi, -1)
    m = b @ Gi
    return np.concatenate([[float(n), g], a.ravel(), C.ravel(), m, b, alpha.sum(axis=1)])


@functools.cache
def explicit_stability_radius(name: str = ROSW_DEFAULT) -> float:
    """Real-axis stability radius of a Rosenbrock-W method on the rows with W = 0 (there it is
    the explicit RK (α, b)): largest r with |R(−x)| ≤ 1 on [0, r], R(z) = 1 + z bᵀ(I − zα)⁻¹𝟙.
    A constant of the tableau, scanned once per process (~2,000 solves, 80 ms: it was a third
    of a 10 s record's set-up when scanned per record)."""
    _, alpha, _, b = ROSW_METHODS[name]
    alpha, b = np.asarray(alpha, float), np.asarray(b, float)
    n = b.size
    dx = 1e-3
    x = 0.0
    while x < 20.0:
        z = -(x + dx)
        R = 1.0 + z * b @ np.linalg.solve(np.eye(n) - z * alpha, np.ones(n))
        if abs(R) > 1.0 + 1e-12:
            return x
        x += dx
    return x


ROSW_EXPLICIT_MARGIN = 0.8  # fraction of the explicit stability radius used by the slow states


def rosw_substeps(dt: float, lam_slow: float, name: str = ROSW_DEFAULT) -> int:
    """Rosenbrock-W sub-steps per step: the inflow is linearly implicit (L-stable with its own
    Jacobian), so only the explicit rows (rigid body, motor lag: |λ| ≤ lam_slow) limit h."""
    r = ROSW_EXPLICIT_MARGIN * explicit_stability_radius(name)
    return max(1, math.ceil(dt * lam_slow / r))
