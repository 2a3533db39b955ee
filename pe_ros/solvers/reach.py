"""Chapter 4 capture game by level-set reachable sets: pe-ros solve reach <scenario>.

Builds a :class:`~pe_ros.core.capture_game.problem.CaptureGameProblem` from the scenario
(its flow, domain with obstacles - e.g. the channel's island -, pursuers, first evader and
capture radius) and reports the capture time ``T`` (Theorem 4.1),
the capture point ``X_f`` (eq. 87), the pursuers' roles (active / guard / redundant,
section 4.4.2) and the optimal paths (eqs. 99-103). Escape (the evader's usable set is not
empty at the horizon) is status ``"escaped"`` with ``capture_time`` null and exit status 1.

With ``--evader-bearing B`` the game is played in closed loop instead (section 4.5,
Fig. 31): the evader holds the constant bearing ``B`` [rad] while the pursuers replan by a
level-set solve every ``--replan-dt`` seconds
(:func:`~pe_ros.core.capture_game.closed_loop_pursuit.closed_loop_pursuit`).

A 3D scenario plays chapter 5's team game instead (every evader, pursuers assigned by
``--rule``; :mod:`.reach_teams`).

Solver settings are command-line options, not scenario fields: ``--preset`` picks
:class:`~pe_ros.core.level_set.LevelSetSettings` ``fast`` / ``default`` / ``accurate``,
``--grid N`` the nodes along the domain's longest axis (square cells). The dissertation's
examples use point capture; a scenario capture radius below half a grid cell cannot be
resolved, so it is then replaced by point capture (r = 0), and the output says so.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from dataclasses import replace
from typing import Any

import numpy as np

from ..core.capture_game.closed_loop_pursuit import closed_loop_pursuit
from ..core.capture_game.problem import CaptureGameProblem, CaptureGameResult, Player
from ..core.capture_game.propagation import check_resolution
from ..core.capture_game.solve import solve_capture_game
from ..core.capture_game.team_assignment import RULES as TEAM_RULES
from ..core.level_set import PRESETS, LevelSetSettings
from ..scenario_file import ScenarioError, load


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``pe-ros solve reach``: the scenario, level-set preset and grid, horizon [s],
    left-out pursuers, capture radius [m], output detail, and closed loop's evader bearing [rad]
    and replan period [s]."""
    p.add_argument("scenario", help="bundled scenario name or YAML file")
    p.add_argument("--preset", choices=sorted(PRESETS), default="default",
                   help="level-set settings preset (default: default = 151 nodes, WENO5)")
    p.add_argument("--grid", type=int, default=None, metavar="N",
                   help="nodes along the domain's longest axis (default: the preset's)")
    p.add_argument("--band", type=float, default=None, metavar="CELLS",
                   help="narrow-band half width in cells (>= 5, inf = dense; default: the "
                        "preset's: dense for default/accurate; 8 is within 0.002 s of dense "
                        "for the hurricane, several times faster)")
    p.add_argument("--threads", type=int, default=None, metavar="N",
                   help="threads of the compiled 3D front steps (default: 1)")
    p.add_argument("--horizon", type=float, default=None,
                   help="seconds after which the evader has escaped (default: t_max)")
    p.add_argument("--without", nargs="+", default=[], metavar="PURSUER",
                   help="leave these pursuers out (reduced games, Definition 4.5)")
    p.add_argument("--capture-radius", type=float, default=None, metavar="R",
                   help="capture radius [m] (default: the scenario's; 0 = point capture)")
    p.add_argument("--no-classify", action="store_true",
                   help="skip the redundant/active/guard classification")
    p.add_argument("--path-points", type=int, default=60,
                   help="points per path in the output (default: 60)")
    p.add_argument("--evader-bearing", type=float, default=None, metavar="B",
                   help="closed loop: evader at constant bearing B [rad], pursuers replan")
    p.add_argument("--replan-dt", type=float, default=0.05,
                   help="closed loop: seconds between replans (default: 0.05)")
    p.add_argument("--rule", choices=TEAM_RULES, default=TEAM_RULES[0],
                   help="3D team game: pursuer assignment rule (prop_5_1: Prop. 5.1, the "
                        "text's; min_max: least overall capture time)")


def refuse_diffusion(sc: Any, solver: str, what: str) -> None:
    """Raise :class:`ScenarioError` on the field ``flow.diffusion`` if the scenario's flow is
    stochastic: ``pe-ros solve <solver>`` is deterministic (``what`` it would do with the
    flow) and cannot use the diffusion G; Prop. 6.1's game is ``pe-ros solve stochastic``.
    Called before anything is solved."""
    if getattr(sc.flow, "is_stochastic", False):
        raise ScenarioError(sc.source, "flow.diffusion",
                            f"`pe-ros solve {solver}` cannot use a stochastic flow ({what}); "
                            "Prop. 6.1's game is `pe-ros solve stochastic`")


def report_warnings(caught: list[warnings.WarningMessage], out: dict[str, Any]) -> None:
    """Print each distinct ``UserWarning`` in ``caught`` as one ``warning:`` line on stderr
    (not Python's file:line form) and list them under ``out["warnings"]``."""
    found = list(dict.fromkeys(str(w.message) for w in caught
                               if issubclass(w.category, UserWarning)))
    for text in found:
        print(f"warning: {text}", file=sys.stderr)
    if found:
        out["warnings"] = found


def settings_from_args(args: argparse.Namespace, shape: tuple[int, ...]) -> LevelSetSettings:
    """The ``--preset``'s settings on ``shape`` with ``--band`` and ``--threads`` applied
    (ValueError naming the option for a band below 5 cells or threads below 1)."""
    settings = replace(PRESETS[args.preset](), grid_shape=shape)
    band = getattr(args, "band", None)
    if band is not None:
        if not band >= 5:
            raise ValueError(f"--band must be >= 5 cells (the WENO5 stencil), got {band:g}")
        settings = replace(settings, band_cells=float(band))   # inf: dense
    threads = getattr(args, "threads", None)
    if threads is not None:
        if threads < 1:
            raise ValueError(f"--threads must be >= 1, got {threads}")
        settings = replace(settings, threads=int(threads))
    return settings


def capture_radius_and_horizon(args: argparse.Namespace, sc: Any, spacing: Any
                               ) -> tuple[float, float, dict[str, Any]]:
    """The game's capture radius [m] and horizon [s] from the options or the scenario, and
    notes: a scenario radius below half a grid cell is played as point capture."""
    notes: dict[str, Any] = {"scenario_capture_radius": sc.simulation.capture_radius}
    if args.capture_radius is not None:
        r = float(args.capture_radius)
    else:
        r = sc.simulation.capture_radius
        if r < 0.5 * float(spacing.max()):
            notes["capture_note"] = (f"capture radius {r:g} m is below half a grid cell "
                                     f"({0.5 * spacing.max():.3g} m): point capture")
            r = 0.0
    horizon = args.horizon if args.horizon is not None else sc.simulation.t_max
    if not horizon > 0:
        raise ValueError(f"--horizon must be > 0, got {horizon}")
    return r, horizon, notes


def grid_shape(lower: tuple[float, ...], upper: tuple[float, ...], n: int) -> tuple[int, ...]:
    """``n`` nodes on the longest axis, the other axes with (nearly) the same spacing."""
    lengths = np.subtract(upper, lower)
    return tuple(max(5, int(round(L / lengths.max() * (n - 1))) + 1) for L in lengths)


def build_problem(sc: Any, args: argparse.Namespace
                  ) -> tuple[CaptureGameProblem, LevelSetSettings, dict[str, Any]]:
    """Scenario + options -> (problem, settings, notes for the output)."""
    if sc.dimension != 2:
        raise ScenarioError(sc.source, "dimension", "the one-evader game here is 2D (3D "
                            "scenarios play the team game, reach_teams.py)")
    flow = sc.flow
    unknown = set(args.without) - {v.id for v in sc.pursuers}
    if unknown:
        raise ScenarioError(sc.source, "--without",
                            f"no such pursuer(s) {sorted(unknown)} (pursuers: "
                            f"{', '.join(v.id for v in sc.pursuers)})")
    pursuers = tuple(Player(v.id, v.position, v.max_speed) for v in sc.pursuers
                     if v.id not in args.without)
    if not pursuers:
        raise ScenarioError(sc.source, "--without", "leaves no pursuer")
    ev = sc.evaders[0]
    settings = PRESETS[args.preset]()
    n = args.grid if args.grid is not None else int(np.max(settings.grid_shape))
    if n < 11:
        raise ValueError(f"--grid must be >= 11, got {n}")
    shape = grid_shape(sc.domain.lower, sc.domain.upper, n)
    settings = settings_from_args(args, shape)
    spacing = (np.subtract(sc.domain.upper, sc.domain.lower)) / (np.array(shape) - 1)
    r, horizon, notes = capture_radius_and_horizon(args, sc, spacing)
    problem = CaptureGameProblem(flow, sc.domain, pursuers, Player(ev.id, ev.position,
                                                                   ev.max_speed),
                                 capture_radius=r, horizon=horizon)
    try:                    # before the progress bar starts (the solver checks it again)
        check_resolution(np.array([p.position for p in pursuers], float),
                         np.array(ev.position, float), r, spacing)
    except ValueError as exc:
        raise ValueError(f"--grid {n}: {exc}") from None
    if len(sc.evaders) > 1:
        notes["evader_note"] = f"only the first evader ({ev.id}) plays"
    return problem, settings, notes


def _progress(quiet: bool):  # type: ignore[no-untyped-def]
    if quiet:
        return None, lambda: None
    from tqdm import tqdm

    bar = tqdm(total=1000, file=sys.stderr, leave=False, unit="", bar_format=(
        "{l_bar}{bar}| {elapsed}<{remaining} {postfix}"))

    def cb(fraction: float, message: str) -> None:
        bar.update(max(0, int(round(1000 * min(fraction, 1.0))) - bar.n))
        bar.set_postfix_str(message, refresh=False)

    return cb, bar.close


def _path(p: Any, k: int) -> dict[str, Any]:
    idx = np.unique(np.linspace(0, len(p.times) - 1, max(2, k)).round().astype(int))
    return {"times": np.round(p.times[idx], 4).tolist(),
            "positions": np.round(p.positions[idx], 4).tolist()}


def _open_loop(problem: CaptureGameProblem, settings: LevelSetSettings,
               args: argparse.Namespace) -> tuple[dict[str, Any], CaptureGameResult]:
    cb, close = _progress(args.quiet)
    try:
        res = solve_capture_game(problem, settings, classify=not args.no_classify,
                                 progress=cb)
    finally:
        close()
    out = {
        "status": res.status, "message": res.message,
        "capture_time": res.capture_time,
        "capture_point": None if res.capture_point is None else
        np.round(res.capture_point, 4).tolist(),
        "roles": res.roles,
        "evader_path_unique": res.evader_path_unique,
        "subgames": [{"pursuers": list(k), "capture_time": v}
                     for k, v in res.subgames.items()],
        "paths": {k: _path(v, args.path_points) for k, v in res.paths.items()},
        "steps": res.steps, "timings": res.timings,
    }
    return out, res


def run(args: argparse.Namespace) -> int:
    """Solve the game in open loop (closed loop with ``--evader-bearing``); print the result (JSON
    with ``--json``) and warnings, plot with ``--plot``; returns 0 on capture, else 1."""
    sc = load(args.scenario)
    refuse_diffusion(sc, "reach", "chapter 4's game would be played on the drift F alone")
    if sc.dimension == 3:             # chapter 5: every evader, teams (reach_teams.py)
        from .reach_teams import run_teams

        return run_teams(sc, args)
    problem, settings, notes = build_problem(sc, args)
    out: dict[str, Any] = {"scenario": sc.name, "preset": args.preset,
                           "grid_shape": list(settings.grid_shape),
                           "capture_radius": problem.capture_radius,
                           "horizon": problem.horizon,
                           "pursuers": [p.id for p in problem.pursuers],
                           "evader": problem.evader.id, **notes}
    if getattr(args, "band", None) is not None:   # the option as applied
        out["band_cells"] = None if math.isinf(settings.band_cells) else settings.band_cells
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UserWarning)
        success, res, cl = _solve(problem, settings, args, out)
    report_warnings(caught, out)
    if args.plot is not None:
        if res is None:
            from ..plotting.reachability_plot import plot_closed_loop

            plot_closed_loop(problem, cl, args.plot)
        else:
            from ..plotting.reachability_plot import plot_capture_game

            plot_capture_game(problem, res, args.plot)
        out["plot"] = str(args.plot)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(out["message"])
        for k in ("capture_note", "evader_note"):
            if k in out:
                print(f"  note: {out[k]}")
        for pid, role in out.get("roles", {}).items():
            print(f"  {pid}: {role}")
    return 0 if success else 1


def _solve(problem: CaptureGameProblem, settings: LevelSetSettings, args: argparse.Namespace,
           out: dict[str, Any]) -> tuple[bool, CaptureGameResult | None, Any]:
    """Open or closed loop; fills ``out``; (success, open-loop result, closed-loop result)."""
    cl = None
    if args.evader_bearing is not None:
        if not math.isfinite(args.evader_bearing):
            raise ValueError("--evader-bearing must be a finite angle in radians")
        cb, close = _progress(args.quiet)
        try:
            cl = closed_loop_pursuit(problem, args.evader_bearing, dt=args.replan_dt,
                                     settings=settings, progress=cb)
        finally:
            close()
        out.update({"mode": "closed_loop", "evader_bearing": args.evader_bearing,
                    "status": cl.status, "message": cl.message,
                    "capture_time": cl.capture_time, "capture_point": None
                    if cl.capture_point is None else np.round(cl.capture_point, 4).tolist(),
                    "replans": cl.replans, "dt": cl.dt,
                    "trajectories": {k: np.round(v, 4).tolist()
                                     for k, v in cl.trajectories.items()},
                    "times": np.round(cl.times, 4).tolist(), "wall_time_s": cl.wall_time})
        return cl.captured, None, cl
    body, res = _open_loop(problem, settings, args)
    out.update({"mode": "open_loop", **body})
    return res.captured, res, cl
