"""The coupled hexacopter model: packing into flat arrays and the njit time loop.

State (architecture.md "Simulation state"), n_r rotors of the vehicle layout (layout.py):
y = [x12 | Ω_1..n_r | inflow n_r·n_x | booms 8·n_r] with x12 = X Y Z φ θ ψ u v w p q r; for the
hexacopter and the 3×4 Peters–He wake (n_x = 13) inflow 18:96, booms 96:144.
The controller integrators (4) and the Dryden filter states (8) are carried beside the state.

One step of ``run_loop`` (dt = sim.integrator.dt):
  1. controller (every n_ctrl steps, sample and hold; its u, v inertial or, with
     sim.controller.velocity_reference = air, relative to the wind at the CG): scheduled LQR →
     mixer with saturation →
     fault multipliers Ω_cmd,i ← (1 − d_i(t))·Ω_cmd,i (fault.py); failed rotors (d = 1) get zero
     loads and frozen inflow from the onset on (the rotor speed state still spins down);
  2. stage-1 evaluation at t_k, from which the outputs at t_k are sampled (strain, IMU, truth ...)
     and accumulated into the block means of the fs-rate record;
  3. rigid body (12) + motor lag (n_r) + inflow (n_r·n_x) advanced over dt (see "Integrator"), rotor
     loads at every stage, the Dryden turbulence held over the step (ZOH, atmosphere.py) and the
     gust evaluated at the stage times;
  4. booms advanced exactly (boom.py, ZOH) with the b-weighted mean of the stage tip loads (all
     six rotor loads, or the thrust alone with sim.boom.tip_loads = thrust) and
     base-motion kinematics (b: the integrator's quadrature weights); two-way coupling
     (sim.boom.coupling = two_way): the flexible hub reaction (boom.hub_reaction: moments of the
     rotor loads and of the deflected boom/tip mass about the deflected positions) and the
     elastic tip velocity in the rotor inflow are held over the step. The elastic *inertia*
     reaction −∫ü dm is left out: fed back explicitly it is a partitioned added-mass loop (boom
     effective mass at the arm ≈ 0.9 of the body's roll/pitch inertia) and it diverged in 0.13 s
     at dt = 2 ms; boom.py bounds the whole flexible correction below 3e-3 of the thrust
     (test_hub_reaction_correction_bound), and in steady or slowly varying flight η̈ ≈ 0 so the
     omitted term vanishes;
  5. Dryden filter advanced to t_{k+1} with the airspeed relative to the gust at t_k;
  6. divergence check: any non-finite state or |y_i| > divergence_limit stops the loop with the
     step and the state index (simulate.py raises ``SimulationDiverged``).

Integrator (sim.integrator.method, or ``pack_model(method=...)``):
The Ritz booms (ω₂ ≈ 9.4e3 rad/s) are propagated exactly, so the integrator sees the inflow, the
motor lag (25 1/s) and the rigid body. The 3×4 Peters–He states are the stiff ones: the inflow
Jacobian has real eigenvalues down to −1.3e3 … −2.7e3 1/s (trim at 2–4 kg … omega_max; they scale
with Ω), beyond explicit RK4's stability limit |λ|h ≤ 2.785 at h = 2 ms.
  * "rosw": the Rosenbrock-W method ROS34PW2 (Rang & Angermann 2005;
    4 stages, order 3 for any W, L-stable, stiffly accurate) with W = blockdiag(0_18, J_1 … J_6):
    rigid body and motors explicit (on those rows it is an order-3 explicit RK, real-axis
    stability radius 1.99 ≫ dt·25 1/s), each rotor's 13 inflow states linearly implicit with its
    own analytic 13×13 Jacobian J_i (rotor.rotors_step_jac; BET load feedback, [V]L⁻¹ and the
    λ_m-dependence of V_T, V, X included). One step per dt = 4 rotor evaluations (RK4 took
    3 × 4). J_i is refreshed every N_JAC_DEFAULT steps and whenever a rotor's effective speed has
    moved by more than JAC_OMEGA_TOL (5 %) or its hub air velocity by more than JAC_VHUB_TOL
    (1 m/s) since the last refresh (stuck to 0 for a failed rotor): a W-method keeps its order
    for any W, and on y' = λy it is stable for all hλ < 0 while W/λ ≥ 0.7, which the triggers
    keep (≈ ±15 %). (I/(hγ) − J_i)⁻¹ is formed once per refresh; the stages apply it.
    Sub-steps (``rosw_substeps``) only if the explicit rows' |λ| at trim (``slow_stiffness``)
    needs them: n_sub = 1 at dt = 2 ms. Accuracy against RK4 at h = 0.25 ms, stability at
    omega_max and in a 10 m/s vertical gust: tests/sim/test_integrator.py.
    The stage sums, the (I/hγ − J_i)⁻¹ products and the BET element loops run on contiguous
    views so LLVM vectorises them; measured on the 50 s benchmark (6 m/s, 3 kg, severe
    turbulence, booms two-way; benchmarks/bench_simulate.py, CPU): 39.0 µs per 2 ms step =
    4 × 6.1 µs 6-rotor kernel + 3.1 µs rest of the RHS + 2.7 µs Jacobian refreshes + 0.6 µs booms
    + 8.3 µs stages/outputs/controller/Dryden → RTF 51× (was 57.4 µs, 35×).
    sim.integrator.rosw_tableau selects the tableau (``ROSW_METHODS``): "ros34pw2" (default),
    "ros3pw" (ROS3Pw, 3 stages: 31.4 µs per step, RTF 64×) or "ros2". ROS3Pw is order 3 only for
    W = J + O(h); here W omits the inflow ↔ body coupling, so it is order 2 (its explicit rows are
    a 2nd-order RK, stability radius 2.0, n_sub = 1), A-stable with |R| = 0.33 at the inflow's
    |λ|h ≈ 5.4 and R(−∞) = −0.73 (not L-stable). At the 10 Hz outputs of the benchmark it differs
    from ROS34PW2 by 0.023 % of the strain RMS (0.32 % of its fluctuation) but 0.53 % of the
    roll/pitch-rate RMS; against a fine reference (ROS34PW2, 4 sub-steps of 0.5 ms) ROS3Pw errs
    by 0.46 % (gyro p) and ROS34PW2 by 0.10 %, so ROS34PW2 stays the default.
  * "rk4": classical RK4 in n_sub equal sub-steps with |λ|max·h ≤ 2.5 (``inflow_stiffness`` at
    trim scaled to omega_max, ``rk4_substeps``): n_sub = 3 at dt = 2 ms (it diverged at 0.13 s
    without sub-steps). The reference for "rosw"; 3.5× slower.
Controller, turbulence, booms and outputs stay on the dt grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from hexfdi.config import ConfigError
from hexfdi.sim import atmosphere, boom, fault, rotor
from hexfdi.sim.airframe import (
    AP_G,
    AP_IXX,
    AP_IYY,
    AP_IZZ,
    AP_JR,
    AP_MASS,
    AP_OMEGA_MAX,
    AP_OMEGA_MIN,
    AP_TAU,
    STATE_NAMES_RB,
    fuselage_drag,
    mix,
    pack_airframe,
    rigid_body_rhs,
)
from hexfdi.sim.controller import (
    REF_ACCEL_MAX,
    actuator_model_step,
    control_law,
    integrator_rates,
    reference_step,
)
from hexfdi.sim.frames import dcm_be
from hexfdi.sim.inflow import invert_inplace
from hexfdi.sim.trim import QuasiSteadyLoads

N_RB = 12
I_OMEGA = 12  # rotor speeds follow the rigid body; the inflow follows the n_r rotor speeds
N_HUB_LOADS = 6  # Fx Fy Fz Mx My Mz: the columns of a rotor's loads that act on its hub/boom


@njit(cache=True, inline="always")
def inflow_offset(n_r):
    """Index of the first inflow state: after the rigid body (12) and the n_r rotor speeds."""
    return N_RB + n_r


# ---- output channels (one row per sample), n_r rotors/booms ----------------------------------
# strain_out (n_r) | strain_in (n_r) | acc 3 | gyro 3 | tip_acc (3·n_r, axis-major) | truth 12 |
# omega (n_r) | thrust (n_r) | wind 3 | fault_active 1;  hexacopter: 0, 6, 12, 15, 18, 36, 48,
# 54, 60, 63 and 64 columns
@njit(cache=True, inline="always")
def out_offsets(n_r):
    """(strain_out, strain_in, acc, gyro, tip, truth, omega, thrust, wind, fault, n_out)."""
    tip = 2 * n_r + 6
    truth = tip + 3 * n_r
    omega = truth + N_RB
    wind = omega + 2 * n_r
    return 0, n_r, 2 * n_r, 2 * n_r + 3, tip, truth, omega, omega + n_r, wind, wind + 3, wind + 4


def n_outputs(n_r: int) -> int:
    """Columns of an output row for n_r rotors (7·n_r + 22)."""
    return int(out_offsets(n_r)[-1])


def n_sensor_outputs(n_r: int) -> int:
    """The leading output columns that carry sensor errors: strains, IMU and tip accelerometers
    (everything before the truth block)."""
    return int(out_offsets(n_r)[5])


def output_columns(n_r: int) -> list[str]:
    """Record column names for n_r rotors, in output-row order (architecture.md)."""
    r = range(1, n_r + 1)
    cols = ([f"strain_out_{i}" for i in r] + [f"strain_in_{i}" for i in r]
            + ["acc_x", "acc_y", "acc_z", "gyro_p", "gyro_q", "gyro_r"]
            + [f"tip_acc_{a}_{i}" for a in "xyz" for i in r]
            + list(STATE_NAMES_RB) + [f"omega_{i}" for i in r]
            + [f"thrust_{i}" for i in r] + ["wind_u", "wind_v", "wind_w", "fault_active"])
    assert len(cols) == n_outputs(n_r)
    return cols

# ---- loop options (integer-valued float64 vector) --------------------------------------------
LO_N_STEPS, LO_N_CTRL, LO_N_BLOCK, LO_BLOCK_MEAN, LO_FULL, LO_TWO_WAY, LO_LIMIT = range(7)
LO_ALPHA = 7  # controller actuator-model update factor 1 − exp(−Δt_ctrl/τ_m)
LO_N_SUB = 8  # integrator sub-steps per step (``rk4_substeps`` / ``rosw_substeps``)
LO_METHOD = 9  # METHOD_RK4 (explicit reference) or METHOD_ROSW (Rosenbrock-W, the default)
LO_N_JAC = 10  # steps between refreshes of the inflow Jacobian (Rosenbrock-W)
# 1: the controller's u, v are air-relative (sim.controller.velocity_reference = air): the body
# velocity minus the wind at the CG (Dryden linear part + gust), as an air-data estimate would
# give; w, Z and the attitudes stay inertial. 0 (ground, the default): inertial u, v.
LO_VEL_AIR = 11
# 1: the booms carry the rotor thrust alone (sim.boom.tip_loads = thrust): the in-plane rotor
# forces and the hub moments still act on the rigid body but not in the boom generalised forces
# (the strain); 0 (all, the default): every rotor load bends the boom.
LO_BOOM_THRUST = 12
N_LO = 13
METHOD_RK4, METHOD_ROSW = 0, 1
# ---- Rosenbrock-W tableau (flat float64, ``rosw_tableau``) ------------------------------------
RW_S, RW_GAMMA = 0, 1
# inflow-Jacobian refresh triggers (besides every n_jac steps): relative change of a rotor's
# effective speed, change of its hub air velocity (m/s) since the last refresh (module docstring)
JAC_OMEGA_TOL = 0.05
JAC_VHUB_TOL = 1.0
N_JAC_DEFAULT = 10
RW_HEAD = 2  # then a (s×s), C (s×s), m (s), b (s), c (s)
# ---- command vector ----------------------------------------------------------------------------
CMD_U0, CMD_U1, CMD_T_CHANGE, CMD_V, CMD_Z, CMD_PSI = range(6)


def state_names(n_x: int, n_r: int) -> list[str]:
    """Names of the flat state vector entries (for divergence messages), n_r rotors/booms."""
    r = range(1, n_r + 1)
    names = list(STATE_NAMES_RB) + [f"omega_{i}" for i in r]
    names += [f"inflow_{i}[{k}]" for i in r for k in range(n_x)]
    dm = ("eta_w1", "eta_w2", "eta_v1", "eta_v2")
    names += [f"boom_{i}.{n}" for i in r for n in dm + tuple(f"d{d}" for d in dm)]
    return names


# ================================================================================================
# njit kernels
# ================================================================================================


@njit(cache=True)
def vehicle_rhs(t, y, omega_cmd, failed6, turb_hub, gust_arr, ap, hubs, spin, rp, tab, n_x,
                tip_vel, corr_F, corr_M, turb_cg, out_dy, loads6, out_fm, w_vhub, w_om, jac,
                out_J):
    """d y/dt for rigid body + motors + inflow; writes the rotor loads (n_r, 8) and out_fm =
    (total non-gravitational force, moment about the CG) in body axes. jac: also the inflow
    Jacobian of each rotor, out_J (n_r, n_x, n_x) = ∂(dx_i/dt)/∂x_i (rotor.rotors_step_jac).
    n_r = hubs.shape[0] rotors (the vehicle layout).

    Hub air velocity (physics-reference §2.1 step 1): V_i = v + ω×r_i + u̇_tip,i − (v_w + ω_w×r_i)
    − C_be v_gust,e; the fuselage sees v − v_w − v_gust (drag at the CG, no moments).
    """
    phi, theta, psi = y[3], y[4], y[5]
    u, v, w = y[6], y[7], y[8]
    p, q, r = y[9], y[10], y[11]
    C = dcm_be(phi, theta, psi)
    ge = np.empty(3)
    atmosphere.gust_velocity_earth(t, gust_arr, ge)
    gb0 = C[0, 0] * ge[0] + C[0, 1] * ge[1] + C[0, 2] * ge[2]
    gb1 = C[1, 0] * ge[0] + C[1, 1] * ge[1] + C[1, 2] * ge[2]
    gb2 = C[2, 0] * ge[0] + C[2, 1] * ge[1] + C[2, 2] * ge[2]
    n_r = hubs.shape[0]
    i_in = inflow_offset(n_r)
    for i in range(n_r):
        rx, ry, rz = hubs[i, 0], hubs[i, 1], hubs[i, 2]
        w_vhub[i, 0] = u + q * rz - r * ry + tip_vel[i, 0] - turb_hub[i, 0] - gb0
        w_vhub[i, 1] = v + r * rx - p * rz + tip_vel[i, 1] - turb_hub[i, 1] - gb1
        w_vhub[i, 2] = w + p * ry - q * rx + tip_vel[i, 2] - turb_hub[i, 2] - gb2
        w_om[i] = 0.0 if failed6[i] else y[I_OMEGA + i]
    nI = n_r * n_x
    dx_in = out_dy[i_in:i_in + nI]
    if jac:
        rotor.rotors_step_jac(w_om, spin, w_vhub, y[i_in:i_in + nI], rp, tab, loads6, dx_in,
                              out_J)
    else:
        rotor.rotors_step(w_om, spin, w_vhub, y[i_in:i_in + nI], rp, tab, loads6, dx_in)
    va = np.empty(3)
    va[0] = u - turb_cg[0] - gb0
    va[1] = v - turb_cg[1] - gb1
    va[2] = w - turb_cg[2] - gb2
    D = fuselage_drag(va, ap)
    F0, F1, F2 = D[0] + corr_F[0], D[1] + corr_F[1], D[2] + corr_F[2]
    M0, M1, M2 = corr_M[0], corr_M[1], corr_M[2]
    tau = ap[AP_TAU]
    jr = ap[AP_JR]
    h_z = 0.0
    for i in range(n_r):
        fx, fy, fz = loads6[i, 0], loads6[i, 1], loads6[i, 2]
        rx, ry, rz = hubs[i, 0], hubs[i, 1], hubs[i, 2]
        F0 += fx
        F1 += fy
        F2 += fz
        M0 += ry * fz - rz * fy + loads6[i, 3]
        M1 += rz * fx - rx * fz + loads6[i, 4]
        M2 += rx * fy - ry * fx + loads6[i, 5]
        om_dot = (omega_cmd[i] - y[I_OMEGA + i]) / tau
        out_dy[I_OMEGA + i] = om_dot
        # spin-up reaction −ḣ of the rotor angular momentum h_i = −s_i J_r Ω_i e_z
        M2 += spin[i] * jr * om_dot
        h_z -= spin[i] * jr * y[I_OMEGA + i]
    # gyroscopic −ω × h with h = (0, 0, h_z)
    M0 -= q * h_z
    M1 += p * h_z
    out_fm[0], out_fm[1], out_fm[2] = F0, F1, F2
    out_fm[3], out_fm[4], out_fm[5] = M0, M1, M2
    rigid_body_rhs(y[:N_RB], out_fm[:3], out_fm[3:], ap, out_dy[:N_RB])


@njit(cache=True)
def _sample(y, x_boom, loads6, fm, ap, gust_arr, t, turb6, etadd, Q, tip_f, eps_o, eps_i,
            omega_b, omega_dot_b, f_cg, fault_on, geom, modal, out):
    """One output row at time t (layout ``out_offsets``; n_r = loads6.shape[0] rotors)."""
    n_r = loads6.shape[0]
    o_so, o_si, o_acc, o_gyro, o_tip, o_truth, o_om, o_thr, o_wind, o_fault, _ = \
        out_offsets(n_r)
    boom.root_strain(x_boom, modal, eps_o, eps_i)
    boom.tip_specific_force(x_boom, etadd, f_cg, omega_b, omega_dot_b, geom, modal, tip_f)
    for i in range(n_r):
        out[o_so + i] = eps_o[i]
        out[o_si + i] = eps_i[i]
        for a in range(3):
            out[o_tip + n_r * a + i] = tip_f[i, a]
        out[o_om + i] = y[I_OMEGA + i]
        out[o_thr + i] = loads6[i, 6]
    for a in range(3):
        out[o_acc + a] = f_cg[a]
        out[o_gyro + a] = omega_b[a]
    for k in range(N_RB):
        out[o_truth + k] = y[k]
    C = dcm_be(y[3], y[4], y[5])
    ge = np.empty(3)
    atmosphere.gust_velocity_earth(t, gust_arr, ge)
    for a in range(3):
        out[o_wind + a] = turb6[a] + C[a, 0] * ge[0] + C[a, 1] * ge[1] + C[a, 2] * ge[2]
    out[o_fault] = 1.0 if fault_on else 0.0


@njit(cache=True)
def _invert_stage_matrices(J6, d, inv6, work):
    """inv6[i] = (d·I − J_i)⁻¹ for every rotor, d = 1/(hγ) (inflow's Gauss–Jordan with partial
    pivoting; work: (n_x, n_x)); the stages then apply it as a matrix–vector product."""
    n = J6.shape[1]
    for r in range(J6.shape[0]):
        for i in range(n):
            for c in range(n):
                work[i, c] = -J6[r, i, c]
            work[i, i] += d
        invert_inplace(work, n, inv6[r])


# no fastmath anywhere in the kernels that feed records: reassociation and contraction (FMA)
# make the rounding depend on the vector width and on which fusions LLVM finds for the CPU, so
# records would differ across machines and between a fresh compile and the cache (issue 18)
@njit(cache=True)
def _rosw_substep(ts, h, wsub, y, F0, L0, fm0, U, rhs, ys, inv6, rw, omega_cmd, failed6,
                  turb_hub, gust_arr, ap, hubs, spin, rp, tab, n_x, tip_vel, corr_F, corr_M,
                  turb_cg, w_vhub, w_om, J6, Fw, Lw, fmw, lmean, fcg_m, omb_m, omd_m):
    """One Rosenbrock-W step of length h from ts on y[:n_rk] (in place), W = blockdiag(0_(12+n_r),
    J_1..J_n_r): rigid body and motors explicit, inflow linearly implicit (Hairer & Wanner II
    §IV.7 (7.25), transformed variables u_i = Σ_j γ_ij k_j):
        (I/(hγ) − W) u_i = f(t + c_i h, y + Σ_j a_ij u_j) + Σ_j (C_ij/h) u_j,  y ← y + Σ m_j u_j.
    F0/L0/fm0: f, loads and force/moment at (ts, y) (stage 1). Adds wsub·b_i-weighted stage
    means of the hub loads, specific force, body rates and angular acceleration (for the booms);
    for the explicit rows k_i = h f_i, so Σ b_i f_i is exactly the mean slope of the step."""
    n_st = int(rw[RW_S])
    gam = rw[RW_GAMMA]
    o_a = RW_HEAD
    o_C = o_a + n_st * n_st
    o_m = o_C + n_st * n_st
    o_b = o_m + n_st
    o_c = o_b + n_st
    n_r = hubs.shape[0]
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
            vehicle_rhs(ts + rw[o_c + i] * h, ys, omega_cmd, failed6, turb_hub, gust_arr, ap,
                        hubs, spin, rp, tab, n_x, tip_vel, corr_F, corr_M, turb_cg, Fw, Lw, fmw,
                        w_vhub, w_om, False, J6)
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
            Mi = inv6[r]
            rr = rhs[o:o + n_x]
            Ur = Ui[o:o + n_x]
            # Ur = Mi·rr with k innermost: n_x independent sums, each in column order (one
            # sum is a dependency chain without fastmath; interleaved they keep the bits)
            for k in range(n_x):
                Ur[k] = 0.0
            for c in range(n_x):
                rc = rr[c]
                for k in range(n_x):
                    Ur[k] += Mi[k, c] * rc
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


@njit(cache=True)
def run_loop(y0, z0, x_turb0, noise, opts, dt, cmd, ap, hubs, spin, mixer, mixer_pinv, rp,
             tab, n_x,
             sched_speeds, sched_x, sched_c, sched_K, gust_arr, turb_arr, fault_arr, boom_geom,
             boom_modal, boom_Phi, boom_Gam, out_rec, out_full, rw, stats):
    """Time loop (module docstring). rw: Rosenbrock-W tableau (``rosw_tableau``; read when
    opts[LO_METHOD] = METHOD_ROSW). stats[0] counts the inflow-Jacobian refreshes. Returns
    (code, step, state index, value): code 0 = finished,
    1 = diverged (non-finite or |y_i| > limit after that step; state index into y)."""
    n_steps = int(opts[LO_N_STEPS])
    n_ctrl = int(opts[LO_N_CTRL])
    n_block = int(opts[LO_N_BLOCK])
    block_mean = opts[LO_BLOCK_MEAN] > 0.5
    full = opts[LO_FULL] > 0.5
    two_way = opts[LO_TWO_WAY] > 0.5
    limit = opts[LO_LIMIT]
    alpha = opts[LO_ALPHA]
    n_sub = int(opts[LO_N_SUB])
    rosw = int(opts[LO_METHOD]) == METHOD_ROSW
    n_jac = int(opts[LO_N_JAC])
    h = dt / n_sub
    n_r = hubs.shape[0]  # rotors (and booms: one per rotor, layout.py)
    i_in = inflow_offset(n_r)
    n_rk = i_in + n_r * n_x
    n_y = n_rk + boom_geom.shape[0] * boom.N_STATES_PER_BOOM
    o_fault = out_offsets(n_r)[9]
    n_out = out_rec.shape[1]
    y = y0.copy()
    z = z0.copy()
    x_turb = x_turb0.copy()
    ys = np.empty(n_rk)
    k1 = np.empty(n_rk)
    k2 = np.empty(n_rk)
    k3 = np.empty(n_rk)
    k4 = np.empty(n_rk)
    loads = np.zeros((4, n_r, rotor.N_LOADS))
    fm = np.zeros((4, 6))  # total force (3) and moment (3) per stage
    w_vhub = np.zeros((n_r, 3))
    w_om = np.empty(n_r)
    turb6 = np.zeros(6)  # Dryden u v w p q r at the CG
    turb_hub = np.zeros((n_r, 3))
    tip_vel = np.zeros((n_r, 3))
    tip_disp = np.zeros((n_r, 3))
    corr_F = np.zeros(3)
    corr_M = np.zeros(3)
    new_F = np.zeros(3)
    new_M = np.zeros(3)
    c4 = np.empty(4)
    e4 = np.empty(4)
    zdot = np.empty(4)
    om_sat = np.empty(n_r)
    omega_cmd = np.empty(n_r)
    scale6 = np.ones(n_r)
    failed6 = np.zeros(n_r, dtype=np.bool_)
    n_q = boom.N_DM * boom_geom.shape[0]
    Q = np.zeros(n_q)
    etadd = np.zeros(n_q)
    zero24 = np.zeros(n_q)
    tip_f = np.zeros((n_r, 3))
    eps_o = np.zeros(n_r)
    eps_i = np.zeros(n_r)
    row = np.zeros(n_out)
    acc = np.zeros(n_out)
    lmean = np.zeros((n_r, rotor.N_LOADS))
    f_cg = np.zeros(3)
    om_b = np.zeros(3)
    omd_b = np.zeros(3)
    fcg_m = np.zeros(3)
    omb_m = np.zeros(3)
    omd_m = np.zeros(3)
    cmd_now = np.zeros(5)
    x12 = np.empty(N_RB)
    vel_air = opts[LO_VEL_AIR] > 0.5
    ge_c = np.zeros(3)
    boom_thrust = opts[LO_BOOM_THRUST] > 0.5
    boom_loads = np.zeros((n_r, rotor.N_LOADS))  # the thrust-only boom loads (tip_loads=thrust)
    wts = np.array([1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0])
    # Rosenbrock-W: inflow Jacobian, (I/(hγ) − J_i)⁻¹ per rotor, stage increments U_i
    J6 = np.zeros((n_r, n_x, n_x))
    inv6 = np.zeros((n_r, n_x, n_x))
    w_inv = np.zeros((n_x, n_x))
    gam = rw[RW_GAMMA]
    U = np.zeros((max(int(rw[RW_S]), 1), n_rk))
    om_J = np.full(n_r, -1.0)  # effective rotor speeds and hub air velocities at the last refresh
    v_J = np.zeros((n_r, 3))
    j_J = -n_jac
    rhs = np.empty(n_rk)
    mass = ap[AP_MASS]
    omin, omax = ap[AP_OMEGA_MIN], ap[AP_OMEGA_MAX]
    x_boom = y[n_rk:n_y]
    atmosphere.dryden_output(x_turb, turb_arr, turb6)
    i_rec = 0
    n_acc = 0
    u_ref = cmd[CMD_U0]
    for j in range(n_steps + 1):
        t = j * dt
        # ---- controller (sample and hold) and fault multipliers ---------------------------------
        if j % n_ctrl == 0:
            for k in range(N_RB):
                x12[k] = y[k]
            if vel_air:
                # air-relative u, v: v_b − (v_turb,cg + C_be v_gust,e); turb6 is held over step j
                Cc = dcm_be(y[3], y[4], y[5])
                atmosphere.gust_velocity_earth(t, gust_arr, ge_c)
                for a in range(2):
                    x12[6 + a] -= turb6[a] + (Cc[a, 0] * ge_c[0] + Cc[a, 1] * ge_c[1]
                                              + Cc[a, 2] * ge_c[2])
            u_new = reference_step(u_ref, cmd[CMD_U1] if t >= cmd[CMD_T_CHANGE] else cmd[CMD_U0],
                                   REF_ACCEL_MAX, n_ctrl * dt)
            cmd_now[4] = -math.atan((u_new - u_ref) / (n_ctrl * dt * ap[AP_G]))
            u_ref = u_new
            cmd_now[0] = u_ref
            cmd_now[1] = cmd[CMD_V]
            cmd_now[2] = cmd[CMD_Z]
            cmd_now[3] = cmd[CMD_PSI]
            control_law(x12, z, cmd_now, sched_speeds, sched_x, sched_c, sched_K, c4, e4)
            flags = mix(c4, mixer, omin, omax, om_sat)
            integrator_rates(e4, x12, sched_speeds, sched_K, mixer, om_sat, omin, omax, flags,
                             zdot)
            for k in range(4):
                z[k] += n_ctrl * dt * zdot[k]
            actuator_model_step(z, mixer_pinv, om_sat, alpha)
        fault.speed_scale(t, fault_arr, scale6)
        fault.failed(t, fault_arr, failed6)
        for i in range(n_r):
            omega_cmd[i] = om_sat[i] * scale6[i]
        atmosphere.hub_turbulence(turb6, hubs, turb_hub)
        # ---- stage 1 and the output sample at t_j ---------------------------------------------
        jac_now = False
        if rosw and j < n_steps:
            jac_now = j - j_J >= n_jac
            for i in range(n_r):
                om_eff = 0.0 if failed6[i] else y[I_OMEGA + i]
                if abs(om_eff - om_J[i]) > JAC_OMEGA_TOL * max(om_J[i], 1.0):
                    jac_now = True
                # w_vhub: hub air velocities of the last stage evaluated (≈ t_j)
                dv2 = 0.0
                for a in range(3):
                    dv2 += (w_vhub[i, a] - v_J[i, a]) ** 2
                if dv2 > JAC_VHUB_TOL * JAC_VHUB_TOL:
                    jac_now = True
        vehicle_rhs(t, y, omega_cmd, failed6, turb_hub, gust_arr, ap, hubs, spin, rp, tab, n_x,
                    tip_vel, corr_F, corr_M, turb6, k1, loads[0], fm[0], w_vhub, w_om, jac_now,
                    J6)
        if jac_now:
            stats[0] += 1.0
            _invert_stage_matrices(J6, 1.0 / (h * gam), inv6, w_inv)
            j_J = j
            for i in range(n_r):
                om_J[i] = w_om[i]
                for a in range(3):
                    v_J[i, a] = w_vhub[i, a]
        for a in range(3):
            f_cg[a] = fm[0, a] / mass
            om_b[a] = y[9 + a]
            omd_b[a] = k1[9 + a]
        if boom_thrust:
            for i in range(n_r):
                boom_loads[i, 2] = loads[0, i, 2]
            boom.boom_generalised_forces(boom_loads, f_cg, om_b, omd_b, boom_geom, boom_modal, Q)
        else:
            boom.boom_generalised_forces(loads[0], f_cg, om_b, omd_b, boom_geom, boom_modal, Q)
        boom.boom_accel(x_boom, Q, boom_modal, etadd)
        if two_way:
            # η̈ = 0: the elastic inertia reaction −∫ü dm is left out (module docstring)
            boom.hub_reaction(x_boom, zero24, loads[0], f_cg, om_b, omd_b, boom_geom, boom_modal,
                              new_F, new_M)
            # the held correction changes at t_j: patch stage 1 (it enters k1 linearly)
            k1[6] += (new_F[0] - corr_F[0]) / mass
            k1[7] += (new_F[1] - corr_F[1]) / mass
            k1[8] += (new_F[2] - corr_F[2]) / mass
            k1[9] += (new_M[0] - corr_M[0]) / ap[AP_IXX]
            k1[10] += (new_M[1] - corr_M[1]) / ap[AP_IYY]
            k1[11] += (new_M[2] - corr_M[2]) / ap[AP_IZZ]
            for a in range(3):
                corr_F[a] = new_F[a]
                corr_M[a] = new_M[a]
            boom.tip_kinematics(x_boom, boom_geom, boom_modal, tip_disp, tip_vel)
        _sample(y, x_boom, loads[0], fm[0], ap, gust_arr, t, turb6, etadd, Q, tip_f, eps_o,
                eps_i, om_b, omd_b, f_cg, fault.fault_active(t, fault_arr), boom_geom,
                boom_modal, row)
        if full:
            for c in range(n_out):
                out_full[j, c] = row[c]
        if j > 0:
            if block_mean:
                for c in range(n_out):
                    acc[c] += row[c]
                n_acc += 1
            if j % n_block == 0:
                for c in range(n_out):
                    out_rec[i_rec, c] = acc[c] / n_acc if block_mean else row[c]
                    acc[c] = 0.0
                # the fault flag is a state at t_k, not an average
                out_rec[i_rec, o_fault] = row[o_fault]
                n_acc = 0
                i_rec += 1
        if j == n_steps:
            break
        # ---- sub-steps (stage 1 of the first is k1 above); boom-load means accumulate ---------
        lmean[:, :] = 0.0
        for a in range(3):
            fcg_m[a] = 0.0
            omb_m[a] = 0.0
            omd_m[a] = 0.0
        for sub in range(n_sub if rosw else 0):
            ts = t + sub * h
            if sub > 0:
                vehicle_rhs(ts, y, omega_cmd, failed6, turb_hub, gust_arr, ap, hubs, spin, rp,
                            tab, n_x, tip_vel, corr_F, corr_M, turb6, k1, loads[0], fm[0],
                            w_vhub, w_om, False, J6)
            _rosw_substep(ts, h, 1.0 / n_sub, y, k1, loads[0], fm[0], U, rhs, ys, inv6, rw,
                          omega_cmd, failed6, turb_hub, gust_arr, ap, hubs, spin, rp, tab, n_x,
                          tip_vel, corr_F, corr_M, turb6, w_vhub, w_om, J6, k2, loads[1], fm[1],
                          lmean, fcg_m, omb_m, omd_m)
        for sub in range(0 if rosw else n_sub):
            ts = t + sub * h
            if sub > 0:
                vehicle_rhs(ts, y, omega_cmd, failed6, turb_hub, gust_arr, ap, hubs, spin, rp,
                            tab, n_x, tip_vel, corr_F, corr_M, turb6, k1, loads[0], fm[0],
                            w_vhub, w_om, False, J6)
            for a in range(3):
                omb_m[a] += wts[0] * y[9 + a] / n_sub
            for k in range(n_rk):
                ys[k] = y[k] + 0.5 * h * k1[k]
            vehicle_rhs(ts + 0.5 * h, ys, omega_cmd, failed6, turb_hub, gust_arr, ap, hubs, spin,
                        rp, tab, n_x, tip_vel, corr_F, corr_M, turb6, k2, loads[1], fm[1],
                        w_vhub, w_om, False, J6)
            for a in range(3):
                omb_m[a] += wts[1] * ys[9 + a] / n_sub
            for k in range(n_rk):
                ys[k] = y[k] + 0.5 * h * k2[k]
            vehicle_rhs(ts + 0.5 * h, ys, omega_cmd, failed6, turb_hub, gust_arr, ap, hubs, spin,
                        rp, tab, n_x, tip_vel, corr_F, corr_M, turb6, k3, loads[2], fm[2],
                        w_vhub, w_om, False, J6)
            for a in range(3):
                omb_m[a] += wts[2] * ys[9 + a] / n_sub
            for k in range(n_rk):
                ys[k] = y[k] + h * k3[k]
            vehicle_rhs(ts + h, ys, omega_cmd, failed6, turb_hub, gust_arr, ap, hubs, spin, rp,
                        tab, n_x, tip_vel, corr_F, corr_M, turb6, k4, loads[3], fm[3], w_vhub,
                        w_om, False, J6)
            for a in range(3):
                omb_m[a] += wts[3] * ys[9 + a] / n_sub
            for st in range(4):
                ws = wts[st] / n_sub
                for i in range(n_r):
                    for c in range(N_HUB_LOADS):
                        lmean[i, c] += ws * loads[st, i, c]
                for a in range(3):
                    fcg_m[a] += ws * fm[st, a] / mass
            for a in range(3):
                omd_m[a] += (wts[0] * k1[9 + a] + wts[1] * k2[9 + a] + wts[2] * k3[9 + a]
                             + wts[3] * k4[9 + a]) / n_sub
            for k in range(n_rk):
                y[k] += h * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]) / 6.0
        # ---- booms: exact ZOH step with the RK4-weighted mean loads and base motion ----------
        if boom_thrust:
            for i in range(n_r):
                for c in range(N_HUB_LOADS):
                    if c != 2:
                        lmean[i, c] = 0.0  # F_z = −T alone (lmean is rebuilt every step)
        boom.boom_generalised_forces(lmean, fcg_m, omb_m, omd_m, boom_geom, boom_modal, Q)
        boom.boom_step(x_boom, Q, boom_Phi, boom_Gam, x_boom)
        # ---- turbulence to t_{j+1}: airspeed relative to the mean (gust) wind, ZOH -------------
        C = dcm_be(y[3], y[4], y[5])
        ge = np.empty(3)
        atmosphere.gust_velocity_earth(t + dt, gust_arr, ge)
        V2 = 0.0
        for a in range(3):
            va = y[6 + a] - (C[a, 0] * ge[0] + C[a, 1] * ge[1] + C[a, 2] * ge[2])
            V2 += va * va
        atmosphere.dryden_step(x_turb, math.sqrt(V2), dt, turb_arr, noise[j + 1], x_turb, turb6)
        # ---- divergence ---------------------------------------------------------------------
        for k in range(n_y):
            if not (abs(y[k]) <= limit):
                return 1, j + 1, k, y[k]
    return 0, n_steps, -1, 0.0


@njit(cache=True)
def steady_rotor(omega, s, v_hub, x, rp, tab, loads, tgt, tol, max_iter):
    """Steady inflow by under-relaxed fixed point x ← x + ½(x_ss(x) − x) (physics-ref §2.2
    "Simplifications"); x is updated in place, loads are evaluated at the converged x.
    Returns the iteration count, or −1 if |x_ss − x| did not fall below tol (m/s)."""
    n = x.shape[0]
    for it in range(max_iter):
        rotor.rotor_steady_target(omega, s, v_hub, x, rp, tab, loads, tgt)
        err = 0.0
        for k in range(n):
            d = tgt[k] - x[k]
            err = max(err, abs(d))
            x[k] += 0.5 * d
        if err < tol:
            rotor.rotor_steady_target(omega, s, v_hub, x, rp, tab, loads, tgt)
            return it + 1
    return -1


@njit(cache=True)
def steady_vehicle(x12, omega6, hubs, spin, rp, tab, x_inflow6, loads6, tol, max_iter):
    """Every rotor at its steady inflow in still air (trim, linearisation, initial state)."""
    n_x = x_inflow6.shape[1]
    tgt = np.empty(n_x)
    vh = np.empty(3)
    worst = 0
    u, v, w, p, q, r = x12[6], x12[7], x12[8], x12[9], x12[10], x12[11]
    for i in range(hubs.shape[0]):
        rx, ry, rz = hubs[i, 0], hubs[i, 1], hubs[i, 2]
        vh[0] = u + q * rz - r * ry
        vh[1] = v + r * rx - p * rz
        vh[2] = w + p * ry - q * rx
        it = steady_rotor(omega6[i], spin[i], vh, x_inflow6[i], rp, tab, loads6[i], tgt, tol,
                          max_iter)
        if it < 0:
            return -1
        worst = max(worst, it)
    return worst


# ================================================================================================
# Python side
# ================================================================================================


def rotor_tables(sim) -> tuple[np.ndarray, np.ndarray]:
    r = sim.rotor
    rp = rotor.pack_rotor_params(rotor.RotorParams.from_config(r, rho=sim.vehicle.rho))
    tab = rotor.build_rotor_tables(rp, inflow=r.inflow, n_radial=r.n_radial,
                                   n_azimuth=r.n_azimuth, n_harmonics=r.n_harmonics,
                                   max_power=r.max_power,
                                   inflow_form=getattr(r, "inflow_form", "v_linv"),
                                   vt_all_axisymmetric=bool(getattr(r, "inflow_vt_axisymmetric",
                                                                    False)))
    return rp, tab


def momentum_inflow_guess(sim, weight: float, n_x: int) -> np.ndarray:
    """Hover momentum inflow v_h = sqrt(T/2ρA) as the first state (v_m = √3·x_0, rotor.py),
    the weight shared by the vehicle's n_rotors."""
    n_r = int(sim.vehicle.n_rotors)
    T = weight * sim.vehicle.g / float(n_r)
    vh = math.sqrt(T / (2.0 * sim.vehicle.rho * math.pi * sim.rotor.radius**2))
    x = np.zeros((n_r, n_x))
    x[:, 0] = vh / math.sqrt(3.0)
    return x


class QuasiSteadyVehicle:
    """The BET/Peters–He vehicle with the inflow at its steady state and no wind (for trim and
    linearisation). ``loads`` warm-starts the inflow from the previous call."""

    def __init__(self, sim, weight: float, tol: float = 1e-12, max_iter: int = 400):
        self.sim = sim
        self.airframe = pack_airframe(sim.vehicle, sim.rotor, weight)
        self.rp, self.tab = rotor_tables(sim)
        self.n_x = int(rotor.n_inflow_states(self.tab))
        self.tol, self.max_iter = tol, max_iter
        self._x = momentum_inflow_guess(sim, weight, self.n_x)

    def loads(self, x12: np.ndarray, omega6: np.ndarray) -> QuasiSteadyLoads:
        af = self.airframe
        loads6 = np.zeros((af.n_rotors, rotor.N_LOADS))
        x_in = self._x.copy()
        it = steady_vehicle(np.asarray(x12, float), np.asarray(omega6, float), af.hubs, af.spin,
                            self.rp, self.tab, x_in, loads6, self.tol, self.max_iter)
        if it < 0:  # a poor warm start: retry from momentum theory
            x_in = momentum_inflow_guess(self.sim, af.mass, self.n_x)
            it = steady_vehicle(np.asarray(x12, float), np.asarray(omega6, float), af.hubs,
                                af.spin, self.rp, self.tab, x_in, loads6, self.tol,
                                10 * self.max_iter)
            if it < 0:
                raise RuntimeError(f"steady inflow did not converge at x12={np.round(x12, 4)}, "
                                   f"omega={np.round(omega6, 2)}")
        self._x = x_in
        return total_loads(x12, loads6, x_in.copy(), af)


def total_loads(x12, loads6, inflow, af) -> QuasiSteadyLoads:
    """Sum of the hub loads about the CG plus fuselage drag in still air."""
    drag = fuselage_drag(np.asarray(x12[6:9], float), af.params)
    F = loads6[:, :3].sum(axis=0) + drag
    M = (np.cross(af.hubs, loads6[:, :3]) + loads6[:, 3:6]).sum(axis=0)
    return QuasiSteadyLoads(F, M, loads6, inflow, drag)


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


def vehicle_jacobian(y, om_cmd, gust, ap, hubs, spin, rp, tab, n_x, want_inflow_jac=False):
    """Central-difference Jacobian A = ∂f/∂y of ``vehicle_rhs`` (rigid body, motors, inflow) at
    y in still air, no boom coupling, with the rotors commanded to om_cmd; with want_inflow_jac
    also the analytic per-rotor inflow Jacobians J6 (n_r, n_x, n_x) at y (else None)."""
    n_r = hubs.shape[0]
    n_rk = inflow_offset(n_r) + n_r * n_x
    z3, z_hub = np.zeros(3), np.zeros((n_r, 3))
    J6 = np.zeros((n_r, n_x, n_x))

    def f(yy, jac=False):
        out = np.zeros(n_rk)
        vehicle_rhs(0.0, yy, om_cmd, np.zeros(n_r, np.bool_), z_hub, gust, ap, hubs, spin, rp,
                    tab, n_x, z_hub, z3, z3, np.zeros(6), out, np.zeros((n_r, rotor.N_LOADS)),
                    np.zeros(6), np.zeros((n_r, 3)), np.zeros(n_r), jac, J6)
        return out

    A = np.empty((n_rk, n_rk))
    for k in range(n_rk):
        hk = 1e-6 * max(1.0, abs(y[k]))
        yp, ym = y.copy(), y.copy()
        yp[k] += hk
        ym[k] -= hk
        A[:, k] = (f(yp) - f(ym)) / (2.0 * hk)
    if not want_inflow_jac:
        return A, None
    f(y, jac=True)
    return A, J6


def slow_stiffness(qs: QuasiSteadyVehicle, trim, tau_motor: float) -> float:
    """Largest |λ| (1/s) of the explicitly integrated rows (rigid body 12 + motor lag 6) at trim:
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
    gust = atmosphere.pack_gust(atmosphere.GustParams())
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


def explicit_stability_radius(name: str = ROSW_DEFAULT) -> float:
    """Real-axis stability radius of a Rosenbrock-W method on the rows with W = 0 (there it is
    the explicit RK (α, b)): largest r with |R(−x)| ≤ 1 on [0, r], R(z) = 1 + z bᵀ(I − zα)⁻¹𝟙."""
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


@dataclass(frozen=True)
class ModelPack:
    """Everything ``run_loop`` needs, as plain arrays (built once per scenario)."""

    y0: np.ndarray
    z0: np.ndarray
    x_turb0: np.ndarray
    noise: np.ndarray
    opts: np.ndarray
    dt: float
    cmd: np.ndarray
    ap: np.ndarray
    hubs: np.ndarray
    spin: np.ndarray
    mixer: np.ndarray
    mixer_pinv: np.ndarray
    rp: np.ndarray
    tab: np.ndarray
    n_x: int
    sched_speeds: np.ndarray
    sched_x: np.ndarray
    sched_c: np.ndarray
    sched_K: np.ndarray
    gust: np.ndarray
    turb: np.ndarray
    fault: np.ndarray
    boom_geom: np.ndarray
    boom_modal: np.ndarray
    boom_Phi: np.ndarray
    boom_Gam: np.ndarray
    n_records: int
    names: tuple
    lam_max: float  # 1/s, stiffness bound that set the sub-steps (inflow for rk4, slow for rosw)
    rw: np.ndarray  # Rosenbrock-W tableau (rosw_tableau), also passed (unused) for rk4
    method: str  # "rosw" (Rosenbrock-W, tableau sim.integrator.rosw_tableau) or "rk4"

    @property
    def n_rotors(self) -> int:
        return int(self.hubs.shape[0])

    @property
    def output_columns(self) -> list[str]:
        return output_columns(self.n_rotors)


def _steps(key: str, ratio: float) -> int:
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ConfigError(f"{key} gives {ratio:.6g} integrator steps per period; it must be a "
                          "whole number ≥ 1 (choose it so that it divides 1/sim.integrator.dt)")
    return int(n)


METHODS = ("rosw", "rk4")


def pack_model(sim, scenario_id: str = "adhoc", schedule=None, trim=None, method=None,
               n_sub=None, n_jac: int = N_JAC_DEFAULT, tableau=None) -> ModelPack:
    """Pack a ``SimConfig`` into arrays: initial trim state, controller schedule at the run's
    weight, turbulence noise for the whole record, gust, faults and booms.

    method: "rosw" (Rosenbrock-W ``tableau``, inflow linearly implicit) or "rk4" (explicit, the
    reference); None reads sim.integrator.method. n_sub: sub-steps per dt (None: the automatic
    stability bound, ``rk4_substeps`` / ``rosw_substeps``). n_jac: steps between inflow-Jacobian
    refreshes (rosw). tableau: the Rosenbrock-W method (``ROSW_METHODS``); None reads
    sim.integrator.rosw_tableau."""
    from hexfdi.sim.controller import design_schedule
    from hexfdi.sim.trim import solve_trim

    dt = float(sim.integrator.dt)
    n_steps = _steps("sim.duration / sim.integrator.dt", sim.duration / dt)
    n_ctrl = _steps("sim.controller.rate", 1.0 / (sim.controller.rate * dt))
    n_block = _steps("sim.sensors.fs", 1.0 / (sim.sensors.fs * dt))
    if n_steps % n_block:
        raise ConfigError(f"sim.duration = {sim.duration:g} s is not a whole number of output "
                          f"samples at sim.sensors.fs = {sim.sensors.fs:g} Hz")
    weight = float(sim.flight.weight)
    qs = QuasiSteadyVehicle(sim, weight)
    af = qs.airframe
    if schedule is None:
        schedule = design_schedule(sim)
    arrays = schedule.at_weight(weight)
    if trim is None:
        trim = solve_trim(qs, float(sim.flight.speed), float(sim.flight.heading))
    n_x = qs.n_x
    layout = af.layout
    n_r = layout.n_rotors
    i_in = inflow_offset(n_r)
    n_rk = i_in + n_r * n_x
    y0 = np.zeros(n_rk + boom.n_boom_states(layout.n_booms))
    y0[:N_RB] = trim.x12
    y0[2] = -float(sim.flight.altitude)
    y0[I_OMEGA:i_in] = trim.omega
    y0[i_in:n_rk] = trim.loads.inflow.ravel()
    bp = boom.BoomParams.from_config(sim.boom, sim.vehicle)
    bpk = boom.pack_boom(bp, dt, layout)
    # booms at their static deflection under the trim loads (no start-up transient)
    f_cg = trim.loads.force_b / af.mass
    Q0 = np.zeros(boom.N_DM * layout.n_booms)
    loads0 = np.ascontiguousarray(trim.loads.rotor_loads)
    thrust_only = getattr(sim.boom, "tip_loads", "all") == "thrust"
    if thrust_only:
        loads0 = np.ascontiguousarray(np.where(np.arange(loads0.shape[1]) == 2, loads0, 0.0))
    boom.boom_generalised_forces(loads0, f_cg, np.zeros(3),
                                 np.zeros(3), bpk.geom, bpk.modal, Q0)
    y0[n_rk:] = boom.initial_state(Q0, bpk.modal)

    tp_params = atmosphere.TurbulenceParams.from_config(sim.turbulence)
    turb = atmosphere.pack_turbulence(tp_params)
    noise = atmosphere.turbulence_noise(int(sim.seed), scenario_id, n_steps)
    x_turb0 = np.zeros(atmosphere.N_TURB_STATES)
    atmosphere.dryden_init(turb, noise[0], x_turb0)
    gust = atmosphere.pack_gust(atmosphere.GustParams.from_config(sim.gust))
    faults = fault.pack_fault_schedule(fault.FaultSchedule.from_config(sim.fault, n_r), n_r)

    fl = sim.flight
    u1 = fl.speed if fl.speed_final is None else fl.speed_final
    t_change = fl.speed_change_time if fl.speed_final is not None else math.inf
    cmd = np.array([fl.speed, u1, t_change, 0.0, -fl.altitude, fl.heading], float)
    opts = np.zeros(N_LO)
    opts[LO_N_STEPS] = n_steps
    opts[LO_N_CTRL] = n_ctrl
    opts[LO_N_BLOCK] = n_block
    opts[LO_BLOCK_MEAN] = 1.0 if sim.sensors.anti_alias == "block_mean" else 0.0
    opts[LO_FULL] = 1.0 if sim.sensors.full_rate else 0.0
    opts[LO_TWO_WAY] = 1.0 if sim.boom.coupling == "two_way" else 0.0
    opts[LO_LIMIT] = sim.integrator.divergence_limit
    opts[LO_ALPHA] = 1.0 - math.exp(-n_ctrl * dt / sim.rotor.tau_motor)
    method = str(sim.integrator.method if method is None else method)
    if method not in METHODS:
        raise ConfigError(f"sim.integrator.method = {method!r}: allowed values are {METHODS}")
    if int(n_jac) < 1:
        raise ConfigError(f"n_jac = {n_jac}: the inflow Jacobian refresh period must be ≥ 1 step")
    if tableau is None:
        tableau = str(getattr(sim.integrator, "rosw_tableau", ROSW_DEFAULT))
    rw = rosw_tableau(tableau)
    if method == "rk4":
        lam_max = max(inflow_stiffness(qs, trim, sim.rotor.omega_max), 1.0 / sim.rotor.tau_motor)
        auto_sub = rk4_substeps(dt, lam_max)
    else:
        lam_max = slow_stiffness(qs, trim, sim.rotor.tau_motor)
        auto_sub = rosw_substeps(dt, lam_max, tableau)
    opts[LO_N_SUB] = auto_sub if n_sub is None else int(n_sub)
    opts[LO_METHOD] = METHOD_RK4 if method == "rk4" else METHOD_ROSW
    opts[LO_N_JAC] = int(n_jac)
    opts[LO_BOOM_THRUST] = 1.0 if thrust_only else 0.0
    opts[LO_VEL_AIR] = 1.0 if getattr(sim.controller, "velocity_reference", "ground") == "air" \
        else 0.0
    # the controller's actuator model starts at the trim channel speeds (no start-up transient)
    z0 = np.concatenate([np.zeros(4), trim.controls])
    return ModelPack(
        y0=y0, z0=z0, x_turb0=x_turb0, noise=noise, opts=opts, dt=dt, cmd=cmd,
        ap=af.params, hubs=np.ascontiguousarray(af.hubs), spin=af.spin,
        mixer=np.ascontiguousarray(af.mixer),
        mixer_pinv=np.ascontiguousarray(np.linalg.pinv(af.mixer)), rp=qs.rp, tab=qs.tab, n_x=n_x,
        sched_speeds=arrays.speeds, sched_x=arrays.x_trim, sched_c=arrays.c_trim,
        sched_K=arrays.K, gust=gust, turb=turb, fault=np.ascontiguousarray(faults),
        boom_geom=bpk.geom, boom_modal=bpk.modal, boom_Phi=bpk.Phi, boom_Gam=bpk.Gam,
        n_records=n_steps // n_block, names=tuple(state_names(n_x, n_r)), lam_max=lam_max,
        rw=rw, method=method,
    )


def run_pack(mp: ModelPack):
    """Run ``run_loop`` on a pack: (record (n_records, n_out), full (n+1, n_out) or None,
    (code, step, index, value)); n_out = ``n_outputs(mp.n_rotors)``."""
    rec, full, status, _ = run_pack_stats(mp)
    return rec, full, status


def rhs_evaluations(mp: ModelPack) -> int:
    """Vehicle RHS (all-rotor BET) evaluations of one run: per step n_sub·s for Rosenbrock-W
    (s stages), 4·n_sub for RK4, plus the output sample at the final time."""
    n_steps = int(mp.opts[LO_N_STEPS])
    n_sub = int(mp.opts[LO_N_SUB])
    per = n_sub * (int(mp.rw[RW_S]) if mp.method == "rosw" else 4)
    return n_steps * per + 1


def run_pack_stats(mp: ModelPack):
    """``run_pack`` plus the number of inflow-Jacobian refreshes (Rosenbrock-W)."""
    n_steps = int(mp.opts[LO_N_STEPS])
    n_out = n_outputs(mp.n_rotors)
    rec = np.zeros((mp.n_records, n_out))
    full = np.zeros((n_steps + 1, n_out) if mp.opts[LO_FULL] > 0.5 else (1, n_out))
    stats = np.zeros(2)
    status = run_loop(mp.y0, mp.z0, mp.x_turb0, mp.noise, mp.opts, mp.dt, mp.cmd, mp.ap,
                      mp.hubs, mp.spin, mp.mixer, mp.mixer_pinv, mp.rp, mp.tab, mp.n_x,
                      mp.sched_speeds,
                      mp.sched_x, mp.sched_c, mp.sched_K, mp.gust, mp.turb, mp.fault,
                      mp.boom_geom, mp.boom_modal, mp.boom_Phi, mp.boom_Gam, rec, full, mp.rw,
                      stats)
    return rec, (full if mp.opts[LO_FULL] > 0.5 else None), status, int(stats[0])
