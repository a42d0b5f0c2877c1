"""The vehicle's right-hand side: rigid body, motor lag and every rotor's inflow with their
BET loads, and its Jacobian (for the integrators' stiffness bounds and tests).

Why apart from the loop: the integrators evaluate it at every stage, the packing and tests
linearise it; it is the one place the vehicle's physics is summed (physics-reference §1–2):
hub air velocity V_i = v + ω×r_i + u̇_tip,i − (v_w + ω_w×r_i) − C_be v_gust,e for each of the
layout's n_r rotors, loads about the CG, the spin-up reaction and the rotors' gyroscopic
moment, fuselage drag at the CG.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hexfdi.sim import atmosphere, rotor
from hexfdi.sim.airframe import AP_JR, AP_TAU, fuselage_drag, rigid_body_rhs
from hexfdi.sim.frames import dcm_be
from hexfdi.sim.state import I_OMEGA, N_RB, RotorArrays, VehicleArrays, inflow_offset


@njit(cache=True)
def vehicle_rhs(t, y, vehicle, rotor_arrays, omega_cmd, failed6, turb_hub, turb_cg, gust_arr,
                tip_vel, corr_F, corr_M, out_dy, loads6, out_fm, w_vhub, w_om, jac, out_J):
    """d y/dt for rigid body + motors + inflow; writes the rotor loads (n_r, 8) and out_fm =
    (total non-gravitational force, moment about the CG) in body axes. jac: also the inflow
    Jacobian of each rotor, out_J (n_r, n_x, n_x) = ∂(dx_i/dt)/∂x_i (rotor.rotors_step_jac).
    n_r = hubs.shape[0] rotors (the vehicle layout). vehicle: ``VehicleArrays``; rotor_arrays:
    ``RotorArrays``; omega_cmd, failed6 (n_r,): commanded speeds and the stopped rotors;
    turb_hub (n_r, 3), turb_cg (≥3,): turbulence at the hubs and the CG; tip_vel (n_r, 3): the
    elastic hub velocities; corr_F, corr_M (3,): the held flexible-boom correction; w_vhub,
    w_om: work arrays (left holding the hub air velocities and effective rotor speeds).

    Hub air velocity (physics-reference §2.1 step 1): V_i = v + ω×r_i + u̇_tip,i − (v_w + ω_w×r_i)
    − C_be v_gust,e; the fuselage sees v − v_w − v_gust (drag at the CG, no moments).
    """
    ap, hubs, spin = vehicle.params, vehicle.hubs, vehicle.spin
    rp, tab, n_x = rotor_arrays.params, rotor_arrays.tables, rotor_arrays.n_x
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


def vehicle_jacobian(y, om_cmd, gust, ap, hubs, spin, rp, tab, n_x, want_inflow_jac=False):
    """Central-difference Jacobian A = ∂f/∂y of ``vehicle_rhs`` (rigid body, motors, inflow) at
    y in still air, no boom coupling, with the rotors commanded to om_cmd; with want_inflow_jac
    also the analytic per-rotor inflow Jacobians J6 (n_r, n_x, n_x) at y (else None)."""
    n_r = hubs.shape[0]
    n_rk = inflow_offset(n_r) + n_r * n_x
    z3, z_hub = np.zeros(3), np.zeros((n_r, 3))
    J6 = np.zeros((n_r, n_x, n_x))

    veh = VehicleArrays(ap, hubs, spin, np.zeros((n_r, 4)), np.zeros((4, n_r)))
    rot = RotorArrays(rp, tab, n_x)

    def f(yy, jac=False):
        out = np.zeros(n_rk)
        vehicle_rhs(0.0, yy, veh, rot, om_cmd, np.zeros(n_r, np.bool_), z_hub, np.zeros(6), gust,
                    z_hub, z3, z3, out, np.zeros((n_r, rotor.N_LOADS)), np.zeros(6),
                    np.zeros((n_r, 3)), np.zeros(n_r), jac, J6)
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
