"""Kernels restructured for speed keep the bits of their plain formulations (issue 19: the
loop got faster, the records must not move): the Rosenbrock-W stage product (integrators.py)
and the Peters–He damping [V]L⁻¹α (inflow.py)."""

import numpy as np
import pytest

from hexfdi.sim import inflow, integrators


def _row_sums(M, r):
    """Ur[k] = Σ_c M[k, c]·r[c], one sum per row in column order from 0.0 (the reference)."""
    out = np.zeros(M.shape[0])
    for k in range(M.shape[0]):
        acc = 0.0
        for c in range(M.shape[1]):
            acc += M[k, c] * r[c]
        out[k] = acc
    return out


@pytest.mark.parametrize("n", [3, 13, 16, 26])  # below, at, above and twice the block
def test_the_blocked_stage_product_is_bit_identical_to_the_row_sums(n):
    rng = np.random.default_rng(n)
    for _ in range(5):
        M = rng.normal(0.0, 1.0, (n, n)) * 10.0 ** rng.integers(-6, 6, (n, n))
        r = rng.normal(0.0, 1.0, n)
        out = np.full(n, np.nan)
        integrators._stage_product(np.ascontiguousarray(M.T), r, out)
        assert out.tobytes() == _row_sums(M, r).tobytes()


def test_the_stage_matrices_are_stored_as_the_transposed_inverses():
    rng = np.random.default_rng(5)
    J6 = rng.normal(0.0, 50.0, (6, 13, 13))
    d = 1.0 / (0.002 * 0.435866521508459)
    inv6 = np.zeros_like(J6)
    integrators.invert_stage_matrices(J6, d, inv6, np.zeros((13, 13)))
    for J, MT in zip(J6, inv6, strict=True):
        np.testing.assert_allclose(MT.T @ (d * np.eye(13) - J), np.eye(13), atol=1e-12)


def _damping_reference(itab, X, V_T, V, x):
    """[V]L⁻¹x as the kernel summed it before (issue 19): L⁻¹ interpolated entry by entry,
    out_i = V_i·Σ_c L⁻¹_ic x_c in column order from 0.0."""
    n_c, n_s = int(itab[inflow._H_NC]), int(itab[inflow._H_NS])
    nv = n_c * n_c + n_s * n_s
    off_vt = int(itab[inflow._H_OFF_VT])
    p0, p1, _, _, h00, h10, h01, h11 = inflow._hermite_interval(itab, X, nv,
                                                                int(itab[inflow._H_NLX]))
    out = np.zeros(n_c + n_s)
    for o, nb, q0 in ((0, n_c, 0), (n_c, n_s, n_c * n_c)):
        for i in range(nb):
            acc = 0.0
            for c in range(nb):
                q = q0 + i * nb + c
                li = (h00 * itab[p0 + q] + h10 * itab[p0 + nv + q] + h01 * itab[p1 + q]
                      + h11 * itab[p1 + nv + q])
                acc += li * x[o + c]
            out[o + i] = acc * (V_T if itab[off_vt + o + i] > 0.5 else V)
    return out


@pytest.mark.parametrize("n_h, p_max", [(3, 4), (4, 6), (1, 1)])
def test_the_damping_product_is_bit_identical_to_the_entrywise_sums(n_h, p_max):
    itab = inflow.build_inflow_table(inflow.make_inflow_model("peters_he", n_h, p_max))
    n_c, n_s = int(itab[inflow._H_NC]), int(itab[inflow._H_NS])
    rng = np.random.default_rng(n_c)
    for X in (0.0, 0.137, 0.5, 0.93, 1.0):
        x = rng.normal(0.0, 0.05, n_c + n_s)
        ref = _damping_reference(itab, X, 0.07, 0.13, x)
        # a work array for every entry (the rotor kernel's) and one too small (row by row)
        for work in (np.zeros((2 * n_c, n_c)), np.zeros((1, 1))):
            out = np.full(n_c + n_s, np.nan)
            inflow.inflow_damping(itab, X, 0.07, 0.13, x, out, work, np.zeros(n_c))
            assert out.tobytes() == ref.tobytes()
