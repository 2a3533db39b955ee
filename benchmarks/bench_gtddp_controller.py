"""Cycle time of the GT-DDP controller for k pursuer-evader pairs (gtddp_pursuit settings).

A cycle is one fleet state: every pair re-solves (the worst case, period = dt) or applies its
feedback policy. Prints ms per cycle and the ratio to the 50 ms budget of a 20 Hz loop.

    python benchmarks/bench_gtddp_controller.py [--pairs 1 2 4] [--cycles 20]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from pe_ros.core.flow.expression_flow import ExpressionFlow
from pe_ros.core.gtddp.gtddp import GTDDPSettings
from pe_ros.core.gtddp.receding_horizon import RecedingHorizonPursuit, RecedingHorizonSettings
from pe_ros.core.sim.fleet import FleetSnapshot

BUDGET_MS = 50.0
FLOW = ("0.1*sin(t)*x - 0.2*y", "-0.1*x + 0.4*cos(t)*y")   # section 7.4.3


def snapshot(k: int, t: float, rng: np.random.Generator) -> FleetSnapshot:
    P = rng.uniform(-1, 1, (k, 2))
    E = P + rng.uniform(0.8, 1.5, (k, 1)) * np.stack([np.ones(k), rng.uniform(-1, 1, k)], 1)
    n = 2 * k
    return FleetSnapshot(
        time=t, step=0, ids=tuple(f"p{i}" for i in range(k)) + tuple(f"e{i}" for i in range(k)),
        roles=("pursuer",) * k + ("evader",) * k, positions=np.vstack([P, E]),
        velocities=np.zeros((n, 2)), controls=np.zeros((n, 2)),
        max_speeds=np.array([1.0] * k + [0.8] * k), captured=np.zeros(n, dtype=bool),
        capture_radius=0.1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, nargs="+", default=[1, 2, 4])
    ap.add_argument("--cycles", type=int, default=20)
    args = ap.parse_args()
    flow = ExpressionFlow(FLOW)
    solver = GTDDPSettings(n_steps=40, max_iterations=3, gamma=0.8)
    for k in args.pairs:
        for label, period in (("re-solve every cycle", 1e-6), ("period 0.1 s, dt 0.05", 0.1)):
            ctl = RecedingHorizonPursuit(flow, RecedingHorizonSettings(period=period,
                                                                       solver=solver))
            active = {f"e{i}": f"p{i}" for i in range(k)}
            rng = np.random.default_rng(0)
            ms = []
            for c in range(args.cycles + 1):
                snap = snapshot(k, 0.05 * c, rng)
                tic = time.perf_counter()
                ctl.update(snap, active)
                if c:                                   # cycle 0 loads the numba cache
                    ms.append(1e3 * (time.perf_counter() - tic))
            med = statistics.median(ms)
            print(f"{k} pair(s), {label:22s}: median {med:7.1f} ms/cycle, max {max(ms):7.1f}, "
                  f"{med / BUDGET_MS:5.2f} x the 50 ms budget")


if __name__ == "__main__":
    main()
