"""The gridded wind (config/flows/synthetic_wind.nc) against the analytic hurricane, same run.

Evaluates the shipped field's trilinear interpolant (``GriddedFlow``) on a dense n^3 grid of
D = [0, 128]^3 (what a level-set solve asks of the flow at each stage): velocity at one time
for all points, velocity with a time per point, and the Jacobian. Baseline in the same run:
the analytic hurricane of eqs. (123)-(124) (``HurricaneFlow``) on the same points. Prints
medians over ``--repeats`` (>= 5) runs, ns per point and the ratio gridded / hurricane.
Then the accuracy of the shipped samples against the formulas they were made from
(tools/make_wind_field.py) at random points and times, and speed_bound against the sampled
maximum. Accuracy is asserted in tests/test_make_wind_field.py and
tests/core/flow/test_gridded_flow.py; speed is measured only here.

    python benchmarks/bench_gridded_wind.py [--repeats 5] [--n 33 65]
"""

from __future__ import annotations

import argparse
import runpy
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import HurricaneFlow
from pe_ros.core.flow.gridded_flow import GriddedFlow
from pe_ros.time_units import nanos_from_seconds
from pe_ros.wind_files import read_wind_file

ROOT = Path(__file__).resolve().parents[1]
D = Box((0.0, 0.0, 0.0), (128.0, 128.0, 128.0))


def median_seconds(fn: Callable[[], object], repeats: int) -> float:
    fn()
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - t0)
    return float(np.median(runs))


def timed_calls(flow: GriddedFlow, hurricane: HurricaneFlow, q: np.ndarray
                ) -> dict[str, tuple[Callable[[], object], Callable[[], object]]]:
    """name -> (gridded call, hurricane call) on the points ``q``."""
    tq = np.full(len(q), 0.7)
    return {"velocity, one time": (lambda: flow.velocity(q, 0.7),
                                   lambda: hurricane.velocity(q, 0.7)),
            "velocity, time/point": (lambda: flow.velocity(q, tq),
                                     lambda: hurricane.velocity(q, 0.7)),
            "jacobian, one time": (lambda: flow.jacobian(q, 0.7),
                                   lambda: hurricane.jacobian(q, 0.7))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--n", type=int, nargs="+", default=[33, 65])
    args = ap.parse_args()
    flow = GriddedFlow(read_wind_file(ROOT / "config/flows/synthetic_wind.nc"),
                       time_outside="periodic")
    hurricane = HurricaneFlow([[0.2, 0.3, 0], [-0.15, 0.1, 0], [0, 0, 0]], [55, 40, 0], 128)
    print(f"{'grid':>6} {'call':<22} {'gridded ms':>11} {'ns/point':>9} "
          f"{'hurricane ms':>13} {'ratio':>6}")
    for n in args.n:
        ax = np.linspace(0.0, 128.0, n)
        q = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3)
        calls = timed_calls(flow, hurricane, q)
        for name, (gridded, analytic) in calls.items():
            tg = median_seconds(gridded, args.repeats)
            ta = median_seconds(analytic, args.repeats)
            print(f"{n:>4}^3 {name:<22} {tg * 1e3:>11.1f} {nanos_from_seconds(tg / len(q)):>9d} "
                  f"{ta * 1e3:>13.1f} {tg / ta:>6.1f}")
    tool = runpy.run_path(str(ROOT / "tools" / "make_wind_field.py"))
    rng = np.random.default_rng(1)
    p = rng.uniform(0.0, 128.0, (200_000, 3))
    t = rng.uniform(0.0, tool["PERIOD"], len(p))
    w = flow.velocity(p, t)
    err = np.linalg.norm(w - tool["synthetic_wind"](*p.T, t), axis=-1)
    aloft = p[:, 2] >= 24.0
    print(f"samples vs formulas over D and a period ({len(p)} points): max {err.max():.2f} m/s, "
          f"rms {np.sqrt(np.mean(err**2)):.3f}; z >= 24 m: max {err[aloft].max():.2f}, "
          f"rms {np.sqrt(np.mean(err[aloft] ** 2)):.3f}")
    print(f"speed_bound(D) {flow.speed_bound(D):.2f} m/s (whole grid {flow.speed_bound():.2f}),"
          f" sampled max {np.linalg.norm(w, axis=-1).max():.2f}")


if __name__ == "__main__":
    main()
