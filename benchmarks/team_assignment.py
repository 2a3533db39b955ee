"""Prop. 5.1 (greedy) against the min-max assignment rule: T_o(greedy) - T_o(min-max).

Two parts (docs/chapter5.md quotes both):

1. ``--random N`` games per size (default 100) in a uniform flow, where both rules and their
   outcome are exact closed forms (:mod:`pe_ros.core.capture_game.ball_cover`): every
   player drifts alike, so the reachable sets are balls; Prop. 5.1's first-entry times
   are the roots of ``|X_E0 - X_P0 - w t| = u t`` and a team's capture time is the first
   time the evader's ball is covered by its pursuers' (eq. 113). The hurricane example's
   scales: D = [0, 128]^3, starts uniform in [20, 108]^3, pursuers at 30-50 m/s, evaders
   at 15-20 m/s, ``--sizes`` pursuers x evaders (default 5x2 and 6x3). Printed: the
   distribution of ``T_o(greedy) - T_o(min-max)`` [s] (greedy's T_o is inf when it
   leaves an evader without a pursuer: counted apart), and how often the rules agree.
2. The shipped ``chapter5_hurricane`` scenario by level sets (``--grid`` nodes per axis,
   default 33; ``--band`` cells, default dense; ``--no-hurricane`` skips it), both rules:
   teams, the team table's predicted T_j, each rule's team game (``solve_team_game``: T_j,
   T_o), and the second method: the Zermelo extremals' meeting of each sub-team's and the
   evader's fronts near the level set's X_f
   (:func:`~pe_ros.core.capture_game.zermelo_shooting.fronts_meet`).

    .venv/bin/python benchmarks/team_assignment.py                  # ~5 min on one core
    .venv/bin/python benchmarks/team_assignment.py --random 100 --no-hurricane
    .venv/bin/python benchmarks/team_assignment.py --random 0 --grid 65 --band 8
"""

from __future__ import annotations

import argparse
import math
import time
import warnings

import numpy as np

from pe_ros.core.capture_game.ball_cover import first_entry_time, team_table
from pe_ros.core.capture_game.team_assignment import (
    EntryTimes,
    greedy_teams,
    min_max_partition,
)


def random_game(rng: np.random.Generator, n: int, m: int) -> tuple[np.ndarray, ...]:
    """Starts and speeds of one random game at the hurricane example's scales."""
    return (rng.uniform(20, 108, (n, 3)), rng.uniform(30, 50, n),
            rng.uniform(20, 108, (m, 3)), rng.uniform(15, 20, m))


def exact_outcomes(P: np.ndarray, u: np.ndarray, E: np.ndarray, v: np.ndarray
                   ) -> tuple[float, float, bool]:
    """(T_o greedy, T_o min-max, same partition) by the closed forms."""
    n, m = len(P), len(E)
    t = np.array([[first_entry_time(P[i], u[i], E[k]) for k in range(m)] for i in range(n)])
    entry = EntryTimes(tuple(f"P{i}" for i in range(n)), tuple(f"E{k}" for k in range(m)),
                       t, (), np.zeros((n, m, 2)), np.zeros((n, m, 2)), math.inf)
    teams, _ = greedy_teams(entry)
    greedy = np.array([next(k for k in range(m) if f"P{i}" in teams[f"E{k}"])
                       for i in range(n)])
    table = team_table(E, v, P, u)
    masks = [sum(1 << i for i in range(n) if greedy[i] == j) for j in range(m)]
    T_g = max(float(table[masks[j], j]) for j in range(m))
    a, T_mm = min_max_partition(table, prefer=greedy)
    return T_g, T_mm, bool(np.array_equal(a, greedy))


def random_part(count: int, sizes: list[tuple[int, int]], seed: int) -> None:
    rng = np.random.default_rng(seed)
    for n, m in sizes:
        tic = time.perf_counter()
        diffs, rel, same, starved = [], [], 0, 0
        for _ in range(count):
            T_g, T_mm, eq = exact_outcomes(*random_game(rng, n, m))
            assert T_mm <= T_g * (1 + 1e-9)
            same += eq
            if not math.isfinite(T_g):
                starved += 1
                continue
            diffs.append(T_g - T_mm)
            rel.append((T_g - T_mm) / T_g)
        d, r = np.array(diffs), np.array(rel)
        q = np.quantile(d, [0.5, 0.75, 0.9, 1.0])
        print(f"\n{n} pursuers x {m} evaders, {count} games (seed {seed}, exact model: "
              f"uniform flow, {time.perf_counter() - tic:.0f} s)")
        print(f"  same partition: {same}/{count}; greedy leaves an evader without a "
              f"pursuer (T_o = inf): {starved}/{count}")
        print(f"  T_o(greedy) - T_o(min-max) over the other {len(d)} [s]: zero (< 1e-9) in "
              f"{int(np.sum(d < 1e-9))}, mean {d.mean():.4f}, median {q[0]:.4f}, "
              f"75% {q[1]:.4f}, 90% {q[2]:.4f}, max {q[3]:.4f}")
        print(f"  relative to T_o(greedy): mean {r.mean():.2%}, 90% {np.quantile(r, 0.9):.2%},"
              f" max {r.max():.2%}")
        edges = [0, 1e-9, 0.05, 0.1, 0.2, 0.5, 1.0, np.inf]
        hist, _ = np.histogram(d, bins=edges)
        labels = ["0", "(0,0.05]", "(0.05,0.1]", "(0.1,0.2]", "(0.2,0.5]", "(0.5,1]", ">1"]
        print("  histogram [s]: " + ", ".join(f"{k}: {c}" for k, c in zip(labels, hist)))


def extremal_meetings(prob, evader, team, game, near):  # type: ignore[no-untyped-def]
    """Every sub-team (1..3 pursuers) whose fronts and the evader's meet within ``near``
    [m] of the level set's X_f, by shooting from it (the second method)."""
    import itertools

    from pe_ros.core.capture_game.zermelo_shooting import fronts_meet

    start = {p.id: (np.array(p.position), p.max_speed) for p in (*prob.pursuers,
                                                                 *prob.evaders)}
    out = []
    for k in (1, 2, 3):
        for sub in itertools.combinations(team, k):
            try:
                meet = fronts_meet(prob.flow, [start[p] for p in (*sub, evader)],
                                   game.capture_point, game.capture_time)
            except ValueError:
                continue
            if np.linalg.norm(meet.point - game.capture_point) < near:
                out.append((sub, meet))
    return out


def hurricane_part(grid: int, preset: str, band: float) -> None:
    from dataclasses import replace

    from pe_ros.core.capture_game.team_game import TeamGameProblem, solve_team_game
    from pe_ros.core.level_set import PRESETS
    from pe_ros.scenario_file import load

    sc = load("chapter5_hurricane")
    prob = TeamGameProblem(sc.flow, sc.domain,
                           tuple((v.id, v.position, v.max_speed) for v in sc.pursuers),
                           tuple((v.id, v.position, v.max_speed) for v in sc.evaders),
                           horizon=sc.simulation.t_max)
    settings = replace(PRESETS[preset](), grid_shape=grid, band_cells=band,
                       history_interval=None)
    h = 128.0 / (grid - 1)
    print(f"\nchapter5_hurricane by level sets, {grid}^3, preset {preset}, band {band} cells "
          f"(text: P1, P2, P5 -> E1, P3, P4 -> E2; T_1 = 1.20, T_2 = 0.76, T_o = 1.20)")
    for rule in ("prop_5_1", "min_max"):
        tic = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = solve_team_game(prob, settings, rule=rule, paths=False)
        a = res.assignment
        teams = "; ".join(f"{e} <- {', '.join(t) or '-'}" for e, t in a.teams.items())
        print(f"  {rule:9s} {teams}   T_j = " + ", ".join(
            f"{e}: {'-' if t is None else f'{t:.3f}'}" for e, t in res.capture_times.items())
            + f"   T_o = {res.overall_capture_time}   ({time.perf_counter() - tic:.0f} s)")
        if a.predicted is not None:
            print("            table's T_j: " + ", ".join(
                f"{e}: {t:.3f}" for e, t in a.predicted.items()))
        print("            by Zermelo extremals (fronts meeting within 2 cells of X_f):")
        for e, game in res.games.items():
            if game is not None and game.capture_point is not None:
                for team, meet in extremal_meetings(prob, e, a.teams[e], game, 2 * h):
                    print(f"              {e} with {', '.join(team)}: T = {meet.time:.4f} s "
                          f"at {np.round(meet.point, 2).tolist()} (level set "
                          f"{game.capture_time:.4f} s at "
                          f"{np.round(game.capture_point, 2).tolist()})")
        if rule == "prop_5_1":
            print("            first-entry times [s] (rows " + ", ".join(a.entry.pursuers)
                  + f"; inf: after t_end = {a.entry.t_end:.3f}):")
            for pid, row in zip(a.entry.pursuers, a.entry.times):
                print(f"              {pid}: " + "  ".join(f"{x:7.3f}" for x in row))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--random", type=int, default=100, help="random games per size")
    ap.add_argument("--sizes", nargs="+", default=["5x2", "6x3"], help="PURSUERSxEVADERS")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--no-hurricane", action="store_true")
    ap.add_argument("--grid", type=int, default=33)
    ap.add_argument("--preset", default="default")
    ap.add_argument("--band", type=float, default=float("inf"),
                    help="narrow-band half width in cells (default: dense)")
    args = ap.parse_args()
    if args.random > 0:
        sizes = [tuple(int(x) for x in s.split("x")) for s in args.sizes]
        random_part(args.random, sizes, args.seed)      # type: ignore[arg-type]
    if not args.no_hurricane:
        hurricane_part(args.grid, args.preset, args.band)


if __name__ == "__main__":
    main()
