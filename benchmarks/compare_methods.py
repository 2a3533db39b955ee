"""Method I vs Method II (section 2.6): the shipped three-target scenario and the
distribution of T_I - T_II over random scenarios.

    python benchmarks/compare_methods.py [--count 100] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pe_ros import scenario_file
from pe_ros.core.relay.method_comparison import compare_methods
from pe_ros.core.relay.multi_target_assignment import run_sequential_pursuit


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--law", default="zermelo", choices=("zermelo", "rols"))
    args = ap.parse_args()
    sc = scenario_file.load("chapter2_three_targets")
    for method in ("I", "II"):
        r = run_sequential_pursuit(sc, method=method, law=args.law)
        caps = ", ".join(f"{o.target_id} by {o.pursuer_id} at {o.capture_time:.2f}s"
                         for o in r.targets)
        print(f"shipped scenario, Method {method:>2}: last capture {r.capture_time:.2f} s "
              f"({caps}); switches {[(round(t, 2), e, p) for t, e, p in r.switches]}")
    start = time.perf_counter()
    cmp = compare_methods(sc, args.count, seed=args.seed, law=args.law)
    print(cmp.summary())
    d = cmp.difference
    hist, edges = np.histogram(d[np.isfinite(d)], bins=8)
    for h, a, b in zip(hist, edges[:-1], edges[1:]):
        print(f"  [{a:6.2f}, {b:6.2f}) s  {'#' * int(h)} {h}")
    print(f"({time.perf_counter() - start:.1f} s wall)")


if __name__ == "__main__":
    main()
