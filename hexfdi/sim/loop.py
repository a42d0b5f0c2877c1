"""The njit time loop of one scenario: controller, faults, the integrator's stages, booms,
turbulence and the sampled output rows, on the dt grid.

Why one loop in one kernel: a scenario runs ~10⁴–10⁵ steps and each crosses every model, so the
loop stays inside compiled code from start to end; its arguments are the named groups of
state.py (built by pack.py), so a new per-rotor input is a field of one group, not a new
position in every signature.

The controller integrators (4) and the Dryden filter states (8) are carried beside the state.

One step of ``run_loop`` (dt = sim.integrator.dt):
  1. controller (every n_ctrl steps, sample and hold; its u, v inertial or, with
     sim.controller.velocity_reference = air, relative to the wind at the CG): scheduled LQR →
     mixer with saturation →
     fault multipliers Ω_cmd,i ← (1 − d_i(t))·Ω_cmd,i (fault.py); failed rotors (d = 1) get zero
     loads and frozen inflow from the onset on (the rotor speed state still spins down);
  2. stage-1 evaluation at t_k, from which the outputs at t_k are sampled (strain, IMU, truth ...)
     and accumulated into the block means of the fs-rate record;
  3. rigid body (12) + motor lag (n_r) + inflow (n_r·n_x) advanced over dt (integrators.py), rotor
     loads at every stage, the Dryden turbulence held over the step (ZOH, atmosphere.py) and the
     gust evaluated at the stage times;
  4. booms advanced exactly (boom.py, ZOH) with the b-weighted mean of the stage tip loads (all
     six load components, or the thrust alone with sim.boom.tip_loads = thrust) and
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
Controller, turbulence, booms and outputs stay on the dt grid.

``vehicle_rhs`` gets ``np.bool_(False)``, not ``False``: a literal would make numba compile it
(and the rotor kernel it calls) a second time (tests/sim/test_specialisations.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hexfdi.sim import atmosphere, boom, fault, rotor
from hexfdi.sim.airframe import (
    AP_G,
    AP_IXX,
    AP_IYY,
    AP_IZZ,
    AP_MASS,
    AP_OMEGA_MAX,
    AP_OMEGA_MIN,
    mix,
)
from hexfdi.sim.controller import (
    REF_ACCEL_MAX,
    actuator_model_step,
    control_law,
    integrator_rates,
    reference_step,
)
from hexfdi.sim.dynamics import vehicle_rhs
from hexfdi.sim.frames import dcm_be
from hexfdi.sim.integrators import (
    JAC_OMEGA_TOL,
    JAC_VHUB_TOL,
    RW_GAMMA,
    RW_S,
    invert_stage_matrices,
    rosw_substep,
)
from hexfdi.sim.state import (
    CMD_PSI,
    CMD_T_CHANGE,
    CMD_U0,
    CMD_U1,
    CMD_V,
    CMD_Z,
    I_OMEGA,
    LO_ALPHA,
    LO_BLOCK_MEAN,
    LO_BOOM_THRUST,
    LO_FULL,
    LO_LIMIT,
    LO_METHOD,
    LO_N_BLOCK,
    LO_N_CTRL,
    LO_N_JAC,
    LO_N_STEPS,
    LO_N_SUB,
    LO_N_TURB,
    LO_TURB_HOLD,
    LO_TWO_WAY,
    LO_VEL_AIR,
    METHOD_ROSW,
    N_HUB_LOADS,
    N_RB,
    inflow_offset,
    out_offsets,
)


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
def run_loop(run, vehicle, rotor_arrays, control, booms, dist, out_rec, out_full, stats):
    """Time loop (module docstring) over the groups of state.py: run (``RunArrays``: initial
    state, options, dt, command, Rosenbrock-W tableau, read when opts[LO_METHOD] =
    METHOD_ROSW), vehicle, rotor_arrays, control, booms, dist (disturbances and faults).
    Writes out_rec (n_records, n_out) and, with opts[LO_FULL], out_full (n_steps + 1, n_out);
    stats[0] counts the inflow-Jacobian refreshes. Returns (code, step, state index, value):
    code 0 = finished, 1 = diverged (non-finite or |y_i| > limit after that step; state index
    into y)."""
    opts, dt, cmd, rw = run.opts, run.dt, run.cmd, run.rw
    ap, hubs = vehicle.params, vehicle.hubs
    n_x = rotor_arrays.n_x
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
    n_turb = int(opts[LO_N_TURB])
    n_hold = int(opts[LO_TURB_HOLD])
    h = dt / n_sub
    n_r = hubs.shape[0]  # rotors (and booms: one per rotor, layout.py)
    i_in = inflow_offset(n_r)
    n_rk = i_in + n_r * n_x
    n_y = n_rk + booms.geom.shape[0] * boom.N_STATES_PER_BOOM
    o_fault = out_offsets(n_r)[9]
    n_out = out_rec.shape[1]
    y = run.y0.copy()
    z = run.z0.copy()
    x_turb = run.x_turb0.copy()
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
    n_q = boom.N_DM * booms.geom.shape[0]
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
    # Rosenbrock-W: inflow Jacobian, (I/(hγ) − J_i)⁻¹ per rotor (stored transposed), stage
    # increments U_i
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
    atmosphere.dryden_output(x_turb, dist.turb, turb6)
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
                atmosphere.gust_velocity_earth(t, dist.gust, ge_c)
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
            control_law(x12, z, cmd_now, control.speeds, control.x_trim, control.c_trim, control.K,
                        c4, e4)
            flags = mix(c4, vehicle.mixer, omin, omax, om_sat)
            integrator_rates(e4, x12, control.speeds, control.K, vehicle.mixer, om_sat, omin, omax,
                             flags,
                             zdot)
            for k in range(4):
                z[k] += n_ctrl * dt * zdot[k]
            actuator_model_step(z, vehicle.mixer_pinv, om_sat, alpha)
        fault.speed_scale(t, dist.fault, scale6)
        fault.failed(t, dist.fault, failed6)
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
        vehicle_rhs(t, y, vehicle, rotor_arrays, omega_cmd, failed6, turb_hub, turb6, dist.gust,
                    tip_vel,
                    corr_F, corr_M, k1, loads[0], fm[0], w_vhub, w_om, jac_now, J6)
        if jac_now:
            stats[0] += 1.0
            invert_stage_matrices(J6, 1.0 / (h * gam), inv6, w_inv)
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
            boom.boom_generalised_forces(boom_loads, f_cg, om_b, omd_b, booms.geom, booms.modal, Q)
        else:
            boom.boom_generalised_forces(loads[0], f_cg, om_b, omd_b, booms.geom, booms.modal, Q)
        boom.boom_accel(x_boom, Q, booms.modal, etadd)
        if two_way:
            # η̈ = 0: the elastic inertia reaction −∫ü dm is left out (module docstring)
            boom.hub_reaction(x_boom, zero24, loads[0], f_cg, om_b, omd_b, booms.geom, booms.modal,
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
            boom.tip_kinematics(x_boom, booms.geom, booms.modal, tip_disp, tip_vel)
        _sample(y, x_boom, loads[0], fm[0], ap, dist.gust, t, turb6, etadd, Q, tip_f, eps_o,
                eps_i, om_b, omd_b, f_cg, fault.fault_active(t, dist.fault), booms.geom,
                booms.modal, row)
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
                vehicle_rhs(ts, y, vehicle, rotor_arrays, omega_cmd, failed6, turb_hub, turb6,
                            dist.gust, tip_vel, corr_F, corr_M, k1, loads[0], fm[0], w_vhub,
                            w_om, np.bool_(False), J6)
            rosw_substep(ts, h, 1.0 / n_sub, y, k1, loads[0], fm[0], U, rhs, ys, inv6, rw, vehicle,
                         rotor_arrays, omega_cmd, failed6, turb_hub, turb6, dist.gust, tip_vel,
                         corr_F, corr_M, w_vhub, w_om, J6, k2, loads[1], fm[1], lmean, fcg_m,
                         omb_m, omd_m)
        for sub in range(0 if rosw else n_sub):
            ts = t + sub * h
            if sub > 0:
                vehicle_rhs(ts, y, vehicle, rotor_arrays, omega_cmd, failed6, turb_hub, turb6,
                            dist.gust, tip_vel, corr_F, corr_M, k1, loads[0], fm[0], w_vhub,
                            w_om, np.bool_(False), J6)
            for a in range(3):
                omb_m[a] += wts[0] * y[9 + a] / n_sub
            for k in range(n_rk):
                ys[k] = y[k] + 0.5 * h * k1[k]
            vehicle_rhs(ts + 0.5 * h, ys, vehicle, rotor_arrays, omega_cmd, failed6, turb_hub,
                        turb6,
                        dist.gust, tip_vel, corr_F, corr_M, k2, loads[1], fm[1], w_vhub, w_om,
                        np.bool_(False), J6)
            for a in range(3):
                omb_m[a] += wts[1] * ys[9 + a] / n_sub
            for k in range(n_rk):
                ys[k] = y[k] + 0.5 * h * k2[k]
            vehicle_rhs(ts + 0.5 * h, ys, vehicle, rotor_arrays, omega_cmd, failed6, turb_hub,
                        turb6,
                        dist.gust, tip_vel, corr_F, corr_M, k3, loads[2], fm[2], w_vhub, w_om,
                        np.bool_(False), J6)
            for a in range(3):
                omb_m[a] += wts[2] * ys[9 + a] / n_sub
            for k in range(n_rk):
                ys[k] = y[k] + h * k3[k]
            vehicle_rhs(ts + h, ys, vehicle, rotor_arrays, omega_cmd, failed6, turb_hub, turb6,
                        dist.gust,
                        tip_vel, corr_F, corr_M, k4, loads[3], fm[3], w_vhub, w_om,
                        np.bool_(False), J6)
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
        boom.boom_generalised_forces(lmean, fcg_m, omb_m, omd_m, booms.geom, booms.modal, Q)
        boom.boom_step(x_boom, Q, booms.Phi, booms.Gam, x_boom)
        # ---- turbulence to t_{j+1}: airspeed relative to the mean (gust) wind, ZOH -------------
        C = dcm_be(y[3], y[4], y[5])
        ge = np.empty(3)
        atmosphere.gust_velocity_earth(t + dt, dist.gust, ge)
        V2 = 0.0
        for a in range(3):
            va = y[6 + a] - (C[a, 0] * ge[0] + C[a, 1] * ge[1] + C[a, 2] * ge[2])
            V2 += va * va
        # on the noise grid (LO_N_TURB, LO_TURB_HOLD): V held over the grid step, turb6 held
        # n_hold integrator steps; n_turb = n_hold = 1 is one step of dt and row j + 1
        if (j + 1) % n_hold == 0:
            k0 = ((j + 1) // n_hold - 1) * n_turb
            for m in range(n_turb):
                atmosphere.dryden_step(x_turb, math.sqrt(V2), dt * n_hold / n_turb, dist.turb,
                                       dist.noise[k0 + m + 1], x_turb, turb6)
        # ---- divergence ---------------------------------------------------------------------
        for k in range(n_y):
            if not (abs(y[k]) <= limit):
                return 1, j + 1, k, y[k]
    return 0, n_steps, -1, 0.0
