"""GT-DDP / SGT-DDP solver: analytic Riccati reference, saddle-point detection, mechanics."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pe_ros.core.gtddp.differential_game import DifferentialGame
from pe_ros.core.gtddp.game_problems import (
    InvertedPendulumGame,
    LinearQuadraticGame,
    pendulum_scenario,
)
from pe_ros.core.gtddp.gtddp import GTDDPSettings, solve_gtddp, warm_start
from pe_ros.core.gtddp.sgtddp import solve_sgtddp

A = np.array([[0.0, 1.0], [-1.0, -0.2]])
B = np.array([[0.0], [1.0]])
C = np.array([[0.5], [0.3]])
Q = np.diag([1.0, 0.5])
R_U = np.array([[0.5]])
Q_F = np.diag([2.0, 1.0])
T_F = 2.0


def riccati_reference(R_v: np.ndarray) -> Any:
    """Dense solution of -dP/dt = A'P + PA + Q - P (B Ru^-1 B' - C Rv^-1 C') P, P(t_f) = Q_f."""
    S = B @ np.linalg.inv(R_U) @ B.T - C @ np.linalg.inv(R_v) @ C.T

    def rhs(t: float, p: np.ndarray) -> np.ndarray:
        P = p.reshape(2, 2)
        return -(A.T @ P + P @ A + Q - P @ S @ P).ravel()

    sol = solve_ivp(rhs, [T_F, 0.0], Q_F.ravel(), rtol=1e-12, atol=1e-12, dense_output=True)
    assert sol.success
    return sol


@pytest.fixture
def lq_game() -> LinearQuadraticGame:
    return LinearQuadraticGame(A, B, C, Q, R_U, [[2.0]], Q_F)


@pytest.mark.parametrize("forward", ["nonlinear", "linearized"])
def test_lq_game_reproduces_riccati_after_one_iteration(lq_game: LinearQuadraticGame,
                                                        forward: str) -> None:  # fmt: skip
    x0 = np.array([1.0, -0.5])
    ref = riccati_reference(np.array([[2.0]]))
    errors = []
    for n_steps in (50, 100):
        s = GTDDPSettings(n_steps=n_steps, max_iterations=1, gamma=1.0, forward=forward)
        r = solve_gtddp(lq_game, x0, 0.0, T_F, settings=s)
        P = np.array([ref.sol(t).reshape(2, 2) for t in r.t])
        errors.append(np.max(np.abs(r.V_xx - P)))
        # feedback gains of the saddle point: L_u = -Ru^-1 B'P, L_v = +Rv^-1 C'P
        np.testing.assert_allclose(r.L_u[:, 0], -(P @ B)[:, :, 0] / 0.5, atol=1e-5)
        np.testing.assert_allclose(r.L_v[:, 0], (P @ C)[:, :, 0] / 2.0, atol=1e-5)
        # after one full step the nominal is the saddle: cost = x0'P(0)x0/2
        assert r.cost_history[1] == pytest.approx(0.5 * x0 @ P[0] @ x0, rel=1e-6)
        assert r.V[0] == pytest.approx(r.cost_history[1], rel=1e-6)
    assert errors[1] < 1e-6
    assert errors[0] / errors[1] > 10.0  # RK4: fourth order in dt, not Euler


def test_scalar_riccati_escape_gives_no_saddle_point() -> None:
    # dx = (u + v) dt, L = (u^2 - R_v v^2)/2, phi = x^2/2: P(t) = 1/(1 - k (t_f - t)),
    # k = 1/R_v - 1; a saddle point exists on [0, 1] iff k < 1, i.e. R_v > 1/2.
    def game(R_v: float) -> LinearQuadraticGame:
        return LinearQuadraticGame([[0.0]], [[1.0]], [[1.0]], [[0.0]], [[1.0]], [[R_v]], [[1.0]])

    s = GTDDPSettings(n_steps=200, max_iterations=3, gamma=1.0)
    ok = solve_gtddp(game(0.6), [1.0], 0.0, 1.0, settings=s)
    assert ok.success
    k = 1 / 0.6 - 1
    assert ok.V_xx[0, 0, 0] == pytest.approx(1.0 / (1.0 - k), rel=1e-6)
    assert ok.cost == pytest.approx(0.5 / (1.0 - k), rel=1e-6)
    bad = solve_gtddp(game(0.4), [1.0], 0.0, 1.0, settings=s)
    assert bad.status == "no_saddle_point"
    assert not bad.success and np.isnan(bad.cost)
    escape = 1.0 - 1.0 / (1 / 0.4 - 1)  # t where the Riccati solution passes through infinity
    assert "conjugate point" in bad.message
    t_reported = float(bad.message.split("t = ")[1].split(":")[0])
    assert t_reported == pytest.approx(escape, abs=0.05)


def test_two_dimensional_game_with_small_R_v_has_no_saddle_point() -> None:
    game = LinearQuadraticGame(A, B, C, Q, R_U, [[0.05]], Q_F)
    r = solve_gtddp(game, [1.0, 0.0], 0.0, T_F, settings=GTDDPSettings(n_steps=200))
    assert r.status == "no_saddle_point"


def test_wrong_curvature_of_maximiser_cost_is_no_saddle_point() -> None:
    game = InvertedPendulumGame(R_v=-0.2)  # L_vv > 0: v would not be a maximiser
    r = solve_gtddp(game, [np.pi, 0.0], 0.0, 0.5, settings=GTDDPSettings(n_steps=100))
    assert r.status == "no_saddle_point"
    assert "eq. 167" in r.message


def test_pendulum_cost_converges_in_a_few_iterations() -> None:
    # Paper (Fig. 41): "the cost converges in 4 iterations" with gamma = 0.8 from u = v = 0.
    r = pendulum_scenario().solve()
    assert r.status == "converged"
    J = r.cost_history
    settled = next(k for k in range(1, J.size) if abs(J[k] - J[-1]) <= 1e-2 * abs(J[-1]))
    assert settled <= 8
    assert J[1] < J[0] and J[-1] < J[1]
    changes = np.abs(np.diff(J))
    assert np.all(changes[3:] <= changes[2:-1] * 1.0001)  # settles monotonically
    assert np.linalg.norm(r.x[-1]) < 0.3  # pendulum ends near upright [0, 0]


def test_linearized_forward_pass_reaches_the_same_saddle() -> None:
    sc = pendulum_scenario(n_steps=200)
    a = sc.solve()
    b = sc.solve(forward="linearized")
    assert a.status == b.status == "converged"
    assert b.cost == pytest.approx(a.cost, rel=1e-6)
    np.testing.assert_allclose(b.u, a.u, atol=1e-3 * np.max(np.abs(a.u)))


def test_python_rollout_matches_compiled_rollout() -> None:
    sc = pendulum_scenario(n_steps=60, max_iterations=3)
    a = sc.solve()
    b = sc.solve(use_jit=False)
    np.testing.assert_allclose(b.cost_history, a.cost_history, rtol=1e-12)
    np.testing.assert_allclose(b.x, a.x, atol=1e-12)


def test_minimiser_only_ddp_baseline_is_cheaper_than_game() -> None:
    sc = pendulum_scenario(n_steps=200)
    game = sc.solve()
    ddp = solve_gtddp(InvertedPendulumGame(with_disturbance=False), sc.x0, 0.0, sc.t_f,
                      u_init=[0.0], settings=sc.settings)  # fmt: skip
    assert ddp.status == "converged" and ddp.v.shape == (201, 0)
    assert ddp.cost < game.cost  # the maximiser can only raise the cost


def test_policy_and_warm_start_for_receding_horizon() -> None:
    sc = pendulum_scenario(n_steps=100)
    r = sc.solve()
    u, v = r.policy(0.25, r.x[50])
    np.testing.assert_allclose(u, r.u[50], atol=1e-12)
    u2, _ = r.policy(0.25, r.x[50] + np.array([0.1, 0.0]))
    np.testing.assert_allclose(u2 - u, 0.1 * r.L_u[50, :, 0], atol=1e-12)
    uw, vw = warm_start(r, 0.1, 0.6, 100)
    assert uw.shape == (101, 1) and vw.shape == (101, 1)
    np.testing.assert_allclose(uw[0], r.u[20], atol=1e-9)
    np.testing.assert_allclose(uw[-1], r.u[-1])  # held past the old horizon
    # shrinking horizon: by the principle of optimality the tail is already the saddle
    uw, vw = warm_start(r, 0.1, 0.5, 80)
    s = replace(sc.settings, n_steps=80)
    nxt = solve_gtddp(sc.game, r.x[20], 0.1, 0.5, u_init=uw, v_init=vw, settings=s)
    assert nxt.status == "converged" and nxt.iterations <= 3 < r.iterations
    np.testing.assert_allclose(nxt.u, r.u[20:], atol=1e-3 * np.max(np.abs(r.u)))


class _Explosive(DifferentialGame):
    n_x, n_u, n_v = 1, 1, 1

    def dynamics(self, x: Any, u: Any, v: Any, t: Any) -> Any:
        return np.asarray(x) ** 2 + np.asarray(u) + np.asarray(v)

    def running_cost(self, x: Any, u: Any, v: Any, t: Any) -> Any:
        return np.asarray(u)[..., 0] ** 2 - 10 * np.asarray(v)[..., 0] ** 2

    def terminal_cost(self, x: Any, t: Any) -> Any:
        return np.asarray(x)[..., 0] ** 2


def test_finite_escape_of_the_state_is_reported_as_diverged() -> None:
    r = solve_gtddp(_Explosive(), [10.0], 0.0, 1.0, settings=GTDDPSettings(n_steps=100))
    assert r.status == "diverged"
    assert not r.success


def test_sgtddp_requires_noise_and_state_dependent_noise_changes_gains() -> None:
    with pytest.raises(ValueError):
        solve_sgtddp(InvertedPendulumGame(), [np.pi, 0.0], 0.0, 1.0)
    game = InvertedPendulumGame(alpha=4.0, disturbance_sign=1.0, R_v=1.0)
    s = GTDDPSettings(n_steps=200)
    sto = solve_sgtddp(game, [np.pi, 0.0], 0.0, 1.0, settings=s)
    det = solve_gtddp(game, [np.pi, 0.0], 0.0, 1.0, settings=GTDDPSettings(n_steps=200,
                                                                            stochastic=False))
    assert sto.status == det.status == "converged"
    # eq. (198): grad G^T V_xx grad G raises V_xx, so the feedback on theta is different
    assert not np.allclose(sto.L_u[:, 0, 0], det.L_u[:, 0, 0], rtol=1e-2)
    assert sto.V_xx[0, 0, 0] > det.V_xx[0, 0, 0]


def test_settings_validation() -> None:
    with pytest.raises(ValueError):
        GTDDPSettings(gamma=0.0)
    with pytest.raises(ValueError):
        GTDDPSettings(forward="euler")
