"""Where one step of the time loop goes, kernel by kernel (issue 19).

    python benchmarks/bench_profile.py [--duration 20] [--runs 3] [OVERRIDE ...]

(Hydra overrides of the sim section, e.g. ``sim.integrator.dt=0.004 sim.controller.rate=250``,
profile another setting.)

The benchmark scenario (6 m/s, 3 kg, severe turbulence, booms two-way, Rosenbrock-W with the
default tableau) is packed and its time loop timed as CPU time of this process (median of
--runs). Each kernel the loop calls is then timed alone, in an njit loop, on arguments taken
from the scenario's initial (trim) state with a 6 m/s hub wind, and multiplied by how often the
loop calls it per step (the RHS evaluations, Jacobian refreshes and control steps are counted
from the run). Printed: µs per step and share of the measured step for

- rotor BET: the element pass (velocities, fast atan2, section loads) and the disk sums of the
  six rotors, i.e. ``rotors_step`` minus the inflow parts below;
- inflow (Peters–He): flow parameters, the induced-inflow field λ = Φᵀα, the load projections
  τ = Φ dF_z and the damping [V]L⁻¹α (interpolated L⁻¹) of the six rotors;
- inflow Jacobian refreshes (``rotors_step_jac`` minus ``rotors_step``) and the inversions of
  (I/hγ − J_i) they trigger;
- the rest of the vehicle RHS (hub velocities, sums of the loads, rigid body, fuselage);
- integrator linear algebra: ``rosw_substep`` minus its RHS evaluations (stage combinations and
  the (I/hγ − J_i)⁻¹ products);
- booms (two-way step, strain, tip accelerometers), turbulence (Dryden step, hub turbulence),
  sampling (one output row), controller (law, mixer, integrators, per control step);
- the remainder: what the loop spends outside these kernels (its own bookkeeping, block means,
  fault schedule, divergence check) and the error of the isolated timings (caches, branches at
  other states).

The isolated kernels run hot in cache, so their sum may differ from the step by a few per cent
either way. Figures depend on the load of this shared machine; the step is measured in the
same process.
"""

from __future__ import annotations

import hexfdi  # noqa: F401  first: its numba/BLAS settings precede numpy, numba

# isort: split
import argparse
import statistics
import time

import numpy as np
from numba import njit

from hexfdi.config import compose, sim_params
from hexfdi.sim import atmosphere, boom, dynamics, inflow, integrators, loop, pack, rotor, state
from hexfdi.sim.airframe import AP_OMEGA_MAX, AP_OMEGA_MIN, mix
from hexfdi.sim.controller import control_law, integrator_rates

# ---- njit loops around single kernels (n calls each) ------------------------------------------


@njit
def _rotors(n, om, spin, vh, xin, rp, tab, L, dx):
    for _ in range(n):
        rotor.rotors_step(om, spin, vh, xin, rp, tab, L, dx)


@njit
def _rotors_jac(n, om, spin, vh, xin, rp, tab, L, dx, J):
    for _ in range(n):
        rotor.rotors_step_jac(om, spin, vh, xin, rp, tab, L, dx, J)


@njit
def _inflow_parts(n, which, n_r, tab, xw, lam_c, mu, lam_m, lam_e, dfz, tau, dxw, wA, wb):
    """The inflow kernels ``rotor._rotor_core`` calls per rotor, n_r rotors per call: all of
    them (which = 0) or only flow parameters (1), λ field (2), τ projection (3), damping (4)."""
    itab = tab[int(tab[rotor._T_OFF_ITAB]):]
    V_T, V, X = inflow.flow_parameters(itab, mu, lam_c, lam_m)
    for _ in range(n):
        for _r in range(n_r):
            if which == 0 or which == 1:
                V_T, V, X = inflow.flow_parameters(itab, mu, lam_c, lam_m + 0.0 * lam_e[0])
            if which == 0 or which == 2:
                rotor._inflow_field(tab, xw, lam_c, lam_e)
            if which == 0 or which == 3:
                rotor._load_projection(tab, dfz, tau)
            if which == 0 or which == 4:
                inflow.inflow_damping(itab, X, V_T, V, xw, dxw, wA, wb)


@njit
def _invert(n, J6, d, inv6, work):
    for _ in range(n):
        loop.invert_stage_matrices(J6, d, inv6, work)


@njit
def _rhs(n, y, J, veh, rot, om, failed, turb_hub, turb_cg, gust, tip_vel, corr_F, corr_M, dy, L,
         fm, w_vhub, w_om):
    for _ in range(n):
        dynamics.vehicle_rhs(0.0, y, veh, rot, om, failed, turb_hub, turb_cg, gust, tip_vel, corr_F,
                          corr_M, dy, L, fm, w_vhub, w_om, np.bool_(False), J)


@njit
def _substep(n, h, y0, F0, L0, fm0, U, rhs, ys, inv6, rw, veh, rot, om, failed, turb_hub,
             turb_cg, gust, tip_vel, corr_F, corr_M, w_vhub, w_om, J6, Fw, Lw, fmw, lmean, fcg_m,
             omb_m, omd_m):
    y = y0.copy()
    for _ in range(n):
        y[:] = y0  # the same step every time (the state would drift otherwise)
        loop.rosw_substep(0.0, h, 1.0, y, F0, L0, fm0, U, rhs, ys, inv6, rw, veh, rot, om,
                          failed, turb_hub, turb_cg, gust, tip_vel, corr_F, corr_M, w_vhub, w_om,
                          J6, Fw, Lw, fmw, lmean, fcg_m, omb_m, omd_m)


@njit
def _booms(n, L, f, z3, geom, modal, Phi, Gam, xb, Q, Q2):
    """The boom kernels of one two-way step (as in benchmarks/bench_simulate.py)."""
    F = np.zeros(3)
    M = np.zeros(3)
    d = np.zeros((geom.shape[0], 3))
    v = np.zeros((geom.shape[0], 3))
    tip = np.zeros((geom.shape[0], 3))
    eo = np.zeros(geom.shape[0])
    ei = np.zeros(geom.shape[0])
    z24 = np.zeros(Q.shape[0])
    for _ in range(n):
        boom.boom_generalised_forces(L, f, z3, z3, geom, modal, Q)
        boom.boom_accel(xb, Q, modal, Q2)
        boom.hub_reaction(xb, z24, L, f, z3, z3, geom, modal, F, M)
        boom.tip_kinematics(xb, geom, modal, d, v)
        boom.root_strain(xb, modal, eo, ei)
        boom.tip_specific_force(xb, Q2, f, z3, z3, geom, modal, tip)
        boom.boom_generalised_forces(L, f, z3, z3, geom, modal, Q)
        boom.boom_step(xb, Q, Phi, Gam, xb)


@njit
def _turbulence(n, x_turb, turb, noise, hubs, turb6, turb_hub):
    x = x_turb.copy()
    for j in range(n):
        atmosphere.dryden_step(x, 6.0, 0.002, turb, noise[j % noise.shape[0]], x, turb6)
        atmosphere.hub_turbulence(turb6, hubs, turb_hub)


@njit
def _sampling(n, y, x_boom, L, fm, ap, gust, turb6, etadd, Q, tip_f, eps_o, eps_i, om_b, omd_b,
              f_cg, geom, modal, row):
    for _ in range(n):
        loop._sample(y, x_boom, L, fm, ap, gust, 0.0, turb6, etadd, Q, tip_f, eps_o, eps_i,
                     om_b, omd_b, f_cg, False, geom, modal, row)


@njit
def _control(n, x12, z, cmd, speeds, x_trim, c_trim, K, mixer, omin, omax):
    c4 = np.empty(4)
    e4 = np.empty(4)
    om = np.empty(mixer.shape[0])
    zdot = np.empty(4)
    for _ in range(n):
        control_law(x12, z, cmd, speeds, x_trim, c_trim, K, c4, e4)
        flags = mix(c4, mixer, omin, omax, om)
        integrator_rates(e4, x12, speeds, K, mixer, om, omin, omax, flags, zdot)


def per_call(f, n: int) -> float:
    """Best-of-5 CPU seconds per call of f(n) after a warm-up call (compiles)."""
    f(1)
    best = np.inf
    for _ in range(5):
        c = time.process_time()
        f(n)
        best = min(best, (time.process_time() - c) / n)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("overrides", nargs="*", help="Hydra overrides of the benchmark scenario")
    args = ap.parse_args()

    sim = sim_params(compose([f"sim.duration={args.duration:g}", "sim/turbulence=severe",
                              *args.overrides]))
    mp = pack.pack_model(sim, "bench")
    pack.run_pack(pack.pack_model(sim_params(compose(["sim.duration=0.1"])), "warm"))
    cpu, n_jac = [], 0
    for _ in range(args.runs):
        c = time.process_time()
        _, _, status, n_jac = pack.run_pack_stats(mp)
        cpu.append(time.process_time() - c)
        assert status[0] == 0, status
    loop_cpu = statistics.median(cpu)
    n_steps = int(mp.opts[state.LO_N_STEPS])
    step = loop_cpu / n_steps
    n_rhs = (pack.rhs_evaluations(mp) - 1) / n_steps  # per step
    n_r, n_x = mp.n_rotors, mp.n_x
    n_stages = int(mp.rw[integrators.RW_S])
    n_ctrl = int(mp.opts[state.LO_N_CTRL])

    # ---- arguments at the initial (trim) state, 6 m/s hub wind -----------------------------
    y = mp.y0.copy()
    i_in = state.inflow_offset(n_r)
    n_rk = i_in + n_r * n_x
    om = y[state.I_OMEGA:i_in].copy()
    vh = np.tile([6.0, 0.0, -0.2], (n_r, 1))
    xin = y[i_in:n_rk].copy()
    rp, tab, spin = mp.rp, mp.tab, mp.spin
    L = np.zeros((n_r, rotor.N_LOADS))
    dx = np.zeros(n_r * n_x)
    J = np.zeros((n_r, n_x, n_x))
    run, veh, rota, ctrl, booms, dist = mp.groups()
    t_rot = per_call(lambda n: _rotors(n, om, spin, vh, xin, rp, tab, L, dx), 20000)
    t_jac = per_call(lambda n: _rotors_jac(n, om, spin, vh, xin, rp, tab, L, dx, J), 5000) - t_rot
    # inflow parts of one rotor's evaluation at its own flow state
    fs = rotor.flow_state(om[0], spin[0], vh[0], xin[:n_x], rp, tab)
    n_e = int(tab[rotor._T_NR]) * int(tab[rotor._T_NPSI])
    n_c = int(tab[rotor._T_NC])
    xw = xin[:n_x] / (om[0] * rp[rotor.RP_R])
    lam_e, dfz = np.zeros(n_e), np.full(n_e, 1e-3)
    tau, dxw = np.zeros(n_x), np.zeros(n_x)
    wA, wb = np.empty((2 * n_c, n_c)), np.empty(n_c)
    t_in = [per_call(lambda n, w=w: _inflow_parts(n, w, n_r, tab, xw, fs["lambda_c"], fs["mu"],
                                                  fs["lambda_m"], lam_e, dfz, tau, dxw, wA, wb),
                     20000) for w in range(5)]
    t_inflow = t_in[0]
    inv6, work = np.zeros((n_r, n_x, n_x)), np.zeros((n_x, n_x))
    _rotors_jac(1, om, spin, vh, xin, rp, tab, L, dx, J)
    d = 1.0 / (mp.dt * run.rw[integrators.RW_GAMMA])
    t_inv = per_call(lambda n: _invert(n, J, d, inv6, work), 20000)
    dy = np.zeros(n_rk)
    fm = np.zeros(6)
    zr = np.zeros((n_r, 3))
    rhs_args = (veh, rota, om, np.zeros(n_r, np.bool_), zr, np.zeros(6), dist.gust, zr,
                np.zeros(3), np.zeros(3), dy, L, fm, np.zeros((n_r, 3)), np.zeros(n_r))
    t_rhs = per_call(lambda n: _rhs(n, y, J, *rhs_args), 20000)
    dynamics.vehicle_rhs(0.0, y, *rhs_args[:-5], F0 := np.zeros(n_rk), L0 := np.zeros_like(L),
                      fm0 := np.zeros(6), np.zeros((n_r, 3)), np.zeros(n_r), np.bool_(False), J)
    U = np.zeros((n_stages, n_rk))
    sub_args = (mp.dt, y, F0, L0, fm0, U, np.empty(n_rk), np.empty(n_rk), inv6, run.rw, veh,
                rota, om, np.zeros(n_r, np.bool_), zr, np.zeros(6), dist.gust, zr, np.zeros(3),
                np.zeros(3), np.zeros((n_r, 3)), np.zeros(n_r), J, np.empty(n_rk),
                np.zeros_like(L), np.zeros(6), np.zeros((n_r, rotor.N_LOADS)), np.zeros(3),
                np.zeros(3), np.zeros(3))
    t_sub = per_call(lambda n: _substep(n, *sub_args), 5000) - (n_stages - 1) * t_rhs
    xb = y[n_rk:].copy()
    nq = boom.N_DM * mp.boom_geom.shape[0]
    t_boom = per_call(lambda n: _booms(n, L0, np.array([0.0, 0.0, -9.81]), np.zeros(3),
                                       mp.boom_geom, mp.boom_modal, mp.boom_Phi, mp.boom_Gam,
                                       xb, np.zeros(nq), np.zeros(nq)), 20000)
    turb6, turb_hub = np.zeros(6), np.zeros((n_r, 3))
    t_turb = per_call(lambda n: _turbulence(n, run.x_turb0, dist.turb, dist.noise, veh.hubs,
                                            turb6, turb_hub), 20000)
    row = np.zeros(len(mp.output_columns))
    t_samp = per_call(lambda n: _sampling(n, y, xb, L0, fm0, veh.params, dist.gust, turb6,
                                          np.zeros(nq), np.zeros(nq), np.zeros((n_r, 3)),
                                          np.zeros(n_r), np.zeros(n_r), y[9:12].copy(),
                                          np.zeros(3), fm0[:3] / 3.0, mp.boom_geom,
                                          mp.boom_modal, row), 20000)
    cmd = np.array([6.0, 0.0, mp.y0[2], 0.0, 0.0])
    t_ctrl = per_call(lambda n: _control(n, y[:12].copy(), run.z0.copy(), cmd, ctrl.speeds,
                                         ctrl.x_trim, ctrl.c_trim, ctrl.K, veh.mixer,
                                         veh.params[AP_OMEGA_MIN], veh.params[AP_OMEGA_MAX]),
                      20000)

    jac_rate = n_jac / n_steps
    parts = {
        "rotor BET (element pass + disk sums, 6 rotors)": n_rhs * (t_rot - t_inflow),
        "inflow Peters–He (flow params, λ field, τ, [V]L⁻¹α)": n_rhs * t_inflow,
        "inflow Jacobian refreshes + (I/hγ − J)⁻¹": jac_rate * (t_jac + t_inv),
        "rest of the vehicle RHS (hub velocities, sums, rigid body)": n_rhs * (t_rhs - t_rot),
        "integrator linear algebra (stage sums, (I/hγ − J)⁻¹ products)": t_sub,
        "booms (two-way step, strain, tip accelerometers)": t_boom,
        "turbulence (Dryden step, hub turbulence)": t_turb,
        "sampling (one output row)": t_samp,
        "controller (law, mixer, integrators; per control step)": t_ctrl / n_ctrl,
    }
    rest = step - sum(parts.values())
    print(f"{args.duration:g} s scenario (6 m/s, 3 kg, severe turbulence, booms "
          f"{sim.boom.coupling}), {n_steps} steps of {mp.dt * 1e3:g} ms: time loop CPU "
          f"{loop_cpu:.2f} s (median of {args.runs}) -> RTF {args.duration / loop_cpu:.1f}x, "
          f"{step * 1e6:.1f} us per step; {n_rhs:.0f} RHS evaluations, {jac_rate:.3f} Jacobian "
          f"refreshes and {1 / n_ctrl:.2f} control steps per step")
    print(f"  single calls: 6-rotor kernel {t_rot * 1e6:.2f} us (inflow parts "
          f"{t_inflow * 1e6:.2f} us), Jacobian extra {t_jac * 1e6:.2f} us, inversions "
          f"{t_inv * 1e6:.2f} us, RHS {t_rhs * 1e6:.2f} us")
    print(f"  inflow parts per 6-rotor call: flow parameters {t_in[1] * 1e6:.2f} us, λ field "
          f"{t_in[2] * 1e6:.2f} us, τ projection {t_in[3] * 1e6:.2f} us, [V]L⁻¹α "
          f"{t_in[4] * 1e6:.2f} us")
    for k, v in parts.items():
        print(f"  {k:64s} {v * 1e6:6.2f} us  ({100 * v / step:5.1f} %)")
    print(f"  {'remainder (loop bookkeeping; error of the isolated timings)':64s} "
          f"{rest * 1e6:6.2f} us  ({100 * rest / step:5.1f} %)")


if __name__ == "__main__":
    main()
