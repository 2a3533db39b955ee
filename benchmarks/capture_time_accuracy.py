"""Capture-time error of the level-set solve against converged references (issue 12).

The section 4.5 games where Proposition 4.1 holds (evader not faster than any pursuer),
solved with the ``accurate`` preset (WENO5 + TVD-RK3, re-initialised) at 101, 151, 201
and 401 nodes per axis, twice: with the lattice estimate of earlier versions
(``run_fronts(subcell=False)``: disks of 0.75-1.5 cells, h/4 lattice margin, X_f at the
last uncovered step) and with the sub-cell estimate (``subcell=True``, the default under
Prop. 4.1: small-time ellipses of >= 2 cells, polished margin, secant root, interpolated
X_f; docs/reachability.md, "Capture time below the grid scale").

References (no level set): :func:`~pe_ros.core.capture_game.extremal_usable_set.
extremal_capture` - the root of the exact margin on Zermelo-extremal polygons, with a
point of the usable set before it and a branch-and-bound proof that it is empty after it;
``--converge`` runs it again with halved time step and polygon spacing and tripled
headings and prints the change. For flow (107) also chapter 3's value of the affine game
(support functions, no PDE, l = 1e-5). The channel (Fig. 30) has no reference: its island
and walls shape the sets and extremals see neither; its level-set T is printed for the
refinement only.

Printed: one markdown table, T and (T - T_ref) per grid, before and after, and |X_f -
X_f,ref| in cells. Usage::

    python benchmarks/capture_time_accuracy.py [--grids 101 151 201 401] [--cases ...]
        [--converge] [--cache DIR]

With ``--cache DIR`` the runs can be split over processes (by ``--cases`` / ``--grids``) and
the table printed at the end from the stored results.

About 25 minutes on 2 shared cores with every grid (401 is most of it).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pe_ros.core.capture_game import reachability_examples as ex
from pe_ros.core.capture_game.extremal_usable_set import extremal_capture
from pe_ros.core.capture_game.problem import CaptureGameProblem, problem_from_arrays
from pe_ros.core.capture_game.propagation import run_fronts
from pe_ros.core.flow.channel_flow import ChannelFlow
from pe_ros.core.level_set import LevelSetSettings
from pe_ros.core.linear_game.linear_flow_value import MinTimeValue
from pe_ros.solvers.reach import grid_shape


def channel() -> CaptureGameProblem:
    f = ChannelFlow()
    return problem_from_arrays(f, f.domain, [(1, 2), (3, 1)], [4.5, 3.0], (6, 1), 1.0,
                               horizon=3.0)


@dataclass(frozen=True)
class Example:
    name: str
    make: Callable[[], CaptureGameProblem]
    guess: float                      # where the reference starts looking [s]
    guess_point: tuple[float, float]  # ... and [m]
    paper: str
    reference: bool = True


EXAMPLES = {
    "P1": Example("Rankine {P1} (Fig. 25 sub-game)",
                  lambda: ex.rankine_three_pursuers(0.5, pursuers=(1,), horizon=6.0),
                  5.19, (22.63, 16.82), "5.38"),
    "P1_P2": Example("Rankine {P1, P2} (Fig. 25 sub-game)",
                     lambda: ex.rankine_three_pursuers(0.5, pursuers=(1, 2), horizon=6.0),
                     5.19, (22.72, 17.13), "5.33"),
    "fig26": Example("Rankine u3 = 2 (Fig. 26)",
                     lambda: ex.rankine_three_pursuers(2.0, horizon=2.0),
                     1.50, (14.89, 15.25), "1.31"),
    "flow107": Example("flow (107), value of the game (Fig. 31)",
                       lambda: ex.one_on_one_107(horizon=1.5), 0.977, (4.58, 4.72), "1.08"),
    "channel": Example("channel with island (Fig. 30, our flow)", channel, 1.54, (0.0, 0.0),
                       "1.44 (its own flow)", reference=False),
}


#: the extremal reference's resolution (``--converge`` compares it with a finer run)
REFERENCE_SETTINGS = dict(n_headings=240, max_dt=0.005, ds_near=2e-3)

#: ``--cache DIR``: every reference and level-set result is stored there as one JSON file
#: and read back instead of recomputed, so runs can be split (by ``--cases``, ``--grids``)
#: over processes and the whole table printed at the end from the stored results
CACHE: Path | None = None


def cached(name: str, compute: Callable[[], dict]) -> dict:
    if CACHE is None:
        return compute()
    path = CACHE / f"{name}.json"
    if path.exists():
        return dict(json.loads(path.read_text()))
    out = compute()
    path.write_text(json.dumps(out))
    return out


def reference(e: Example, fine: bool) -> tuple[float, np.ndarray, str]:
    key = next(k for k, v in EXAMPLES.items() if v is e)
    out = cached(f"ref-{key}-{'fine' if fine else 'default'}",
                 lambda: _reference(e, fine))
    return out["T"], np.array(out["X"]), out["note"]


def _reference(e: Example, fine: bool) -> dict:
    tic = time.perf_counter()
    prob = e.make()
    # the finer run halves the time step and the polygon spacing near X_f and triples the
    # initial headings (extremal_capture's own defaults)
    kw = {} if fine else REFERENCE_SETTINGS
    r = extremal_capture(prob.flow, [(p.position, p.max_speed) for p in prob.pursuers],
                         (prob.evader.position, prob.evader.max_speed), guess=e.guess,
                         guess_point=e.guess_point, box=prob.domain, **kw)
    if r.capture_time is None or r.capture_point is None:
        raise RuntimeError(f"{e.name}: the extremal reference found no capture")
    note = (f"before {r.before_margin:+.1e} m at T-{r.certify_dt:g}, empty after "
            f"(lower bound {r.after_lower_bound:+.1e} m), fronts inside the box: "
            f"{r.inside_box} ({time.perf_counter() - tic:.0f} s)")
    return {"T": r.capture_time, "X": r.capture_point.tolist(), "note": note}


def level_set(e: Example, n: int, subcell: bool) -> tuple[float, np.ndarray, float, float]:
    key = next(k for k, v in EXAMPLES.items() if v is e)
    out = cached(f"ls-{key}-{n}-{'subcell' if subcell else 'lattice'}",
                 lambda: _level_set(e, n, subcell))
    return out["T"], np.array(out["X"]), out["h"], out["wall"]


def _level_set(e: Example, n: int, subcell: bool) -> dict:
    prob = e.make()
    lo, hi = prob.domain.lower, prob.domain.upper
    s = LevelSetSettings.accurate(grid_shape=grid_shape(tuple(lo), tuple(hi), n))
    tic = time.perf_counter()
    run = run_fronts(prob, s, t_stop=prob.t0 + prob.horizon, store_history=False,
                     progress=None, cancel=None, subcell=subcell)
    if run.T is None or run.X_f is None:
        raise RuntimeError(f"{e.name} at {n}: {run.status}")
    return {"T": run.T, "X": run.X_f.tolist(), "h": run.grid.min_spacing,
            "wall": time.perf_counter() - tic}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--grids", type=int, nargs="+", default=[101, 151, 201, 401])
    ap.add_argument("--cases", nargs="+", default=list(EXAMPLES), choices=list(EXAMPLES))
    ap.add_argument("--converge", action="store_true",
                    help="run every reference again with finer settings")
    ap.add_argument("--cache", type=Path, default=None,
                    help="store / reuse every result in this directory (one JSON each)")
    args = ap.parse_args()
    global CACHE
    if args.cache is not None:
        args.cache.mkdir(parents=True, exist_ok=True)
        CACHE = args.cache
    print("| example | paper | reference T | nodes | before: T (T - T_ref) | "
          "after: T (T - T_ref) | X_f error before / after [cells] | wall before / after |")
    print("|---|---|---|---|---|---|---|---|")
    notes = []
    worst_201 = 0.0
    for key in args.cases:
        e = EXAMPLES[key]
        if e.reference:
            T_ref, X_ref, note = reference(e, fine=False)
            notes.append(f"{e.name}: T_ref = {T_ref:.6f}, X_f = {np.round(X_ref, 4)}; {note}")
            if args.converge:
                T_fine, X_fine, _ = reference(e, fine=True)
                notes.append(f"{e.name}: finer reference T = {T_fine:.7f} "
                             f"(change {T_fine - T_ref:+.1e} s, X_f moved "
                             f"{np.linalg.norm(X_fine - X_ref):.1e} m)")
            if key == "flow107":
                prob = e.make()
                A = ex.affine_107_flow().jacobian(np.zeros((1, 2)), 0.0)[0]
                k = prob.pursuers[0].max_speed - prob.evader.max_speed
                x = np.subtract(prob.evader.position, prob.pursuers[0].position)
                t3 = MinTimeValue(A, k, 1e-5, horizon=4.0).evaluate(x).time
                notes.append(f"{e.name}: chapter 3 value (l = 1e-5, limit l -> 0 is "
                             f"l / k = 3e-6 higher) {t3:.6f}, extremal - chapter 3 = "
                             f"{T_ref - t3:+.1e} s")
        for n in args.grids:
            T0, X0, h, w0 = level_set(e, n, subcell=False)
            T1, X1, _, w1 = level_set(e, n, subcell=True)
            if e.reference:
                d0, d1 = T0 - T_ref, T1 - T_ref
                x0, x1 = (np.linalg.norm(X0 - X_ref) / h, np.linalg.norm(X1 - X_ref) / h)
                if n == 201:
                    worst_201 = max(worst_201, abs(d1))
                print(f"| {e.name} | {e.paper} | {T_ref:.4f} | {n} | {T0:.4f} ({d0:+.4f}) | "
                      f"{T1:.4f} ({d1:+.4f}) | {x0:.2f} / {x1:.2f} | {w0:.0f} / {w1:.0f} s |",
                      flush=True)
            else:
                print(f"| {e.name} | {e.paper} | - | {n} | {T0:.4f} | {T1:.4f} | - | "
                      f"{w0:.0f} / {w1:.0f} s |", flush=True)
    print()
    for line in notes:
        print("*", line)
    if 201 in args.grids:
        print(f"* largest |T - T_ref| at 201 nodes after: {worst_201:.4f} s (goal 0.01)")
    return 0 if worst_201 < 0.01 else 1


if __name__ == "__main__":
    sys.exit(main())
