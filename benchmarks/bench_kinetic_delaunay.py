"""Algorithm 1 (section 2.5) against rebuilding the Delaunay triangulation with scipy.

For n generators with 1 or 10% of them moving per step (random-walk steps of a tenth of
the mean spacing), prints the median time per step of ``KineticDelaunay.update`` and of
``scipy.spatial.Delaunay`` on the new points, and their ratio (> 1: the update wins).

    python benchmarks/bench_kinetic_delaunay.py [--sizes 100 1000 10000] [--steps 20]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.spatial import Delaunay

from pe_ros.core.relay.kinetic_delaunay import KineticDelaunay, scipy_triangle_set, triangle_set


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 10000])
    ap.add_argument("--steps", type=int, default=20)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    print(f"{'n':>6} {'moving':>7} {'update ms':>10} {'scipy ms':>9} {'ratio':>7} "
          f"{'removed/step':>13} {'checked':>8}")
    for n in args.sizes:
        for moving in (1, max(1, n // 10)):
            P = rng.uniform(0, 1, (n, 2))
            step = 0.1 / np.sqrt(n)
            kd = KineticDelaunay(P)
            t_up, t_sp = [], []
            removed = 0
            steps = args.steps if n <= 1000 else max(3, args.steps // 4)
            for _ in range(steps):
                idx = rng.choice(n, moving, replace=False)
                P = P.copy()
                P[idx] += rng.normal(0, step, (moving, 2))
                t0 = time.perf_counter()
                st = kd.update(P)
                t1 = time.perf_counter()
                Delaunay(P)
                t2 = time.perf_counter()
                t_up.append(t1 - t0)
                t_sp.append(t2 - t1)
                removed += st.removed
            ok = triangle_set(kd.triangles()) == scipy_triangle_set(P)
            up, sp = float(np.median(t_up)), float(np.median(t_sp))
            print(f"{n:>6} {moving:>7} {up * 1e3:>10.3f} {sp * 1e3:>9.3f} "
                  f"{sp / up:>7.2f} {removed / steps:>13.2f} {'ok' if ok else 'DIFF':>8}")


if __name__ == "__main__":
    main()
