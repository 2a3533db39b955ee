"""The 3D team game on two threads: the per-front work (band rebuilds, clip, CFL rate,
re-initialisation, first-arrival times) runs a front per thread, and nothing may change.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np

from pe_ros.core.capture_game.team_game import TeamGameProblem, solve_team_game
from pe_ros.core.level_set.settings import LevelSetSettings
from pe_ros.scenario_file import load


def test_two_threads_give_the_one_thread_game_bit_for_bit() -> None:
    """Section 5.5's hurricane game (both teams, one sweep) at 25^3 on the band, RK2, one
    thread against two: capture times, capture points, the fields at T and every front's
    first-arrival times equal to the last bit. A regression pin of the threading against
    the serial loop, not of the values. Catches per-front jobs that write another front's
    arrays (the arrival times of the sweep's fronts are filled in the pool), a race on a
    band's shared state (``last``, ``resumed``, scratch) and a CFL step taken before every
    front's rate is in."""
    sc = load("chapter5_hurricane")
    prob = TeamGameProblem(sc.flow, sc.domain,
                           tuple((v.id, v.position, v.max_speed) for v in sc.pursuers),
                           tuple((v.id, v.position, v.max_speed) for v in sc.evaders),
                           horizon=sc.simulation.t_max)
    base = replace(LevelSetSettings(), grid_shape=25, band_cells=5.0, rk_order=2,
                   history_interval=None)
    res = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)    # the flow outruns p1, p2 somewhere
        for threads in (1, 2):
            res.append(solve_team_game(prob, replace(base, threads=threads),
                                       classify=False, paths=False))
    one, two = res
    assert one.capture_times == two.capture_times
    assert all(t is not None for t in one.capture_times.values())
    for e, g in one.games.items():
        h = two.games[e]
        assert g is not None and h is not None
        np.testing.assert_array_equal(one.capture_points[e], two.capture_points[e])
        assert g.arrival_times.keys() == h.arrival_times.keys() and g.arrival_times
        for k in g.arrival_times:
            np.testing.assert_array_equal(g.arrival_times[k], h.arrival_times[k])
            assert np.isfinite(g.arrival_times[k]).any()
        for k in g.fields:
            np.testing.assert_array_equal(g.fields[k], h.fields[k])
