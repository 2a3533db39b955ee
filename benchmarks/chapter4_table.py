"""Section 4.5 checks too slow for the test suite: prints example | paper | ours | second method.

* Fig. 25 structure at 151 nodes (default preset): P1 active, P2 and P3 guards (exit 1 if
  not) - a 151-node solve with the re-solved reduced games takes longer than the suite's
  budget;
* Fig. 30 channel (analytic substitute flow) at 101 and 201 nodes along the channel;
* Fig. 31 closed loop (flow 107) at two resolutions vs chapter 3's optimal feedback.

Run: python benchmarks/chapter4_table.py   (about a minute on 2 cores)
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from pe_ros.core.capture_game.closed_loop_pursuit import closed_loop_pursuit
from pe_ros.core.capture_game.problem import problem_from_arrays
from pe_ros.core.capture_game.reachability_examples import one_on_one_107, rankine_three_pursuers
from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.flow.channel_flow import ChannelFlow
from pe_ros.core.level_set import LevelSetSettings
from pe_ros.core.linear_game.linear_flow_game import LinearGameProblem
from pe_ros.core.linear_game.linear_flow_value import MinTimeValue, optimal_strategy, simulate_game
from pe_ros.solvers.reach import grid_shape

A107 = np.array([[0.0, 0.3], [-0.15, 0.0]])


def chapter3(bearing: float | None) -> float:
    prob = LinearGameProblem(A107, -A107 @ np.array([5.0, 5.0]), v_P=4.0, v_E=1.0,
                             l=1e-3 if bearing is None else 0.01)
    value = MinTimeValue.from_problem(prob, horizon=4.0)
    if bearing is None:
        return value.evaluate(np.array([2.0, 2.0])).time
    head = np.array([math.cos(bearing), math.sin(bearing)])
    return simulate_game(prob, [2, 2], [4, 4], pursuer=optimal_strategy(value),
                         evader=lambda _x: head, horizon=3.0, dt=0.001).capture_time


def row(name: str, paper: str, ours: str, other: str, secs: float) -> None:
    print(f"| {name} | {paper} | {ours} | {other} | {secs:.1f} s |", flush=True)


def main() -> int:
    ok = True
    print("| example | paper | ours | second method | wall |")
    print("|---|---|---|---|---|")
    tic = time.perf_counter()
    r = solve_capture_game(rankine_three_pursuers(0.5), LevelSetSettings.default())
    ok &= r.roles == {"P1": "active", "P2": "guard", "P3": "guard"}
    row("Fig. 25 Rankine u3 = 0.5, 151", "4.25, P1 active, P2 P3 guards",
        f"{r.capture_time:.3f}, {r.roles}", "-", time.perf_counter() - tic)
    f = ChannelFlow()
    prob = problem_from_arrays(f, f.domain, [(1, 2), (3, 1)], [4.5, 3.0], (6, 1), 1.0,
                               horizon=4.0)
    for n in (101, 201):
        tic = time.perf_counter()
        r = solve_capture_game(prob, LevelSetSettings.fast(grid_shape=grid_shape(
            (0, 0), (10, 3), n)))
        clear = min(float(np.min(np.linalg.norm(p.positions - [4.5, 1.5], axis=-1)))
                    for p in r.paths.values())
        ok &= clear > 0.5
        row(f"Fig. 30 channel (own flow), {n} fast", "1.44 (its flow)",
            f"{r.capture_time:.3f}, {r.roles}, island clearance {clear:.2f} m", "-",
            time.perf_counter() - tic)
    tic = time.perf_counter()
    v = solve_capture_game(one_on_one_107(), LevelSetSettings.default()).capture_time
    row("Fig. 31 value, 151", "1.08", f"{v:.3f}", f"{chapter3(None):.3f} (ch. 3 value)",
        time.perf_counter() - tic)
    for b, paper in ((math.pi / 2, "0.93"), (math.pi / 4, "1.04")):
        ref = chapter3(b)
        for n, dt in ((81, 0.05), (151, 0.025)):
            tic = time.perf_counter()
            c = closed_loop_pursuit(one_on_one_107(), b, dt=dt,
                                    settings=LevelSetSettings.fast(grid_shape=n))
            row(f"Fig. 31 closed loop b = {b:.4f}, {n} nodes, dt {dt}", paper,
                f"{c.capture_time:.3f} ({c.replans} replans)",
                f"{ref:.3f} (ch. 3 feedback, dt 0.001)", time.perf_counter() - tic)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
