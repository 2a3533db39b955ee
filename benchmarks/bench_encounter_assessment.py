"""Chapter 3 live check (``assess_encounter``) against the accurate value table, same run.

The planner's ``~/assess_encounter`` service answers one pursuer/evader pair with
``assess_encounter`` (a ``MinTimeValue`` table of 601 times x 128 angles over 30 s, built
per call). Baseline in the same run: the same question answered by the accurate table the
tests use as reference (1501 x 256). For each of the four section 3.4 cases (the text's
initial positions of Figs. 16(b)-20(b)) prints the median over ``--repeats`` (>= 5) runs of
``--calls`` calls, the ratio baseline / live (> 1: the live check is cheaper) and the
capture-time difference between the two (accuracy is asserted in
``tests/core/linear_game/test_linear_flow_value.py``; speed is measured only here).

    python benchmarks/bench_encounter_assessment.py [--repeats 7] [--calls 10]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from pe_ros.core.linear_game.linear_flow_game import LinearGameProblem
from pe_ros.core.linear_game.linear_flow_value import MinTimeValue, assess_encounter

CASES = {  # section 3.4: A, and (x_E(0), x_P(0)) of Figs. 16(b)-20(b)
    1: ([[0.0, 10.0], [-5.0, 0.0]], [-0.764, 0.337], [-0.524, 0.336]),
    2: ([[1.4020, -1.0772], [1.4770, 0.7756]], [-0.20, 0.683], [-0.230, 0.579]),
    3: ([[0.3188, -0.4336], [-1.3077, 0.3426]], [0.785, 0.499], [0.926, 0.747]),
    4: ([[1.0, 2.0], [2.0, 1.0]], [0.951, -0.852], [1.265, -1.165]),
}


def median_seconds(fn: Callable[[], object], repeats: int, calls: int) -> float:
    """Median over ``repeats`` runs of the mean time of ``calls`` calls (one warm-up)."""
    fn()
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        runs.append((time.perf_counter() - t0) / calls)
    return float(np.median(runs))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--calls", type=int, default=10)
    args = ap.parse_args()
    if args.repeats < 5:
        ap.error("--repeats must be >= 5 (medians of at least five runs)")
    print(f"{'case':>4} {'live ms':>8} {'reference ms':>13} {'ratio':>6} {'T live s':>9} "
          f"{'|dT| s':>8}")
    for case, (A, xe, xp) in CASES.items():
        p = LinearGameProblem(np.array(A))
        xe_, xp_ = np.array(xe), np.array(xp)
        mid = 0.5 * (xe_ + xp_)
        kw = dict(pursuer_speed=p.v_P, evader_speed=p.v_E, capture_radius=p.l)

        def live(p=p, xe_=xe_, xp_=xp_, mid=mid, kw=kw):  # type: ignore[no-untyped-def]
            return assess_encounter(xp_, xe_, p.flow(mid), p.A, **kw)

        def reference(p=p, xe_=xe_, xp_=xp_):  # type: ignore[no-untyped-def]
            v = MinTimeValue.from_problem(p, horizon=30.0, n_time=1501, n_angle=256)
            return v.evaluate(xe_ - xp_)

        t_live = median_seconds(live, args.repeats, args.calls)
        t_ref = median_seconds(reference, args.repeats, max(1, args.calls // 2))
        T_live, T_ref = live().capture_time, reference().time
        print(f"{case:>4} {t_live * 1e3:>8.2f} {t_ref * 1e3:>13.2f} {t_ref / t_live:>6.1f} "
              f"{T_live:>9.4f} {abs(T_live - T_ref):>8.1e}")


if __name__ == "__main__":
    main()
