"""Section 7.4.3 written twice must be one game.

:class:`PursuitEvasionFlowGame` (the paper's flow in closed form, numerical derivatives of
the :class:`DifferentialGame` defaults, compiled drift) against :class:`FlowFieldPursuitGame`
(any :class:`FlowField`, analytic derivatives, eq. 153) with an :class:`ExpressionFlow` of
the same field ``w_1 = 0.1 sin(t) x - 0.2 y``, ``w_2 = -0.1 x + 0.4 cos(t) y``.
"""

from __future__ import annotations

import numpy as np
import pytest

from pe_ros.core.flow.expression_flow import ExpressionFlow
from pe_ros.core.gtddp.flow_pursuit_game import FlowFieldPursuitGame
from pe_ros.core.gtddp.game_problems import (
    PAPER_FLOW, PursuitEvasionFlowGame, pursuit_evasion_scenario,
)
from pe_ros.core.gtddp.gtddp import solve_gtddp

PAPER_FIELD = ("0.1*sin(t)*x - 0.2*y", "-0.1*x + 0.4*cos(t)*y")
NO_FLOW = ("0*x", "0*y")
#: a few units in the last place of O(1) values: what "the same arithmetic" may differ by
ROUNDING = 8 * np.finfo(float).eps
#: accuracy of the reference's second derivatives (fourth-order central differences of the
#: complex-step gradient, pe_ros.core.gtddp.differential_game: "error about 1e-10")
SECOND_DERIVATIVES = 1e-10
#: tolerance of the regression pin (tests/regression/solve_outputs.py)
PIN = 1e-12


@pytest.fixture(params=[False, True], ids=["no_flow", "paper_flow"])
def with_flow(request: pytest.FixtureRequest) -> bool:
    return bool(request.param)


def _games(with_flow: bool) -> tuple[PursuitEvasionFlowGame, FlowFieldPursuitGame]:
    paper = PursuitEvasionFlowGame(flow_coefficients=PAPER_FLOW if with_flow else (0, 0, 0, 0))
    generic = FlowFieldPursuitGame(ExpressionFlow(PAPER_FIELD if with_flow else NO_FLOW),
                                   pursuer_speed=paper.v_P, evader_speed=paper.v_E)
    return paper, generic


def _samples(n: int = 64) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(743)
    return (rng.uniform(-3, 3, (n, 4)), rng.uniform(-4, 4, (n, 1)), rng.uniform(-4, 4, (n, 1)),
            rng.uniform(0, 10, n))


def test_dynamics_agree(with_flow: bool) -> None:
    paper, generic = _games(with_flow)
    x, u, v, t = _samples()
    np.testing.assert_allclose(generic.dynamics(x, u, v, t), paper.dynamics(x, u, v, t),
                               rtol=0, atol=ROUNDING)
    f, params = paper.jit_dynamics()
    out = np.empty(4)
    for k in range(x.shape[0]):          # one state: the solver's rollouts (compiled / Python)
        f(x[k], u[k], v[k], t[k], params, out)
        ref = paper.dynamics(x[k], u[k], v[k], t[k])
        np.testing.assert_allclose(out, ref, rtol=0, atol=ROUNDING)
        np.testing.assert_allclose(generic.dynamics(x[k], u[k], v[k], t[k]), ref,
                                   rtol=0, atol=ROUNDING)


def test_dynamics_jacobians_agree(with_flow: bool) -> None:
    # the reference's complex step is exact to rounding
    paper, generic = _games(with_flow)
    x, u, v, t = _samples()
    for got, ref in zip(generic.dynamics_jacobians(x, u, v, t),
                        paper.dynamics_jacobians(x, u, v, t)):
        np.testing.assert_allclose(got, ref, rtol=0, atol=ROUNDING)


def test_cost_derivatives_agree(with_flow: bool) -> None:
    paper, generic = _games(with_flow)
    x, u, v, t = _samples()
    got, ref = generic.running_cost_derivatives(x, u, v, t), paper.running_cost_derivatives(
        x, u, v, t)
    scale = np.max(np.abs(ref.L))                # |L| reaches ~30 on these samples
    np.testing.assert_allclose(generic.running_cost(x, u, v, t), paper.running_cost(x, u, v, t),
                               rtol=0, atol=ROUNDING * scale)
    for name in ("L", "L_x", "L_u", "L_v"):
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), rtol=0,
                                   atol=ROUNDING * scale, err_msg=name)
    for name in ("L_xx", "L_uu", "L_vv", "L_ux", "L_vx", "L_uv"):
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), rtol=0,
                                   atol=SECOND_DERIVATIVES, err_msg=name)
    for a, b in zip(generic.terminal_cost_derivatives(x, t),
                    paper.terminal_cost_derivatives(x, t)):
        np.testing.assert_array_equal(a, b)


def test_gtddp_solves_agree(with_flow: bool) -> None:
    # The whole solve of section 7.4.3 (500 steps, the scenario's settings): the generic game
    # rolls out in Python, the paper's in compiled code
    sc = pursuit_evasion_scenario(with_flow=with_flow)
    _, generic = _games(with_flow)
    ref = sc.solve()
    got = solve_gtddp(generic, sc.x0, sc.t0, sc.t_f, u_init=sc.u_init, v_init=sc.v_init,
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
