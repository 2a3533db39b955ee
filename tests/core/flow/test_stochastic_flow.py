"""The stochastic-flow contract (eq. 126): diffusions against their formulas, the drift
delegation that keeps deterministic consumers working, and the constructors' validation."""

import numpy as np
import pytest

from pe_ros.core.flow.flow_models import AffineFlow, RankineFlow, Singularity
from pe_ros.core.flow.stochastic_flow import (
    AffineDiffusion,
    ConstantDiffusion,
    ExpressionDiffusion,
    StochasticFlow,
)

A138 = np.array([[0.2, 0.3], [-0.15, 0.1]])
DRIFT_138 = AffineFlow.about(A138, [15.0, 15.0])


def test_constant_diffusion_broadcasts_b_and_its_rate_is_b_bt() -> None:
    """Catches a matrix() that ignores leading axes or a rate computed as G'G (wrong for a
    non-square G: G G' is d x d, G'G is m x m)."""
    B = np.array([[0.25, 0.0, 0.1], [0.05, 0.2, 0.0]])          # d = 2, m = 3
    g = ConstantDiffusion(B)
    x = np.zeros((4, 5, 2))
    assert g.matrix(x, 0.0).shape == (4, 5, 2, 3)
    assert g.noise_dimension == 3 and g.dimension == 2 and g.is_constant
    np.testing.assert_allclose(g.covariance_rate(x, 0.0)[1, 2], B @ B.T, rtol=0, atol=1e-15)


def test_affine_diffusion_follows_its_documented_layout() -> None:
    """G(X)_ij = G0_ij + sum_k G1_ijk X_k, checked entry by entry with loops: catches an
    einsum contracting the wrong axis of G1 (G1_ikj instead of G1_ijk)."""
    rng = np.random.default_rng(3)
    G0 = rng.normal(size=(2, 3))
    G1 = rng.normal(size=(2, 3, 2))
    g = AffineDiffusion(G0, G1)
    X = rng.normal(size=(7, 2))
    out = g.matrix(X, 0.0)
    for n in range(7):
        for i in range(2):
            for j in range(3):
                expected = G0[i, j] + sum(G1[i, j, k] * X[n, k] for k in range(2))
                assert out[n, i, j] == pytest.approx(expected, abs=1e-14)
    assert not g.is_constant
    assert AffineDiffusion(G0, np.zeros((2, 3, 2))).is_constant


def test_expression_diffusion_matches_the_formula_and_reports_constancy() -> None:
    """Catches entries evaluated at the wrong coordinate (x for y) or a constant expression
    that does not broadcast over the points."""
    g = ExpressionDiffusion([["0.25", "0"], ["0.05*y", "0.1*x + t"]])
    X = np.array([[1.0, 2.0], [3.0, -4.0]])
    out = g.matrix(X, 0.5)
    expected = np.array([[[0.25, 0.0], [0.1, 0.6]], [[0.25, 0.0], [-0.2, 0.8]]])
    np.testing.assert_allclose(out, expected, atol=1e-15)
    assert not g.is_constant and not g.is_steady
    const = ExpressionDiffusion([["0.25", "0"], ["0", 0.25]])
    assert const.is_constant
    np.testing.assert_allclose(const.matrix(X, 0.0), np.broadcast_to(0.25 * np.eye(2),
                                                                     (2, 2, 2)))


def test_stochastic_flow_delegates_to_the_drift() -> None:
    """Every deterministic consumer must see the mean field F (eq. 130): catches a wrapper
    that changes velocity, Jacobian, bound or flags, or loses the drift's obstacles."""
    flow = StochasticFlow(DRIFT_138, ConstantDiffusion(0.25 * np.eye(2)))
    x = np.array([[12.0, 12.0], [3.0, 20.0]])
    np.testing.assert_array_equal(flow.velocity(x, 0.0), DRIFT_138.velocity(x, 0.0))
    np.testing.assert_array_equal(flow.jacobian(x, 0.0), DRIFT_138.jacobian(x, 0.0))
    assert flow.is_stochastic and not DRIFT_138.is_stochastic
    assert (flow.is_affine, flow.is_steady, flow.is_uniform) == (True, True, False)
    assert flow.speed_bound(None) == DRIFT_138.speed_bound(None)
    assert flow.drift is DRIFT_138 and flow.noise_dimension == 2
    assert "affine" in flow.name and "constant" in flow.name
    rankine = RankineFlow([0.0, 0.0], [Singularity((14.0, 13.0), 1.0,
                                                   ((0.0, -1.0), (1.0, 0.0)))])
    sr = StochasticFlow(rankine, ConstantDiffusion(np.eye(2)))
    assert not sr.is_affine and sr.obstacles == rankine.obstacles


@pytest.mark.parametrize(("build", "words"), [
    (lambda: ConstantDiffusion([0.25, 0.25]), "d x m"),
    (lambda: ConstantDiffusion(np.eye(4)), "2 or 3"),
    (lambda: ConstantDiffusion([[0.25, np.nan], [0.0, 0.25]]), "non-finite"),
    (lambda: ConstantDiffusion([[0.25, np.inf], [0.0, 0.25]]), "non-finite"),
    (lambda: AffineDiffusion(np.eye(2), np.zeros((2, 2))), "(d, m, d)"),
    (lambda: AffineDiffusion(np.eye(2), np.full((2, 2, 2), np.nan)), "G1 has a non-finite"),
    (lambda: ExpressionDiffusion([["0.25", "0"], ["0"]]), "same length"),
    (lambda: ExpressionDiffusion([["1/x", "0"], ["0", "1"]]), "not finite"),
    (lambda: ExpressionDiffusion("0.25"), "list of rows"),
    (lambda: StochasticFlow(DRIFT_138, ConstantDiffusion(np.eye(3))), "3 rows"),
])
def test_bad_diffusions_are_refused_with_a_message_naming_the_problem(build, words) -> None:
    """Catches a constructor that accepts a wrong shape or a NaN/inf entry (which would turn
    every sampled trajectory into NaN much later, far from the cause)."""
    with pytest.raises(ValueError, match=None) as info:
        build()
    assert words in str(info.value)
