"""``pe-ros solve reach`` on a 3D scenario: chapter 5's team game (sections 5.2-5.4).

Builds a :class:`~pe_ros.core.capture_game.team_game.TeamGameProblem` from the scenario
(every pursuer, every evader), assigns the pursuers by ``--rule`` (``prop_5_1``: Prop. 5.1,
the text's; ``min_max``: the least overall capture time over team partitions,
docs/chapter5.md) and solves each team's game: ``T_j``, ``X_f``, roles and paths per
evader, ``T_o = max_j T_j``. The first-entry matrix of Prop. 5.1 (``null`` = not entered
by ``t_end``) and, for ``min_max``, the team table are in the output. Exit status 0 when
every evader is captured, else 1.

The grid is ``--grid N`` nodes along the longest axis (default :data:`DEFAULT_GRID_3D`:
3D fronts are dense and 8x dearer per halving of the cell); the preset gives the scheme.
"""

from __future__ import annotations

import argparse
import json
import math
import warnings
from typing import Any

import numpy as np

from ..core.capture_game.propagation import check_resolution
from ..core.capture_game.team_game import TeamGameProblem, TeamGameResult, solve_team_game
from ..core.level_set import LevelSetSettings
from ..scenario_file import ScenarioError

#: nodes along the longest axis of a 3D scenario unless ``--grid`` says otherwise
DEFAULT_GRID_3D = 33


def build_team_problem(sc: Any, args: argparse.Namespace
                       ) -> tuple[TeamGameProblem, LevelSetSettings, dict[str, Any]]:
    """Scenario + options -> (team problem, settings, notes for the output)."""
    from .reach import capture_radius_and_horizon, grid_shape, settings_from_args

    if args.evader_bearing is not None:
        raise ScenarioError(sc.source, "--evader-bearing",
                            "the closed loop is 2D; a 3D scenario plays the team game")
    unknown = set(args.without) - {v.id for v in sc.pursuers}
    if unknown:
        raise ScenarioError(sc.source, "--without",
                            f"no such pursuer(s) {sorted(unknown)} (pursuers: "
                            f"{', '.join(v.id for v in sc.pursuers)})")
    pursuers = tuple((v.id, v.position, v.max_speed) for v in sc.pursuers
                     if v.id not in args.without)
    if not pursuers:
        raise ScenarioError(sc.source, "--without", "leaves no pursuer")
    n = args.grid if args.grid is not None else DEFAULT_GRID_3D
    if n < 11:
        raise ValueError(f"--grid must be >= 11, got {n}")
    shape = grid_shape(sc.domain.lower, sc.domain.upper, n)
    settings = settings_from_args(args, shape)
    spacing = (np.subtract(sc.domain.upper, sc.domain.lower)) / (np.array(shape) - 1)
    r, horizon, notes = capture_radius_and_horizon(args, sc, spacing)
    evaders = tuple((v.id, v.position, v.max_speed) for v in sc.evaders)
    for e in evaders:       # before the progress bar: what every team's game would refuse
        try:
            check_resolution(np.array([p[1] for p in pursuers], float), np.array(e[1], float),
                             r, spacing)
        except ValueError as exc:
            raise ValueError(f"--grid {n}: {exc} ({e[0]})") from None
    try:
        problem = TeamGameProblem(sc.flow, sc.domain, pursuers, evaders, capture_radius=r,
                                  horizon=horizon)
    except ValueError as exc:
        raise ScenarioError(sc.source, "vehicles", str(exc)) from None
    return problem, settings, notes


def _num(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _path(p: Any, k: int) -> dict[str, Any]:
    idx = np.unique(np.linspace(0, len(p.times) - 1, max(2, k)).round().astype(int))
    return {"times": np.round(p.times[idx], 4).tolist(),
            "positions": np.round(p.positions[idx], 4).tolist()}


def team_output(res: TeamGameResult, path_points: int) -> dict[str, Any]:
    """The JSON body of a team game (module docstring)."""
    a = res.assignment
    entry = a.entry
    out: dict[str, Any] = {
        "status": res.status, "message": res.message,
        "overall_capture_time": res.overall_capture_time,
        "rule": a.rule, "teams": {e: list(t) for e, t in a.teams.items()},
        "idle": list(a.idle), "assignment_message": a.message,
        "greedy_teams": {e: list(t) for e, t in a.greedy_teams.items()},
        "entry_times": {"pursuers": list(entry.pursuers), "evaders": list(entry.evaders),
                        "times": [[_num(float(x)) for x in row] for row in entry.times],
                        "how": [list(row) for row in entry.how], "t_end": entry.t_end},
        "predicted_capture_times": None if a.predicted is None else
        {e: _num(t) for e, t in a.predicted.items()},
        "predicted_overall": _num(a.overall),
        "roles": {p: str(r) for p, r in res.roles.items()},
        "games": {}, "timings": {**res.timings, "assignment": a.timings},
    }
    if a.table is not None:
        tab = a.table
        out["team_table"] = [
            {"team": [p for i, p in enumerate(tab.pursuers) if s >> i & 1], "evader": e,
             "capture_time": _num(float(tab.times[s, j])), "exact": bool(tab.exact[s, j])}
            for s in range(1, len(tab.times)) for j, e in enumerate(tab.evaders)]
        out["team_table_t_end"] = tab.t_end
    for e, g in res.games.items():
        if g is None:
            out["games"][e] = {"status": "no_pursuer", "capture_time": None,
                               "capture_point": None}
            continue
        out["games"][e] = {
            "status": g.status, "message": g.message, "capture_time": g.capture_time,
            "capture_point": None if g.capture_point is None else
            np.round(g.capture_point, 4).tolist(),
            "roles": {p: str(r) for p, r in g.roles.items()},
            "evader_path_unique": g.evader_path_unique,
            "subgames": [{"pursuers": list(k), "capture_time": v}
                         for k, v in g.subgames.items()],
            "paths": {k: _path(v, path_points) for k, v in g.paths.items()},
            "steps": g.steps, "t_init": g.t_init}
    return out


def run_teams(sc: Any, args: argparse.Namespace) -> int:
    """Solve the team game of a 3D scenario and print it (see :func:`.reach.run`)."""
    from .reach import _progress, report_warnings

    problem, settings, notes = build_team_problem(sc, args)
    out: dict[str, Any] = {"scenario": sc.name, "mode": "teams", "preset": args.preset,
                           "grid_shape": list(settings.grid_shape),
                           "capture_radius": problem.capture_radius,
                           "horizon": problem.horizon,
                           "pursuers": [p.id for p in problem.pursuers],
                           "evaders": [e.id for e in problem.evaders], **notes}
    if getattr(args, "band", None) is not None:   # the option as applied
        out["band_cells"] = None if math.isinf(settings.band_cells) else settings.band_cells
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UserWarning)
        cb, close = _progress(args.quiet)
        try:
            res = solve_team_game(problem, settings, rule=args.rule,
                                  classify=not args.no_classify, progress=cb)
        finally:
            close()
    out.update(team_output(res, args.path_points))
    report_warnings(caught, out)
    if args.plot is not None:
        from ..plotting.team_game_plot import plot_team_game

        plot_team_game(problem, res, args.plot)
        out["plot"] = str(args.plot)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(res.message)
        if "capture_note" in out:
            print(f"  note: {out['capture_note']}")
        for e, team in res.teams.items():
            g = res.games[e]
            roles = ", ".join(f"{p}: {res.roles[p]}" for p in team)
            T = "-" if g is None or g.capture_time is None else f"{g.capture_time:.3f} s"
            print(f"  {e} <- {roles or 'nobody'}  T = {T}")
    return 0 if res.captured else 1
