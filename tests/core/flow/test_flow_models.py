"""Flow models against their formulas (eqs. 98, 104-105, 123-124) and their Jacobians
against independent central differences."""

import numpy as np
import pytest

from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import (
    AffineFlow,
    FrozenPointFlow,
    HurricaneFlow,
    RankineFlow,
    Singularity,
    UniformFlow,
    UniformTimeVaryingFlow,
    build_flow,
)

RANKINE_45 = RankineFlow([0.2, -0.3], [  # section 4.5
    Singularity((18.0, 18.0), 3.0, ((0.0, 3.0), (-1.5, 0.0))),
    Singularity((12.0, 19.0), 2.0, ((4.0, 2.0), (0.0, -2.0))),
    Singularity((14.0, 12.0), 3.0, ((2.0, 1.0), (-2.0, 2.0))),
])
HURRICANE = HurricaneFlow([[0.2, 0.3, 0], [-0.15, 0.1, 0], [0, 0, 0]], [55, 40, 0], 128)


def fd_jacobian(flow, x, t=0.0, h=1e-6):
    d = x.shape[-1]
    cols = []
    for j in range(d):
        e = np.zeros(d)
        e[j] = h
        cols.append((flow.velocity(x + e, t) - flow.velocity(x - e, t)) / (2 * h))
    return np.stack(cols, axis=-1)


def test_chapter2_wind_and_its_exact_integral() -> None:
    f = UniformTimeVaryingFlow(["-0.2 - 0.2*cos(t)", "0.3"])
    np.testing.assert_allclose(f.velocity(np.zeros((3, 2)), 0.0), [[-0.4, 0.3]] * 3)
    t0, t1 = 0.7, 9.3
    exact = [-0.2 * (t1 - t0) - 0.2 * (np.sin(t1) - np.sin(t0)), 0.3 * (t1 - t0)]
    np.testing.assert_allclose(f.displacement(t0, t1), exact, rtol=0, atol=1e-13)
    assert f.speed_bound() == pytest.approx(0.5, abs=1e-6)


def test_non_smooth_expression_uses_adaptive_quadrature() -> None:
    f = UniformTimeVaryingFlow(["abs(t - 1)", "0"])
    assert f.displacement(0.0, 3.0)[0] == pytest.approx(0.5 + 2.0, abs=1e-10)


def test_affine_about_center_eq98() -> None:
    A = np.array([[0.2, 0.3], [-0.15, 0.1]])
    f = AffineFlow.about(A, [15, 15])
    x = np.array([[0.0, 0.0], [15.0, 15.0], [20.0, 3.0]])
    np.testing.assert_allclose(f.velocity(x, 0.0), (x - 15.0) @ A.T)
    np.testing.assert_allclose(f.jacobian(x, 0.0), np.broadcast_to(A, (3, 2, 2)))
    box = Box((0.0, 0.0), (25.0, 25.0))
    grid = np.stack(np.meshgrid(np.linspace(0, 25, 101), np.linspace(0, 25, 101)), -1)
    sampled = np.linalg.norm(f.velocity(grid.reshape(-1, 2), 0.0), axis=-1).max()
    assert f.speed_bound(box) == pytest.approx(sampled, rel=1e-12)


def test_rankine_formula_inside_and_outside() -> None:
    x = np.array([[18.5, 18.0], [5.0, 5.0], [14.0, 12.0]])
    expected = []
    for p in x:
        w = np.array([0.2, -0.3])
        for c, r, A in zip(RANKINE_45.centers, RANKINE_45.radii, RANKINE_45.As):
            d = p - c
            w = w + A @ d / max(r**2, d @ d)
        expected.append(w)
    np.testing.assert_allclose(RANKINE_45.velocity(x, 0.0), expected, atol=1e-14)


def test_rankine_jacobian_and_bound() -> None:
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 25, size=(200, 2))
    # keep away from the non-differentiable circles |X - X_s| = r_s
    d = np.linalg.norm(x[:, None, :] - RANKINE_45.centers, axis=-1)
    x = x[np.all(np.abs(d - RANKINE_45.radii) > 1e-3, axis=1)]
    np.testing.assert_allclose(RANKINE_45.jacobian(x, 0.0), fd_jacobian(RANKINE_45, x),
                               atol=1e-7)
    grid = rng.uniform(0, 25, size=(20000, 2))
    assert np.linalg.norm(RANKINE_45.velocity(grid, 0.0), axis=-1).max() <= \
        RANKINE_45.speed_bound()


def test_hurricane_formula_and_jacobian() -> None:
    rng = np.random.default_rng(2)
    x = rng.uniform([0, 0, 1], [128, 128, 128], size=(100, 3))
    A = HURRICANE.A
    expected = np.sqrt(x[:, 2:] / 128) * ((x - [55, 40, 0]) @ A.T)
    np.testing.assert_allclose(HURRICANE.velocity(x, 0.0), expected)
    assert np.all(HURRICANE.velocity(x, 0.0)[:, 2] == 0.0)
    np.testing.assert_allclose(HURRICANE.jacobian(x, 0.0), fd_jacobian(HURRICANE, x),
                               atol=1e-6)
    box = Box((0.0,) * 3, (128.0,) * 3)
    assert np.linalg.norm(HURRICANE.velocity(x, 0.0), axis=-1).max() <= HURRICANE.speed_bound(box)


def test_frozen_point_flow_is_uniform_in_space() -> None:
    f = FrozenPointFlow(RANKINE_45, [13.0, 13.0])
    w = RANKINE_45.velocity(np.array([13.0, 13.0]), 0.0)
    np.testing.assert_allclose(f.velocity(np.zeros((4, 2)), 3.0), [w] * 4)
    np.testing.assert_allclose(f.displacement(1.0, 3.0), 2.0 * w)


def test_build_flow_names_missing_parameters() -> None:
    with pytest.raises(KeyError):
        build_flow("affine", {})
    with pytest.raises(ValueError, match="unknown flow model"):
        build_flow("tornado", {})
    assert isinstance(build_flow("uniform", {"velocity": [1, 0]}), UniformFlow)


def test_rankine_center_of_the_wrong_length_is_refused() -> None:
    # a 1-entry center used to broadcast silently to (c, c)
    with pytest.raises(ValueError, match="center must be 2 numbers"):
        build_flow("rankine", {"singularities": [
            {"center": [5.0], "radius": 1.0, "A": [[0.0, 1.0], [-1.0, 0.0]]}]})
