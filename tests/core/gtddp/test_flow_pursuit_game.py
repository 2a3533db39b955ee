"""The game of section 7.4.3 against an independent transcription of the text.

The reference below writes the paper's flow ``w_1 = 0.1 sin(t) x - 0.2 y``,
``w_2 = -0.1 x + 0.4 cos(t) y`` in closed form and takes every derivative from the
numerical defaults of :class:`DifferentialGame` (complex step, central differences). Until
the "one house" redesign it was the shipped ``PursuitEvasionFlowGame`` beside
:class:`FlowFieldPursuitGame`; the two were first compared here (dynamics and Jacobians to
rounding, second derivatives to ~1e-11, whole solves to ~1e-14), then the shipped class
became a specialisation of the flow-field game. Both the specialisation (compiled drift)
and the flow-field game with a hand-written :class:`ExpressionFlow` must stay the same game.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
import pytest

from pe_ros.core.flow.expression_flow import ExpressionFlow
from pe_ros.core.gtddp.differential_game import DifferentialGame, FloatArray
from pe_ros.core.gtddp.flow_pursuit_game import FlowFieldPursuitGame, PursuitEvasionFlowGame
from pe_ros.core.gtddp.game_problems import PAPER_FLOW, pursuit_evasion_scenario
from pe_ros.core.gtddp.gtddp import GTDDPResult, solve_gtddp

PAPER_FIELD = ("0.1*sin(t)*x - 0.2*y", "-0.1*x + 0.4*cos(t)*y")
NO_FLOW = ("0*x", "0*y")
#: a few units in the last place of O(1) values: what "the same arithmetic" may differ by
ROUNDING = 8 * np.finfo(float).eps
#: accuracy of the reference's second derivatives (fourth-order central differences of the
#: complex-step gradient, pe_ros.core.gtddp.differential_game: "error about 1e-10")
SECOND_DERIVATIVES = 1e-10
#: tolerance of the regression pin (tests/regression/solve_outputs.py)
PIN = 1e-12


class ClosedFormGame(DifferentialGame):
    """Section 7.4.3 as printed: ``x = [x_P, y_P, x_E, y_E]``, headings ``u``, ``v``,
    ``L = (P - E) . (dP/dt - dE/dt)``, ``phi = 0``; derivatives numerical."""

    n_x, n_u, n_v = 4, 1, 1

    def __init__(self, c: tuple[float, ...], v_P: float = 1.0, v_E: float = 0.8) -> None:
        self.c, self.v_P, self.v_E = c, v_P, v_E

    def _w(self, px: Any, py: Any, t: Any) -> tuple[Any, Any]:
        c1, c2, c3, c4 = self.c
        return c1 * np.sin(t) * px + c2 * py, c3 * px + c4 * np.cos(t) * py

    def dynamics(self, x: Any, u: Any, v: Any, t: Any) -> FloatArray:
        x, u, v = np.asarray(x), np.asarray(u)[..., 0], np.asarray(v)[..., 0]
        w1p, w2p = self._w(x[..., 0], x[..., 1], t)
        w1e, w2e = self._w(x[..., 2], x[..., 3], t)
        return np.stack(np.broadcast_arrays(
            self.v_P * np.cos(u) + w1p, self.v_P * np.sin(u) + w2p,
            self.v_E * np.cos(v) + w1e, self.v_E * np.sin(v) + w2e), axis=-1)

    def running_cost(self, x: Any, u: Any, v: Any, t: Any) -> FloatArray:
        x = np.asarray(x)
        f = self.dynamics(x, u, v, t)
        return (x[..., 0] - x[..., 2]) * (f[..., 0] - f[..., 2]) + (x[..., 1] - x[..., 3]) * (
            f[..., 1] - f[..., 3])

    def terminal_cost(self, x: Any, t: Any) -> FloatArray:
        return np.zeros(np.asarray(x).shape[:-1])


@pytest.fixture(params=[False, True], ids=["no_flow", "paper_flow"])
def with_flow(request: pytest.FixtureRequest) -> bool:
    return bool(request.param)


@pytest.fixture(params=["specialisation", "expression_flow"])
def game(request: pytest.FixtureRequest, with_flow: bool) -> FlowFieldPursuitGame:
    if request.param == "specialisation":
        return PursuitEvasionFlowGame(flow_coefficients=PAPER_FLOW if with_flow else (0,) * 4)
    return FlowFieldPursuitGame(ExpressionFlow(PAPER_FIELD if with_flow else NO_FLOW),
                                pursuer_speed=1.0, evader_speed=0.8)


def _reference(with_flow: bool) -> ClosedFormGame:
    return ClosedFormGame(PAPER_FLOW if with_flow else (0.0,) * 4)


@cache
def _reference_solve(with_flow: bool) -> GTDDPResult:
    sc = pursuit_evasion_scenario(with_flow=with_flow)
    return solve_gtddp(_reference(with_flow), sc.x0, sc.t0, sc.t_f, u_init=sc.u_init,
                       v_init=sc.v_init, settings=sc.settings)


def _samples(n: int = 64) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(743)
    return (rng.uniform(-3, 3, (n, 4)), rng.uniform(-4, 4, (n, 1)), rng.uniform(-4, 4, (n, 1)),
            rng.uniform(0, 10, n))


def test_dynamics_agree(game: FlowFieldPursuitGame, with_flow: bool) -> None:
    ref = _reference(with_flow)
    x, u, v, t = _samples()
    np.testing.assert_allclose(game.dynamics(x, u, v, t), ref.dynamics(x, u, v, t),
                               rtol=0, atol=ROUNDING)
    jit = game.jit_dynamics()
    assert (jit is not None) == isinstance(game, PursuitEvasionFlowGame)
    out = np.empty(4)
    for k in range(x.shape[0]):          # one state: the solver's rollouts (compiled / Python)
        expected = ref.dynamics(x[k], u[k], v[k], t[k])
        np.testing.assert_allclose(game.dynamics(x[k], u[k], v[k], t[k]), expected,
                                   rtol=0, atol=ROUNDING)
        if jit is not None:
            jit[0](x[k], u[k], v[k], t[k], jit[1], out)
            np.testing.assert_allclose(out, expected, rtol=0, atol=ROUNDING)


def test_dynamics_jacobians_agree(game: FlowFieldPursuitGame, with_flow: bool) -> None:
    # the reference's complex step is exact to rounding
    x, u, v, t = _samples()
    for got, ref in zip(game.dynamics_jacobians(x, u, v, t),
                        _reference(with_flow).dynamics_jacobians(x, u, v, t)):
        np.testing.assert_allclose(got, ref, rtol=0, atol=ROUNDING)


def test_cost_derivatives_agree(game: FlowFieldPursuitGame, with_flow: bool) -> None:
    reference = _reference(with_flow)
    x, u, v, t = _samples()
    got, ref = game.running_cost_derivatives(x, u, v, t), reference.running_cost_derivatives(
        x, u, v, t)
    scale = np.max(np.abs(ref.L))                # |L| reaches ~30 on these samples
    np.testing.assert_allclose(game.running_cost(x, u, v, t),
                               reference.running_cost(x, u, v, t), rtol=0, atol=ROUNDING * scale)
    for name in ("L", "L_x", "L_u", "L_v"):
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), rtol=0,
                                   atol=ROUNDING * scale, err_msg=name)
    for name in ("L_xx", "L_uu", "L_vv", "L_ux", "L_vx", "L_uv"):
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), rtol=0,
                                   atol=SECOND_DERIVATIVES, err_msg=name)
    for a, b in zip(game.terminal_cost_derivatives(x, t),
                    reference.terminal_cost_derivatives(x, t)):
        np.testing.assert_array_equal(a, b)


def test_gtddp_solves_agree(game: FlowFieldPursuitGame, with_flow: bool) -> None:
    # The whole solve of section 7.4.3 (500 steps, the scenario's settings); the reference
    # rolls out in Python with numerical derivatives
    sc = pursuit_evasion_scenario(with_flow=with_flow)
    ref = _reference_solve(with_flow)
    got = solve_gtddp(game, sc.x0, sc.t0, sc.t_f, u_init=sc.u_init, v_init=sc.v_init,
                      settings=sc.settings)
    assert ref.status == "converged"
    assert (got.status, got.iterations) == (ref.status, ref.iterations)
    for name in ("cost_history", "x", "u", "v"):     # what the regression pin compares
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), rtol=PIN, atol=0,
                                   err_msg=name)
    for name in ("V", "V_x"):
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), rtol=0,
                                   atol=ROUNDING, err_msg=name)
    # the gains see the reference's second derivatives
    for name in ("L_u", "L_v", "V_xx"):
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), rtol=0,
                                   atol=SECOND_DERIVATIVES, err_msg=name)


def test_scenario_plays_the_specialisation() -> None:
    for with_flow in (False, True):
        g = pursuit_evasion_scenario(with_flow=with_flow).game
        assert isinstance(g, PursuitEvasionFlowGame)
        assert g.flow_coefficients == (PAPER_FLOW if with_flow else (0.0,) * 4)
