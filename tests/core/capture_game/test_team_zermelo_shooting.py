"""The shooting reference of chapter 5 (pe_ros.core.capture_game.zermelo_shooting) against
the closed forms of a uniform flow, where every extremal is a straight line at full speed
plus the drift and every front a drifting ball (pe_ros.core.capture_game.ball_cover)."""

from __future__ import annotations

import numpy as np
import pytest

from pe_ros.core.capture_game.ball_cover import capture_time, first_entry_time
from pe_ros.core.capture_game.zermelo_shooting import (
    fronts_meet,
    meeting_time_tolerance,
    min_time_to_reach,
)
from pe_ros.core.flow.flow_models import UniformFlow

W = np.array([0.3, -0.2, 0.1])


def test_min_time_to_reach_is_the_drifting_balls_first_entry() -> None:
    """T* from shooting equals the least root of |Y - X0 - w t| = u t, and the normal at
    the target is the unit vector from the drifted start. Catches a costate with the wrong
    sign (the heading then turns) or the flow left out of the state equation."""
    flow = UniformFlow(W)
    for x0, u, y in (((2.0, 2.0, 2.0), 2.0, (4.0, 4.0, 4.0)),
                     ((8.0, 2.0, 5.0), 2.5, (6.0, 6.0, 6.0))):
        T, n = min_time_to_reach(flow, x0, u, y)
        assert T == pytest.approx(first_entry_time(x0, u, y, W), abs=1e-8)
        d = np.array(y) - np.array(x0) - W * T
        np.testing.assert_allclose(n, d / np.linalg.norm(d), atol=1e-7)


def test_fronts_meet_is_the_ball_covers_capture() -> None:
    """Two meetings with closed forms. One pursuer (2 m/s) and an evader (1 m/s) 3 m away:
    the evader's ball is swallowed at T = 3 s, touching at the far point (parallel normals,
    k = 2). Two pursuers and an evader in 2D: the last uncovered point is where their three
    circles meet (a vertex, k = d + 1), at the ball cover's capture time. The meeting-time
    tolerance of the one-pursuer case is the closed form 2 h / (u - v). Catches a
    tangency equation that accepts non-parallel normals (the solve then stops at another
    point and time) and a sign error in the sensitivity formula."""
    flow = UniformFlow(W)
    m = fronts_meet(flow, [(np.zeros(3), 2.0), (np.array([3.0, 0, 0]), 1.0)],
                    [5.5, 0.4, -0.3], 2.7)
    assert m.time == pytest.approx(3.0, abs=1e-7)
    np.testing.assert_allclose(m.point, [6.0, 0, 0] + W * 3.0, atol=1e-6)
    assert meeting_time_tolerance(m, 0.1) == pytest.approx(0.2 / (2.0 - 1.0), rel=1e-6)
    flow2 = UniformFlow(W[:2])
    P = [np.array([3.0, 0.5]), np.array([-0.5, 2.8])]
    T = capture_time([0.0, 0.0], 1.0, P, [2.0, 2.2])
    # the vertex is opposite both pursuers: start from the ball cover's farthest guess
    guess = -(P[0] / np.linalg.norm(P[0]) + P[1] / np.linalg.norm(P[1]))
    guess = guess / np.linalg.norm(guess) * T + W[:2] * T
    m2 = fronts_meet(flow2, [(P[0], 2.0), (P[1], 2.2), (np.zeros(2), 1.0)], guess, 0.9 * T)
    assert m2.time == pytest.approx(T, rel=1e-7)
