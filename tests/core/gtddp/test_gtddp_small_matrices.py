"""The 1 x 1 shortcuts of the GT-DDP linearisation against LAPACK (numpy.linalg)."""

from __future__ import annotations

import numpy as np
import pytest

from pe_ros.core.gtddp.gtddp import _eigvalsh, _inv


@pytest.mark.parametrize("k", [1, 2, 3])
def test_inverse_and_eigenvalues_match_lapack(k: int) -> None:
    """Catches a shortcut that is not LAPACK's answer: a reciprocal taken for k > 1, a wrong
    shape, or a 1 x 1 result that differs in the last bit (which would move the regression
    pins of every game with scalar controls)."""
    rng = np.random.default_rng(17)
    A = rng.normal(size=(257, k, k)) * 10.0 ** rng.uniform(-8, 8, size=(257, 1, 1))
    S = A + np.swapaxes(A, 1, 2)
    np.testing.assert_array_equal(_inv(A), np.linalg.inv(A))
    np.testing.assert_array_equal(_eigvalsh(S), np.linalg.eigvalsh(S))
