"""Eq. (97) level sets against the forbidden-region rule (eq. 86) under grid refinement.

The chapter 4 examples where some pursuer is slower than the evader (Fig. 25 with u3 = 0.5
and its sub-games, Figs. 27 and 28), each solved by

* ``LS``: :func:`~pe_ros.core.capture_game.solve.solve_capture_game` (default preset; the
  evader's front slowed to ``min_i u_bar_i`` inside the pursuers' sets, eq. 97; the lattice
  capture test), at ``--ls-grids`` nodes per axis;
* ``FR``: :func:`~pe_ros.core.capture_game.forbidden_region.solve_forbidden_region`
  (semi-Lagrangian Bellman steps, the evader's set cut by the slower pursuers' sets after
  every step, no modified speed), at ``--fr-grids`` with ``dt = --fr-dt * 100 / (N - 1)``
  (the step refined with the grid).

Printed per run: T [s], X_f, and diagnostics of the level-set run at T: the pursuers
whose set is empty there (``min phi > 0``: lost to the grid, see
``tests/core/capture_game/test_forbidden_region.py``), the sub-cell margin of the fields
at T (:func:`~pe_ros.core.capture_game.usable_set.usable_margin_subcell`, in cells:
negative = a pocket the lattice test counted as captured) and the result's
``undecided_at_grid`` flag. The prop. 4.1 sub-games (P1, P1+P2) are there as controls:
no slower pursuer, so both methods solve eq. (88).

    .venv/bin/python benchmarks/forbidden_region_refinement.py            # ~20 min, 1 core
    .venv/bin/python benchmarks/forbidden_region_refinement.py --cases fig28 \\
        --ls-grids 81 121 --fr-grids 101 201
    .venv/bin/python benchmarks/forbidden_region_refinement.py --fronts 1.0 \\
        --cases fig25 fig27 fig28 --ls-grids 161 --fr-grids 201   # each slow front
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from pe_ros.core.capture_game import reachability_examples as ex
from pe_ros.core.capture_game.forbidden_region import (
    ForbiddenRegionSettings,
    solve_forbidden_region,
)
from pe_ros.core.capture_game.propagation import run_fronts
from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.capture_game.usable_set import usable_margin_subcell
from pe_ros.core.capture_game.zermelo_extremals import shoot_extremals
from pe_ros.core.level_set import LevelSetSettings
from pe_ros.core.level_set.grid import Grid

CASES = {
    "fig25": (lambda: ex.rankine_three_pursuers(0.5, horizon=6.0), 4.25),
    "fig25_P1_P3": (lambda: ex.rankine_three_pursuers(0.5, pursuers=(1, 3), horizon=6.0),
                    5.04),
    "fig25_P1_P2": (lambda: ex.rankine_three_pursuers(0.5, pursuers=(1, 2), horizon=6.0),
                    5.33),
    "fig25_P1": (lambda: ex.rankine_three_pursuers(0.5, pursuers=(1,), horizon=6.0), 5.38),
    "fig27": (lambda: ex.rankine_four_slow_pursuers(horizon=2.5), 1.99),
    "fig28": (lambda: ex.faster_evader(True, horizon=2.5), 1.71),
}


def _fmt(x: float | None, nd: int = 3) -> str:
    return "escape" if x is None else f"{x:.{nd}f}"


def run_level_set(name: str, n: int) -> dict:
    prob = CASES[name][0]()
    tic = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = solve_capture_game(prob, LevelSetSettings.default(grid_shape=n),
                                 classify=False, paths=False)
    secs = time.perf_counter() - tic
    grid = res.grid
    assert grid is not None
    h = grid.min_spacing
    lost = [p.id for p in prob.pursuers if float(np.min(res.fields[p.id])) > 0.0]
    sub = None
    if res.captured:
        m, _, _ = usable_margin_subcell(grid, res.fields[prob.evader.id],
                                        [res.fields[p.id] for p in prob.pursuers],
                                        prob.capture_radius, window=np.inf)
        sub = m / h
    return dict(T=res.capture_time, X=res.capture_point, lost=lost, sub=sub,
                flag=getattr(res, "undecided_at_grid", None), secs=secs)


def run_forbidden(name: str, n: int, dt100: float) -> dict:
    prob = CASES[name][0]()
    dt = dt100 * 100.0 / (n - 1)
    tic = time.perf_counter()
    res = solve_forbidden_region(prob, ForbiddenRegionSettings(grid_shape=n, dt=dt))
    return dict(T=res.capture_time, X=res.capture_point, dt=dt,
                secs=time.perf_counter() - tic)


def front_shortfall(name: str, n_ls: int, n_fr: int, t_check: float, dt100: float
                    ) -> list[tuple[str, float, float]]:
    """Per pursuer slower than the evader: ``max phi / h`` of each method's field at
    ``t_check`` over the endpoints of that pursuer's Zermelo extremals (every endpoint of
    an admissible path is in the exact reachable set, caustics or not, so an exact method
    has ``phi <= 0`` there; a positive value is reach the grid lost)."""
    prob = CASES[name][0]()
    v = prob.evader.max_speed
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ls = run_fronts(prob, LevelSetSettings.default(grid_shape=n_ls), t_stop=t_check,
                        store_history=False, progress=None, cancel=None)
    fr = solve_forbidden_region(prob, ForbiddenRegionSettings(
        grid_shape=n_fr, dt=dt100 * 100.0 / (n_fr - 1)), t_stop=t_check)
    g_fr = Grid.from_box(prob.domain, n_fr)
    out = []
    for p in prob.pursuers:
        if p.max_speed >= v:
            continue
        fan = shoot_extremals(prob.flow, p.position, p.max_speed, prob.t0, [t_check],
                              n_headings=360).positions[0]
        a = float(np.max(ls.grid.interpolate(ls.fields_T[p.id], fan))) / ls.grid.min_spacing
        b = float(np.max(g_fr.interpolate(fr.fields[p.id], fan))) / g_fr.min_spacing
        out.append((p.id, a, b))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--ls-grids", nargs="*", type=int, default=[81, 121, 161])
    ap.add_argument("--fr-grids", nargs="*", type=int, default=[101, 201, 401])
    ap.add_argument("--fr-dt", type=float, default=0.1,
                    help="FR time step at 101 nodes [s]; scaled by 100 / (N - 1)")
    ap.add_argument("--fronts", type=float, default=None, metavar="T_CHECK",
                    help="instead: each slower pursuer's front at T_CHECK against its "
                         "Zermelo extremals (LS at the first --ls-grids, FR at the first "
                         "--fr-grids)")
    args = ap.parse_args()
    if args.fronts is not None:
        print(f"max phi / h at the extremal endpoints, t = {args.fronts} s (> 0: reach "
              f"lost; LS {args.ls_grids[0]}, FR {args.fr_grids[0]} nodes)")
        for name in args.cases:
            for pid, a, b in front_shortfall(name, args.ls_grids[0], args.fr_grids[0],
                                             args.fronts, args.fr_dt):
                print(f"{name:12s} {pid:3s} LS {a:+8.2f}  FR {b:+8.2f}", flush=True)
        return
    print(f"{'case':12s} {'method':6s} {'N':>4s} {'T [s]':>7s} {'X_f':>16s}  "
          f"{'diagnostics':40s} {'secs':>6s}")
    for name in args.cases:
        paper = CASES[name][1]
        for n in args.ls_grids:
            r = run_level_set(name, n)
            X = "-" if r["X"] is None else np.array2string(np.round(r["X"], 2))
            diag = (f"lost={','.join(r['lost']) or '-'} subcell={_fmt(r['sub'], 2)} h "
                    f"flag={r['flag']}")
            print(f"{name:12s} {'LS':6s} {n:4d} {_fmt(r['T']):>7s} {X:>16s}  {diag:40s} "
                  f"{r['secs']:6.1f}", flush=True)
        for n in args.fr_grids:
            r = run_forbidden(name, n, args.fr_dt)
            X = "-" if r["X"] is None else np.array2string(np.round(r["X"], 2))
            diag = f"dt={r['dt']:.4f}"
            print(f"{name:12s} {'FR':6s} {n:4d} {_fmt(r['T']):>7s} {X:>16s}  {diag:40s} "
                  f"{r['secs']:6.1f}", flush=True)
        print(f"{name:12s} paper T = {paper} (printed, for comparison only)", flush=True)


if __name__ == "__main__":
    main()
