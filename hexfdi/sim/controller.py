"""Gain-scheduled LQR with integral action, designed on the model linearised at trim points.

Size (≈570 lines, one concern): design, schedule and the njit law that reads the schedule;
most of the length is the measured reasons for each limit below.

Physics-reference §5 items 2–3. The design model is the rigid body with the inflow *residualised*
(quasi-steady: the inflow sits at its steady state for every perturbed state, via the steady-inflow
solver) plus the first-order motor lag τ_m on the four mixer channels. Designing without the lag
moved the roll/pitch poles from −13 ± 6j to −7 ± 20j (ζ ≈ 0.33) once the 40 ms lag was put back,
so the lag is in the design model. The controller cannot see the rotor speeds (nor faults): it
feeds back its own internal model ĉ of the lagged channel speeds, driven by the commands it sent
after saturation (an open-loop actuator observer).

Design state (10 + 4 + 4)
    x = [u v w p q r φ θ ψ Z | ∫e_u ∫e_v ∫e_Z ∫e_ψ | ĉ − c*],  e = measured − command;
inputs c = [Ω0 ΩR ΩP ΩY] (rad/s, mixed to the n rotor speeds by ``airframe.mixer_matrix``).
A, B by central differences of the quasi-steady model about each trim (X, Y do not feed back).

Weights by Bryson's rule, Q_ii = 1/x_max,i², R_jj = 1/c_max,j², with the maxima of
``DEFAULT_STATE_MAX`` / ``DEFAULT_INPUT_MAX`` chosen so that the loops land near the §5 targets
(roll/pitch ≈ 10 rad/s, yaw ≈ 3, heave 2–3, u/v 0.8–1.5); ``sim.controller.q_weights`` (18 values)
and ``r_weights`` (4 values) replace the diagonals. Gains and trim values are designed on the grid
``schedule_speeds × schedule_weights``, linearly interpolated in the (known) gross weight once per
run and in the *measured* body speed u at every control update.

Control law (njit ``control_law``): with trim values x*(u), c*(u) interpolated at the measured u,
    c = c*(u) − K(u)·[u − u_c, v − v_c, w − w*, p, q, r, φ − φ*, θ − θ*, ψ − ψ_c, Z − Z_c, z,
                      ĉ − c*(u)]
and ż = (u − u_c, v − v_c, Z − Z_c, ψ − ψ_c) except while the mixer cannot realise the channel an
integrator acts through (anti-windup, ``integrator_rates``);
ĉ ← ĉ + (1 − e^{−Δt/τ_m})(M⁺ Ω_mix − ĉ) (``actuator_model_step``; Ω_mix the mixer output,
``airframe.mix``: clipped rotors fixed at their limit, their deficit re-allocated to the
others). The speed command reaches the law through a rate limit of REF_ACCEL_MAX
(``reference_step``). The controller knows nothing of faults: it sees the rigid-body state only.
Velocity reference (``sim.controller.velocity_reference``, fidelity study H2): "ground" (default)
feeds the inertial body u, v; "air" feeds u, v minus the wind at the CG (Dryden linear part +
gust, body axes; loop.py run_loop), so the speed errors, their integrators and the schedule
lookup use the air-relative speed, while w, Z and the attitudes stay inertial. Measured (5.5 m/s,
3 kg, calm, 10 m/s 1-cosine gust with 2 s ramps, tests/sim/test_fidelity.py): holding airspeed
through such a gust takes a ±10 m/s ground-speed change within 2 s; |θ| reaches 51° and
the altitude error reaches 1.95 m (ground reference: θ within 8.7°, 0.06 m).

Rotor loss (measured, tests/sim/test_closed_loop.py): with d = 1 the controller keeps asking the
dead rotor for more speed and its command stays at omega_max; the mixer's re-allocation makes the
other five realise the channels, the integrators (not held by that clip) carry the vehicle to the
five-rotor trim, which exists inside the limits with the opposite rotor slowed (6 m/s, 3 kg:
rotor 4 at 203 rad/s after a rotor-1 loss, rotor 5 at 183 after rotor 2, rotor 3 at 100 after
rotor 6). Linearised at that trim with the failed rotor's command clipped, the closed loop of the
healthy-designed gains (before the u / heading retune below) and plain per-rotor clipping is
stable for rotors 1 and 2 (slowest modes −0.3 … −0.4 1/s, heading) but marginal or unstable for
rotor 6 (−0.02 … +0.13 ± 2.7j, roll and lateral speed, rotor 3 nearly stopped), and the
simulation with plain clipping rolled away after a rotor-6 loss; with the re-allocating mixer
it recovers (no crash over the fault grid).

Saturated regime (outer-loop error limits E_UV_MAX, E_PSI_MAX): the speed errors u − u_c,
v − v_c and the heading error the law (and the integrators) act on are clipped to ±2 m/s and
±0.5 rad, so that speed and heading can never command more tilt or yaw than a bounded error
would, and altitude/attitude keep priority. Why (measured, severe Dryden, d = 1, 4 m/s, 2 kg,
test-fault-r1-d100-v4-m2): the five-rotor trim has rotor 4 at only 130–230 rad/s; a gust drives
it to omega_min (t ≈ 8.4 s), the free set {2, 3, 5, 6} couples pitch and yaw, the mixer gives yaw
up, the body yaws (r → −0.9 rad/s), the body-axis speed loop chases the rotating frame (v → 9.5
m/s), its roll demand saturated the rotors and the vehicle fell 16.7 m. With the limits: 0.75 m
altitude error over 30 s. The ±1 m/s limit failed the calm rotor-6 loss requirement
(|u − 6| = 0.28 m/s at 3 s): the v integrator removes the phantom-rotor roll offset and needs
the larger error.

Spin regime (R_SPIN_0, R_SPIN_1, E_UV_SPIN): once a complete or 90 % loss leaves four rotors
that cannot separate yaw from pitch or roll (the opposite rotor clipped at omega_min; for a
PNPNPN hexacopter in hover, yaw balance after one loss needs the opposite rotor at exactly zero
thrust), the body spins up. Tracking *body-axis* speeds in a frame yawing at |r| ≈ 1–4 rad/s is
meaningless: the commanded direction rotates with the body, and the ±2 m/s errors above still
demanded ≈ 0.4 rad of tilt; at 4 kg that saturated the rotors and the vehicle tumbled. So the
speed-error limit blends linearly from E_UV_MAX at |r| = R_SPIN_0 to E_UV_SPIN at R_SPIN_1, the
heading-error limit from E_PSI_MAX to 0, and the u, v integrators are held while |r| > R_SPIN_0:
the vehicle keeps altitude and attitude ("relaxed hover") and drifts in speed until the spin
stops. The yaw spin itself is physics of this rotor layout, not removed. Measured on the 66
Table 1 scenarios with d ≥ 0.8, 4–5 m/s, severe turbulence: before, 4 tumbled (tilt > 1 rad,
falls of 420–1470 m) and 26 spun (|r| > 0.5 rad/s); with the spin regime (final study records,
t ≥ 2 s) none is lost, the worst tilt is 0.65 rad and the worst altitude error 1.84 m, 24 spin.
Over all 228 scenarios with d ≥ 0.7: 2 still leave controlled flight (train-fault-r2-d90-v6-m4
at 39 s, test-fault-r6-d100-v8-m4 at 14 s: heavy and fast, the four rotors at omega_max while
spinning; simulate.py's LOST_* limits end their records), 57 spin (|r| up to 5.2 rad/s), the
worst of the others tilts 0.92 rad and loses 2.5 m. The other 524 scenarios (healthy, gusts,
d < 0.7) stay within 0.47 rad, 0.96 m and |r| ≤ 0.33 rad/s. The calm complete losses at 6 m/s,
3 kg peak at |r| = 0.33–0.40 rad/s, below R_SPIN_0.

Python side::

    design = design_point(model, speed, state_max=None, input_max=None) -> DesignPoint
    sched  = design_schedule(sim: SimConfig) -> Schedule    # once per process (the disk
                                                             # cache: hexfdi/stages/simulate.py)
    gains  = sched.at_weight(weight) -> ScheduleArrays               # arrays for control_law
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass

import numpy as np
import scipy.linalg as sla
from numba import njit
from threadpoolctl import threadpool_limits

from hexfdi.config import ConfigError
from hexfdi.sim.airframe import AP_TAU, MIX_UNREALISED, MIX_YAW_REDUCED
from hexfdi.sim.frames import wrap_angle
from hexfdi.sim.quasi_steady import QuasiSteadyVehicle
from hexfdi.sim.trim import TrimPoint, accelerations, solve_trim

N_X = 10  # u v w p q r φ θ ψ Z
N_Z = 4  # integrators of e_u, e_v, e_Z, e_ψ
N_AUG = N_X + N_Z
N_C = 4
N_K = N_AUG + N_C  # with the actuator-model states
DESIGN_STATE_NAMES = ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "Z",
                      "int_u", "int_v", "int_Z", "int_psi",
                      "act_Omega0", "act_OmegaR", "act_OmegaP", "act_OmegaY")
INPUT_NAMES = ("Omega0", "OmegaR", "OmegaP", "OmegaY")
# design state index → rigid-body state index (x12 = X Y Z φ θ ψ u v w p q r)
X12_INDEX = np.array([6, 7, 8, 9, 10, 11, 3, 4, 5, 2])
# Bryson maxima [E], tuned on the BET model: u ≈ 1.4 rad/s, v ≈ 1.0, heave 2.7–3.2, yaw 3.0–3.4
# (§5 targets). Roll/pitch are stiffer than the §5 "≈ 10 rad/s" (modes at 37–42 rad/s, ζ ≥ 0.71 with
# the motor lag in the model): with φ, θ maxima of 0.08 rad (≈ 14 rad/s) the static attitude
# stiffness was 7–9 N m/rad, and the 1.4 N m nose-down moment of a rotor-1 loss pitched the
# vehicle 0.8 rad; with 0.03 rad it is 28–41 N m/rad and the excursion 0.35 rad.
# Speed (u 0.15 m/s, ∫e_u 0.12) and heading-integral (0.2) maxima were tightened from 0.3 / 0.3 /
# 0.3 so that the vehicle recovers a complete rotor loss within the 3 s: rotor 1, 6 m/s,
# 3 kg, |u − 6| ≤ 0.2 m/s from 4.1 s after the onset → 2.4 s (rotor 6: 3.8 → 2.8 s); the heading
# integral mode went from 0.33 to 0.5 rad/s (ψ back within 0.05 rad 9 s instead of > 13 s after
# a rotor-6 loss). The gains remain designed on the healthy linearised model only.
DEFAULT_STATE_MAX = np.array([0.15, 0.3, 0.5, 0.5, 0.5, 1.0, 0.03, 0.03, 0.1, 0.2,
                              0.12, 0.3, 0.2, 0.2, 100.0, 100.0, 100.0, 100.0])
DEFAULT_INPUT_MAX = np.array([60.0, 60.0, 60.0, 40.0])
# central-difference steps per design state and per input (units of each)
_DX = np.array([1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-4, 1e-4, 1e-4, 1e-3])
_DC = 0.05  # rad/s
# reference generator: the speed reference follows a command step at this acceleration [E];
# ≈ tan⁻¹(2/g) = 11.5° of extra pitch, so a 4 → 8 m/s step neither saturates rotors nor winds
# up the integrators, and it is reached in 2 s
REF_ACCEL_MAX = 2.0  # m/s²
# outer-loop error limits (priority of altitude and attitude over speed and heading, module
# docstring "Saturated regime"): the speed and heading errors the law acts on are clipped here
E_UV_MAX = 2.0  # m/s; 1.0 failed the calm rotor-6 recovery (docstring)
E_PSI_MAX = 0.5  # rad
# spin regime (docstring): from |r| = R_SPIN_0 to R_SPIN_1 the speed-error limit blends from
# E_UV_MAX to E_UV_SPIN and the heading-error limit from E_PSI_MAX to 0
R_SPIN_0 = 0.5  # rad/s; above the calm complete-loss transients
R_SPIN_1 = 1.0  # rad/s
E_UV_SPIN = 0.2  # m/s


# PID cascade (sim.controller.design = pid, fidelity study H3; McKay, Niemiec & Gandhi 2018
# structure, physics-reference §5 item 3): target loop frequencies (rad/s) and damping [E], the
# §5 targets (yaw 3, heave 2.5, u/v 1.0) except roll/pitch: at the §5 10 rad/s (ζ 0.7) and at
# 15 rad/s (ζ 0.8) a complete loss of rotor 1 (6 m/s, 3 kg, calm) tilted the vehicle past
# 1 rad (lost at 2.4 s / 8.0 s), against the paper's "demonstrated to perform well even in the
# event of rotor 1, 2, or 6 failure"; at 20 rad/s, ζ 0.9 all three losses are held (tilt
# 25° / 20° / 18°, altitude 0.73 / 0.45 / 0.54 m; tests/sim/test_fidelity.py).
PID_ATTITUDE = (20.0, 0.9)  # ω, ζ of the roll and pitch PD loops
PID_YAW = (3.0, 0.7)  # ω, ζ of the yaw PID: (s + ω)(s² + 2ζωs + ω²)
PID_HEAVE = (2.5, 0.7)  # ω, ζ of the altitude PID (same form)
PID_SPEED = (1.0, 0.8)  # ω, ζ of the u, v PI loops on the tilt command


def pid_gain_matrix(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The PID cascade written as a gain on the design state (c = c* − K x, module docstring):
    attitude PD φ, θ → ΩR, ΩP on the commanded tilt; u, v PI → θ_cmd, φ_cmd (outer loop on the
    body velocities); altitude PID → Ω0 (∫e_Z, Z, w); heading PID → ΩY (∫e_ψ, ψ, r). Each loop
    is placed on its own scalar channel of the linearised model: control power b = ∂(ṗ, q̇, ṙ,
    ẇ)/∂(ΩR, ΩP, ΩY, Ω0) and tilt-to-acceleration a = ∂(u̇, v̇)/∂(θ, φ) (≈ ∓g) from A, B;
    cross-couplings and the motor lag are left to the loop margins (the closed loop of the
    design model is checked at every schedule point, tests/sim/test_fidelity.py).
    Simplification: no attitude integrators (the design state has none; the u, v integrators
    remove a steady tilt offset) — McKay et al.'s attitude I-terms are omitted."""
    K = np.zeros((N_C, N_K))
    iu, iv, iw, ip, iq, ir, iphi, ith, ipsi, iZ = range(N_X)
    izu, izv, izZ, izpsi = range(N_X, N_AUG)
    wa, za = PID_ATTITUDE
    k_att, k_rate = wa * wa, 2.0 * za * wa
    ws, zs = PID_SPEED
    kp_s, ki_s = 2.0 * zs * ws, ws * ws
    # pitch: q̇ = b_q ΩP; θ_cmd − θ* = −(kp e_u + ki ∫e_u)/a_uθ so that u̇ ≈ −(kp e_u + ki ∫e_u)
    b_q, a_u = B[iq, 2], A[iu, ith]
    K[2, ith], K[2, iq] = k_att / b_q, k_rate / b_q
    K[2, iu], K[2, izu] = k_att * kp_s / (b_q * a_u), k_att * ki_s / (b_q * a_u)
    # roll: ṗ = b_p ΩR; φ_cmd − φ* = −(kp e_v + ki ∫e_v)/a_vφ
    b_p, a_v = B[ip, 1], A[iv, iphi]
    K[1, iphi], K[1, ip] = k_att / b_p, k_rate / b_p
    K[1, iv], K[1, izv] = k_att * kp_s / (b_p * a_v), k_att * ki_s / (b_p * a_v)
    # heave and heading: third order, characteristic (s + ω)(s² + 2ζωs + ω²)
    for row, b, cols, (w0, z0) in ((0, B[iw, 0], (iw, iZ, izZ), PID_HEAVE),
                                   (3, B[ir, 3], (ir, ipsi, izpsi), PID_YAW)):
        k_d, k_p, k_i = w0 * (1.0 + 2.0 * z0), w0 * w0 * (1.0 + 2.0 * z0), w0**3
        for col, k in zip(cols, (k_d, k_p, k_i), strict=True):
            K[row, col] = k / b
    return K


@dataclass(frozen=True)
class DesignPoint:
    trim: TrimPoint
    A: np.ndarray  # (10, 10) quasi-steady rigid-body state matrix
    B: np.ndarray  # (10, 4)
    A_aug: np.ndarray  # (18, 18) with the integrators and the motor lag
    B_aug: np.ndarray  # (18, 4)
    K: np.ndarray  # (4, 18) LQR gain, c = c* − K x
    eig_cl: np.ndarray  # (18,) closed-loop eigenvalues of the design model, A_aug − B_aug K
    tau_motor: float


def linearise(model, trim: TrimPoint) -> tuple[np.ndarray, np.ndarray]:
    """A = ∂f/∂x, B = ∂f/∂c of the quasi-steady model at trim, central differences (§5 item 2)."""
    mixer = model.airframe.mixer
    x0 = trim.x12
    c0 = trim.controls

    def f(x12, c):
        return accelerations(model, x12, mixer @ c)[X12_INDEX]

    A = np.empty((N_X, N_X))
    for j in range(N_X):
        h = _DX[j]
        xp, xm = x0.copy(), x0.copy()
        xp[X12_INDEX[j]] += h
        xm[X12_INDEX[j]] -= h
        A[:, j] = (f(xp, c0) - f(xm, c0)) / (2.0 * h)
    B = np.empty((N_X, N_C))
    for j in range(N_C):
        cp, cm = c0.copy(), c0.copy()
        cp[j] += _DC
        cm[j] -= _DC
        B[:, j] = (f(x0, cp) - f(x0, cm)) / (2.0 * _DC)
    return A, B


def augment(A: np.ndarray, B: np.ndarray, tau_motor: float) -> tuple[np.ndarray, np.ndarray]:
    """Integrators ż = (u, v, Z, ψ) − commands and the motor lag ċ_a = (c − c_a)/τ_m."""
    Aa = np.zeros((N_K, N_K))
    Aa[:N_X, :N_X] = A
    Aa[:N_X, N_AUG:] = B
    for k, j in enumerate((0, 1, 9, 8)):  # u, v, Z, ψ
        Aa[N_X + k, j] = 1.0
    Aa[N_AUG:, N_AUG:] = -np.eye(N_C) / tau_motor
    Ba = np.zeros((N_K, N_C))
    Ba[N_AUG:] = np.eye(N_C) / tau_motor
    return Aa, Ba


def lqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """K = R⁻¹BᵀP with P the stabilising solution of the continuous algebraic Riccati equation."""
    P = sla.solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(R, B.T @ P)


def weights(state_max=None, input_max=None, q_weights=(), r_weights=()):
    """Bryson diagonals, or the explicit ``q_weights`` / ``r_weights`` when given."""
    xm = DEFAULT_STATE_MAX if state_max is None else np.asarray(state_max, float)
    um = DEFAULT_INPUT_MAX if input_max is None else np.asarray(input_max, float)
    Q = np.diag(1.0 / xm**2)
    R = np.diag(1.0 / um**2)
    if len(q_weights):
        q = np.asarray(q_weights, float)
        if q.shape != (N_K,) or np.any(q < 0) or not np.all(np.isfinite(q)):
            raise ConfigError(f"sim.controller.q_weights = {list(q_weights)} must be {N_K} "
                              f"non-negative values for {', '.join(DESIGN_STATE_NAMES)}")
        Q = np.diag(q)
    if len(r_weights):
        r = np.asarray(r_weights, float)
        if r.shape != (N_C,) or np.any(r <= 0) or not np.all(np.isfinite(r)):
            raise ConfigError(f"sim.controller.r_weights = {list(r_weights)} must be {N_C} "
                              f"positive values for {', '.join(INPUT_NAMES)}")
        R = np.diag(r)
    return Q, R


def design_point(model, speed: float, Q=None, R=None, guess=None,
                 tau_motor: float | None = None, design: str = "lqr") -> DesignPoint:
    """Trim, linearise and design the LQR (or, ``design="pid"``, the PID cascade of
    ``pid_gain_matrix``) at one speed for the model's weight."""
    tau = float(model.airframe.params[AP_TAU] if tau_motor is None else tau_motor)
    trim = solve_trim(model, speed, guess=guess)
    A, B = linearise(model, trim)
    Aa, Ba = augment(A, B, tau)
    if design == "pid":
        K = pid_gain_matrix(A, B)
    else:
        if Q is None or R is None:
            Q, R = weights()
        K = lqr(Aa, Ba, Q, R)
    return DesignPoint(trim, A, B, Aa, Ba, K, np.linalg.eigvals(Aa - Ba @ K), tau)


def closed_loop_matrix(dp: DesignPoint, law_jacobian: np.ndarray | None = None) -> np.ndarray:
    """Plant + true motor lag + the controller's own actuator model, as implemented.

    States [x (10) | z (4) | c_a (4) true lagged channel speeds | ĉ (4) controller's model]:
    ẋ = A x + B c_a, ż = C x, ċ_a = (c − c_a)/τ, ĉ̇ = (c − ĉ)/τ with c = J·[x, z, ĉ] where J is
    −K (design law) or ``law_jacobian`` (∂c/∂[x, z, ĉ] of the scheduled law as implemented,
    including the trim-schedule slopes in u). The mixer is linear and the two rotor-speed
    combinations outside its range are lag-stable and unexcited, so the lag acts on c.
    """
    J = -dp.K if law_jacobian is None else law_jacobian
    tau = dp.tau_motor
    n = N_K + N_C
    M = np.zeros((n, n))
    M[:N_AUG, :N_AUG] = dp.A_aug[:N_AUG, :N_AUG]
    M[:N_X, N_AUG:N_K] = dp.A_aug[:N_X, N_AUG:]  # B acts through the true motor speeds
    ia, ic = slice(N_AUG, N_K), slice(N_K, n)
    for rows in (ia, ic):
        M[rows, :N_AUG] = J[:, :N_AUG] / tau
        M[rows, ic] += J[:, N_AUG:] / tau
    M[ia, ia] -= np.eye(N_C) / tau
    M[ic, ic] -= np.eye(N_C) / tau
    return M


# ------------------------------------------------------------------------------------------------
# schedule
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ScheduleArrays:
    """One gross weight: the arrays ``control_law`` reads (speeds ascending)."""

    speeds: np.ndarray  # (ns,)
    x_trim: np.ndarray  # (ns, 10) design-state trim values (u, v, ψ, Z entries unused)
    c_trim: np.ndarray  # (ns, 4)
    K: np.ndarray  # (ns, 4, 18)
    weight: float


@dataclass(frozen=True)
class Schedule:
    speeds: np.ndarray  # (ns,)
    weights: np.ndarray  # (nw,)
    x_trim: np.ndarray  # (ns, nw, 10)
    c_trim: np.ndarray  # (ns, nw, 4)
    omega_trim: np.ndarray  # (ns, nw, n_rotors)
    K: np.ndarray  # (ns, nw, 4, 18)
    A: np.ndarray  # (ns, nw, 10, 10)
    B: np.ndarray  # (ns, nw, 10, 4)
    eig_cl: np.ndarray  # (ns, nw, 18) complex, design model

    def at_weight(self, weight: float) -> ScheduleArrays:
        """Linear interpolation in the gross weight (clamped to the designed range)."""
        w = self.weights
        if len(w) == 1:
            i, j, f = 0, 0, 0.0
        else:
            wc = min(max(weight, w[0]), w[-1])
            i = min(int(np.searchsorted(w, wc, side="right")) - 1, len(w) - 2)
            j = i + 1
            f = (wc - w[i]) / (w[j] - w[i])

        def lerp(a):
            return np.ascontiguousarray((1.0 - f) * a[:, i] + f * a[:, j])

        return ScheduleArrays(self.speeds.copy(), lerp(self.x_trim), lerp(self.c_trim),
                              lerp(self.K), float(weight))


def design_schedule_for(model_factory, speeds, weights_kg, Q=None, R=None,
                        design: str = "lqr") -> Schedule:
    """Design at every (speed, weight); ``model_factory(weight)`` gives the quasi-steady model."""
    speeds = np.asarray(speeds, float)
    weights_kg = np.asarray(weights_kg, float)
    ns, nw = len(speeds), len(weights_kg)
    xt = np.zeros((ns, nw, N_X))
    ct = np.zeros((ns, nw, N_C))
    ot = None  # (ns, nw, n_rotors), sized by the first trim (the vehicle layout)
    Ks = np.zeros((ns, nw, N_C, N_K))
    As = np.zeros((ns, nw, N_X, N_X))
    Bs = np.zeros((ns, nw, N_X, N_C))
    ev = np.zeros((ns, nw, N_K), complex)
    for b, wgt in enumerate(weights_kg):
        model = model_factory(float(wgt))
        guess = None
        for a, V in enumerate(speeds):
            dp = design_point(model, float(V), Q, R, guess, design=design)
            tp = dp.trim
            guess = np.concatenate([tp.controls, [tp.phi, tp.theta]])
            xt[a, b] = tp.x12[X12_INDEX]
            ct[a, b] = tp.controls
            if ot is None:
                ot = np.zeros((ns, nw, len(tp.omega)))
            ot[a, b] = tp.omega
            Ks[a, b], As[a, b], Bs[a, b] = dp.K, dp.A, dp.B
            ev[a, b] = dp.eig_cl
    return Schedule(speeds, weights_kg, xt, ct, ot, Ks, As, Bs, ev)


def design_key(sim) -> str:
    """Hash of everything in the config the design depends on: vehicle, rotor, controller (not
    flight/wind; not ``velocity_reference``, a run-time switch), the default weights and, for
    the PID design, its gains. ``sim`` is a ``SimConfig`` (dataclasses). The disk cache
    (hexfdi/stages/simulate.py) adds the design's source code and the BLAS settings."""
    parts = {k: asdict(getattr(sim, k)) for k in ("vehicle", "rotor", "controller")}
    parts["controller"].pop("velocity_reference", None)
    parts["defaults"] = [DEFAULT_STATE_MAX.tolist(), DEFAULT_INPUT_MAX.tolist()]
    if parts["controller"].get("design") == "pid":
        parts["pid"] = [PID_ATTITUDE, PID_YAW, PID_HEAVE, PID_SPEED]
    return hashlib.sha1(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:16]


# The design runs with this many BLAS threads whatever the machine or OPENBLAS_NUM_THREADS says:
# designed with 1 thread instead of 2, the scheduled gains K moved by up to 6.8e-13 (2-core
# development machine, 2026-12-17), and after a complete rotor loss that grew to 67 µε in the
# records; 1 is what a Snakemake ``threads: 1`` job sets, so the committed records keep their
# design (tests/test_reproducibility.py)
DESIGN_BLAS_THREADS = 1


def design(sim) -> Schedule:
    """Design the scheduled controller of a ``SimConfig`` for its vehicle layout (no cache):
    at every (sim.controller.schedule_speeds × schedule_weights) on the quasi-steady model."""
    c = sim.controller
    Q, R = weights(q_weights=list(c.q_weights), r_weights=list(c.r_weights))
    # one BLAS thread (DESIGN_BLAS_THREADS): OpenBLAS's results depend on its thread count
    with threadpool_limits(limits=DESIGN_BLAS_THREADS, user_api="blas"):
        return design_schedule_for(lambda wgt: QuasiSteadyVehicle(sim, wgt),
                                   list(c.schedule_speeds),
                                   list(c.schedule_weights) or [sim.flight.weight], Q, R,
                                   design=str(c.design))


def design_schedule(sim, designer=None) -> Schedule:
    """The controller of a ``SimConfig``, designed once per process and vehicle/rotor/controller
    configuration (``design_key``). ``designer(sim) -> Schedule`` replaces ``design`` on a miss
    (the simulate stage passes its disk cache, hexfdi/stages/simulate.py)."""
    key = design_key(sim)
    hit = _MEMORY.get(key)
    if hit is None:
        hit = (designer or design)(sim)
        if len(_MEMORY) >= 16:
            _MEMORY.pop(next(iter(_MEMORY)))
        _MEMORY[key] = hit
    return hit


_MEMORY: dict[str, Schedule] = {}


# ------------------------------------------------------------------------------------------------
# njit control law
# ------------------------------------------------------------------------------------------------


@njit(cache=True)
def _bracket(speeds, sig):
    """Index i and fraction f of the measured speed in the schedule (clamped at the ends)."""
    ns = speeds.shape[0]
    if sig <= speeds[0]:
        return 0, 0.0
    if sig >= speeds[ns - 1]:
        return ns - 2, 1.0
    i = 0
    while speeds[i + 1] < sig:
        i += 1
    return i, (sig - speeds[i]) / (speeds[i + 1] - speeds[i])


@njit(cache=True)
def control_law(x12, z, cmd, speeds, x_trim, c_trim, K, out_c, out_e):
    """Scheduled LQR (module docstring). z = (4 integrators, ĉ (4)); cmd = (u_c, v_c, Z_c, ψ_c,
    θ_ff) with θ_ff the pitch feed-forward of the reference acceleration, −atan(u̇_ref/g).
    Writes c (4) and the integrator inputs e = (u − u_c, v − v_c, Z − Z_c, wrap(ψ − ψ_c))."""
    i, f = _bracket(speeds, x12[6])
    g = 1.0 - f
    dx = np.empty(18)
    sp = min(max((abs(x12[11]) - R_SPIN_0) / (R_SPIN_1 - R_SPIN_0), 0.0), 1.0)
    e_uv = (1.0 - sp) * E_UV_MAX + sp * E_UV_SPIN
    e_psi = E_PSI_MAX * (1.0 - sp)
    dx[0] = min(max(x12[6] - cmd[0], -e_uv), e_uv)
    dx[1] = min(max(x12[7] - cmd[1], -e_uv), e_uv)
    dx[2] = x12[8] - (g * x_trim[i, 2] + f * x_trim[i + 1, 2])
    dx[3] = x12[9]
    dx[4] = x12[10]
    dx[5] = x12[11]
    dx[6] = x12[3] - (g * x_trim[i, 6] + f * x_trim[i + 1, 6])
    dx[7] = x12[4] - (g * x_trim[i, 7] + f * x_trim[i + 1, 7] + cmd[4])
    dx[8] = min(max(wrap_angle(x12[5] - cmd[3]), -e_psi), e_psi)
    dx[9] = x12[2] - cmd[2]
    for k in range(4):
        dx[10 + k] = z[k]
    cs = np.empty(4)
    for j in range(4):
        cs[j] = g * c_trim[i, j] + f * c_trim[i + 1, j]
        dx[14 + j] = z[4 + j] - cs[j]
    for j in range(4):
        s = cs[j]
        for k in range(18):
            s -= (g * K[i, j, k] + f * K[i + 1, j, k]) * dx[k]
        out_c[j] = s
    out_e[0] = dx[0]
    out_e[1] = dx[1]
    out_e[2] = dx[9]
    out_e[3] = dx[8]


@njit(cache=True)
def integrator_rates(e, x12, speeds, K, mixer, omega_cmd, omega_min, omega_max, mix_flags,
                     out_zdot):
    """ż = e, except (anti-windup) while the mixer cannot realise the demand an integrator acts
    through: the heading integrator is held while the yaw channel is given up
    (MIX_YAW_REDUCED or MIX_UNREALISED), the u, v and altitude integrators while collective,
    roll or pitch are (MIX_UNREALISED), and the u, v integrators while the body spins
    (|r| > R_SPIN_0: body-axis speed errors rotate with the body; docstring "Spin regime").

    A clipped rotor by itself holds nothing: ``airframe.mix`` re-allocates its deficit to the
    free rotors, which realise the whole demand as long as they span the four channels. The
    earlier rule ("hold an integrator if it pushes any clipped rotor further") froze the loops
    for good after a rotor loss, because the controller, which knows nothing of faults, keeps
    the dead rotor's command at omega_max: d = 1 on rotor 1 at 6 m/s, 3 kg held the speed
    integrator (u = 8.4 m/s instead of 6 after 20 s) and the heading integrator (ψ drift
    0.8 rad). (x12, speeds, K, omega_cmd and the limits are part of the signature the model
    loop calls with; the realisability test needs only the mixer's flags.)
    """
    for k in range(4):
        out_zdot[k] = e[k]
    if mix_flags & (MIX_YAW_REDUCED | MIX_UNREALISED):
        out_zdot[3] = 0.0
    if abs(x12[11]) > R_SPIN_0:
        out_zdot[0] = 0.0
        out_zdot[1] = 0.0
    if mix_flags & MIX_UNREALISED:
        out_zdot[0] = 0.0
        out_zdot[1] = 0.0
        out_zdot[2] = 0.0


@njit(cache=True)
def reference_step(u_ref, u_cmd, a_max, dt):
    """Rate-limited speed reference: u_ref moves toward u_cmd by at most a_max·dt."""
    d = u_cmd - u_ref
    lim = a_max * dt
    return u_ref + min(max(d, -lim), lim)


@njit(cache=True)
def actuator_model_step(z, mixer_pinv, omega_sat, alpha):
    """ĉ ← ĉ + α (M⁺ Ω_sat − ĉ), α = 1 − e^{−Δt/τ_m}: exact for the command held over Δt."""
    for j in range(4):
        s = 0.0
        for r in range(mixer_pinv.shape[1]):
            s += mixer_pinv[j, r] * omega_sat[r]
        z[4 + j] += alpha * (s - z[4 + j])


def law_jacobian(arrays: ScheduleArrays, x12: np.ndarray, cmd: np.ndarray, c_act: np.ndarray,
                 h: float = 1e-5) -> np.ndarray:
    """∂c/∂[design state] of the implemented ``control_law`` at (x12, z = 0, ĉ = c_act),
    central differences: the scheduled law's linearisation, with the trim-schedule slopes."""
    J = np.zeros((N_C, N_K))
    cp, cm, e = np.empty(4), np.empty(4), np.empty(4)
    cmd = np.concatenate([np.asarray(cmd, float)[:4], np.zeros(5 - min(len(cmd), 5))])[:5]
    for k in range(N_K):
        xp, xm = x12.copy(), x12.copy()
        zp = np.concatenate([np.zeros(4), c_act])
        zm = zp.copy()
        if k < N_X:
            xp[X12_INDEX[k]] += h
            xm[X12_INDEX[k]] -= h
        else:
            zp[k - N_X] += h
            zm[k - N_X] -= h
        control_law(xp, zp, cmd, arrays.speeds, arrays.x_trim, arrays.c_trim, arrays.K, cp, e)
        control_law(xm, zm, cmd, arrays.speeds, arrays.x_trim, arrays.c_trim, arrays.K, cm, e)
        J[:, k] = (cp - cm) / (2.0 * h)
    return J


def mode_table(M: np.ndarray, names=DESIGN_STATE_NAMES, scale=None):
    """(eigenvalue, dominant state name) pairs of a closed-loop matrix, slowest first; states
    are scaled by ``scale`` (default: the Bryson maxima) before picking the dominant one."""
    ev, V = np.linalg.eig(M)
    n = M.shape[0]
    s = np.ones(n)
    base = DEFAULT_STATE_MAX if scale is None else np.asarray(scale)
    s[:min(n, len(base))] = base[:min(n, len(base))]
    out = []
    for k in np.argsort(-ev.real):
        v = np.abs(V[:, k]) / s
        j = int(np.argmax(v))
        out.append((ev[k], names[j] if j < len(names) else f"x{j}"))
    return out
