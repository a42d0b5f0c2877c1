"""Does integrating scenarios in lockstep (SIMD across scenarios) pay for the rotor kernel's
latency-bound part? A measurement before building it (issue 19, route (a)).

    python benchmarks/bench_lockstep.py

The part of the 6-rotor kernel that cannot vectorise over the blade elements without
reassociating is the disk sums (``rotor._rotor_core``: 7 sums over the 96 elements, each in
element order). Lockstep batching would vectorise them across B scenarios instead, every lane
summing in the single-scenario order (bit-identical). Timed here on the benchmark rotor's element
tables with random section loads, per rotor and scenario, CPU time, best of 5:

- one scenario after the other (the present kernel's loop, B times);
- lockstep with the lane index innermost over (n_e, B) arrays, B a run-time value (the
  accumulators live in a (7, B) array);
- lockstep for B = 4 with the 28 accumulators as scalars (what a compile-time lane count allows).

Each lockstep result is checked byte for byte against the sequential one. The BET element pass
and the λ field are already vectorised over the elements (benchmarks/bench_profile.py), so
lockstep cannot speed them up either.
"""

from __future__ import annotations

import hexfdi  # noqa: F401  first: its numba/BLAS settings precede numpy, numba

# isort: split
import time

import numpy as np
from numba import njit

from hexfdi.sim import rotor


@njit
def _sums(e_r, e_s, e_c, dfz_e, dfx_e, out):
    """The disk sums of ``rotor._rotor_core`` for one rotor, in element order."""
    Fz = 0.0
    Fx = 0.0
    rFx = 0.0
    H = 0.0
    Yf = 0.0
    rFz_s = 0.0
    rFz_c = 0.0
    for e in range(e_r.shape[0]):
        rb = e_r[e]
        spsi = e_s[e]
        cpsi = e_c[e]
        dfz = dfz_e[e]
        dfx = dfx_e[e]
        Fz += dfz
        Fx += dfx
        rFx += rb * dfx
        H += dfx * spsi
        Yf -= dfx * cpsi
        rFz_s += rb * dfz * spsi
        rFz_c += rb * dfz * cpsi
    out[0], out[1], out[2], out[3] = Fz, Fx, rFx, H
    out[4], out[5], out[6] = Yf, rFz_s, rFz_c


@njit
def _sequential(n, e_r, e_s, e_c, dz, dx, out):
    """dz, dx (B, n_e); out (B, 7)."""
    for i in range(n):
        dz[0, 0] = 1e-3 + i * 1e-15  # a changing input (the loop would be hoisted otherwise)
        for b in range(dz.shape[0]):
            _sums(e_r, e_s, e_c, dz[b], dx[b], out[b])


@njit
def _lockstep(n, e_r, e_s, e_c, dzT, dxT, acc):
    """dzT, dxT (n_e, B), lane innermost; acc (7, B)."""
    B = dzT.shape[1]
    for i in range(n):
        dzT[0, 0] = 1e-3 + i * 1e-15
        for k in range(7):
            for b in range(B):
                acc[k, b] = 0.0
        for e in range(e_r.shape[0]):
            rb = e_r[e]
            spsi = e_s[e]
            cpsi = e_c[e]
            z = dzT[e]
            x = dxT[e]
            for b in range(B):
                acc[0, b] += z[b]
                acc[1, b] += x[b]
                acc[2, b] += rb * x[b]
                acc[3, b] += x[b] * spsi
                acc[4, b] -= x[b] * cpsi
                acc[5, b] += rb * z[b] * spsi
                acc[6, b] += rb * z[b] * cpsi


@njit
def _lockstep4(n, e_r, e_s, e_c, dzT, dxT, acc):
    """B = 4 with scalar accumulators (z: F_z, x: F_x, r: rF_x, h: H, y: Y, s, c: rF_z sin/cos)."""
    for i in range(n):
        dzT[0, 0] = 1e-3 + i * 1e-15
        z0 = z1 = z2 = z3 = x0 = x1 = x2 = x3 = r0 = r1 = r2 = r3 = 0.0
        h0 = h1 = h2 = h3 = y0 = y1 = y2 = y3 = s0 = s1 = s2 = s3 = c0 = c1 = c2 = c3 = 0.0
        for e in range(e_r.shape[0]):
            rb = e_r[e]
            sp = e_s[e]
            cp = e_c[e]
            z = dzT[e, 0:4]
            x = dxT[e, 0:4]
            z0 += z[0]
            z1 += z[1]
            z2 += z[2]
            z3 += z[3]
            x0 += x[0]
            x1 += x[1]
            x2 += x[2]
            x3 += x[3]
            r0 += rb * x[0]
            r1 += rb * x[1]
            r2 += rb * x[2]
            r3 += rb * x[3]
            h0 += x[0] * sp
            h1 += x[1] * sp
            h2 += x[2] * sp
            h3 += x[3] * sp
            y0 -= x[0] * cp
            y1 -= x[1] * cp
            y2 -= x[2] * cp
            y3 -= x[3] * cp
            s0 += rb * z[0] * sp
            s1 += rb * z[1] * sp
            s2 += rb * z[2] * sp
            s3 += rb * z[3] * sp
            c0 += rb * z[0] * cp
            c1 += rb * z[1] * cp
            c2 += rb * z[2] * cp
            c3 += rb * z[3] * cp
        for b, v in enumerate((z0, z1, z2, z3)):
            acc[0, b] = v
        for b, v in enumerate((x0, x1, x2, x3)):
            acc[1, b] = v
        for b, v in enumerate((r0, r1, r2, r3)):
            acc[2, b] = v
        for b, v in enumerate((h0, h1, h2, h3)):
            acc[3, b] = v
        for b, v in enumerate((y0, y1, y2, y3)):
            acc[4, b] = v
        for b, v in enumerate((s0, s1, s2, s3)):
            acc[5, b] = v
        for b, v in enumerate((c0, c1, c2, c3)):
            acc[6, b] = v


def _per(f, n: int = 100000) -> float:
    f(1)
    best = np.inf
    for _ in range(5):
        c = time.process_time()
        f(n)
        best = min(best, (time.process_time() - c) / n)
    return best


def main() -> None:
    rp = rotor.pack_rotor_params(rotor.RotorParams())
    tab = rotor.build_rotor_tables(rp)
    n_e = int(tab[rotor._T_NR]) * int(tab[rotor._T_NPSI])

    def section(key):
        return tab[int(tab[key]):int(tab[key]) + n_e].copy()

    e_r, e_s, e_c = (section(k) for k in (rotor._T_OFF_ER, rotor._T_OFF_ES, rotor._T_OFF_EC))
    rng = np.random.default_rng(19)
    for B in (4, 8):
        dz, dx = rng.normal(0.0, 1e-3, (B, n_e)), rng.normal(0.0, 1e-3, (B, n_e))
        dzT, dxT = np.ascontiguousarray(dz.T), np.ascontiguousarray(dx.T)
        out, acc = np.zeros((B, 7)), np.zeros((7, B))
        t_seq = _per(lambda n, dz=dz, dx=dx, out=out: _sequential(n, e_r, e_s, e_c, dz.copy(),
                                                                  dx, out)) / B
        t_lock = _per(lambda n, dzT=dzT, dxT=dxT, acc=acc: _lockstep(n, e_r, e_s, e_c,
                                                                     dzT.copy(), dxT, acc)) / B
        _sequential(1, e_r, e_s, e_c, dz, dx, out)
        _lockstep(1, e_r, e_s, e_c, dzT, dxT, acc)
        same = out.T.tobytes() == np.ascontiguousarray(acc).tobytes()
        line = (f"B = {B}: disk sums per rotor and scenario: one after the other "
                f"{t_seq * 1e9:5.0f} ns, lockstep (run-time B) {t_lock * 1e9:5.0f} ns "
                f"[bit-identical {same}]")
        if B == 4:
            t4 = _per(lambda n, dzT=dzT, dxT=dxT, acc=acc: _lockstep4(n, e_r, e_s, e_c,
                                                                      dzT.copy(), dxT, acc)) / B
            _lockstep4(1, e_r, e_s, e_c, dzT, dxT, acc)
            same4 = out.T.tobytes() == np.ascontiguousarray(acc).tobytes()
            line += f", lockstep (4 lanes, scalar accumulators) {t4 * 1e9:5.0f} ns " \
                    f"[bit-identical {same4}]"
        print(line)


if __name__ == "__main__":
    main()
