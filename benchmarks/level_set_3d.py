"""3D level-set fronts (eqs. 114-117, section 5.4.1) vs hj_reachability 0.7.0, dense 3D.

The same problem for both: D = [-1, 1]^3 on 65^3 nodes (h = 1/32), the uniform flow
w = (0.3, -0.2, 0.1) m/s, speed u = 1 m/s, the initial set the ball of radius r0 = 2.5 h
about c0 = -w T (its signed distance on the nodes), propagated for T = 120 hj steps
(hj's CFL step is 0.75 / sum_i (u + |w_i|) / h_i for this flow, so T = 90 h / 3.6). The
exact front at T is the sphere of radius r0 + u T about c0 + w T = 0, 4.5 cells from the
walls; both front errors are measured against it (:func:`.accuracy.front_error`, 200 rays).

hj_reachability runs "very_high" (WENO5 + TVD-RK3, global Lax-Friedrichs, CFL 0.75) as
shipped (JAX float32 default), as the backward reachable set of dX/dt = -(u + w) from the
ball (the forward set of dX/dt = u + w), compiled by a first call; ours runs WENO5 + TVD-RK3
(upwind flux) dense, on narrow bands of 8, 6 and 5 cells, with 1 and 2 threads, at CFL 0.5
and hj's 0.75; WENO5 + TVD-RK2 on the 5-cell band (the stage count is the per-step cost:
RK2 is two thirds of RK3, and whether its front error stays at or below hj's is what the
error column shows); and ENO2 + RK2 on a band (the ``fast`` preset's scheme). Per-step
times are the medians of ``--repeats`` (>= 5) whole solves divided by the steps each took,
and ratios against hj in the same run; the CPU column is process CPU time / wall time (how
many cores a solver kept busy).

Then the same problem at 64^3, 128^3 and 256^3 cells (65, 129, 257 nodes; the sphere scales
with the grid), one child process per size for the peak memory (VmHWM, reset after the
imports): time per step, steps, total time, band nodes per step and front error; dense
per-step time from a few steps.

Usage: ``python benchmarks/level_set_3d.py [--repeats 5] [--sizes 65,129,257]
[--no-hj] [--no-scaling] [--no-comparison]``
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np

from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.level_set import FrontPropagator, LevelSetSettings
from pe_ros.core.level_set.accuracy import front_error
from pe_ros.core.level_set.grid import Grid

W = np.array([0.3, -0.2, 0.1])
U = 1.0
HJ_STEPS = 120


@dataclass(frozen=True)
class Problem:
    """The ball problem on ``nodes^3`` nodes of [-1, 1]^3 (see the module docstring)."""

    nodes: int

    @property
    def h(self) -> float:
        return 2.0 / (self.nodes - 1)

    @property
    def T(self) -> float:
        """Duration [s]: 120 hj steps at 65 nodes (the same on every grid)."""
        return HJ_STEPS * 0.75 * (2.0 / 64) / float(np.sum(U + np.abs(W)))

    @property
    def r0(self) -> float:
        """Initial radius [m]: 2.5 cells at 65 nodes (the same on every grid)."""
        return 2.5 * 2.0 / 64

    @property
    def c0(self) -> np.ndarray:
        return -W * self.T

    def grid(self) -> Grid:
        return Grid.from_box(Box((-1.0,) * 3, (1.0,) * 3), self.nodes)

    def error_cells(self, grid: Grid, phi: np.ndarray) -> float:
        """Front error against the exact sphere at T, in cells of this grid."""
        return front_error(grid, phi, self.c0 + W * self.T, self.r0 + U * self.T) / self.h


def ours(prob: Problem, settings: LevelSetSettings) -> tuple[np.ndarray, int, float, int]:
    """(phi at T, steps, wall seconds, mean nodes updated per step)."""
    g = prob.grid()
    prop = FrontPropagator(g, UniformFlow(W), settings)
    phi = prop.initial(prob.c0, prob.r0)
    u = prop.speed_field(U)
    t, nodes = 0.0, 0
    tic = time.perf_counter()
    while t < prob.T - 1e-12:
        (phi,), dt = prop.step([phi], [u], t, prob.T)
        t += dt
        nodes += prop._bands3[0].n if prop._bands3 else phi.size
    return phi, prop.steps, time.perf_counter() - tic, nodes // max(prop.steps, 1)


def timed(run, repeats: int) -> tuple[float, float, object]:
    """(median wall s, median CPU / wall, last result) over ``repeats`` calls after a
    warm-up call (compilation, cache load)."""
    out = run()
    walls, cpus = [], []
    for _ in range(repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        out = run()
        w1 = time.perf_counter() - w0
        walls.append(w1)
        cpus.append((time.process_time() - c0) / w1)
    return float(np.median(walls)), float(np.median(cpus)), out


def hj_solver(prob: Problem):  # type: ignore[no-untyped-def]
    """(solve() -> phi at T, steps): hj_reachability on the same grid, flow and ball."""
    import hj_reachability as hj
    import jax
    import jax.numpy as jnp

    grid = hj.Grid.from_lattice_parameters_and_boundary_conditions(
        hj.sets.Box(np.array([-1.0] * 3), np.array([1.0] * 3)), (prob.nodes,) * 3)
    w = jnp.asarray(W)

    class Reversed(hj.ControlAndDisturbanceAffineDynamics):
        """dX/dt = -(u + w): its backward reachable set of the ball is the forward set."""

        def __init__(self) -> None:
            super().__init__("min", "max", hj.sets.Ball(jnp.zeros(3), U),
                             hj.sets.Ball(jnp.zeros(3), 0.0))

        def open_loop_dynamics(self, state, time):  # type: ignore[no-untyped-def]
            return -w

        def control_jacobian(self, state, time):  # type: ignore[no-untyped-def]
            return -jnp.eye(3)

        def disturbance_jacobian(self, state, time):  # type: ignore[no-untyped-def]
            return jnp.zeros((3, 3))

    settings = hj.SolverSettings.with_accuracy("very_high")
    dyn = Reversed()
    phi0 = jnp.linalg.norm(grid.states - jnp.asarray(prob.c0), axis=-1) - prob.r0
    # the number of steps hj takes: its own RK3 step, looped on the host (not timed)
    t, v, steps = 0.0, phi0, 0
    while abs(-prob.T - t) > 0:
        t, v = settings.time_integrator(settings, dyn, grid, t, v, -prob.T)
        t = float(t)
        steps += 1

    def solve() -> np.ndarray:
        out = hj.step(settings, dyn, grid, 0.0, phi0, -prob.T, progress_bar=False)
        return np.asarray(jax.block_until_ready(out), dtype=float)

    return solve, steps


def comparison(repeats: int, with_hj: bool) -> None:
    prob = Problem(65)
    g = prob.grid()
    print(f"problem: 65^3 nodes on [-1, 1]^3 (h = {prob.h:.5f} m), w = {W.tolist()} m/s, "
          f"u = {U} m/s, ball r0 = {prob.r0:.4f} m -> sphere of radius "
          f"{prob.r0 + U * prob.T:.4f} m at T = {prob.T:.4f} s; medians of {repeats} solves")
    rows: list[tuple[str, float, int, float, float, float]] = []
    base = None
    if with_hj:
        try:
            solve, hj_steps = hj_solver(prob)
        except ImportError:
            print("hj_reachability not installed (pip install -r requirements/bench.txt): "
                  "no baseline")
        else:
            tic = time.perf_counter()
            solve()
            print(f"hj_reachability: compile + first solve {time.perf_counter() - tic:.1f} s")
            wall, cpu, phi = timed(solve, repeats)
            base = wall / hj_steps
            rows.append(("hj_reachability very_high (dense)", wall, hj_steps, cpu,
                         prob.error_cells(g, phi), float(prob.nodes ** 3)))  # type: ignore
    weno = dict(scheme="weno5", rk_order=3, reinit_every=0, grid_shape=65)
    cases = [
        ("pe_ros WENO5+RK3 dense", LevelSetSettings(**weno)),
        ("pe_ros WENO5+RK3 band 8", LevelSetSettings(**weno, band_cells=8.0)),
        ("pe_ros WENO5+RK3 band 6", LevelSetSettings(**weno, band_cells=6.0)),
        ("pe_ros WENO5+RK3 band 6, 2 threads", LevelSetSettings(**weno, band_cells=6.0,
                                                                  threads=2)),
        ("pe_ros WENO5+RK3 band 6, cfl 0.75", LevelSetSettings(**weno, band_cells=6.0,
                                                                 cfl=0.75)),
        ("pe_ros WENO5+RK3 band 6, cfl 0.75, 2 thr", LevelSetSettings(
            **weno, band_cells=6.0, cfl=0.75, threads=2)),
        ("pe_ros WENO5+RK3 band 5, cfl 0.75, 2 thr", LevelSetSettings(
            **weno, band_cells=5.0, cfl=0.75, threads=2)),
        ("pe_ros WENO5+RK2 band 5, cfl 0.75", LevelSetSettings(
            **{**weno, "rk_order": 2}, band_cells=5.0, cfl=0.75)),
        ("pe_ros WENO5+RK2 band 5, cfl 0.75, 2 thr", LevelSetSettings(
            **{**weno, "rk_order": 2}, band_cells=5.0, cfl=0.75, threads=2)),
        ("pe_ros ENO2+RK2 band 6 (fast preset)", LevelSetSettings.fast(
            grid_shape=65, reinit_every=0)),
    ]
    for name, s in cases:
        wall, cpu, (phi, steps, _, nodes) = timed(lambda s=s: ours(prob, s), repeats)
        rows.append((name, wall, steps, cpu, prob.error_cells(g, phi), float(nodes)))
    print(f"{'solver':42} {'ms/step':>8} {'x hj':>6} {'steps':>5} {'total s':>7} "
          f"{'x hj':>6} {'CPU':>4} {'nodes/step':>10} {'error [cells]':>13}")
    hj_total = rows[0][1] if base is not None else None
    for name, wall, steps, cpu, err, nodes in rows:
        per = wall / steps
        r_step = f"{base / per:6.1f}" if base is not None else "     -"
        r_tot = f"{hj_total / wall:6.1f}" if hj_total is not None else "     -"
        print(f"{name:42} {1e3 * per:8.2f} {r_step} {steps:5d} {wall:7.2f} {r_tot} "
              f"{cpu:4.1f} {nodes:10.0f} {err:13.4f}")


def _reset_peak() -> bool:
    """Reset this process's peak resident memory (Linux: ``5`` to /proc/self/clear_refs)."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _peak_mb() -> float:
    """Peak resident memory [MB] since the last reset (VmHWM; ru_maxrss if unavailable)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return float(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _rss_mb() -> float:
    """Current resident memory [MB] (VmRSS)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return float(line.split()[1]) / 1024
    return float("nan")


def child(nodes: int, dense_steps: int) -> None:
    """One size of the scaling study, printed as one JSON line (run in its own process)."""
    prob = Problem(nodes)
    g = prob.grid()
    s = LevelSetSettings(scheme="weno5", rk_order=3, reinit_every=0, grid_shape=nodes,
                         band_cells=6.0)
    ours(Problem(33), LevelSetSettings(scheme="weno5", rk_order=3, reinit_every=0,
                                       grid_shape=33, band_cells=6.0))      # cache load
    # the imports and the numba cache load peak near 0.6 GB before any solve: the peak is
    # reset after them, so the figures below are the solve's own (plus the resident base)
    rss0 = _rss_mb()
    _reset_peak()
    phi, steps, wall, band_nodes = ours(prob, s)
    err = prob.error_cells(g, phi)
    rss_band = _peak_mb()
    del phi
    _reset_peak()
    dense_ms = float("nan")
    if dense_steps:
        prop = FrontPropagator(g, UniformFlow(W), LevelSetSettings(
            scheme="weno5", rk_order=3, reinit_every=0, grid_shape=nodes))
        p = prop.initial(prob.c0, prob.r0)
        u = prop.speed_field(U)
        (p,), dt = prop.step([p], [u], 0.0, prob.T)
        times = []
        for _ in range(dense_steps):
            tic = time.perf_counter()
            (p,), dt = prop.step([p], [u], 0.0, prob.T)
            times.append(time.perf_counter() - tic)
        dense_ms = 1e3 * float(np.median(times))
    print(json.dumps(dict(nodes=nodes, steps=steps, wall=wall, band_nodes=band_nodes,
                          error_cells=err, rss0_mb=rss0, rss_band_mb=rss_band,
                          rss_mb=_peak_mb(),
                          dense_ms=dense_ms)))


def scaling(sizes: list[int]) -> None:
    print("\nscaling, WENO5+RK3 band 6, 1 thread, one process per size (RSS0: resident "
          "memory before the solve, after imports and cache load; RSS band / RSS dense: peak "
          "resident memory during the band solve / during 3 dense steps, base included)")
    print(f"{'cells':>7} {'steps':>5} {'ms/step':>8} {'total s':>8} {'band nodes':>10} "
          f"{'ns/node-stage':>13} {'error [cells]':>13} {'dense ms/step':>13} "
          f"{'RSS0 MB':>7} {'RSS band MB':>11} {'RSS dense MB':>12}")
    for n in sizes:
        out = subprocess.run([sys.executable, __file__, "--child", str(n)], check=True,
                             capture_output=True, text=True).stdout.strip().splitlines()[-1]
        r = json.loads(out)
        per = r["wall"] / r["steps"]
        print(f"{n - 1:>5}^3 {r['steps']:5d} {1e3 * per:8.1f} {r['wall']:8.1f} "
              f"{r['band_nodes']:10d} {1e9 * per / (3 * r['band_nodes']):13.0f} "
              f"{r['error_cells']:13.4f} {r['dense_ms']:13.0f} {r['rss0_mb']:7.0f} "
              f"{r['rss_band_mb']:11.0f} "
              f"{r['rss_mb']:12.0f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--sizes", default="65,129,257", help="nodes per axis of the scaling study")
    ap.add_argument("--no-hj", action="store_true", help="skip the hj_reachability baseline")
    ap.add_argument("--no-scaling", action="store_true")
    ap.add_argument("--no-comparison", action="store_true", help="the scaling study only")
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child, dense_steps=3)
        return
    if not args.no_comparison:
        comparison(max(args.repeats, 5), not args.no_hj)
    if not args.no_scaling:
        scaling([int(n) for n in args.sizes.split(",")])


if __name__ == "__main__":
    main()
