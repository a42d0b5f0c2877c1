"""Airframe: geometry, mass properties, fuselage drag, mixer and the 6-DOF rigid-body RHS.

Physics-reference §1.2–1.3. Body axes x forward, y right, z down; the n rotors' azimuths β_i,
hubs r_i = (R_arm cos β_i, R_arm sin β_i, −d) and spins s_i come from the vehicle's
``VehicleLayout`` (layout.py; the default hexacopter: β_i = (i−1)·60° clockwise from the nose seen
from above, s_i = +1 (CCW seen from above) for rotors 1, 3, 5 and −1 for 2, 4, 6).

Python side::

    af = pack_airframe(vehicle: VehicleConfig, rotor: RotorConfig, weight: float) -> Airframe
    hub_positions(vehicle) -> (n, 3);  spin_directions(layout) -> (n,)
    mixer_matrix(layout) -> (n, 4)
    mass_properties(vehicle, weight) -> (m, inertia (3,))

njit kernels (plain float64 arrays; ``ap`` is ``Airframe.params``, layout ``AP_*`` below)::

    fuselage_drag(v_air_b (3,), ap) -> F_b (3,)
    rigid_body_rhs(x12 (12,), F_b (3,), M_b (3,), ap, out (12,))   # writes d(x12)/dt
    mix(c4 (4,), mixer (n,4), omega_min, omega_max, out (n,)) -> flags (MIX_* bit mask)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from hexfdi.config import ConfigError
from hexfdi.sim.frames import dcm_be, euler_rates, gravity_body
from hexfdi.sim.layout import VehicleLayout, hexacopter_layout

# layout of the packed airframe parameter vector ``ap``
AP_MASS, AP_IXX, AP_IYY, AP_IZZ, AP_RHO, AP_G, AP_FX, AP_FY, AP_FZ = range(9)
AP_TAU, AP_OMEGA_MIN, AP_OMEGA_MAX, AP_JR = range(9, 13)
N_AP = 13

STATE_NAMES_RB = ("X", "Y", "Z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


@dataclass(frozen=True)
class Airframe:
    """Packed vehicle at one gross weight: numbers for the njit kernels plus the geometry arrays."""

    params: np.ndarray  # (N_AP,) layout AP_*
    hubs: np.ndarray  # (n, 3) hub positions r_i, body axes, m
    spin: np.ndarray  # (n,) s_i
    mixer: np.ndarray  # (n, 4) Ω_i = M (Ω0, ΩR, ΩP, ΩY)
    layout: VehicleLayout  # the rotor count, azimuths and booms the arrays above come from

    @property
    def n_rotors(self) -> int:
        return self.layout.n_rotors

    @property
    def mass(self) -> float:
        return float(self.params[AP_MASS])

    @property
    def inertia(self) -> np.ndarray:
        return self.params[AP_IXX:AP_IZZ + 1].copy()


def _layout(layout):
    return hexacopter_layout() if layout is None else layout


def rotor_azimuths(layout: VehicleLayout | None = None) -> np.ndarray:
    """β_i of the layout (default: the hexacopter's (i−1)·60°), clockwise from the nose (§1.3)."""
    return _layout(layout).azimuths


def hub_positions(vehicle) -> np.ndarray:
    """r_i = (R_arm cos β_i, R_arm sin β_i, −d): rotor plane d above the CG (§1.3, layout.py)."""
    return VehicleLayout.from_config(vehicle).hubs


def spin_directions(layout: VehicleLayout | None = None) -> np.ndarray:
    """s_i of the layout (default: the hexacopter's PNPNPN, +1 for rotors 1, 3, 5)."""
    return _layout(layout).spin


def mixer_matrix(layout: VehicleLayout | None = None) -> np.ndarray:
    """Ω_i = Ω0 + ΩR·(−sin β_i) + ΩP·cos β_i + ΩY·s_i (§1.3, geometric form), (n, 4)."""
    lay = _layout(layout)
    beta = lay.azimuths
    return np.column_stack([np.ones(lay.n_rotors), -np.sin(beta), np.cos(beta), lay.spin])


def mass_properties(vehicle, weight: float) -> tuple[float, np.ndarray]:
    """m = weight; I = I_ref·(1 + growth·(m − m_ref)): payload at the CG raises I mildly (§1.2)."""
    if not (math.isfinite(weight) and weight > 0.0):
        raise ConfigError(f"sim.flight.weight = {weight!r} is outside the allowed range "
                          "(0, inf) kg")
    scale = 1.0 + vehicle.inertia_growth * (weight - vehicle.inertia_ref_weight)
    if scale <= 0.0:
        raise ConfigError(f"sim.flight.weight = {weight!r} gives a non-positive inertia "
                          f"(inertia_growth = {vehicle.inertia_growth}); use weight > "
                          f"{vehicle.inertia_ref_weight - 1.0 / vehicle.inertia_growth:g} kg")
    return float(weight), np.asarray(vehicle.inertia_ref, dtype=float) * scale


def pack_airframe(vehicle, rotor, weight: float) -> Airframe:
    m, inertia = mass_properties(vehicle, weight)
    layout = VehicleLayout.from_config(vehicle)
    ap = np.zeros(N_AP)
    ap[AP_MASS] = m
    ap[AP_IXX:AP_IZZ + 1] = inertia
    ap[AP_RHO] = vehicle.rho
    ap[AP_G] = vehicle.g
    ap[AP_FX:AP_FZ + 1] = vehicle.drag_area
    ap[AP_TAU] = rotor.tau_motor
    ap[AP_OMEGA_MIN] = rotor.omega_min
    ap[AP_OMEGA_MAX] = rotor.omega_max
    ap[AP_JR] = rotor.spin_inertia
    return Airframe(ap, layout.hubs, layout.spin, mixer_matrix(layout), layout)


@njit(cache=True)
def fuselage_drag(v_air_b, ap):
    """D_k = −½ρ f_k |V| V_k: flat-plate areas per body axis, no fuselage moments (§1.2)."""
    speed = math.sqrt(v_air_b[0] ** 2 + v_air_b[1] ** 2 + v_air_b[2] ** 2)
    q = -0.5 * ap[AP_RHO] * speed
    out = np.empty(3)
    out[0] = q * ap[AP_FX] * v_air_b[0]
    out[1] = q * ap[AP_FY] * v_air_b[1]
    out[2] = q * ap[AP_FZ] * v_air_b[2]
    return out


@njit(cache=True)
def rigid_body_rhs(x, F_b, M_b, ap, out):
    """Newton–Euler in body axes with a diagonal inertia (products ≈ 0, §1.2).

    m(v̇ + ω×v) = F_b + m g_b;  I ω̇ + ω×(Iω) = M_b;  Ẋ_e = C_beᵀ v_b; Euler 3-2-1 rates.
    """
    phi, theta, psi = x[3], x[4], x[5]
    u, v, w = x[6], x[7], x[8]
    p, q, r = x[9], x[10], x[11]
    C = dcm_be(phi, theta, psi)
    for i in range(3):
        out[i] = C[0, i] * u + C[1, i] * v + C[2, i] * w
    out[3], out[4], out[5] = euler_rates(phi, theta, p, q, r)
    g_b = gravity_body(phi, theta, ap[AP_G])
    inv_m = 1.0 / ap[AP_MASS]
    out[6] = F_b[0] * inv_m + g_b[0] - (q * w - r * v)
    out[7] = F_b[1] * inv_m + g_b[1] - (r * u - p * w)
    out[8] = F_b[2] * inv_m + g_b[2] - (p * v - q * u)
    Ixx, Iyy, Izz = ap[AP_IXX], ap[AP_IYY], ap[AP_IZZ]
    out[9] = (M_b[0] - (Izz - Iyy) * q * r) / Ixx
    out[10] = (M_b[1] - (Ixx - Izz) * r * p) / Iyy
    out[11] = (M_b[2] - (Iyy - Ixx) * p * q) / Izz


# bits of ``mix``'s return value
MIX_CLIPPED = 1  # at least one rotor is at a limit (its deficit re-allocated to the others)
MIX_YAW_REDUCED = 2  # the free rotors could not realise the whole yaw demand
MIX_UNREALISED = 4  # ... nor the whole collective / roll / pitch demand
MIX_YAW_WEIGHT = 0.1  # yaw's weight against collective, roll, pitch in the re-allocation
_MIX_REG = 1e-9  # Tikhonov term, relative to the allocation matrix trace
_MIX_TOL = 1e-6  # rad/s per rad/s of command: a channel error below this counts as realised


@njit(cache=True)
def mix(c4, mixer, omega_min, omega_max, out):
    """Ω_cmd = M c with saturation handled by re-allocation; returns a MIX_* bit mask.

    Rotors whose command M c lies outside [omega_min, omega_max] are fixed at that limit and
    their deficit is re-allocated to the free rotors F so that the *channel* effect stays
    c: δΩ_F minimises ‖W D⁻¹(M_Fᵀ δΩ_F − M_Sᵀ Δ_S)‖² + ε‖δΩ_F‖² (D = MᵀM, so that D⁻¹MᵀΩ
    are the channel speeds Ω0 ΩR ΩP ΩY a rotor-speed vector realises, Δ_S the clipped rotors'
    missing speed, W = diag(1, 1, 1, MIX_YAW_WEIGHT)); rotors the re-allocation drives out of
    range are clipped in turn (redistributed pseudo-inverse, ≤ 6 passes).

    Any five rotors span the four channels, so one clipped rotor costs nothing: the others
    realise c exactly. Two or more can leave a rank-deficient set (opposite rotors 1 and 4, or
    3 and 6, couple pitch or roll with yaw); then the weighting gives up yaw first
    (MIX_YAW_REDUCED) and collective, roll and pitch only when no choice is left
    (MIX_UNREALISED) — the classical degraded strategy (Du et al., peers.md §4.6).

    Why not the PX4-style rule "scale the yaw part of every rotor until the worst rotor fits,
    then shift the collective" (the earlier mixer): the mixer sees commands, not thrust. After a
    rotor loss the controller, which knows nothing of faults, asks the dead rotor for ever more
    speed and its command sits at omega_max for good; that rule then scaled away the yaw of all
    six rotors to fit one useless command, and the healthy rotors lost the yaw authority the
    failure demands (measured: d = 0.7 on rotor 1, 8 m/s, 4 kg: r → 10 rad/s and a crash).
    Plain per-rotor clipping keeps that authority but lets the clipped rotor's share of every
    channel go missing: after a rotor-6 loss rotor 3 is driven to omega_min as well, the
    vehicle is left on the rank-3 set {1, 2, 4, 5}, and it rolled away (φ → −0.78 rad at 6 m/s,
    3 kg). The re-allocation never takes authority from the free rotors; it only adds the
    clipped rotors' missing share to them.
    """
    n = mixer.shape[0]
    nc = mixer.shape[1]
    flags = 0
    for i in range(n):
        s = 0.0
        for j in range(nc):
            s += mixer[i, j] * c4[j]
        out[i] = s
    inside = True
    for i in range(n):
        if out[i] > omega_max or out[i] < omega_min:
            inside = False
    if inside:  # the usual case: nothing to re-allocate (and nothing allocated)
        return flags
    D = mixer.T @ mixer
    Dinv = np.linalg.inv(D)
    w2 = np.ones(nc)
    w2[nc - 1] = MIX_YAW_WEIGHT * MIX_YAW_WEIGHT
    # channel-space weight C = D⁻¹ W² D⁻¹ (symmetric: D is diagonal for the geometric mixer)
    C = Dinv @ np.diag(w2) @ Dinv
    omega0 = out.copy()
    fixed = np.zeros(n, dtype=np.bool_)
    big = 1.0
    for i in range(n):
        big = max(big, abs(omega0[i]))
    for _ in range(n):
        newly = False
        for i in range(n):
            if fixed[i]:
                continue
            if out[i] > omega_max:
                out[i] = omega_max
                fixed[i] = True
                newly = True
            elif out[i] < omega_min:
                out[i] = omega_min
                fixed[i] = True
                newly = True
        if not newly:
            break
        flags |= MIX_CLIPPED
        # effect deficit of the clipped rotors, Σ_S m_r (Ω0_r − Ω_r), in Mᵀ units
        d = np.zeros(nc)
        for i in range(n):
            if fixed[i]:
                for j in range(nc):
                    d[j] += mixer[i, j] * (omega0[i] - out[i])
        nf = 0
        for i in range(n):
            if not fixed[i]:
                nf += 1
        if nf == 0:
            break
        F = np.empty(nf, np.int64)
        k = 0
        for i in range(n):
            if not fixed[i]:
                F[k] = i
                k += 1
        MF = np.empty((nf, nc))
        for a in range(nf):
            MF[a] = mixer[F[a]]
        A = MF @ C @ MF.T
        tr = 0.0
        for a in range(nf):
            tr += A[a, a]
        for a in range(nf):
            A[a, a] += _MIX_REG * tr / nf
        delta = np.linalg.solve(A, MF @ (C @ d))
        for a in range(nf):
            out[F[a]] = omega0[F[a]] + delta[a]
    for i in range(n):  # the last pass may leave a rotor just outside
        out[i] = min(max(out[i], omega_min), omega_max)
    if flags:
        # realised channel speeds D⁻¹ Mᵀ Ω against the demand
        eff = Dinv @ (mixer.T @ out)
        tol = _MIX_TOL * big
        if abs(eff[nc - 1] - c4[nc - 1]) > tol:
            flags |= MIX_YAW_REDUCED
        for j in range(nc - 1):
            if abs(eff[j] - c4[j]) > tol:
                flags |= MIX_UNREALISED
    return flags
