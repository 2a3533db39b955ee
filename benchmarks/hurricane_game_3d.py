"""The whole hurricane game of section 5.5 (eqs. 123-124): time and peak memory per grid.

What ``pe-ros solve reach chapter5_hurricane --grid N --band B`` computes, timed in one
child process per grid: Prop. 5.1's assignment (every pursuer's front until its first evader
start point), then both teams' games (fronts, capture test, the redundant / active / guard
classification of Definition 4.5 - one reduced game per removable pursuer - and the back-
traced paths), WENO5 (the ``default`` preset's scheme; ``--preset fast``: ENO2) with TVD-RK2
(``--rk-order 2``, the default here; ``--rk-order 0``: the preset's RK3) on the 3D narrow
band of ``--band`` cells, point capture. RK2 is a third fewer stages; at 129^3 (band 5) it
moved T_1 / T_2 by +2.9e-5 / +2.3e-5 s against RK3 (1.178666 / 0.743429 s against 1.178638 /
0.743406 s; the extremals 1.1765 / 0.7428 s: the level set's error against them +0.0022 /
+0.0006 s either way), far inside the extremals' tolerance, so the game's time is measured
with it (docs/chapter5.md, 2026-12-18; ``pe-ros solve reach`` keeps RK3). Each child first
solves the 25^3 game once (numba cache load and the import-time memory peak, excluded), then
resets its peak resident memory (Linux VmHWM) and times ``--repeats`` solves (median);
printed: the median wall time, its phases (assignment, fronts, classification, paths) from
the solver's own timings, the steps, T_1 and T_2, and the peak resident memory of the solves
(the process's resident base of imports included, printed apart).

Baseline in the same run: the 33^3 dense game (the grid ``solve reach`` uses by default) and
the ratio of each grid's time to it; the issue's goal is the 128^3 game in < 30 s on 2 cores
with peak memory < 2 GB.

The solve is the one sweep of ``solve_team_game`` (every front grown once, each team's
game resumed from its checkpoint); ``--separate`` also times, after each grid's sweep and
in its own child, the separate games (Prop. 5.1's fronts, then each team's game from t0:
``one_sweep=False``), the baseline of the sweep in the same run.

Usage: ``python benchmarks/hurricane_game_3d.py [--grids 33,65,129] [--band 8] [--threads 1]
[--repeats 5] [--preset default] [--rk-order 2] [--separate]``
(``--rk-order 0``: the preset's RK3, the figures before 2026-12-18)
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
import warnings
from dataclasses import replace

import numpy as np

from pe_ros.core.capture_game.team_assignment import TeamGameProblem
from pe_ros.core.capture_game.team_game import solve_team_game
from pe_ros.core.level_set.settings import PRESETS, LevelSetSettings
from pe_ros.scenario_file import load
from pe_ros.solvers.reach import grid_shape

GOAL_S = 30.0
GOAL_MB = 2048.0


def _status(key: str) -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return float(line.split()[1]) / 1024
    return float("nan")


def _reset_peak() -> None:
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")


def _problem() -> tuple[TeamGameProblem, object]:
    sc = load("chapter5_hurricane")
    pursuers = tuple((v.id, v.position, v.max_speed) for v in sc.pursuers)
    evaders = tuple((v.id, v.position, v.max_speed) for v in sc.evaders)
    return TeamGameProblem(sc.flow, sc.domain, pursuers, evaders, capture_radius=0.0,
                           horizon=sc.simulation.t_max), sc


def _settings(sc: object, nodes: int, band: float, threads: int,
              preset: str = "default", rk_order: int = 0) -> LevelSetSettings:
    d = sc.domain  # type: ignore[attr-defined]
    s = replace(PRESETS[preset](), grid_shape=grid_shape(d.lower, d.upper, nodes),
                band_cells=band, threads=threads)
    return replace(s, rk_order=rk_order) if rk_order else s


def _phases(res: object) -> dict[str, float]:
    out = {"assignment": res.timings.get("assignment_secs", 0.0)}  # type: ignore[attr-defined]
    for key in ("fronts", "classification", "paths"):
        out[key] = sum(g.timings.get(f"{key}_secs", 0.0)
                       for g in res.games.values() if g is not None)  # type: ignore[attr-defined]
    return out


def child(nodes: int, band: float, threads: int, repeats: int, preset: str,
          rk_order: int = 0, separate: bool = False) -> None:
    """One grid, printed as one JSON line (run in its own process); ``separate``: the
    assignment, then each team's game from t0 (``one_sweep=False``) instead of the one
    sweep."""
    problem, sc = _problem()
    warnings.simplefilter("ignore")
    sweep = False if separate else None
    solve_team_game(problem, _settings(sc, 25, band, threads, preset, rk_order),
                    one_sweep=sweep)  # cache
    base = _status("VmRSS")
    _reset_peak()
    s = _settings(sc, nodes, band, threads, preset, rk_order)
    walls, phases, res = [], [], None
    for _ in range(repeats):
        res = None          # the previous result (its path history) is not part of the peak
        tic = time.perf_counter()
        res = solve_team_game(problem, s, one_sweep=sweep)
        walls.append(time.perf_counter() - tic)
        phases.append(_phases(res))
    assert res is not None
    k = int(np.argsort(walls)[len(walls) // 2])
    steps = sum(g.steps for g in res.games.values() if g is not None)
    print(json.dumps(dict(nodes=nodes, wall=float(np.median(walls)), walls=walls,
                          phases=phases[k], steps=steps,
                          T={e: t for e, t in res.capture_times.items()},
                          teams={e: list(t) for e, t in res.teams.items()},
                          base_mb=base, peak_mb=_status("VmHWM"))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grids", default="33,65,129", help="nodes per axis (33 runs dense)")
    ap.add_argument("--band", type=float, default=8.0, help="band half width [cells]")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--preset", choices=sorted(PRESETS), default="default",
                    help="level-set scheme preset (default: WENO5 + RK3; fast: ENO2 + RK2)")
    ap.add_argument("--rk-order", type=int, choices=(0, 1, 2, 3), default=2,
                    help="TVD-RK order instead of the preset's (0: the preset's; default 2, "
                         "see the module docstring)")
    ap.add_argument("--separate", action="store_true",
                    help="also time the separate games (the assignment, then each team's "
                         "game from t0: one_sweep=False) after each grid's one sweep, in "
                         "the same run")
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--child-separate", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        band = float("inf") if args.band <= 0 else args.band
        child(args.child, band, args.threads, args.repeats, args.preset, args.rk_order,
              args.child_separate)
        return
    print(f"chapter5_hurricane, whole team game (Prop. 5.1 + both teams: fronts, "
          f"classification, paths), preset {args.preset}"
          + (f" with TVD-RK{args.rk_order}" if args.rk_order else "")
          + f", {args.threads} thread(s), medians of "
          f"{args.repeats}; 33^3 dense is the baseline")
    print(f"{'grid':>6} {'band':>5} {'games':>8} {'wall s':>8} {'x 33^3':>7} {'assign':>7} "
          f"{'fronts':>7} "
          f"{'classif':>7} {'paths':>6} {'steps':>6} {'T_1':>7} {'T_2':>7} "
          f"{'base MB':>7} {'peak MB':>7}")
    base_wall = None
    for n in [int(x) for x in args.grids.split(",")]:
        band = 0.0 if n == 33 else args.band
        rows = {}
        for sep in ((False, True) if args.separate else (False,)):
            out = subprocess.run([sys.executable, __file__, "--child", str(n), "--band",
                                  str(band), "--threads", str(args.threads), "--repeats",
                                  str(args.repeats), "--preset", args.preset, "--rk-order",
                                  str(args.rk_order)] + (["--child-separate"] if sep else []),
                                 check=True, capture_output=True, text=True)
            r = rows[sep] = json.loads(out.stdout.strip().splitlines()[-1])
            if n == 33 and not sep:
                base_wall = r["wall"]
            ratio = f"{r['wall'] / base_wall:7.1f}" if base_wall else f"{'-':>7}"
            p = r["phases"]
            T = [t if t is not None else float("nan") for _, t in sorted(r["T"].items())]
            print(f"{n - 1:>4}^3 {'dense' if band == 0 else f'{band:g}':>5} "
                  f"{'separate' if sep else 'sweep':>8} {r['wall']:8.1f} "
                  f"{ratio} {p['assignment']:7.1f} {p['fronts']:7.1f} "
                  f"{p['classification']:7.1f} {p['paths']:6.1f} {r['steps']:6d} "
                  f"{T[0]:7.4f} {T[1]:7.4f} {r['base_mb']:7.0f} {r['peak_mb']:7.0f}")
        if args.separate:
            print(f"       one sweep / separate games: "
                  f"{rows[False]['wall'] / rows[True]['wall']:.2f}x the time")
        r = rows[False]
        if n >= 129:
            verdict = ("met" if r["wall"] < GOAL_S and r["peak_mb"] < GOAL_MB else "NOT met")
            print(f"       goal (< {GOAL_S:.0f} s, < {GOAL_MB / 1024:.0f} GB at 128^3): "
                  f"{verdict}: {r['wall'] / GOAL_S:.1f}x the time budget")


if __name__ == "__main__":
    main()
