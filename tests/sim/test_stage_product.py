"""The Rosenbrock-W stage product of integrators.py: blocked sums with the bits of the plain
row sums (issue 19: the loop got faster, the records must not move)."""

import numpy as np
import pytest

from hexfdi.sim import integrators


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
