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
classification and paths. ``--band`` / ``--threads`` override the preset's band and threads
(the live planner's own settings are the preset's, see ``TeamPlanner``).

Usage: ``python benchmarks/team_replan_3d.py [--grids 33 49 64] [--repeats 5] [--band 5]
[--threads 2]``
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.capture_game.team_assignment import TeamGameProblem, assign_teams
from pe_ros.core.level_set.settings import LevelSetSettings
from pe_ros.scenario_file import load
from pe_ros.solvers.reach import grid_shape

BUDGET_S = 0.5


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


def _median_s(fn, repeats: int) -> tuple[float, float]:
    fn()  # warm-up
    runs = []
    for _ in range(repeats):
        tic = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - tic)
    return float(np.median(runs)), float(np.min(runs))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="chapter5_hurricane_live")
    parser.add_argument("--grids", type=int, nargs="+", default=[33, 49, 64])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--preset", default="fast", choices=["fast", "default", "accurate"])
    parser.add_argument("--band", type=float, default=0.0,
                        help="band half width in cells (0: the preset's)")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    problem = _problem(args.scenario)
    preset = getattr(LevelSetSettings, args.preset)
    lo, hi = problem.domain.lower, problem.domain.upper

    def settings(n: int, **kw) -> LevelSetSettings:
        s = replace(preset(), grid_shape=grid_shape(lo, hi, n), threads=args.threads)
        if args.band:
            s = replace(s, band_cells=args.band)
        return replace(s, **kw)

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
