"""Time-to-intercept (eq. 7) and full assignment per step at 1000 pursuers x 100 targets.

Baseline in the same run: the scalar brentq solver (``time_to_intercept``) per pair.
Prints seconds per call and ratios. Goal: >= 100 assignments per second.

    python benchmarks/bench_time_to_intercept.py [--pursuers 1000] [--targets 100]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pe_ros.core.flow.flow_models import UniformTimeVaryingFlow
from pe_ros.core.relay.multi_target_assignment import assign_targets
from pe_ros.core.relay.zermelo import time_to_intercept, time_to_intercept_batch


def best_of(fn, repeats: int) -> float:  # type: ignore[no-untyped-def]
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pursuers", type=int, default=1000)
    ap.add_argument("--targets", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=15)
    args = ap.parse_args()
    n, m = args.pursuers, args.targets
    flow = UniformTimeVaryingFlow(["-0.2 - 0.2*cos(t)", "0.3"], speed_bound=0.5)
    rng = np.random.default_rng(0)
    P, E = rng.uniform(-10, 20, (n, 2)), rng.uniform(-10, 20, (m, 2))
    u = np.full(n, 1.2)
    t = 1.3
    k = 300
    idx = rng.integers(0, n, k), rng.integers(0, m, k)
    t0 = time.perf_counter()
    for i, j in zip(*idx):
        time_to_intercept(P[i], E[j], 1.2, flow, t)
    scalar_per_pair = (time.perf_counter() - t0) / k
    scalar_full = scalar_per_pair * n * m
    batch = best_of(lambda: time_to_intercept_batch(P, E, u, flow, t), args.repeats)
    res = time_to_intercept_batch(P, E, u, flow, t)
    ref = np.array([time_to_intercept(P[i], E[j], 1.2, flow, t).time for i, j in zip(*idx)])
    err = float(np.max(np.abs(res.time[idx] - ref)))
    print(f"eq. (7), {n} x {m} pairs, chapter 2 wind, t_k = {t}")
    print(f"  scalar brentq (baseline)     {scalar_full * 1e3:9.1f} ms  (measured on {k} pairs)")
    print(f"  vectorised batch             {batch * 1e3:9.1f} ms  x{scalar_full / batch:,.0f}"
          f"  (max |dT| vs brentq {err:.1e} s, {res.iterations} Newton steps)")
    for method in ("I", "II"):
        for prune in (False, True):
            s = best_of(lambda mt=method, pr=prune: assign_targets(P, u, E, flow, t, method=mt,
                                                                 prune=pr),
                        args.repeats)
            a = assign_targets(P, u, E, flow, t, method=method, prune=prune)
            print(f"  assignment Method {method:>2} prune={prune!s:5} {s * 1e3:9.1f} ms  "
                  f"{1 / s:7.1f} /s  x{scalar_full / s:,.0f}  ({a.solved_pairs} pairs solved,"
                  f" {a.rounds} rounds)")


if __name__ == "__main__":
    main()
