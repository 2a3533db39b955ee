"""Euler-Maruyama speed: 10^5 trajectories of section 6.4's flow (138) to t = 2.

Times :func:`pe_ros.core.stochastic.sampling.euler_maruyama` (numpy, vectorised over the
trajectories) for 10^5 trajectories from [12, 12] under u = 2[cos pi/4, sin pi/4], and in
the same run two references: the baseline, a plain Python loop over the steps of one
trajectory (numpy scalars, the step of the sampler) scaled by 10^5, and the floor, the
time to draw the 2 x 10^5 x steps standard normals alone (no method that draws them with
numpy can be faster). Medians of ``--repeats`` runs, for each step ``--dt``. Last column:
the exact Gaussian transition of this affine flow (:func:`.sampling.affine_exact`) at the
same step; its law at the step times is exact at any dt (Euler-Maruyama's is O(dt) off),
so a coarse step costs path resolution only, not accuracy.

Usage: ``python benchmarks/stochastic_sampling.py [--repeats 5] [--dt 0.01 0.02 0.05]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pe_ros.core.flow.flow_models import AffineFlow
from pe_ros.core.flow.stochastic_flow import ConstantDiffusion, StochasticFlow
from pe_ros.core.stochastic.sampling import affine_exact, euler_maruyama, euler_maruyama_step

A = np.array([[0.2, 0.3], [-0.15, 0.1]])
FLOW = StochasticFlow(AffineFlow.about(A, [15.0, 15.0]), ConstantDiffusion(0.25 * np.eye(2)))
U = 2.0 * np.array([np.cos(np.pi / 4), np.sin(np.pi / 4)])
N, T = 100_000, 2.0


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def draw_normals(steps: int) -> None:
    """The floor: only the standard normals the sampler draws."""
    rng = np.random.default_rng(0)
    buf = np.empty((N, 2))
    for _ in range(steps):
        rng.standard_normal(out=buf)


def one_trajectory(dt: float, seed: int) -> np.ndarray:
    """The baseline: one trajectory, a Python loop over the steps."""
    rng = np.random.default_rng(seed)
    x = np.array([[12.0, 12.0]])
    steps = int(round(T / dt))
    for k in range(steps):
        dw = rng.standard_normal((1, 2)) * np.sqrt(dt)
        x = euler_maruyama_step(FLOW, x, U, k * dt, dt, dw)
    return x


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--dt", type=float, nargs="+", default=[0.01, 0.02, 0.05])
    args = parser.parse_args()
    print(f"{N} trajectories of flow (138) to t = {T} s, medians of {args.repeats}")
    print(f"{'dt [s]':>8} {'steps':>6} {'sampler [s]':>12} {'normals only [s]':>17} "
          f"{'loop x N [s]':>13} {'speed-up':>9} {'exact transition [s]':>21}")
    for dt in args.dt:
        steps = int(round(T / dt))
        sampler = median_time(
            lambda dt=dt: euler_maruyama(FLOW, [12.0, 12.0], U, T, n_paths=N, dt=dt, seed=0),
            args.repeats)
        floor = median_time(lambda steps=steps: draw_normals(steps), args.repeats)
        loop = median_time(lambda dt=dt: one_trajectory(dt, 0), args.repeats) * N
        exact = median_time(
            lambda dt=dt: affine_exact(FLOW, [12.0, 12.0], U, T, n_paths=N, dt=dt, seed=0),
            args.repeats)
        print(f"{dt:8.3f} {steps:6d} {sampler:12.3f} {floor:17.3f} {loop:13.1f} "
              f"{loop / sampler:8.0f}x {exact:21.3f}")


if __name__ == "__main__":
    main()
