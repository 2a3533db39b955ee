"""Chapter 6: the augmented-set game (Prop. 6.1) against the deterministic game at the same grid.

Prints, per grid, the median wall time of 5 solves of section 6.4's game (scenario
chapter6_stochastic, point capture as the text's Prop. 6.1 and with the scenario's 0.5 m
radius) by :func:`~pe_ros.core.stochastic.stochastic_game.solve_stochastic_game` and by
chapter 4's :func:`~pe_ros.core.capture_game.solve.solve_capture_game` in the drift alone
(``classify=False, paths=False``: the fronts and the capture test, what the augmented game
also does), their ratio (goal: <= 2), both T and the exact reference's, the augmented game's
split (front steps, augmented fields, capture test, covariances); then Prop. 6.1's
probability by ``--samples`` sampled games (seeded) beside beta^2.

    .venv/bin/python benchmarks/stochastic_game.py [--grids 101 201] [--samples 10000]
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import numpy as np

from pe_ros.core.capture_game.problem import CaptureGameProblem, Player
from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.level_set import LevelSetSettings
from pe_ros.core.stochastic.affine_reference import AffineStochasticGame
from pe_ros.core.stochastic.moments import chi2_radius
from pe_ros.core.stochastic.sampled_games import sample_games
from pe_ros.core.stochastic.stochastic_game import solve_stochastic_game
from pe_ros.scenario_file import load


def _problem(sc, flow, r: float) -> CaptureGameProblem:  # type: ignore[no-untyped-def]
    p, e = sc.pursuers[0], sc.evaders[0]
    return CaptureGameProblem(flow, sc.domain, (Player(p.id, p.position, p.max_speed),),
                              Player(e.id, e.position, e.max_speed), capture_radius=r,
                              horizon=sc.simulation.t_max)


def main() -> None:
    """Print the table (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grids", type=int, nargs="+", default=[101, 201])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--samples", type=int, default=10000)
    ap.add_argument("--seed", type=int, default=None)
    args = ap.parse_args()
    sc = load("chapter6_stochastic")
    flow = sc.flow
    A = np.asarray(flow.jacobian(np.zeros((1, 2)), 0.0))[0]
    b = np.asarray(flow.velocity(np.zeros((1, 2)), 0.0))[0]
    Q = np.asarray(flow.diffusion.covariance_rate(np.zeros((1, 2)), 0.0))[0]
    alpha = chi2_radius(0.95, 2)
    p, e = sc.pursuers[0], sc.evaders[0]
    for r in (0.0, sc.simulation.capture_radius):
        ref = AffineStochasticGame(A, b, np.array(p.position), p.max_speed,
                                   np.array(e.position), e.max_speed, Q, Q, alpha,
                                   capture_radius=r)
        T_ref = ref.capture_time(sc.simulation.t_max, scan=100)
        print(f"capture radius {r:g} m: exact reference T = {T_ref:.5f} s (text: 1.88 s)")
        for n in args.grids:
            settings = replace(LevelSetSettings(), grid_shape=(n, n))
            aug_p, det_p = _problem(sc, flow, r), _problem(sc, flow.drift, r)
            solve_stochastic_game(aug_p, settings)            # warm the compiled kernels
            solve_capture_game(det_p, settings, classify=False, paths=False)
            ta, td, split = [], [], []
            for _ in range(args.runs):
                t0 = time.perf_counter()
                ra = solve_stochastic_game(aug_p, settings)
                ta.append(time.perf_counter() - t0)
                split.append(ra.timings)
                t0 = time.perf_counter()
                rd = solve_capture_game(det_p, settings, classify=False, paths=False)
                td.append(time.perf_counter() - t0)
            ma, md = statistics.median(ta), statistics.median(td)
            print(f"  {n:4d} nodes: augmented T = {ra.capture_time:.5f} s "
                  f"({ra.capture_time - T_ref:+.5f}), deterministic T = "
                  f"{rd.capture_time:.5f} s; median {ma:.3f} s vs {md:.3f} s: ratio "
                  f"{ma / md:.2f} (goal <= 2)")
            parts = {k: statistics.median(t[k] for t in split)
                     for k in ("steps_secs", "augment_secs", "capture_test_secs",
                               "covariance_secs")}
            print("        augmented game's medians: " + ", ".join(
                f"{k.removesuffix('_secs')} {v:.3f} s" for k, v in parts.items()))
    if args.samples:
        r = sc.simulation.capture_radius
        seed = sc.simulation.seed if args.seed is None else args.seed
        ref = AffineStochasticGame(A, b, np.array(p.position), p.max_speed,
                                   np.array(e.position), e.max_speed, Q, Q, alpha,
                                   capture_radius=r)
        T = ref.capture_time(sc.simulation.t_max, scan=100)
        for strategy in ("feedback", "open_loop"):
            t0 = time.perf_counter()
            s = sample_games(ref, args.samples, seed=seed, T=T, t_end=T + 0.5,
                             pursuer=strategy)
            lo, hi = s.interval
            print(f"sampled games ({strategy} pursuer, {s.n}, seed {s.seed}, dt {s.dt} s): "
                  f"captured by T={T:.4f} s: {s.probability:.4f} (99 % CP [{lo:.4f}, "
                  f"{hi:.4f}]) against beta^2 = 0.9025; by T + 0.25 s: "
                  f"{s.probability_by(T + 0.25):.4f}, by T + 0.5 s: "
                  f"{s.probability_by(T + 0.5):.4f} ({time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
