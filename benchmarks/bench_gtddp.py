"""Per-iteration time of GT-DDP on the pendulum game (section 7.4.1) with 500 time steps.

Baseline in the same run: ordinary continuous-time DDP (the same solver with the maximiser
removed, ``v = 0``) on the same pendulum. Goal from the issue: < 4 ms per GT-DDP iteration
(a numpy implementation ~20 ms, a C++ library ~1.4 ms). Compilation is excluded by a warm-up.

Usage: ``python benchmarks/bench_gtddp.py [--repeats 20]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pe_ros.core.gtddp.game_problems import InvertedPendulumGame, pendulum_scenario
from pe_ros.core.gtddp.gtddp import GTDDPResult, solve_gtddp


def _ms_per_iteration(solve, repeats: int) -> tuple[float, float, GTDDPResult]:
    solve()  # warm-up: numba compilation / cache load
    samples = []
    result = None
    for _ in range(repeats):
        tic = time.perf_counter()
        result = solve()
        samples.append((time.perf_counter() - tic) / max(result.iterations, 1))
    assert result is not None
    return 1e3 * float(np.median(samples)), 1e3 * float(np.min(samples)), result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--n-steps", type=int, default=500)
    args = parser.parse_args()
    sc = pendulum_scenario(n_steps=args.n_steps)
    ddp_game = InvertedPendulumGame(with_disturbance=False)

    def gt() -> GTDDPResult:
        return sc.solve()

    def ddp() -> GTDDPResult:
        return solve_gtddp(ddp_game, sc.x0, 0.0, sc.t_f, u_init=[0.0], settings=sc.settings)

    gt_med, gt_min, gt_res = _ms_per_iteration(gt, args.repeats)
    dd_med, dd_min, dd_res = _ms_per_iteration(ddp, args.repeats)
    print(f"pendulum, n_steps = {args.n_steps}, gamma = {sc.settings.gamma}")
    print(f"GT-DDP : {gt_med:6.3f} ms/iteration (min {gt_min:.3f}), "
          f"{gt_res.iterations} iterations, cost {gt_res.cost:.6f}, {gt_res.status}")
    print(f"DDP    : {dd_med:6.3f} ms/iteration (min {dd_min:.3f}), "
          f"{dd_res.iterations} iterations, cost {dd_res.cost:.6f}, {dd_res.status}")
    print(f"ratio GT-DDP / DDP: {gt_med / dd_med:.2f}")
    t = gt_res.timings_s
    it = max(gt_res.iterations, 1)
    print("GT-DDP split per iteration (ms): "
          f"linearize {1e3 * t['linearize_s'] / it:.3f}, "
          f"backward {1e3 * t['backward_s'] / it:.3f}, "
          f"forward {1e3 * t['forward_s'] / it:.3f}")  # fmt: skip
    print(f"goal < 4 ms/iteration: {'met' if gt_med < 4.0 else 'NOT met'}")


if __name__ == "__main__":
    main()
