"""The live 3D replan's solver settings (issue 13, goal b; docs/chapter5.md, "2026-12-18:
the live replan"): the ``fast`` preset in 3D is WENO5 + TVD-RK3 at CFL 1.0 of the
directional rate on the 5-cell band (``FAST_3D``), 2D keeps the preset, and the 3D setting
is checked against a closed form. The team planner's decisions against the offline team
game are checked by tests/test_team_live_3d.py (real nodes)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pe_ros.core.capture_game.problem import problem_from_arrays
from pe_ros.core.capture_game.reachability_planner import FAST_3D, ReachabilityPlannerSettings
from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.capture_game.team_planner import DEFAULT_GRID_3D, TeamPlanner
from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import build_flow
from pe_ros.core.level_set import LevelSetSettings
from pe_ros.core.planners import reachability_settings
from pe_ros.core.sim.closed_loop import simulate
from pe_ros.scenario_file import load

BOX2 = Box((0.0, 0.0), (4.0, 3.0))
BOX3 = Box((0.0, 0.0, 0.0), (4.0, 3.0, 3.0))


def test_fast_in_3d_is_weno5_rk3_and_every_other_case_is_the_preset() -> None:
    """Catches the 3D override leaking into 2D (chapter 4's pinned decisions would move) or
    into another preset, the grid override lost when the 3D fields are applied, and a team
    planner that builds its solver past the planner settings (the per-line ENO2 path)."""
    assert ReachabilityPlannerSettings().level_set(BOX2) == LevelSetSettings.fast()
    assert (ReachabilityPlannerSettings(grid=41).level_set(BOX2)
            == LevelSetSettings.fast(grid_shape=(41, 31)))
    for name, build in (("default", LevelSetSettings.default),
                        ("accurate", LevelSetSettings.accurate)):
        assert ReachabilityPlannerSettings(preset=name).level_set(BOX3) == build()
    s3 = ReachabilityPlannerSettings(grid=41).level_set(BOX3)
    assert ((s3.scheme, s3.rk_order, s3.cfl, s3.cfl_rate, s3.band_cells)
            == ("weno5", 3, 1.0, "directional", 5.0))
    assert ReachabilityPlannerSettings().level_set(BOX2).cfl_rate == "axes"
    assert s3.threads == 2 and ReachabilityPlannerSettings().level_set(BOX2).threads == 1
    assert s3.grid_shape == (41, 31, 31)
    # the rest of the preset is kept (re-initialisation, history for the paths)
    fast = LevelSetSettings.fast()
    assert (s3.reinit_every, s3.history_interval) == (fast.reinit_every, fast.history_interval)
    team = TeamPlanner(BOX3, 0.25, ReachabilityPlannerSettings())
    assert team.level_set.grid_shape == (DEFAULT_GRID_3D, 25, 25)
    assert {k: getattr(team.level_set, k) for k in FAST_3D} == dict(FAST_3D)


@pytest.mark.parametrize("w", [(0.0, 0.0, 0.0), (0.2, -0.1, 0.1)])
def test_fast_3d_capture_time_is_distance_minus_radius_over_speed_difference(w) -> None:
    """1 pursuer (2 m/s) vs 1 evader (1 m/s) 1 m apart in a constant 3D flow, r = 0.25 m:
    T = (|d| - r) / (u - v) (the balls about the drifting start points; closed form).
    Catches a WENO5 + RK3 pair at CFL 1.0 of the directional rate that is unstable or
    biased on the band (a step up to sqrt(3) times the axis rate's), and a 3D setting
    less accurate than the ones before the one it replaced: T within a twentieth of a cell
    of relative motion (seen: 0.0011 / 0.0020 s), X_f within a tenth of a cell, T's error
    no larger than ENO2 + RK2 at CFL 0.6's (0.0023 / 0.0077) nor than WENO5 + RK2 at CFL
    0.75's (0.0013 / 0.0020), and fewer steps than the setting it replaced (WENO5 + RK2 at
    CFL 0.9 of the axis rate, 35 / 38 steps; seen 19 / 21). That setting is nearer the
    closed form here (0.0011 / 0.0012 s) and farther from the Zermelo extremals on the
    hurricane (docs/chapter5.md, "fourth round"): the trade is written down there."""
    flow = build_flow("uniform", {"velocity": list(w)})
    settings = ReachabilityPlannerSettings(grid=41).level_set(BOX3)
    rk2 = replace(settings, rk_order=2, cfl=0.9, cfl_rate="axes")
    old = replace(rk2, scheme="eno2", cfl=0.6, band_cells=6.0)
    cfl075 = replace(rk2, cfl=0.75)
    prob = problem_from_arrays(flow, BOX3, [(0.8, 1.5, 1.5)], 2.0, (1.8, 1.5, 1.5), 1.0,
                               horizon=3.0, capture_radius=0.25)
    res, ref, ref075, ref_rk2 = (solve_capture_game(prob, s, paths=False)
                                 for s in (settings, old, cfl075, rk2))
    T_exact, h = 0.75, 0.1
    assert res.captured and ref.captured and ref075.captured and ref_rk2.captured
    assert res.capture_time is not None and res.capture_point is not None
    assert ref.capture_time is not None and ref075.capture_time is not None
    err = abs(res.capture_time - T_exact)
    assert err < 0.05 * h / (2.0 - 1.0)
    assert err <= abs(ref.capture_time - T_exact)
    assert err <= abs(ref075.capture_time - T_exact)
    assert res.steps < 0.6 * ref_rk2.steps
    assert abs(res.capture_point[0] - (1.8 + T_exact + w[0] * T_exact)) < 0.1 * h


def test_the_live_game_on_two_stage_threads_is_the_one_thread_game_bit_for_bit() -> None:
    """The offline closed loop of ``chapter5_hurricane_live`` (its own 33^3 grid) with the
    planner's 3D settings (``FAST_3D``: 2 stage threads) against the same on one thread:
    every plan made (time, T_j, X_f, roles, steps, the backtracked paths), every command
    and the captures equal to the last bit. Catches a threaded 3D step, capture test or
    path that is not the serial one (a race, a reduction split across the threads): the
    live planner takes the second thread only because nothing it decides may change."""
    sc = load("chapter5_hurricane_live")
    settings = reachability_settings(sc)
    two = ReachabilityPlannerSettings(grid=33).level_set(sc.domain)
    assert two.threads == 2
    runs = []
    for ls in (two, replace(two, threads=1)):
        planner = TeamPlanner(sc.domain, sc.simulation.capture_radius, settings,
                              level_set=ls)
        plans: list = []

        class Recording:
            def __init__(self, planner: TeamPlanner, plans: list) -> None:
                self.planner, self.plans = planner, plans

            def plan(self, snap, flow, *, upstream=None):  # type: ignore[no-untyped-def]
                dec = self.planner.plan(snap, flow, upstream=upstream)
                self.plans.extend(dec.plan.new_plans if dec.new_plan else ())
                return dec
        runs.append((simulate(sc, planner=Recording(planner, plans)), plans))
    (res2, plans2), (res1, plans1) = runs
    assert res1.success and len(res1.captures) == 2
    assert [(c.evader_id, c.pursuer_id, c.time) for c in res2.captures] == \
        [(c.evader_id, c.pursuer_id, c.time) for c in res1.captures]
    np.testing.assert_array_equal(res2.positions, res1.positions)
    np.testing.assert_array_equal(res2.controls, res1.controls)
    assert len(plans1) == len(plans2) > 2          # the first plans and in-run replans
    assert sum(len(p.result.paths) for p in plans1) > 2
    for a, b in zip(plans2, plans1):
        assert (a.time, a.evader_id) == (b.time, b.evader_id)
        ra, rb = a.result, b.result
        assert (ra.capture_time, ra.steps, ra.roles) == (rb.capture_time, rb.steps, rb.roles)
        np.testing.assert_array_equal(ra.capture_point, rb.capture_point)
        assert ra.paths.keys() == rb.paths.keys()
        for k in ra.paths:
            np.testing.assert_array_equal(ra.paths[k].positions, rb.paths[k].positions)
            np.testing.assert_array_equal(ra.paths[k].controls, rb.paths[k].controls)
