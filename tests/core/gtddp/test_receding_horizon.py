"""Receding-horizon GT-DDP for a fleet (sections 7.3, 7.4.3): saddle, cadence, bookkeeping,
and the three parts of the loop: horizon shortening (and its floor), warm start, the cold
retry and the line-of-sight fallback."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pe_ros.core.flow.expression_flow import ExpressionFlow
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.gtddp.flow_pursuit_game import FlowFieldPursuitGame, line_of_sight
from pe_ros.core.gtddp.gtddp import solve_gtddp, warm_start
from pe_ros.core.gtddp.receding_horizon import (
    GtddpSteering,
    RecedingHorizonPursuit,
    RecedingHorizonSettings,
    flee_heading,
    with_solver,
)
from pe_ros.core.sim.decision import Assignment, Decision, Role
from pe_ros.core.sim.fleet import FleetSnapshot

V_P, V_E = 1.0, 0.8
PAPER_FIELD = ("0.1*sin(t)*x - 0.2*y", "-0.1*x + 0.4*cos(t)*y")     # section 7.4.3


def snapshot(t: float, P: tuple[float, float], E: tuple[float, float], *,
             captured: bool = False, speeds: tuple[float, float] = (V_P, V_E)) -> FleetSnapshot:
    return FleetSnapshot(
        time=t, step=0, ids=("p1", "e1"), roles=("pursuer", "evader"),
        positions=np.array([P, E], dtype=float), velocities=np.zeros((2, 2)),
        controls=np.zeros((2, 2)), max_speeds=np.array(speeds, dtype=float),
        captured=np.array([False, captured]), capture_radius=0.1)


@pytest.fixture
def controller() -> RecedingHorizonPursuit:
    return RecedingHorizonPursuit(UniformFlow((0.0, 0.0)), RecedingHorizonSettings())


def test_without_flow_both_play_the_line_of_sight(controller: RecedingHorizonPursuit) -> None:
    # section 7.4.3 without flow: the saddle is the line of sight for both players
    [cmd] = controller.update(snapshot(0.0, (0.0, 0.0), (1.0, 0.5)), {"e1": "p1"})
    los = math.atan2(0.5, 1.0)
    assert (cmd.pursuer_id, cmd.evader_id, cmd.resolved) == ("p1", "e1", True)
    assert cmd.status in ("converged", "max_iterations")
    assert cmd.u == pytest.approx(los, abs=1e-6) and cmd.v == pytest.approx(los, abs=1e-6)
    assert cmd.plan is not None and cmd.plan.t[-1] == pytest.approx(2.0)    # full horizon


def test_resolves_once_per_period_and_follows_the_policy_between(
        controller: RecedingHorizonPursuit) -> None:
    P, E = np.array([0.0, 0.0]), np.array([1.0, 0.5])
    resolved = []
    for k in range(5):                      # dt = 0.05 s, period 0.1 s
        t = 0.05 * k
        [cmd] = controller.update(snapshot(t, tuple(P), tuple(E)), {"e1": "p1"})
        resolved.append(cmd.resolved)
        P = P + 0.05 * V_P * np.array([math.cos(cmd.u), math.sin(cmd.u)])
        E = E + 0.05 * V_E * np.array([math.cos(cmd.v), math.sin(cmd.v)])
    assert resolved == [True, False, True, False, True]


def test_horizon_shrinks_near_capture(controller: RecedingHorizonPursuit) -> None:
    # H = min(horizon, max(min_horizon, horizon_fraction d / (v_P - v_E))): d = 0.3 m gives
    # 0.5 * 0.3 / 0.2 = 0.75 s
    [cmd] = controller.update(snapshot(1.0, (0.0, 0.0), (0.3, 0.0)), {"e1": "p1"})
    assert cmd.plan is not None
    assert cmd.plan.t[-1] - cmd.plan.t[0] == pytest.approx(0.75)


def test_horizon_floor_and_no_shortening_for_a_slower_pursuer() -> None:
    """The other two branches of ``H = min(horizon, max(min_horizon, ...))``: d = 0.08 m gives
    0.5 * 0.08 / 0.2 = 0.2 s, raised to the 0.25 s floor; a pursuer slower than its evader
    keeps the full 2 s (the formula's ``v_P - v_E`` is not positive). Catches a missing
    floor (0.2), a floor applied as a cap, or a horizon divided by a negative speed gap."""
    rh = RecedingHorizonPursuit(UniformFlow((0.0, 0.0)), RecedingHorizonSettings())
    [cmd] = rh.update(snapshot(0.0, (0.0, 0.0), (0.08, 0.0)), {"e1": "p1"})
    assert cmd.plan is not None and cmd.status == "converged"
    assert cmd.plan.t[-1] - cmd.plan.t[0] == pytest.approx(0.25)
    rh = RecedingHorizonPursuit(UniformFlow((0.0, 0.0)), RecedingHorizonSettings())
    [cmd] = rh.update(snapshot(0.0, (0.0, 0.0), (0.3, 0.0), speeds=(0.8, 1.0)), {"e1": "p1"})
    assert cmd.plan is not None
    assert cmd.plan.t[-1] - cmd.plan.t[0] == pytest.approx(2.0)


def test_re_solve_is_warm_started_from_the_previous_plan() -> None:
    """Section 7.3: each re-solve starts from the pair's previous solution resampled on the
    new horizon (held constant past its end). With zero solver iterations the returned plan
    *is* the initial guess, so its controls must be the first plan's, interpolated here with
    ``np.interp``; in the paper's flow they bend away from the line of sight by more than
    0.05 rad, so a cold start (a constant line of sight) fails this."""
    rh = RecedingHorizonPursuit(ExpressionFlow(PAPER_FIELD), RecedingHorizonSettings())
    [first] = rh.update(snapshot(0.0, (0.0, 0.0), (1.0, 1.0)), {"e1": "p1"})
    assert first.plan is not None and first.plan.t[-1] == pytest.approx(2.0)
    assert np.ptp(first.plan.u) > 0.05                   # the flow bends the headings
    # the next solve performs no iteration (settings are read at every solve)
    rh.settings = with_solver(rh.settings, max_iterations=0)
    P, E = (0.1, 0.15), (1.05, 1.1)
    [cmd] = rh.update(snapshot(0.1, P, E), {"e1": "p1"})
    assert cmd.resolved and cmd.plan is not None
    t = cmd.plan.t
    assert (t[0], t[-1]) == pytest.approx((0.1, 2.1))
    for got, old in ((cmd.plan.u, first.plan.u), (cmd.plan.v, first.plan.v)):
        expected = np.interp(np.minimum(t, 2.0), first.plan.t, old[:, 0])
        np.testing.assert_allclose(got[:, 0], expected, rtol=0, atol=1e-12)
    cold = line_of_sight(np.array([*P, *E]))
    assert np.max(np.abs(cmd.plan.u[:, 0] - cold)) > 0.05


def test_failed_warm_start_is_retried_cold() -> None:
    """A warm start that has no saddle point is retried from the line of sight. The evader
    jumps to the other side of the pursuer: the old headings point away from it
    (``L_uu < 0``, eq. 166), and the warm-started solve alone fails (checked directly); the
    controller must still return the converged saddle, the new line of sight (no flow), not
    the fallback."""
    rh = RecedingHorizonPursuit(UniformFlow((0.0, 0.0)), RecedingHorizonSettings())
    [first] = rh.update(snapshot(0.0, (0.0, 0.0), (1.0, 0.5)), {"e1": "p1"})
    assert first.plan is not None
    game = FlowFieldPursuitGame(UniformFlow((0.0, 0.0)), pursuer_speed=V_P, evader_speed=V_E)
    u0, v0 = warm_start(first.plan, 0.1, 2.1, rh.settings.solver.n_steps)
    alone = solve_gtddp(game, [0.0, 0.0, -1.0, -0.5], 0.1, 2.1, u_init=u0, v_init=v0,
                        settings=rh.settings.solver)
    assert alone.status == "no_saddle_point"
    [cmd] = rh.update(snapshot(0.1, (0.0, 0.0), (-1.0, -0.5)), {"e1": "p1"})
    assert cmd.resolved and cmd.status == "converged" and cmd.plan is not None
    los = math.atan2(-0.5, -1.0)
    assert cmd.u == pytest.approx(los, abs=1e-6) and cmd.v == pytest.approx(los, abs=1e-6)


def test_no_saddle_point_falls_back_to_the_line_of_sight() -> None:
    """Closer than the floor horizon can use (d = 0.02 m closes in 0.1 s < 0.25 s), the
    fixed-time game has no saddle point - checked by a direct solve - and the pair plays the
    line of sight with status ``line_of_sight`` and no plan, re-solving at every call; the
    planner front door reports it in its notes and commands ``speed [cos, sin]`` of it. In a
    uniform flow [0.3, -0.2] (which a solve would compensate) the heading is exactly the
    geometric line of sight. Catches a failed plan used anyway, or a fallback to u = 0."""
    flow = UniformFlow((0.3, -0.2))
    rh = RecedingHorizonPursuit(flow, RecedingHorizonSettings())
    P, E = (0.5, 0.5), (0.5 + 0.02 * math.cos(2.0), 0.5 + 0.02 * math.sin(2.0))
    game = FlowFieldPursuitGame(flow, pursuer_speed=V_P, evader_speed=V_E)
    x = np.array([*P, *E])
    direct = solve_gtddp(game, x, 0.0, 0.25, u_init=line_of_sight(x), v_init=line_of_sight(x),
                         settings=rh.settings.solver)
    assert direct.status == "no_saddle_point"
    for t in (0.0, 0.05):
        [cmd] = rh.update(snapshot(t, P, E), {"e1": "p1"})
        assert (cmd.status, cmd.plan, cmd.resolved) == ("line_of_sight", None, True)
        assert cmd.u == pytest.approx(2.0, abs=1e-12) and cmd.v == pytest.approx(2.0, abs=1e-12)
    steer = GtddpSteering(flow, RecedingHorizonSettings(), speeds={"p1": V_P, "e1": V_E},
                          pursuers=("p1",), optimal_evaders=("e1",))
    upstream = Decision(0.0, (Assignment("p1", "e1", Role.ACTIVE, 0.1, E),), {}, ("e1",))
    d = steer.plan(snapshot(0.0, P, E), flow, upstream=upstream)
    assert d.error is None and d.notes == ("p1: no saddle point, line of sight",)
    assert d.paths == {}
    np.testing.assert_allclose(d.controls["p1"], V_P * np.array([math.cos(2.0), math.sin(2.0)]))
    np.testing.assert_allclose(d.controls["e1"], V_E * np.array([math.cos(2.0), math.sin(2.0)]))


def test_pairs_unlisted_or_captured_are_dropped(controller: RecedingHorizonPursuit) -> None:
    assert len(controller.update(snapshot(0.0, (0, 0), (1, 1)), {"e1": "p1"})) == 1
    assert controller.update(snapshot(0.1, (0, 0), (1, 1), captured=True), {"e1": "p1"}) == []
    assert controller.update(snapshot(0.2, (0, 0), (1, 1)), {"e1": "e1"}) == []   # not a pursuer
    assert controller.update(snapshot(0.3, (0, 0), (1, 1)), {}) == []
    [cmd] = controller.update(snapshot(0.35, (0, 0), (1, 1)), {"e1": "p1"})
    assert cmd.resolved                    # forgotten, so solved afresh inside the period


def test_non_finite_state_is_refused(controller: RecedingHorizonPursuit) -> None:
    with pytest.raises(ValueError, match="non-finite position"):
        controller.update(snapshot(0.0, (0.0, np.nan), (1.0, 1.0)), {"e1": "p1"})
    with pytest.raises(ValueError, match="not finite"):
        controller.update(snapshot(np.inf, (0.0, 0.0), (1.0, 1.0)), {"e1": "p1"})


def test_flee_heading_and_line_of_sight() -> None:
    snap = snapshot(0.0, (0.0, 0.0), (-1.0, 1.0))
    assert flee_heading(snap, "e1") == pytest.approx(3 * math.pi / 4)
    assert line_of_sight(np.array([0.0, 0.0, -1.0, 1.0])) == pytest.approx(3 * math.pi / 4)


def test_settings_validation_and_with_solver() -> None:
    with pytest.raises(ValueError):
        RecedingHorizonSettings(period=0.0)
    s = with_solver(RecedingHorizonSettings(), n_steps=20)
    assert s.solver.n_steps == 20 and s.solver.max_iterations == 3 and s.horizon == 2.0
