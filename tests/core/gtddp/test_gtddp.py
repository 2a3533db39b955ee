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


def settled_after(J: np.ndarray, rtol: float) -> int:
    """The first number of updates after which every cost is within ``rtol`` of the last."""
    return next(k for k in range(J.size) if np.all(np.abs(J[k:] - J[-1]) <= rtol * abs(J[-1])))


def test_pendulum_cost_converges_in_four_iterations() -> None:
    """Section 7.4.1 (Fig. 41): "the cost converges in 4 iterations" (gamma = 0.8, u = v = 0).

    Measured: within 1 % after 3 updates, within 0.1 % after 4, 1e-4 after 5 (the solver's
    1e-6 stop after 10). Bugs caught (tried by mutating the kernels): a forward pass that
    steps short of Algorithm 2's ``gamma l_u`` (gamma applied twice: 0.1 % only after 6) or
    applies half the feedback ``L_u dx`` (30 iterations); wrong second-order terms (no
    ``V_xx`` in ``Q_xx``, no ``L_u'Q_uu L_u``) make this solve diverge.
    """
    r = pendulum_scenario().solve()
    assert r.status == "converged"
    J = r.cost_history
    assert settled_after(J, 1e-3) <= 4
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


#: multiplicative noise of the SGT-DDP reference: G(x) = [G_1 x, G_2 x] (n_w = 2, both
#: non-symmetric, so a transposed G'PG or a sum over only one column fails)
G_MULT = np.array([[[0.3, 0.5], [-0.2, 0.4]], [[0.0, -0.3], [0.25, 0.1]]])


class MultiplicativeNoiseLQGame(LinearQuadraticGame):
    """``dx = (A x + B u + C v) dt + sum_j G_j x dw_j`` with the cost of
    :class:`LinearQuadraticGame`; ``G(x)[:, j] = G_j x``, ``dG_ij/dx_k = (G_j)_ik``."""

    def __init__(self) -> None:
        super().__init__(A, B, C, Q, R_U, [[2.0]], Q_F)
        self.n_w = G_MULT.shape[0]

    def diffusion(self, x: Any, t: Any) -> np.ndarray:
        return np.einsum("jik,...k->...ij", G_MULT, np.asarray(x, dtype=float))

    def diffusion_jacobian(self, x: Any, t: Any) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        return np.broadcast_to(np.transpose(G_MULT, (1, 0, 2)), x.shape[:-1] + (2, 2, 2))


def stochastic_riccati_reference(noise: bool = True) -> Any:
    """``-dP/dt = A'P + PA + Q - P S P + sum_j G_j' P G_j``, ``P(t_f) = Q_f`` (solve_ivp)."""
    S = B @ np.linalg.inv(R_U) @ B.T - C @ C.T / 2.0

    def rhs(t: float, p: np.ndarray) -> np.ndarray:
        P = p.reshape(2, 2)
        d = A.T @ P + P @ A + Q - P @ S @ P
        if noise:
            d = d + sum(G.T @ P @ G for G in G_MULT)
        return -d.ravel()

    sol = solve_ivp(rhs, [T_F, 0.0], Q_F.ravel(), rtol=1e-12, atol=1e-12, dense_output=True)
    assert sol.success
    return sol


def test_sgtddp_reproduces_the_riccati_equation_of_multiplicative_noise() -> None:
    """SGT-DDP (Algorithm 3, eq. 198) on an LQ game with multiplicative noise, exact answer.

    For ``dx = (A x + B u + C v) dt + sum_j G_j x dw_j``, ``L = (x'Qx + u'R_u u - v'R_v v)/2``
    and ``phi = x'Q_f x / 2`` try ``V(x, t) = x'P(t)x / 2`` in the Isaacs (HJI) equation
    ``-V_t = min_u max_v [L + V_x'(A x + B u + C v)] + tr(V_xx G(x) G(x)') / 2``. The saddle
    is ``u = -R_u^-1 B'P x``, ``v = R_v^-1 C'P x``, and ``tr(P G(x) G(x)') = sum_j x'G_j'P G_j x``
    is quadratic in x, so the ansatz closes with no constant term:
    ``-dP/dt = A'P + PA + Q - P (B R_u^-1 B' - C R_v^-1 C') P + sum_j G_j' P G_j``,
    ``P(t_f) = Q_f``. The expansion of eq. (198) is exact here (``grad G^(j) = G_j``,
    ``Q_xx += G_j' V_xx G_j``, ``Q_x += (G_j x)' V_xx G_j``, ``V += tr(V_xx G G')/2``), so after
    one full step (gamma = 1): ``V_xx = P``, ``V = x'P x / 2`` and ``V_x = P x`` along the
    nominal, the gains are ``-R_u^-1 B'P`` and ``R_v^-1 C'P``, and the nominal is the mean
    ``dx/dt = (A - B R_u^-1 B'P + C R_v^-1 C'P) x`` (noise has zero mean, the loop is linear).

    Bugs caught: a missing, halved, transposed (``G P G'``) or first-column-only noise term
    in ``Q_xx`` (the noise moves P by 0.72, asserted), a wrong ``Q_x`` noise term (V_x), a
    missing trace term (V(0) by 0.30), and - by the error ratio between N = 50 and 100, 16.8
    measured, 2 for Euler - a backward sweep of lower order. Measured max |V_xx - P|:
    1.0e-6 (N = 50), 6.0e-8 (N = 100); |V(0) - x0'P(0)x0/2| 3e-9 at N = 100.
    """
    game = MultiplicativeNoiseLQGame()
    ref, det = stochastic_riccati_reference(), stochastic_riccati_reference(noise=False)
    x0 = np.array([1.0, -0.5])
    mean = solve_ivp(
        lambda t, x: (A - (B @ B.T / 0.5 - C @ C.T / 2.0) @ ref.sol(t).reshape(2, 2)) @ x,
        [0.0, T_F], x0, rtol=1e-12, atol=1e-12, dense_output=True)
    errors, mean_errors = [], []
    for n_steps in (50, 100):
        s = GTDDPSettings(n_steps=n_steps, max_iterations=1, gamma=1.0)
        r = solve_sgtddp(game, x0, 0.0, T_F, settings=s)
        assert r.success
        P = np.array([ref.sol(t).reshape(2, 2) for t in r.t])
        P_det = np.array([det.sol(t).reshape(2, 2) for t in r.t])
        assert np.max(np.abs(P - P_det)) > 0.5            # the noise term matters
        errors.append(np.max(np.abs(r.V_xx - P)))
        np.testing.assert_allclose(r.L_u[:, 0], -(P @ B)[:, :, 0] / 0.5, atol=1e-5)
        np.testing.assert_allclose(r.L_v[:, 0], (P @ C)[:, :, 0] / 2.0, atol=1e-5)
        np.testing.assert_allclose(r.V_x, np.einsum("kij,kj->ki", P, r.x), atol=1e-6)
        value = 0.5 * x0 @ P[0] @ x0
        assert value - r.cost_history[-1] > 0.2            # the trace term is in V
        assert r.V[0] == pytest.approx(value, abs=1e-6)
        # controls are first-order holds: the nominal is second-order accurate
        mean_errors.append(np.max(np.abs(r.x - mean.sol(r.t).T)))
    assert errors[1] < 2e-7
    assert errors[0] / errors[1] > 10.0   # RK4: fourth order in dt, not Euler
    assert mean_errors[1] < 1e-4 and mean_errors[0] / mean_errors[1] > 3.5


def test_sgtddp_requires_noise() -> None:
    with pytest.raises(ValueError):
        solve_sgtddp(InvertedPendulumGame(), [np.pi, 0.0], 0.0, 1.0)


def test_settings_validation() -> None:
    with pytest.raises(ValueError):
        GTDDPSettings(gamma=0.0)
    with pytest.raises(ValueError):
        GTDDPSettings(forward="euler")
