"""Closed-loop play (Fig. 31): level-set replanning vs chapter 3's optimal feedback.

Flow (107) is affine, so the 1-v-1 game is also the linear-flow game of chapter 3: its value
(:class:`MinTimeValue`) and optimal feedback (eq. 70) are an independent method with the
same information (the pursuer does not know the evader's strategy)."""

import math

import numpy as np
import pytest

from pe_ros.core.capture_game.closed_loop_pursuit import closed_loop_pursuit
from pe_ros.core.capture_game.reachability_examples import one_on_one_107
from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.level_set import LevelSetSettings
from pe_ros.core.linear_game.linear_flow_game import LinearGameProblem
from pe_ros.core.linear_game.linear_flow_value import MinTimeValue, optimal_strategy, simulate_game

A107 = np.array([[0.0, 0.3], [-0.15, 0.0]])
N, DT = 81, 0.05
H = 10.0 / (N - 1)


def _chapter3(bearing: float | None, l: float = 0.01) -> float:  # noqa: E741
    prob = LinearGameProblem(A107, -A107 @ np.array([5.0, 5.0]), v_P=4.0, v_E=1.0, l=l)
    value = MinTimeValue.from_problem(prob, horizon=4.0)
    if bearing is None:
        return value.evaluate(np.array([2.0, 2.0])).time
    head = np.array([math.cos(bearing), math.sin(bearing)])
    play = simulate_game(prob, [2, 2], [4, 4], pursuer=optimal_strategy(value),
                         evader=lambda _x: head, horizon=3.0, dt=0.002)
    assert play.captured
    return play.capture_time


def test_value_of_game_107_two_methods() -> None:
    # text: 1.08. Level set (Theorem 4.1) vs chapter 3's value with point capture l -> 0
    T = solve_capture_game(one_on_one_107(), LevelSetSettings.fast(grid_shape=N)).capture_time
    assert T == pytest.approx(_chapter3(None, l=1e-3), abs=H / (4.0 - 1.0))


@pytest.mark.parametrize("bearing", [math.pi / 2])
def test_closed_loop_constant_bearing(bearing: float) -> None:
    prob = one_on_one_107()
    settings = LevelSetSettings.fast(grid_shape=N)
    res = closed_loop_pursuit(prob, bearing, dt=DT, settings=settings)
    value = solve_capture_game(prob, settings, classify=False, paths=False).capture_time
    assert res.captured and res.capturer == "P1"
    assert res.capture_time < value               # the evader is suboptimal
    assert res.replans >= int(0.5 * res.capture_time / DT)
    # same feedback information, independent method; controls held over dt
    assert res.capture_time == pytest.approx(_chapter3(bearing), abs=DT)
    xp, xe = res.trajectories["P1"][-1], res.trajectories["E"][-1]
    assert np.allclose(xp, xe) and np.allclose(res.capture_point, xe)
    assert res.times[-1] == pytest.approx(res.capture_time)


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="dt"):
        closed_loop_pursuit(one_on_one_107(), 0.0, dt=0.0)


def test_same_policy_as_the_live_planner() -> None:
    """The closed loop and the planner node's offline twin (fleet + planner_for) are one
    policy: with the live scenario's capture radius and grid they fly the same
    trajectories step for step; only the capture instant differs (inside the step here,
    at the step end in the fleet)."""
    from pe_ros import scenario_file
    from pe_ros.core.capture_game.problem import CaptureGameProblem, Player
    from pe_ros.core.planners import planner_for
    from pe_ros.core.sim.closed_loop import simulate

    sc = scenario_file.load("chapter4_flow107_bearing_pi2")
    flow = sc.flow
    live = simulate(sc, planner=planner_for(sc))
    p, e = sc.pursuers[0], sc.evaders[0]
    prob = CaptureGameProblem(flow, sc.domain, (Player(p.id, p.position, p.max_speed),),
                              Player(e.id, e.position, e.max_speed),
                              capture_radius=sc.simulation.capture_radius,
                              horizon=sc.simulation.t_max)
    res = closed_loop_pursuit(prob, e.behaviour.bearing, dt=sc.simulation.dt,
                              settings=LevelSetSettings.fast())
    assert res.captured and live.success
    (c,) = live.captures
    assert c.time - sc.simulation.dt <= res.capture_time <= c.time
    k = len(res.times) - 1                  # steps flown before the capture step
    assert k >= 10
    for i, vid in enumerate(live.ids):
        assert np.allclose(res.trajectories[vid][:k], live.positions[:k, i], atol=1e-9)
