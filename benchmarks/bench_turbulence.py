"""Cost of one Dryden step (hexfdi.sim.atmosphere.dryden_step), in µs, plus gust/fault kernels.

Run: ``python benchmarks/bench_turbulence.py [n_steps]``. Prints one line per kernel.
The airspeed varies every step (as in a coupled simulation), so Φ and Q_d are recomputed each time.
"""

from __future__ import annotations

import hexfdi  # noqa: F401  first: its numba/BLAS settings precede numpy, numba

# isort: split
import sys
import time

import numpy as np
from numba import njit

from hexfdi.config import FaultConfig, GustConfig, RotorFaultConfig, TurbulenceConfig
from hexfdi.sim.atmosphere import (
    N_TURB_STATES,
    GustParams,
    TurbulenceParams,
    dryden_init,
    dryden_step,
    gust_velocity_earth,
    hub_turbulence,
    pack_gust,
    pack_turbulence,
    turbulence_noise,
)
from hexfdi.sim.fault import FaultSchedule, pack_fault_schedule, speed_scale


@njit(cache=True)
def _loop_dryden(tp, noise, V, dt, x, vel6):
    acc = 0.0
    for k in range(noise.shape[0] - 1):
        dryden_step(x, V[k], dt, tp, noise[k + 1], x, vel6)
        acc += vel6[2]
    return acc


@njit(cache=True)
def _loop_hub(vel6, r_hub, out, n):
    acc = 0.0
    for k in range(n):
        vel6[0] = k * 1e-6
        hub_turbulence(vel6, r_hub, out)
        acc += out[0, 0]
    return acc


@njit(cache=True)
def _loop_gust(gp, dt, n, out3):
    acc = 0.0
    for k in range(n):
        gust_velocity_earth(k * dt, gp, out3)
        acc += out3[0]
    return acc


@njit(cache=True)
def _loop_fault(sched, dt, n, out6):
    acc = 0.0
    for k in range(n):
        speed_scale(k * dt, sched, out6)
        acc += out6[0]
    return acc


def _time(fn, *args, repeat=3):
    fn(*args)  # compile / warm
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(*args)
        best = min(best, time.perf_counter() - t0)
    return best


def main(n_steps: int = 200_000) -> None:
    dt = 0.002
    tp = pack_turbulence(TurbulenceParams.from_config(TurbulenceConfig(level="severe")))
    noise = turbulence_noise(0, "bench", n_steps)
    rng = np.random.default_rng(1)
    V = 6.0 + 0.5 * rng.standard_normal(n_steps)  # airspeed changes every step
    x = np.empty(N_TURB_STATES)
    vel6 = np.empty(6)
    dryden_init(tp, noise[0], x)
    t = _time(_loop_dryden, tp, noise, V, dt, x, vel6)
    print(f"dryden_step          {1e6 * t / n_steps:8.3f} us/step  ({n_steps} steps, V varying)")

    beta = np.deg2rad(60.0 * np.arange(6))
    r_hub = np.column_stack([0.3048 * np.cos(beta), 0.3048 * np.sin(beta), -0.03 * np.ones(6)])
    out = np.empty((6, 3))
    t = _time(_loop_hub, vel6, r_hub, out, n_steps)
    print(f"hub_turbulence       {1e6 * t / n_steps:8.3f} us/call")

    gp = pack_gust(GustParams.from_config(GustConfig(kind="one_minus_cosine", magnitude=10.0,
                                                 direction=[-1.0, 0.0, 0.0])))
    out3 = np.empty(3)
    t = _time(_loop_gust, gp, 1e-4, n_steps, out3)
    print(f"gust_velocity_earth  {1e6 * t / n_steps:8.3f} us/call")

    sched = pack_fault_schedule(FaultSchedule.from_config(FaultConfig(kind="none", additional=[
        RotorFaultConfig(rotor=1, degradation=0.5),
        RotorFaultConfig(rotor=2, degradation=1.0, ramp=1.0)])))
    out6 = np.empty(6)
    t = _time(_loop_fault, sched, 1e-4, n_steps, out6)
    print(f"speed_scale          {1e6 * t / n_steps:8.3f} us/call")

    t0 = time.perf_counter()
    turbulence_noise(0, "bench", n_steps)
    print(f"turbulence_noise     {1e6 * (time.perf_counter() - t0) / n_steps:8.3f} us/step "
          f"(numpy generation, once per record)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200_000)
