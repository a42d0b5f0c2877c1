"""Steady level-flight trim (physics-reference §5 item 1).

Unknowns y = (Ω0, ΩR, ΩP, ΩY, φ, θ); conditions: the six body accelerations (u̇ v̇ ẇ ṗ q̇ ṙ) vanish
with the inflow at its steady state. Flight condition: body forward speed u = V (the commanded
quantity, architecture.md), v = 0, p = q = r = 0, ψ = heading, and *level* flight Ż = 0, which fixes
w = u tanθ / cosφ (at v = 0). Solved by damped Newton with a central-difference
Jacobian, from hover or a given guess.

The vehicle enters only through a *quasi-steady model* object with

    model.airframe                       -> hexfdi.sim.airframe.Airframe
    model.loads(x12, omega6)             -> QuasiSteadyLoads (inflow at its steady state, no wind)

(``hexfdi.sim.quasi_steady.QuasiSteadyVehicle`` is the BET/Peters–He one), so trim and
linearisation share one definition of the forces with the time simulation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hexfdi.config import ConfigError
from hexfdi.sim.airframe import AP_G, AP_MASS, AP_OMEGA_MAX, AP_OMEGA_MIN, rigid_body_rhs


@dataclass(frozen=True)
class QuasiSteadyLoads:
    """Loads with the inflow at equilibrium: totals about the CG plus per-rotor detail."""

    force_b: np.ndarray  # (3,) N, rotors + fuselage drag (no gravity), body axes
    moment_b: np.ndarray  # (3,) N m about the CG
    rotor_loads: np.ndarray  # (n_rotors, 8) Fx Fy Fz Mx My Mz T Q per rotor (rotor.py layout)
    inflow: np.ndarray  # (n_rotors, n_x) steady inflow states (rotor.py units)
    drag_b: np.ndarray  # (3,) N, fuselage drag alone


@dataclass(frozen=True)
class TrimPoint:
    speed: float  # m/s, body u
    weight: float  # kg
    phi: float  # rad
    theta: float  # rad
    w: float  # m/s, body w giving level flight
    controls: np.ndarray  # (4,) Ω0 ΩR ΩP ΩY, rad/s
    omega: np.ndarray  # (n_rotors,) rotor speeds, rad/s
    x12: np.ndarray  # (12,) rigid-body state at trim (X = Y = 0, Z = 0)
    loads: QuasiSteadyLoads = field(repr=False)
    residual: float  # max |acceleration| left, m/s² or rad/s²

    @property
    def rpm(self) -> np.ndarray:
        return self.omega * 30.0 / math.pi


class TrimError(RuntimeError):
    """The trim equations have no solution inside the rotor speed limits (or did not converge)."""


def trim_state(speed: float, phi: float, theta: float, heading: float = 0.0) -> np.ndarray:
    """Rigid-body state of steady level flight at body speed u = V: Ż = 0 ⇒ w = u tanθ / cosφ."""
    x = np.zeros(12)
    x[3], x[4], x[5] = phi, theta, heading
    x[6] = speed
    x[8] = speed * math.tan(theta) / math.cos(phi)
    return x


def accelerations(model, x12: np.ndarray, omega6: np.ndarray) -> np.ndarray:
    """d(x12)/dt of the quasi-steady model (no wind, rotor speeds held)."""
    ld = model.loads(x12, omega6)
    out = np.empty(12)
    rigid_body_rhs(x12, ld.force_b, ld.moment_b, model.airframe.params, out)
    return out


def solve_trim(model, speed: float, heading: float = 0.0, guess: np.ndarray | None = None,
               tol: float = 1e-11) -> TrimPoint:
    """Trim at body forward speed ``speed`` (m/s) for the model's airframe (its weight)."""
    if not (math.isfinite(speed) and 0.0 <= speed <= 30.0):
        raise ConfigError(f"trim speed = {speed!r} is outside the allowed range [0, 30] m/s")
    af = model.airframe
    ap = af.params
    m, g = ap[AP_MASS], ap[AP_G]
    lo, hi = ap[AP_OMEGA_MIN], ap[AP_OMEGA_MAX]
    mixer = af.mixer
    if guess is None:
        guess = np.array([_hover_omega_guess(model), 0.0, 0.0, 0.0, 0.0, 0.0])
    # rad/s and rad have very different sizes: scale unknowns and residuals to O(1)
    y_scale = np.array([guess[0], 10.0, 10.0, 10.0, 0.1, 0.1])
    inertia = af.params[1:4]
    r_scale = np.concatenate([np.full(3, g), np.full(3, m * g * 0.3) / inertia])

    def residual(ys):
        y = ys * y_scale
        x = trim_state(speed, y[4], y[5], heading)
        xd = accelerations(model, x, mixer @ y[:4])
        return xd[6:12] / r_scale

    # the steady-inflow solve is converged to ~1e-12: a 1e-5 relative difference step keeps the
    # Jacobian clean of its residual noise
    y, res = _newton(residual, np.asarray(guess, float) / y_scale, tol)
    y = y * y_scale
    x = trim_state(speed, y[4], y[5], heading)
    omega = mixer @ y[:4]
    res = float(np.max(np.abs(accelerations(model, x, omega)[6:12])))
    if not res <= 1e-6:
        raise TrimError(f"trim at V = {speed:g} m/s, weight = {m:g} kg did not converge "
                        f"(max residual acceleration {res:.3g})")
    if np.any(omega > hi) or np.any(omega < lo):
        raise TrimError(f"trim at V = {speed:g} m/s, weight = {m:g} kg needs rotor speeds "
                        f"{np.round(omega, 1).tolist()} rad/s outside [{lo:g}, {hi:g}]")
    return TrimPoint(speed=float(speed), weight=float(m), phi=float(y[4]), theta=float(y[5]),
                     w=float(x[8]), controls=y[:4].copy(), omega=omega, x12=x,
                     loads=model.loads(x, omega), residual=res)


def _newton(fun, y0, tol, h=1e-6, max_iter=30):
    """Damped Newton with a central-difference Jacobian. The residual carries the steady-inflow
    solver's ~1e-12 noise, which a forward-difference MINPACK step (≈1.5e-8) cannot resolve."""
    y = y0.copy()
    r = fun(y)
    n = len(y)
    for _ in range(max_iter):
        if np.max(np.abs(r)) < tol:
            break
        J = np.empty((n, n))
        for j in range(n):
            yp, ym = y.copy(), y.copy()
            yp[j] += h
            ym[j] -= h
            J[:, j] = (fun(yp) - fun(ym)) / (2.0 * h)
        step = np.linalg.solve(J, -r)
        lam = 1.0
        for _ in range(12):  # backtracking on the residual norm
            y_new = y + lam * step
            r_new = fun(y_new)
            if np.linalg.norm(r_new) < np.linalg.norm(r):
                break
            lam *= 0.5
        y, r = y_new, r_new
    return y, float(np.max(np.abs(r)))


def _hover_omega_guess(model) -> float:
    """Collective giving thrust = weight in hover, by bisection on the model's own thrust."""
    af = model.airframe
    m, g = af.params[AP_MASS], af.params[AP_G]
    x = np.zeros(12)
    lo, hi = max(af.params[AP_OMEGA_MIN], 50.0), af.params[AP_OMEGA_MAX]

    def thrust(om):
        return -model.loads(x, np.full(af.n_rotors, om)).force_b[2] - m * g

    if thrust(hi) < 0.0:
        raise TrimError(f"weight {m:g} kg exceeds the hover thrust at omega_max = {hi:g} rad/s")
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if thrust(mid) < 0.0 else (lo, mid)
    return 0.5 * (lo + hi)


def solve_trim_sweep(model, speeds, heading: float = 0.0) -> list[TrimPoint]:
    """Trims at increasing speeds, each started from the previous one (continuation from hover)."""
    out: list[TrimPoint] = []
    guess = None
    for V in speeds:
        tp = solve_trim(model, float(V), heading, guess)
        guess = np.concatenate([tp.controls, [tp.phi, tp.theta]])
        out.append(tp)
    return out
