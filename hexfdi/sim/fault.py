"""Rotor degradation schedule (physics-reference §5 item 4; mission.md §1).

Public API (the time loop, loop.py, calls the njit kernels directly)::

    sched = pack_fault_schedule(FaultSchedule.from_config(sim.fault), n_rotors)
                                               # float64[n_faults, N_FAULT_FIELDS]
    speed_scale(t, sched, out6)                # @njit: out6[i] = 1 − d_i(t)  (Ω_i ← (1 − d)Ω_cmd)
    failed(t, sched, out6_bool)                # @njit: True where d_i(t) = 1 (rotor stopped)
    fault_active(t, sched) -> bool             # @njit: any rotor with d_i(t) > 0

njit signatures (float64 C-contiguous arrays; one entry per rotor of the vehicle, n_r):
    speed_scale(t, sched_arr[n, 4], out6[n_r]) -> None
    failed(t, sched_arr[n, 4], out6_bool[n_r]) -> None
    fault_active(t, sched_arr[n, 4]) -> bool
    degradation_at(t, sched_arr[n, 4], k) -> float          d of one schedule row k at time t

Rows of ``sched_arr``: [rotor (1..n_r, stored as float), degradation d, onset (s), ramp (s)].
An empty schedule is a (0, 4) array (healthy vehicle).

Decisions:
* d(t) = 0 for t < onset; abrupt (ramp = 0): d(t) = d for t ≥ onset (onset inclusive);
  ramp > 0: d(t) = d·min(1, (t − onset)/ramp), linear in time (the paper's faults are abrupt;
  the ramp is an option).
* The multiplier applies to the *commanded* speed: Ω_i,cmd ← (1 − d_i(t))·Ω_i,cmd, before the
  motor lag. With d = 1 the rotor is "failed" once d(t) reaches 1 (t ≥ onset + ramp): the
  simulator zeroes that rotor's loads and freezes its inflow states (mission.md §1).
* Several rotors may be degraded at once; the same rotor twice is an error (ambiguous).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numba import njit

try:  # the project's config error type; plain ValueError subclass if config is unavailable
    from hexfdi.config import ConfigError
except ImportError:  # pragma: no cover - only when hexfdi.config is absent or mid-import

    class ConfigError(ValueError):
        """A configuration value outside its allowed range."""


N_FAULT_FIELDS = 4
F_ROTOR, F_DEG, F_ONSET, F_RAMP = 0, 1, 2, 3


def _number(name: str, value, lo: float, hi: float | None, integer: bool = False) -> float:
    if isinstance(value, bool):
        raise ConfigError(f"{name} = {value!r} is not a number")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} = {value!r} is not a number") from None
    rng = f"[{lo:g}, {'inf)' if hi is None else f'{hi:g}]'}"
    if not math.isfinite(v) or v < lo or (hi is not None and v > hi):
        raise ConfigError(f"{name} = {value!r} is outside the allowed range {rng}")
    if integer and v != int(v):
        raise ConfigError(f"{name} = {value!r} is not an integer in {rng}")
    return v


@dataclass(frozen=True)
class RotorFault:
    """Degradation d of rotor ``rotor`` (1..n) from ``onset`` s, reached over ``ramp`` s.

    No defaults and no range checks of its own: the defaults and ranges are declared once, in
    ``hexfdi.config.RotorFaultConfig``/``FaultConfig``, and checked by the config validator
    (a rotor the vehicle lacks, a rotor degraded twice included)."""

    rotor: int
    degradation: float
    onset: float  # s (paper: faults begin at 2 s)
    ramp: float  # s, 0 = abrupt


@dataclass(frozen=True)
class FaultSchedule:
    """Simultaneous rotor faults; each rotor at most once (checked by the config validator)."""

    faults: tuple[RotorFault, ...]

    @classmethod
    def from_config(cls, cfg) -> FaultSchedule:
        """From ``sim.fault`` (hexfdi.config.FaultConfig, validated: kind none|rotor, rotor,
        degradation, onset, ramp, additional=[RotorFaultConfig...])."""
        faults = [_fault_from(cfg)] if cfg.kind == "rotor" else []
        faults += [_fault_from(extra) for extra in cfg.additional]
        return cls(tuple(faults))


def _fault_from(cfg) -> RotorFault:
    return RotorFault(rotor=int(cfg.rotor), degradation=float(cfg.degradation),
                      onset=float(cfg.onset), ramp=float(cfg.ramp))


def pack_fault_schedule(schedule: FaultSchedule | Iterable[RotorFault],
                        n_rotors: int | None = None) -> np.ndarray:
    """float64[n, 4] rows [rotor, d, onset, ramp] for the njit kernels; each rotor must be one
    of the vehicle's 1..``n_rotors`` (the kernels index per-rotor arrays with it; None: the
    caller sized them, as tests with hand-built arrays do)."""
    if not isinstance(schedule, FaultSchedule):
        schedule = FaultSchedule(tuple(schedule))
    for f in schedule.faults:
        _number("fault.rotor", f.rotor, 1, n_rotors, integer=True)
    arr = np.zeros((len(schedule.faults), N_FAULT_FIELDS))
    for k, f in enumerate(schedule.faults):
        arr[k] = (float(f.rotor), float(f.degradation), float(f.onset), float(f.ramp))
    return arr


@njit(cache=True)
def degradation_at(t, sched_arr, k):
    """d_k(t): 0 before onset, then d (abrupt) or d·min(1, (t − onset)/ramp)."""
    d = sched_arr[k, F_DEG]
    onset = sched_arr[k, F_ONSET]
    ramp = sched_arr[k, F_RAMP]
    if t < onset:
        return 0.0
    if ramp > 0.0:
        frac = (t - onset) / ramp
        if frac < 1.0:
            return d * frac
    return d


@njit(cache=True)
def speed_scale(t, sched_arr, out6):
    """Multiplier (1 − d_i(t)) on each rotor's commanded speed (paper §II: Ω ← (1 − d)Ω_cmd)."""
    for i in range(out6.shape[0]):
        out6[i] = 1.0
    for k in range(sched_arr.shape[0]):
        i = int(sched_arr[k, F_ROTOR]) - 1
        out6[i] = 1.0 - degradation_at(t, sched_arr, k)


@njit(cache=True)
def failed(t, sched_arr, out6_bool):
    """True for a completely failed rotor (d = 1 reached): loads zeroed, inflow frozen."""
    for i in range(out6_bool.shape[0]):
        out6_bool[i] = False
    for k in range(sched_arr.shape[0]):
        # same test as speed_scale's multiplier reaching 0, so the two never disagree at a knot
        if degradation_at(t, sched_arr, k) >= 1.0:
            out6_bool[int(sched_arr[k, F_ROTOR]) - 1] = True


@njit(cache=True)
def fault_active(t, sched_arr):
    """Any rotor degraded at t (the ``fault_active`` truth column)."""
    for k in range(sched_arr.shape[0]):
        if degradation_at(t, sched_arr, k) > 0.0:
            return True
    return False
