"""Section 5.5's first example as shipped (config/scenarios/chapter5_hurricane.yaml): the
hurricane flow of eqs. (123)-(124), five pursuers, two evaders.

The text reports Prop. 5.1's teams P1, P2, P5 -> E1 and P3, P4 -> E2 (and T_1 = 1.20,
T_2 = 0.76, which docs/chapter5.md compares with the converged values; a grid this coarse
decides the split, not the times). The second method is Zermelo's navigation problem solved
by shooting (:mod:`pe_ros.core.capture_game.zermelo_shooting`, no level set): the minimum
time-to-reach ``T*(X_P0, X_E0)`` of Problem 5.1 (proof 5.3.1 equates it with the first
entry) and the fronts' meeting point at capture: where the evader's last uncovered pocket
closes, its front and its active pursuers' fronts pass through one point ``X_f`` at ``T``
(four fronts: a vertex; three: a point where their normals are coplanar).
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest

from pe_ros.core.capture_game.team_assignment import INTERPOLATED, NOT_REACHED, SMALL_TIME
from pe_ros.core.capture_game.team_game import TeamGameProblem, solve_team_game
from pe_ros.core.capture_game.zermelo_shooting import (
    fronts_meet,
    meeting_time_tolerance,
    min_time_to_reach,
)
from pe_ros.core.level_set.settings import LevelSetSettings
from pe_ros.scenario_file import load


@pytest.mark.slow
def test_hurricane_teams_entry_and_capture_times_against_zermelo_extremals() -> None:
    """The shipped example at 33^3 (h = 4 m; the 3D band of 8 cells). (1) Prop. 5.1's
    teams are the text's, P1, P2, P5 -> E1 and P3, P4 -> E2. (2) Each pursuer's first
    entry is within one cell of front motion (h / the normal speed u + w . n at the
    evader's start) of Zermelo's minimum time-to-reach (measured: <= 0.12 of that at
    25-33^3), the other evader's later. (3) Each T_j and X_f is where the team's fronts
    meet by extremals - E1: the vertex of P1, P2, P5 and E1's fronts, 1.1765 s; E2: P3, P4
    and E2's fronts with coplanar normals, 0.7428 s (P4 alone: 0.8236 s, so P3 is needed)
    - within one cell of every front: a front moved by d_i shifts the meeting time by
    -sum c_i d_i / sum c_i s_i (c spanning the normals' dependency, s_i the normal
    speeds), so the bound is h sum |c_i| / |sum c_i s_i|; X_f within two cells. Measured:
    +0.0025 s, +0.0021 s (the level set converges to them from above: 1.1787 / 0.7447 at
    65^3, 1.1782 / 0.7438 at 129^3; the text prints 1.20 / 0.76). The split alone would
    not see the wind (still air gives the same teams); the times do: in still air P3
    reaches E2's start at 0.573 s, in the hurricane at 0.83 s. Catches the fronts advanced
    without (or with a wrongly scaled) sqrt(z / h) wind, a pursuer/evader index mix-up in
    the entry matrix, and a team game that plays a team with the wrong evader or
    pursuers."""
    sc = load("chapter5_hurricane")
    prob = TeamGameProblem(sc.flow, sc.domain,
                           tuple((v.id, v.position, v.max_speed) for v in sc.pursuers),
                           tuple((v.id, v.position, v.max_speed) for v in sc.evaders),
                           horizon=sc.simulation.t_max)
    settings = replace(LevelSetSettings(), grid_shape=33, band_cells=8.0,
                       history_interval=None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)    # the flow outruns p1, p2 somewhere
        res = solve_team_game(prob, settings, classify=False, paths=False)
    assert res.teams == {"e1": ("p1", "p2", "p5"), "e2": ("p3", "p4")}
    entry = res.assignment.entry
    t = entry.times
    h = 128.0 / 32
    ratios = np.full((5, 2), np.nan)
    for i, p in enumerate(prob.pursuers):
        # Prop. 5.1 stops a front at its first entry: one finite time per row, the other
        # start not entered by then (the front was followed to at least that time). The
        # one sweep starts every front when E2's small-time set is 2.25 cells wide (0.6 s
        # at 33^3), so P4's entry (0.46 s) is solved on its small-time ellipse
        assert np.isfinite(t[i]).sum() == 1 and entry.how[i].count(NOT_REACHED) == 1
        assert entry.how[i].count(INTERPOLATED) + entry.how[i].count(SMALL_TIME) == 1
        for k, e in enumerate(prob.evaders):
            T, n = min_time_to_reach(sc.flow, p.position, p.max_speed, e.position)
            tol = h / (p.max_speed + float(sc.flow.velocity(np.array(e.position), T) @ n))
            if np.isfinite(t[i, k]):
                ratios[i, k] = abs(t[i, k] - T) / tol
            else:
                assert T > np.nanmin(t[i]) + tol
    print("first-entry error / (h / normal speed)\n", np.round(ratios, 3))
    assert np.nanmax(ratios) < 1.0
    start = {v.id: (np.array(v.position), v.max_speed) for v in (*prob.pursuers,
                                                                 *prob.evaders)}
    for e, team in res.teams.items():
        game = res.games[e]
        assert game is not None and game.capture_time is not None
        meet = fronts_meet(sc.flow, [start[k] for k in (*team, e)], game.capture_point,
                           game.capture_time)
        tol = meeting_time_tolerance(meet, h)
        print(f"{e}: T level set {game.capture_time:.4f} s, extremals {meet.time:.4f} s "
              f"(tolerance {tol:.4f} s); X_f {np.round(game.capture_point, 2)} vs "
              f"{np.round(meet.point, 2)}")
        assert abs(game.capture_time - meet.time) < tol
        assert np.linalg.norm(game.capture_point - meet.point) < 2 * h
