"""Time of one live replan of chapter 5's team game (the hurricane, section 5.5) in 3D.

A replan of planner mode ``reachability`` in 3D with several evaders
(:class:`pe_ros.core.capture_game.team_planner.TeamPlanner`) re-solves each team's
one-evader game (Problem 5.2: fronts, usable set, roles, paths) at fixed teams; the teams
are assigned once (Prop. 5.1). This script times exactly that: the teams of
``chapter5_hurricane_live`` from ``assign_teams`` once, then ``solve_capture_game`` for
every team from the initial state, per grid, medians of ``--repeats`` (>= 5) runs after a
warm-up (numba compile / cache load excluded).

Baselines in the same run: the numpy level-set path on the coarsest grid (how much the
compiled 3D kernels buy), and the goal of the issue, one replan per 0.5 s of simulated time
(printed as the ratio replan / 0.5 s; the live run's real-time factor is 0 in lockstep, so
this is the rate at which the planner keeps up with a 1x real-time simulation).

Where the time goes is printed per grid from the solver's own timings (summed over the
teams): the front steps, the capture test, the arrival times, re-initialisation at T,
classification and paths, with the live planner's settings for ``--preset``
(``ReachabilityPlannerSettings.level_set``: in 3D ``fast`` is ``FAST_3D``, WENO5 + RK3 at
CFL 1.0 of the directional rate);
``--band`` / ``--threads`` override its band and threads.

Usage: ``python benchmarks/team_replan_3d.py [--grids 33 49 64] [--repeats 5] [--band 5]
[--threads 2]``

The live replan's levers (issue 13, goal b; docs/chapter5.md "2026-12-18: the live
replan"), each in one run against the settings the live planner had before (``eno2_rk2``):

* ``--variants weno5_rk3_dir weno5_rk2``: the replan from the initial state with other solver
  settings (:data:`VARIANTS`), interleaved repeats, the ratio to the first variant;
  ``--concurrent`` adds the two team games solved at once on two Python threads of one
  stage thread each (the kernels release the GIL).
* ``--accuracy``: each variant's T_j in the point-capture hurricane (chapter5_hurricane)
  against the Zermelo extremals' meeting of the same team's fronts
  (:func:`~pe_ros.core.capture_game.zermelo_shooting.fronts_meet`, started from the level
  set's X_f and T: an independent method, nothing shared but the flow), and
  ``--battery`` (30) capture times against the closed form in random uniform flows.
* ``--closed-loop``: the replans a live run really makes - the offline closed loop
  (:func:`~pe_ros.core.sim.closed_loop.simulate`) of the scenario with the team planner at
  the grid, every decision that made a plan timed: the first plan (at t0, with the team
  assignment, before the clock runs) apart from the in-run replans (count, median, 90 %,
  max, front steps), and the captures; each decision's median over ``--loops`` loops (the
  same decisions: the solves are deterministic).
* ``--tolerances 2 4``: the closed loop with these deviation tolerances [m] instead of the
  scenario's (how often a team replans: the evaders hold u = 0 and leave their predicted
  paths, so the tolerance, not ``replan_period``, sets the replans' times and lengths).
* ``--whole-start``: each variant's replan also with the players' start fields computed on
  the whole grid (before 2026-12-18's second round: now on each player's box, the same
  results bit for bit; docs/chapter5.md, "2026-12-18, second round: the live replan").
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import replace
from typing import Any, NamedTuple

import numpy as np

from pe_ros.core.capture_game import propagation
from pe_ros.core.capture_game.reachability_planner import (
    FAST_3D,
    ReachabilityPlannerSettings,
)
from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.capture_game.team_assignment import TeamGameProblem, assign_teams
from pe_ros.core.level_set.settings import LevelSetSettings
from pe_ros.core.sim.decision import Role
from pe_ros.scenario_file import load
from pe_ros.solvers.reach import grid_shape

BUDGET_S = 0.5

#: FAST_3D until 2026-12-18's fourth round: WENO5 + TVD-RK2 at CFL 0.9 of the axis rate
_RK2: dict[str, object] = {"scheme": "weno5", "rk_order": 2, "cfl": 0.9, "cfl_rate": "axes",
                           "band_cells": 5.0, "threads": 2}

#: solver settings tried for the live 3D replan, as overrides (after --band): ``eno2_rk2``
#: is the ``fast`` preset as it stands (the live 3D planner's until 2026-12-18);
#: ``weno5_rk3_dir`` is the planner's ``fast`` in 3D now (``FAST_3D``: the kernels' chunked
#: SIMD path, ``kernels_3d.stage_3d``, on the 5-cell band, TVD-RK3 at CFL 1.0 of the
#: directional rate; 2 stage threads whatever ``--threads`` says); ``weno5_rk2`` the
#: setting it replaced (RK2 at CFL 0.9 of the axis rate), ``weno5_rk2_t1`` that on one
#: stage thread
VARIANTS: dict[str, dict[str, object]] = {
    "eno2_rk2": {"scheme": "eno2", "rk_order": 2, "cfl": 0.6, "cfl_rate": "axes",
                 "band_cells": 6.0},
    "weno5_rk3_dir": dict(FAST_3D),
    "weno5_rk2": dict(_RK2),
    # the live planner's solver before 2026-12-18 exactly (the preset's one stage thread)
    "eno2_rk2_t1": {"scheme": "eno2", "rk_order": 2, "cfl": 0.6, "cfl_rate": "axes",
                    "band_cells": 6.0, "threads": 1},
    "weno5_rk2_t1": {**_RK2, "threads": 1},
    # the live planner's solver before 2026-12-18's second round (re-initialised every 10
    # steps, the preset's) and without re-initialisation during the steps
    "weno5_rk2_t1_r10": {**_RK2, "threads": 1, "reinit_every": 10},
    "weno5_rk2_t1_r0": {**_RK2, "threads": 1, "reinit_every": 0},
    # the RK2 CFL before 2026-12-18's third round (0.75; then 0.9) and a larger one
    "weno5_rk2_t1_cfl075": {**_RK2, "threads": 1, "cfl": 0.75},
    "weno5_rk2_t1_cfl1": {**_RK2, "threads": 1, "cfl": 1.0},
    # the fourth round's two levers one at a time: the directional rate with RK2, RK3 at
    # CFL 0.9 of it
    "weno5_rk2_dir": {**_RK2, "cfl_rate": "directional"},
    "weno5_rk3_dir09": {**FAST_3D, "cfl": 0.9},
}


@contextmanager
def _whole_start() -> Iterator[None]:
    """The start fields on the whole grid, as before 2026-12-18's second round (the
    baseline of ``--whole-start``: results equal bit for bit, only the time differs)."""
    saved = propagation._far_level
    propagation._far_level = lambda *a, **k: None
    try:
        yield
    finally:
        propagation._far_level = saved


def _problem(name: str) -> TeamGameProblem:
    sc = load(name)
    pursuers = tuple((v.id, v.position, v.max_speed) for v in sc.pursuers)
    evaders = tuple((v.id, v.position, v.max_speed) for v in sc.evaders)
    return TeamGameProblem(sc.flow, sc.domain, pursuers, evaders,
                           capture_radius=sc.simulation.capture_radius,
                           horizon=sc.simulation.t_max)


PHASES = ("steps_secs", "capture_test_secs", "arrival_secs", "reinit_secs",
          "classification_secs", "paths_secs", "total_secs")


def _replan(problem: TeamGameProblem, teams: dict[str, tuple[str, ...]],
            settings: LevelSetSettings, phases: dict[str, float] | None = None
            ) -> dict[str, float]:
    out = {}
    for ev, team in teams.items():
        res = solve_capture_game(problem.subgame(ev, team), settings)
        out[ev] = res.capture_time
        if phases is not None:
            for k in PHASES:
                phases[k] = phases.get(k, 0.0) + res.timings.get(k, 0.0)
    return out


def _replan_concurrent(problem: TeamGameProblem, teams: dict[str, tuple[str, ...]],
                       settings: LevelSetSettings, pool: ThreadPoolExecutor
                       ) -> dict[str, float]:
    """The team games of one replan solved at once, one Python thread each (lever 1)."""
    futures = {ev: pool.submit(solve_capture_game, problem.subgame(ev, team), settings)
               for ev, team in teams.items()}
    return {ev: f.result().capture_time for ev, f in futures.items()}


def _accuracy(n: int, settings: dict[str, LevelSetSettings]) -> None:
    """T_j of each variant in the point-capture hurricane against the extremals."""
    from pe_ros.core.capture_game.zermelo_shooting import fronts_meet

    problem = replace(_problem("chapter5_hurricane"), capture_radius=0.0)  # the extremals'
    print(f"accuracy at {n}^3, point capture (chapter5_hurricane), "
          "T_j - the extremals' meeting of the team's and the evader's fronts:")
    for name, s in settings.items():
        teams = assign_teams(problem, s).teams
        row = []
        for ev, team in teams.items():
            sub = problem.subgame(ev, team)
            res = solve_capture_game(sub, s, paths=False)
            # the whole team's fronts (<= d + 1 of them here): the classifier may call a
            # member redundant within its time tolerance (P3 at 33^3), and the extremals
            # of P4 alone then answer another question (one front swallowing E2's set)
            active = list(sub.pursuers)
            players = [(np.asarray(p.position, float), p.max_speed) for p in active]
            players.append((np.asarray(sub.evader.position, float), sub.evader.max_speed))
            meet = fronts_meet(problem.flow, players, res.capture_point, res.capture_time)
            row.append(f"{ev} {res.capture_time:.5f} (extremals {meet.time:.5f}, "
                       f"{res.capture_time - meet.time:+.5f}; "
                       f"{', '.join(p.id for p in active)}; active "
                       f"{', '.join(p for p, r in res.roles.items() if r == Role.ACTIVE)})")
        print(f"  {name:<10} " + "; ".join(row))


def _battery(cases: int, grid: int, variants: dict[str, dict[str, object]]) -> None:
    """The capture time against the closed form T = (|d| - r) / (u - v) (one pursuer,
    2 m/s, one evader, 1 m/s, 1 m apart, r = 0.25 m, T = 0.75 s: the balls about the
    drifting starts) in ``cases`` uniform flows (|w_i| <= 0.3 m/s) and directions d drawn
    at random (seed 1), on the 4 x 3 x 3 m box at ``grid`` nodes on its long axis
    (test_team_planner.py's problem): RMS and max |T - 0.75|, the mean error, the steps."""
    from pe_ros.core.capture_game.problem import problem_from_arrays
    from pe_ros.core.domain import Box
    from pe_ros.core.flow.flow_models import build_flow

    box = Box((0.0, 0.0, 0.0), (4.0, 3.0, 3.0))
    base = ReachabilityPlannerSettings(grid=grid).level_set(box)
    rng = np.random.default_rng(1)
    errs: dict[str, list[float]] = {v: [] for v in variants}
    steps: dict[str, list[int]] = {v: [] for v in variants}
    for _ in range(cases):
        w = rng.uniform(-0.3, 0.3, 3)
        d = rng.standard_normal(3)
        d /= np.linalg.norm(d)
        mid = np.array([2.0, 1.5, 1.5]) - 0.375 * w      # capture near the box's centre
        prob = problem_from_arrays(build_flow("uniform", {"velocity": list(w)}), box,
                                   [tuple(mid - 0.5 * d)], 2.0, tuple(mid + 0.5 * d), 1.0,
                                   horizon=3.0, capture_radius=0.25)
        for v, kw in variants.items():
            res = solve_capture_game(prob, replace(base, **kw), paths=False)
            assert res.capture_time is not None
            errs[v].append(res.capture_time - 0.75)
            steps[v].append(res.steps)
    print(f"closed-form battery ({cases} uniform flows and directions, {grid} nodes on the "
          "long axis, T = 0.75 s): T - T_exact")
    for v in variants:
        e = np.array(errs[v])
        print(f"  {v:<16} RMS {np.sqrt(np.mean(e ** 2)):.5f} s, max {np.abs(e).max():.5f} s,"
              f" mean {e.mean():+.5f} s, steps {np.mean(steps[v]):.1f}")


def _start_fields(problem: TeamGameProblem, teams: dict[str, tuple[str, ...]],
                  settings: LevelSetSettings, repeats: int) -> None:
    """The players' start fields of each team game (``run_fronts``' t_init of the
    first replan's 2.25 cells), on the whole grid against on each player's box."""
    from pe_ros.core.level_set.front_propagator import FrontPropagator
    from pe_ros.core.level_set.grid import Grid

    for ev, team in teams.items():
        sub = problem.subgame(ev, team)
        grid = Grid.from_box(sub.domain, settings.grid_shape)
        prop = FrontPropagator(grid, sub.flow, settings,
                               sub.domain.obstacle_distance(grid.points))
        agents = (*sub.pursuers, sub.evader)
        t_init = sub.t0 + propagation.PLAYER_MIN_RADIUS_CELLS * grid.min_spacing / min(
            a.max_speed for a in agents)
        far = propagation._far_level(sub, settings, prop, t_init)

        def fields(f: float | None, sub: Any = sub, prop: Any = prop, agents: Any = agents,
                   t_init: float = t_init) -> None:
            for a in agents:
                propagation.small_time_front(prop, sub.flow, np.array(a.position),
                                             a.max_speed, sub.t0, t_init, far=f)
        walls: dict[str, list[float]] = {"whole": [], "box": []}
        fields(None), fields(far)
        for _ in range(repeats):
            for k, f in (("whole", None), ("box", far)):
                tic = time.perf_counter()
                fields(f)
                walls[k].append(time.perf_counter() - tic)
        whole, box = (float(np.median(walls[k])) for k in ("whole", "box"))
        # the capture test on these fields with fresh arrays against the kept buffers
        from pe_ros.core.capture_game.usable_set import MarginScratch, usable_margin_subcell

        phis = [propagation.small_time_front(prop, sub.flow, np.array(a.position),
                                             a.max_speed, sub.t0, t_init, far=far)
                for a in agents]
        scratch = MarginScratch()
        tests: dict[str, list[float]] = {"fresh": [], "kept": []}
        for _ in range(repeats):
            for k, sc in (("fresh", None), ("kept", scratch)):
                tic = time.perf_counter()
                for _ in range(10):
                    usable_margin_subcell(grid, phis[-1], phis[:-1], sub.capture_radius,
                                          scratch=sc)
                tests[k].append((time.perf_counter() - tic) / 10)
        fresh, kept = (float(np.median(tests[k])) for k in ("fresh", "kept"))
        print(f"  capture test of {ev}'s game: fresh arrays {fresh * 1e3:.2f} ms, kept "
              f"buffers {kept * 1e3:.2f} ms ({kept / fresh:.2f}x)")
        far_cells = np.nan if far is None else far / grid.min_spacing
        print(f"  start fields of {ev}'s game ({len(agents)}): whole grid "
              f"{whole * 1e3:.1f} ms, on the boxes {box * 1e3:.1f} ms ({box / whole:.2f}x; "
              f"far {far_cells:.1f} cells)")


class _Loop(NamedTuple):
    """One offline closed loop: ``made`` (sim time, wall s of the decision, evader ->
    front steps) for every decision that made a plan, the in-run replans' summed
    ``phases`` [s] and each one's (``each``), the loop's ``result`` and its ``wall`` time
    [s]."""

    made: list[tuple[float, float, dict[str, int]]]
    phases: dict[str, float]
    each: list[dict[str, float]]
    result: Any
    wall: float


def _closed_loop(scenario_name: str, n: int, settings: LevelSetSettings,
                 tolerance: float | None = None) -> _Loop:
    """Every plan-making decision of the offline closed loop, timed (module docstring);
    ``tolerance``: the deviation tolerance [m] instead of the scenario's."""
    from pe_ros.core.capture_game.team_planner import TeamPlanner
    from pe_ros.core.planners import reachability_settings
    from pe_ros.core.sim.closed_loop import simulate

    sc = load(scenario_name)
    rs = replace(reachability_settings(sc), grid=n)
    if tolerance is not None:
        rs = replace(rs, deviation_tolerance=tolerance)
    planner = TeamPlanner(sc.domain, sc.simulation.capture_radius, rs, level_set=settings)
    made: list[tuple[float, float, dict[str, int]]] = []
    phases: dict[str, float] = {}
    each: list[dict[str, float]] = []

    class Timed:
        def plan(self, snap, flow, *, upstream=None):  # type: ignore[no-untyped-def]
            tic = time.perf_counter()
            dec = planner.plan(snap, flow, upstream=upstream)
            wall = time.perf_counter() - tic
            if dec.new_plan:
                made.append((snap.time, wall, {e: dec.plan.plans[e].result.steps
                                               for e in dec.plan.fresh}))
                if len(made) > 1:
                    each.append({})
                for e in dec.plan.fresh if len(made) > 1 else ():
                    for k in PHASES:
                        v = dec.plan.plans[e].result.timings.get(k, 0.0)
                        phases[k] = phases.get(k, 0.0) + v
                        each[-1][k] = each[-1].get(k, 0.0) + v
            return dec

    tic = time.perf_counter()
    res = simulate(sc, planner=Timed())
    return _Loop(made, phases, each, res, time.perf_counter() - tic)


def _report_loops(n: int, name: str, loops: list[_Loop]) -> None:
    """Per decision, the median wall time over the loops (their decisions are the same:
    the solves are deterministic), then the distribution over the in-run replans."""
    made = loops[0].made
    assert all([(t, m) for t, _, m in lp.made] == [(t, m) for t, _, m in made]
               for lp in loops), "the loops made different decisions"
    walls = np.median(np.array([[w for _, w, _ in lp.made] for lp in loops]), axis=0)
    res = loops[0].result
    print(f"closed loop {n}^3 {name} (medians of {len(loops)} loops): {res.status}, loop "
          f"{np.median([lp.wall for lp in loops]):.1f} s wall; captures "
          + ", ".join(f"{c.evader_id} by {c.pursuer_id} at {c.time:.2f} s" for c in res.captures))
    print(f"  first plan (t0, with the assignment): {walls[0]:.2f} s, steps {made[0][2]}")
    rest = walls[1:]
    if len(rest):
        print(f"  {len(rest)} in-run replans: median {np.median(rest):.2f} s, "
              f"90 % {np.quantile(rest, 0.9):.2f}, max {rest.max():.2f}, min "
              f"{rest.min():.2f}, {int(np.sum(rest <= BUDGET_S))} of {len(rest)} within "
              f"{BUDGET_S:g} s; summed {rest.sum():.2f} s; "
              f"teams per replan {max(len(m) for _, _, m in made[1:])} at most; sim times "
              f"between plans {np.round(np.diff([t for t, _, _ in made]), 2).tolist()}")
        phases = {k: float(np.median([lp.phases.get(k, 0.0) for lp in loops]))
                  for k in PHASES}
        print("  in-run replans summed: " + ", ".join(
            f"{k.removesuffix('_secs')} {v:.2f}" for k, v in phases.items()) + " s")
        worst = int(np.argmax(rest))
        print(f"  the worst in-run replan (t = {made[1 + worst][0]:.2f} s): " + ", ".join(
            f"{k.removesuffix('_secs')} "
            f"{float(np.median([lp.each[worst].get(k, 0.0) for lp in loops])):.2f}"
            for k in PHASES) + " s")
        print("  (t s, wall s, steps): " + ", ".join(
            f"({t:.2f}, {w:.2f}, {sum(m.values())})"
            for (t, _, m), w in zip(made[1:], rest)))


def _median_s(fn, repeats: int) -> tuple[float, float]:
    fn()  # warm-up
    runs = []
    for _ in range(repeats):
        tic = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - tic)
    return float(np.median(runs)), float(np.min(runs))


def _levers(args: argparse.Namespace, problem: TeamGameProblem,
            settings: Callable[..., LevelSetSettings]) -> None:
    """The variants of :data:`VARIANTS` in one run (module docstring)."""
    for n in args.grids:
        variants = {v: settings(n, **VARIANTS[v]) for v in args.variants}
        teams = assign_teams(problem, variants[args.variants[0]]).teams
        print(f"{n}^3, {args.threads} stage thread(s), teams "
              + "; ".join(f"{', '.join(t)} -> {e}" for e, t in teams.items()))
        pool = ThreadPoolExecutor(max_workers=len(teams))
        runs: dict[str, Callable[[], dict[str, float]]] = {}
        for v, s in variants.items():
            runs[v] = lambda s=s, teams=teams: _replan(problem, teams, s)
            if args.whole_start:
                def whole(s: LevelSetSettings = s, teams: dict = teams) -> dict[str, float]:
                    with _whole_start():
                        return _replan(problem, teams, s)
                runs[f"{v} whole start"] = whole
            if args.concurrent:
                one = replace(s, threads=1)
                runs[f"{v} concurrent"] = lambda s=one, teams=teams, pool=pool: \
                    _replan_concurrent(problem, teams, s, pool)
        T = {k: fn() for k, fn in runs.items()}            # warm-up, and the T_j
        walls: dict[str, list[float]] = {k: [] for k in runs}
        for _ in range(args.repeats):                       # interleaved: same load
            for k, fn in runs.items():
                tic = time.perf_counter()
                fn()
                walls[k].append(time.perf_counter() - tic)
        base = float(np.median(walls[next(iter(runs))]))
        print(f"  {'replan from t0':<22} {'median s':>9} {'min s':>7} {'ratio':>6}  T_j")
        for k, w in walls.items():
            print(f"  {k:<22} {np.median(w):>9.2f} {min(w):>7.2f} "
                  f"{np.median(w) / base:>6.2f}  "
                  + ", ".join(f"{e} {t:.4f}" for e, t in T[k].items()))
        pool.shutdown()
        if args.whole_start:
            _start_fields(problem, teams, variants[args.variants[0]], args.repeats)
        if args.accuracy:
            _accuracy(n, variants)
            _battery(args.battery, 41, {v: VARIANTS[v] for v in args.variants})
        if args.closed_loop:
            tols = args.tolerances or [None]
            loops: dict[str, list[_Loop]] = {}
            for _ in range(args.loops):                     # interleaved: same load
                for v, s in variants.items():
                    for tol in tols:
                        name = v if tol is None else f"{v} tolerance {tol:g} m"
                        loops.setdefault(name, []).append(
                            _closed_loop(args.scenario, n, s, tol))
                    if args.whole_start:
                        loops.setdefault(f"{v} whole start", [])
                        with _whole_start():
                            loops[f"{v} whole start"].append(
                                _closed_loop(args.scenario, n, s))
            for v, runs_v in loops.items():
                _report_loops(n, v, runs_v)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="chapter5_hurricane_live")
    parser.add_argument("--grids", type=int, nargs="+", default=[33, 49, 64])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--preset", default="fast", choices=["fast", "default", "accurate"])
    parser.add_argument("--band", type=float, default=0.0,
                        help="band half width in cells (0: the preset's)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=None,
                        help="time these settings against each other (module docstring)")
    parser.add_argument("--concurrent", action="store_true",
                        help="with --variants: also the team games at once, 1 thread each")
    parser.add_argument("--whole-start", action="store_true",
                        help="with --variants: also with the start fields on the whole grid")
    parser.add_argument("--accuracy", action="store_true",
                        help="with --variants: T_j against the extremals (point capture) "
                        "and a battery of capture times against the closed form")
    parser.add_argument("--battery", type=int, default=30,
                        help="with --accuracy: closed-form cases (random flows, directions)")
    parser.add_argument("--closed-loop", action="store_true",
                        help="with --variants: the replans of the offline closed loop")
    parser.add_argument("--tolerances", type=float, nargs="+", default=None,
                        help="with --closed-loop: deviation tolerances [m] to play (default: "
                        "the scenario's)")
    parser.add_argument("--loops", type=int, default=3,
                        help="closed loops per variant (per-decision medians)")
    args = parser.parse_args()
    problem = _problem(args.scenario)
    lo, hi = problem.domain.lower, problem.domain.upper

    def settings(n: int, **kw) -> LevelSetSettings:
        s = replace(ReachabilityPlannerSettings(preset=args.preset).level_set(problem.domain),
                    grid_shape=grid_shape(lo, hi, n), threads=args.threads)
        if args.band:
            s = replace(s, band_cells=args.band)
        return replace(s, **kw)

    if args.variants:
        _levers(args, problem, settings)
        return

    coarse = min(args.grids)
    teams = assign_teams(problem, settings(coarse)).teams
    print(f"preset {args.preset}, band {settings(coarse).band_cells:g} cells, "
          f"{args.threads} thread(s)")
    print(f"teams (Prop. 5.1 at {coarse}^3): "
          + "; ".join(f"{', '.join(t)} -> {e}" for e, t in teams.items()))
    numpy_path = settings(coarse, use_numba=False, band_cells=float("inf"))  # dense: no band
    base, _ = _median_s(lambda: _replan(problem, teams, numpy_path), args.repeats)
    print(f"{'grid':>6} {'path':<8} {'replan s':>9} {'min s':>7} {'/ numpy':>8} "
          f"{'/ 0.5 s':>8}  T_j")
    print(f"{coarse:>4}^3 {'numpy':<8} {base:>9.2f} {'':>7} {1.0:>8.2f} "
          f"{base / BUDGET_S:>8.1f}")
    for n in args.grids:
        s = settings(n)
        med, best = _median_s(lambda s=s: _replan(problem, teams, s), args.repeats)
        phases: dict[str, float] = {}
        T = _replan(problem, teams, s, phases)
        ratio = f"{med / base:>8.3f}" if n == coarse else f"{'':>8}"
        print(f"{n:>4}^3 {'compiled':<8} {med:>9.2f} {best:>7.2f} {ratio} "
              f"{med / BUDGET_S:>8.1f}  "
              + ", ".join(f"{e} {t:.4f}" for e, t in T.items()))
        print("       one replan: " + ", ".join(f"{k.removesuffix('_secs')} {v:.2f}"
                                                for k, v in phases.items()) + " s")


if __name__ == "__main__":
    main()
