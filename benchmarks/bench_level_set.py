"""Level-set fronts vs hj_reachability 0.7.0, fair by construction (issue 17), and replans.

Case 1 (the comparison): [0, 25]^2, one vehicle from X0 = [13, 13] at u = 1.5 m/s in the
uniform flow w = (0.3, -0.2) m/s, whose reachable set at t is exactly the disk of radius
u t about X0 + w t. Fair by construction:

* one initial set: the signed distance of that disk at t0 = 0.5 s (radius 0.75 m), the same
  array on the same nodes given to both (hj's nodes are checked to be ours);
* one error measure: the largest distance between the zero level and the exact circle at
  T = 4.25 s (radius 6.375 m) along 360 rays, the same function for both (a bicubic spline
  of phi, whose own floor - the exact signed distance measured the same way - is printed);
* hj's own settings: ``SolverSettings.with_accuracy("medium" | "high" | "very_high")`` as
  shipped (CFL 0.75, global Lax-Friedrichs, float32); "low" (first order) misses by more
  than the 0.6 m search window;
* dense and banded runs of ours, the presets as shipped and the schemes without
  re-initialisation (which moves the front: see docs/reachability.md);
* medians of ``--repeats`` (>= 5) warm runs, repetitions interleaved across all methods on
  a grid, the first call (hj's jit, numba's cache load) timed apart; wall and process CPU
  time (the machine is shared: CPU time is the figure a noisy neighbour moves least);
* equal front error: every method on the grids ``--sizes``; the time each needs to reach a
  target error is interpolated (log-log) between the two grids that bracket it, and the
  ratio is the fastest hj level's time over ours at the same error.

Case 2: a full replan (3 pursuers + 1 evader, Fig. 26 setting) at 201 x 201, dense and
narrow band (medians of warm runs) and where its time goes (``CaptureGameResult.timings``);
case 2b the unsteady channel with w on the band vs the whole grid; case 3 the 3D numpy path.

Usage: ``python benchmarks/bench_level_set.py [--only fair|replan] [--repeats 5]
[--sizes 61,81,101,141,201] [--no-hj]``
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np
from scipy.interpolate import RectBivariateSpline

from pe_ros.core.capture_game import reachability_examples as ex
from pe_ros.core.capture_game.problem import problem_from_arrays
from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.domain import Box
from pe_ros.core.flow.channel_flow import ChannelFlow
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.level_set import FrontPropagator, LevelSetSettings, propagate
from pe_ros.core.level_set.grid import Grid
from pe_ros.core.level_set.initial_front import disk_sdf
from pe_ros.solvers.reach import grid_shape

BOX = Box((0.0, 0.0), (25.0, 25.0))
START = np.array([13.0, 13.0])
U = 1.5


# --- Case 1: the fair comparison (issue 17) ---------------------------------------------
FAIR_W = np.array([0.3, -0.2])     # uniform flow [m/s]: the exact front is a drifted circle
FAIR_T0, FAIR_T = 0.5, 4.25        # [s]; the initial set is the exact disk at t0
FAIR_SIZES = (61, 81, 101, 141, 201)
HJ_LEVELS = ("medium", "high", "very_high")   # "low" (first order) misses by > 0.6 m
DENSE_MAX = 201                                # dense runs above it take minutes


def fair_initial(grid: Grid) -> np.ndarray:
    """The one initial set: the signed distance of the reachable disk at ``FAIR_T0``
    (radius ``U t0`` about ``X0 + w t0``, exact in a uniform flow) on the nodes."""
    return disk_sdf(grid, START + FAIR_W * FAIR_T0, U * FAIR_T0)


def fair_error(grid: Grid, phi: np.ndarray) -> float:
    """The one error measure: the largest distance [m] between the zero level of ``phi``
    and the exact front, the circle of radius ``U T`` about ``X0 + w T``, along 360 rays.
    ``phi`` is interpolated by a bicubic spline (bilinear interpolation alone would put a
    floor of ~h^2 / (4 R) under every method: 6e-4 m at 201 nodes, as large as the best
    errors here); the floor of this measure is printed (the exact signed distance)."""
    spline = RectBivariateSpline(*grid.axes, phi, kx=3, ky=3)
    th = np.linspace(0.0, 2.0 * np.pi, 360, endpoint=False)
    d = np.stack([np.cos(th), np.sin(th)], -1)
    s = np.linspace(U * FAIR_T - 0.6, U * FAIR_T + 0.6, 1201)
    x = START + FAIR_W * FAIR_T + s[None, :, None] * d[:, None, :]
    v = spline.ev(x[..., 0], x[..., 1])
    worst = 0.0
    for row in v:
        up = np.nonzero(np.diff(np.sign(row)) > 0)[0]
        if len(up) == 0:
            return float("inf")
        i = up[0]
        r = s[i] - row[i] * (s[i + 1] - s[i]) / (row[i + 1] - row[i])
        worst = max(worst, abs(r - U * FAIR_T))
    return worst


def ours_fair(settings: LevelSetSettings, grid: Grid, phi0: np.ndarray
              ) -> Callable[[], np.ndarray]:
    """A solve from ``phi0`` at ``FAIR_T0`` to ``FAIR_T`` with our propagator."""
    flow = UniformFlow(FAIR_W)

    def solve() -> np.ndarray:
        prop = FrontPropagator(grid, flow, settings)
        phi, u, t = phi0.copy(), prop.speed_field(U), FAIR_T0
        while t < FAIR_T - 1e-12:
            (phi,), dt = prop.step([phi], [u], t, FAIR_T)
            t += dt
        return phi
    return solve


def hj_fair(level: str, grid: Grid, phi0: np.ndarray) -> Callable[[], np.ndarray]:
    """hj_reachability's solve of the same problem from the same array, as shipped
    (``SolverSettings.with_accuracy(level)``: CFL 0.75, global Lax-Friedrichs, float32):
    the forward set of dX/dt = u + w is the backward set of dX/dt = -(u + w) from 0 to
    -(T - t0)."""
    import hj_reachability as hj
    import jax
    import jax.numpy as jnp

    n = grid.shape[0]
    hgrid = hj.Grid.from_lattice_parameters_and_boundary_conditions(
        hj.sets.Box(np.asarray(BOX.lower), np.asarray(BOX.upper)), (n, n))
    if not np.allclose(np.asarray(hgrid.states), grid.points, atol=1e-5):
        raise RuntimeError("hj's nodes differ from ours: the comparison would not be fair")
    w = jnp.asarray(FAIR_W)

    class Reversed(hj.ControlAndDisturbanceAffineDynamics):
        """dX/dt = -(u + w), |u| <= U."""

        def __init__(self) -> None:
            super().__init__("min", "max", hj.sets.Ball(jnp.zeros(2), U),
                             hj.sets.Ball(jnp.zeros(2), 0.0))

        def open_loop_dynamics(self, state, time):  # type: ignore[no-untyped-def]
            return -w

        def control_jacobian(self, state, time):  # type: ignore[no-untyped-def]
            return -jnp.eye(2)

        def disturbance_jacobian(self, state, time):  # type: ignore[no-untyped-def]
            return jnp.zeros((2, 2))

    settings = hj.SolverSettings.with_accuracy(level)
    dyn = Reversed()
    values = jnp.asarray(phi0)

    def solve() -> np.ndarray:
        out = hj.step(settings, dyn, hgrid, 0.0, values, -(FAIR_T - FAIR_T0),
                      progress_bar=False)
        return np.asarray(jax.block_until_ready(out), dtype=float)
    return solve


def time_at(points: list[tuple[float, float]], target: float) -> tuple[float, str]:
    """Time to reach ``target`` error from (error, time) points ordered by grid, coarse to
    fine. The errors are first replaced by their envelope ``max(e[i:])`` (a grid counts as
    reaching the target only if every finer grid does too: a lucky cancellation on one
    coarse grid does not count); then log-log interpolation between the two grids that
    bracket the target. ``(t, "<=")`` if the coarsest grid is already below it,
    ``(nan, "")`` if no grid reaches it."""
    env = [max(e for e, _ in points[i:]) for i in range(len(points))]
    pts = [(e, t) for e, (_, t) in zip(env, points)]
    if pts[0][0] <= target:
        return pts[0][1], "<="
    for (e0, t0), (e1, t1) in zip(pts, pts[1:]):
        if e0 >= target >= e1 and e1 < e0:
            f = math.log(e0 / target) / math.log(e0 / e1)
            return math.exp(math.log(t0) + f * math.log(t1 / t0)), ""
    return float("nan"), ""


def fair(sizes: tuple[int, ...], repeats: int, with_hj: bool) -> None:
    """Every method on every grid from the same array with the same error measure;
    repetitions interleaved across methods (so load drift hits all alike)."""
    dense = float("inf")
    ours_methods = {       # (settings, dense: skipped above DENSE_MAX nodes)
        "ours fast preset (ENO2+RK2 band 6)": (LevelSetSettings.fast(), False),
        "ours ENO2+RK2 band 6, no reinit": (LevelSetSettings.fast(reinit_every=0), False),
        "ours ENO2+RK2 dense, no reinit": (LevelSetSettings.fast(reinit_every=0,
                                                                 band_cells=dense), True),
        "ours accurate preset band 6": (LevelSetSettings.accurate(band_cells=6.0), False),
        "ours WENO5+RK3 band 6, no reinit": (LevelSetSettings.accurate(
            band_cells=6.0, reinit_every=0), False),
        "ours WENO5+RK3 dense, no reinit": (LevelSetSettings.accurate(reinit_every=0), True),
        "ours WENO5+RK3 band 5, CFL 0.75, no reinit": (LevelSetSettings.accurate(
            band_cells=5.0, cfl=0.75, reinit_every=0), False),
    }
    print(f"fair comparison: [0, 25]^2, w = {FAIR_W.tolist()} m/s, u = {U} m/s, the exact "
          f"disk of radius {U * FAIR_T0} m at t0 = {FAIR_T0} s given to both, front error "
          f"at T = {FAIR_T} s against the exact circle (radius {U * FAIR_T} m); times are "
          f"medians of {repeats} warm runs, first call (jit / cache load) apart")
    rows: dict[str, list[tuple[int, float, float, float]]] = {}     # (N, wall, error, CPU)
    for n in sizes:
        grid = Grid.from_box(BOX, n)
        phi0 = fair_initial(grid)
        solvers: dict[str, Callable[[], np.ndarray]] = {}
        if with_hj:
            for level in HJ_LEVELS:
                solvers[f"hj {level}"] = hj_fair(level, grid, phi0)
        for name, (s, is_dense) in ours_methods.items():
            if not (is_dense and n > DENSE_MAX):
                solvers[name] = ours_fair(replace(s, grid_shape=n), grid, phi0)
        first, errs = {}, {}
        walls: dict[str, list[float]] = {k: [] for k in solvers}
        cpus: dict[str, list[float]] = {k: [] for k in solvers}
        for name, solve in solvers.items():
            tic = time.perf_counter()
            errs[name] = fair_error(grid, solve())
            first[name] = time.perf_counter() - tic
        for _ in range(repeats):
            for name, solve in solvers.items():
                c0, tic = time.process_time(), time.perf_counter()
                solve()
                walls[name].append(time.perf_counter() - tic)
                cpus[name].append(time.process_time() - c0)
        floor = fair_error(grid, disk_sdf(grid, START + FAIR_W * FAIR_T, U * FAIR_T))
        print(f"N = {n} (h = {grid.min_spacing:.4f} m; the measure's own floor, the exact "
              f"signed distance at T: {floor:.2e} m)")
        base = float(np.median(walls["hj very_high"])) if with_hj else float("nan")
        for name in solvers:
            med = float(np.median(walls[name]))
            cpu = float(np.median(cpus[name]))
            rows.setdefault(name, []).append((n, med, errs[name], cpu))
            print(f"  {name:42s} {med:8.3f} s (first {first[name]:6.2f} s, CPU {cpu:7.3f} s)"
                  f"  error {errs[name]:.2e} m = "
                  f"{errs[name] / grid.min_spacing:.3f} cell  {base / med:6.2f}x hj very_high")
    if not with_hj:
        return
    # equal front error: the time each method needs to reach a target (Pareto, interpolated)
    targets = sorted({float(f"{e:.2g}") for _, _, e, _ in rows["hj very_high"]}
                     | {0.02, 0.01, 0.005, 0.002, 0.001}, reverse=True)
    names = list(rows)
    for k, name in enumerate(names):
        print(f"  [{k}] {name}")
    for label, col in (("wall", 1), ("CPU", 3)):
        equal_error_table(rows, targets, label, col)


def equal_error_table(rows: dict[str, list[tuple[int, float, float, float]]],
                      targets: list[float], label: str, col: int) -> None:
    """Time (column ``col`` of the rows) to reach each target error, and the ratio
    against the fastest hj level at that error."""
    print(f"{label} time [s] to reach a front error (log-log between grids; '-' not reached "
          "on these grids; '<=' already reached on the coarsest), ratio = fastest hj level / "
          "ours (an upper bound '<=' when that hj time is one, a lower bound '>=' when ours "
          "is):")
    print(f"  {'error [m]':>10} " + " ".join(f"{f'[{k}]':>17}" for k in range(len(rows))))
    for e in targets:
        at = {k: time_at([(row[2], row[col]) for row in v], e) for k, v in rows.items()}
        hj_at = [(t, mark) for k, (t, mark) in at.items() if k.startswith("hj")
                 and np.isfinite(t)]
        hj_best, hj_mark = min(hj_at) if hj_at else (float("nan"), "")
        cells = []
        for k, (t, mark) in at.items():
            if not np.isfinite(t):
                txt = "-"
            elif k.startswith("hj"):
                txt = mark + f"{t:.3f}"
            else:
                rmark = "<=" if hj_mark else (">=" if mark else "")
                txt = mark + f"{t:.3f}" + (f" ({rmark}{hj_best / t:.1f}x)"
                                           if np.isfinite(hj_best) else "")
            cells.append(f"{txt:>17}")
        print(f"  {e:10.4f} " + " ".join(cells))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per method (>= 5)")
    ap.add_argument("--sizes", default=",".join(map(str, FAIR_SIZES)),
                    help="grids of the fair comparison (nodes per axis)")
    ap.add_argument("--no-hj", action="store_true", help="ours only (no baseline)")
    ap.add_argument("--only", choices=("fair", "replan"), help="one part only")
    args = ap.parse_args()
    if args.only != "replan":
        fair(tuple(int(v) for v in args.sizes.split(",")), args.repeats, not args.no_hj)
    if args.only != "fair":
        replan()


def replan() -> None:
    """Cases 2, 2b and 3: full replans, the unsteady channel and the 3D numpy path."""
    prob = ex.rankine_three_pursuers(2.0)
    for name, s, runs in (("accurate", LevelSetSettings.accurate(reinit_every=0), 1),
                          ("fast@201 dense", LevelSetSettings.fast(
                              grid_shape=201, reinit_every=0, band_cells=float("inf")), 3),
                          ("fast@201 (band 6)", LevelSetSettings.fast(grid_shape=201,
                                                                      reinit_every=0), 7)):
        solve_capture_game(prob, s)     # warm-up (numba cache load)
        els, results = [], []
        for _ in range(runs):
            tic = time.perf_counter()
            results.append(solve_capture_game(prob, s))
            els.append(time.perf_counter() - tic)
        el = float(np.median(els))
        res = results[int(np.argsort(els)[len(els) // 2])]
        tm = res.timings
        other = (tm["fronts_secs"] - tm["steps_secs"] - tm["capture_test_secs"]
                 - tm["arrival_secs"])
        print(f"full replan 3P+1E, 201x201, {name}: median {el:.3f} s of {runs} "
              f"(min {min(els):.3f} s; T={res.capture_time:.4f} s, goal 0.3 s: "
              f"{el / 0.3:.2f}x the goal)\n    of which front steps {tm['steps_secs']:.3f} s, "
              f"capture test "
              f"{tm['capture_test_secs']:.3f} s, arrival times {tm['arrival_secs']:.3f} s, "
              f"setup and loop {other:.3f} s, re-initialisation at T "
              f"{tm['reinit_secs']:.3f} s, classification "
              f"{tm.get('classification_secs', 0.0):.3f} s, paths "
              f"{tm.get('paths_secs', 0.0):.3f} s")
    # Case 2b: a time-varying flow (section 4.5's channel, 201 x 61): w evaluated on the
    # band only (flow_on_band, the default) against the whole grid at every RK stage
    cf = ChannelFlow()
    cprob = problem_from_arrays(cf, cf.domain, [(1, 2), (3, 1)], [4.5, 3.0], (6, 1), 1.0,
                                horizon=4.0)
    cs = LevelSetSettings.fast(grid_shape=grid_shape((0, 0), (10, 3), 201))
    timed = {}
    for on_band in (False, True):
        st = replace(cs, flow_on_band=on_band)
        solve_capture_game(cprob, st)   # warm-up
        els = []
        for _ in range(3):
            tic = time.perf_counter()
            cres = solve_capture_game(cprob, st)
            els.append(time.perf_counter() - tic)
        timed[on_band] = (float(np.median(els)), cres.capture_time)
    (t_whole, T_whole), (t_band, T_band) = timed[False], timed[True]
    print(f"channel replan 2P+1E, 201x61, unsteady flow: w on the band {t_band:.3f} s, on "
          f"the whole grid {t_whole:.3f} s ({t_whole / t_band:.1f}x; T {T_band:.6f} / "
          f"{T_whole:.6f} s)")
    # Case 3: the dimension-generic numpy path in 3D (the kernels are 2D): a ball in w = 0
    g3 = Grid.from_box(Box((-2.0,) * 3, (2.0,) * 3), 41)
    s3 = LevelSetSettings(grid_shape=41, scheme="eno2", rk_order=2, reinit_every=0)
    tic = time.perf_counter()
    phi3, steps3 = propagate(UniformFlow([0.0, 0.0, 0.0]), g3, np.zeros(3), 1.0, 1.2, s3)
    el3 = time.perf_counter() - tic
    print(f"3D numpy path, 41^3 ENO2+RK2 ball to t = 1.2 s: {el3:.2f} s ({steps3} steps, "
          f"{el3 / steps3 * 1e3:.1f} ms per step), front error "
          f"{sphere_error(g3, phi3, 1.2) / g3.min_spacing:.2f} cell")


def sphere_error(grid: Grid, phi: np.ndarray, R: float) -> float:
    """Largest |r - R| of the zero level of ``phi`` on 200 rays from the origin."""
    k = np.arange(200) + 0.5
    pol, az = np.arccos(1.0 - 2.0 * k / 200), np.pi * (1.0 + 5.0 ** 0.5) * k
    d = np.stack([np.cos(az) * np.sin(pol), np.sin(az) * np.sin(pol), np.cos(pol)], -1)
    s = np.linspace(R - 0.4, R + 0.4, 400)
    errs = []
    for row in grid.interpolate(phi, s[None, :, None] * d[:, None, :]):
        i = np.nonzero(np.diff(np.sign(row)) > 0)[0][0]
        errs.append(s[i] - row[i] * (s[i + 1] - s[i]) / (row[i + 1] - row[i]) - R)
    return float(np.max(np.abs(errs)))

if __name__ == "__main__":
    main()
