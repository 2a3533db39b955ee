"""The differential-game contract: numerical derivatives against analytic ones."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from pe_ros.core.gtddp.differential_game import (
    DifferentialGame,
    numerical_hessian,
    numerical_jacobian,
)
from pe_ros.core.gtddp.game_problems import InvertedPendulumGame, LinearQuadraticGame, ScalarGame


class NumericalOnly(DifferentialGame):
    """Delegates the required methods only, so every derivative is the numerical default."""

    def __init__(self, inner: DifferentialGame, method: str) -> None:
        self.inner = inner
        self.n_x, self.n_u, self.n_v, self.n_w = inner.n_x, inner.n_u, inner.n_v, inner.n_w
        self.derivative_method = method  # type: ignore[misc]

    def dynamics(self, x: Any, u: Any, v: Any, t: Any) -> Any:
        return self.inner.dynamics(x, u, v, t)

    def running_cost(self, x: Any, u: Any, v: Any, t: Any) -> Any:
        return self.inner.running_cost(x, u, v, t)

    def terminal_cost(self, x: Any, t: Any) -> Any:
        return self.inner.terminal_cost(x, t)

    def diffusion(self, x: Any, t: Any) -> Any:
        return self.inner.diffusion(x, t)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240607)


def _games() -> list[DifferentialGame]:
    A = [[0.0, 1.0], [-2.0, -0.3]]
    return [
        InvertedPendulumGame(sigma=1.5, alpha=0.7),
        ScalarGame(b=0.4),
        LinearQuadraticGame(A, [[0.0], [1.0]], [[0.2], [0.5]], np.diag([1.0, 2.0]), [[0.5]],
                            [[3.0]], np.eye(2)),
    ]  # fmt: skip


@pytest.mark.parametrize("method,tol", [("complex_step", 1e-8), ("central", 1e-6)])
@pytest.mark.parametrize("game", _games(), ids=["pendulum", "scalar", "lq"])
def test_numerical_derivatives_match_analytic(
    game: DifferentialGame, method: str, tol: float, rng: np.random.Generator
) -> None:
    num = NumericalOnly(game, method)
    x = rng.normal(size=(7, game.n_x))
    u = rng.normal(size=(7, game.n_u))
    v = rng.normal(size=(7, game.n_v))
    t = rng.uniform(0, 1, size=7)
    analytic, numeric = game.dynamics_jacobians(x, u, v, t), num.dynamics_jacobians(x, u, v, t)
    pairs = zip(analytic, numeric, strict=True)
    for a, b in pairs:
        np.testing.assert_allclose(b, a, atol=tol, rtol=tol)
    da, db = game.running_cost_derivatives(x, u, v, t), num.running_cost_derivatives(x, u, v, t)
    for name in ("L", "L_x", "L_u", "L_v", "L_xx", "L_uu", "L_vv", "L_ux", "L_vx", "L_uv"):
        np.testing.assert_allclose(getattr(db, name), getattr(da, name), atol=tol, err_msg=name)
    for a, b in zip(game.terminal_cost_derivatives(x[0], 1.0),
                    num.terminal_cost_derivatives(x[0], 1.0), strict=True):  # fmt: skip
        np.testing.assert_allclose(b, a, atol=tol * 10)
    np.testing.assert_allclose(
        num.diffusion_jacobian(x, t), game.diffusion_jacobian(x, t), atol=tol
    )


@pytest.mark.parametrize("method", ["complex_step", "central"])
def test_numerical_jacobian_and_hessian_of_known_function(method: str) -> None:
    def f(z: Any) -> Any:
        return np.sin(z[..., 0]) * np.exp(z[..., 1]) + z[..., 0] ** 3

    z = np.array([[0.3, -0.2], [1.1, 0.4]])
    g = numerical_jacobian(f, z, method=method)
    expected_g = np.stack(
        [np.cos(z[:, 0]) * np.exp(z[:, 1]) + 3 * z[:, 0] ** 2, np.sin(z[:, 0]) * np.exp(z[:, 1])],
        axis=-1,
    )
    np.testing.assert_allclose(g, expected_g, rtol=1e-9)
    h = numerical_hessian(f, z, method=method)
    s, c, e = np.sin(z[:, 0]), np.cos(z[:, 0]), np.exp(z[:, 1])
    expected_h = np.array([[[-si * ei + 6 * zi, ci * ei], [ci * ei, si * ei]]
                           for si, ci, ei, zi in zip(s, c, e, z[:, 0], strict=True)])  # fmt: skip
    np.testing.assert_allclose(h, expected_h, rtol=1e-6, atol=1e-8)


def test_unknown_derivative_method_is_rejected() -> None:
    with pytest.raises(ValueError, match="unknown derivative method"):
        numerical_jacobian(lambda z: z, np.zeros(2), method="forward")
