"""Level-set fronts vs hj_reachability 0.7.0 ("very_high": WENO5 + TVD-RK3).

Case 1: 201 x 201 grid on [0, 25]^2, Rankine flow (eqs. 104-105), one pursuer from
[13, 13] at 1.5 m/s to t = 4.25 s. Accuracy: front-radius error at t = 4.25 with w = 0
(exact: circle of radius 6.375); a narrow-band run is also compared with the dense run of
the same scheme (largest distance between their Rankine fronts, in cells). Case 2: a full
replan (3 pursuers + 1 evader, Fig. 26 setting) at 201 x 201, dense and narrow band: the
median of several warm runs (the machine is shared and noisy) and where its time goes
(``CaptureGameResult.timings``). Case 3: the 3D numpy path (a ball, 41^3).
Figures are printed as ratios against the baseline in the same run.

Usage: ``python benchmarks/bench_level_set.py``
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from pe_ros.core.capture_game import reachability_examples as ex
from pe_ros.core.capture_game.problem import problem_from_arrays
from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.domain import Box
from pe_ros.core.flow.channel_flow import ChannelFlow
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.level_set import LevelSetSettings, propagate
from pe_ros.core.level_set.accuracy import front_error
from pe_ros.core.level_set.grid import Grid
from pe_ros.solvers.reach import grid_shape

BOX = Box((0.0, 0.0), (25.0, 25.0))
START = np.array([13.0, 13.0])
U, T_END, N = 1.5, 4.25, 201


def radius_error(grid: Grid, phi: np.ndarray, R: float) -> float:
    """Front-radius error [m] around START, window +-0.6 m (600 samples per ray)."""
    return front_error(grid, phi, START, R, window_cells=0.6 / grid.min_spacing, samples=600)


def front_gap(grid: Grid, a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance between the zero levels of ``a`` and ``b`` along rays from START,
    in cells (inf if a ray crosses them a different number of times)."""
    th = np.linspace(0, 2 * np.pi, 180, endpoint=False)
    s = np.linspace(0.3, 12.0, 3000)
    d = np.stack([np.cos(th), np.sin(th)], -1)
    x = START + s[None, :, None] * d[:, None, :]
    gap = 0.0
    for ra, rb in zip(grid.interpolate(a, x), grid.interpolate(b, x)):
        ca = s[np.nonzero(np.diff(np.sign(ra)))[0]]
        cb = s[np.nonzero(np.diff(np.sign(rb)))[0]]
        if len(ca) != len(cb):
            return float("inf")
        if len(ca):
            gap = max(gap, float(np.max(np.abs(ca - cb))))
    return gap / grid.min_spacing


def hj_solve(flow_kind: str) -> tuple[float, float, np.ndarray]:
    import hj_reachability as hj
    import jax.numpy as jnp

    grid = hj.Grid.from_lattice_parameters_and_boundary_conditions(
        hj.sets.Box(np.array([0.0, 0.0]), np.array([25.0, 25.0])), (N, N))
    rank = ex.rankine_flow()

    class Pursuer(hj.ControlAndDisturbanceAffineDynamics):
        def __init__(self) -> None:
            super().__init__("min", "max", hj.sets.Ball(jnp.zeros(2), U),
                             hj.sets.Ball(jnp.zeros(2), 0.0))

        def open_loop_dynamics(self, state, time):  # type: ignore[no-untyped-def]
            if flow_kind == "still":
                return jnp.zeros(2)
            d = state[None, :] - jnp.asarray(rank.centers)
            om = 1.0 / jnp.maximum(jnp.asarray(rank.radii) ** 2, jnp.sum(d * d, -1))
            return -(jnp.asarray(rank.w0)
                     + jnp.einsum("s,sij,sj->i", om, jnp.asarray(rank.As), d))

        def control_jacobian(self, state, time):  # type: ignore[no-untyped-def]
            return -jnp.eye(2)

        def disturbance_jacobian(self, state, time):  # type: ignore[no-untyped-def]
            return jnp.zeros((2, 2))

    # forward reachable set of dX/dt = u + w = backward reachable set of dX/dt = -(u + w)
    # (control minimising: reach the initial disk), solved from 0 to -t
    phi0 = jnp.linalg.norm(grid.states - START, axis=-1) - 0.1
    settings = hj.SolverSettings.with_accuracy("very_high")
    dyn = Pursuer()
    tic = time.perf_counter()
    out = hj.step(settings, dyn, grid, 0.0, phi0, -(T_END - 0.1 / U), progress_bar=False)
    out.block_until_ready()
    first = time.perf_counter() - tic
    tic = time.perf_counter()
    out = hj.step(settings, dyn, grid, 0.0, phi0, -(T_END - 0.1 / U), progress_bar=False)
    out.block_until_ready()
    warm = time.perf_counter() - tic
    return first, warm, np.asarray(out)


def ours(flow, settings: LevelSetSettings) -> tuple[float, np.ndarray]:
    g = Grid.from_box(BOX, N)
    propagate(flow, g, START, U, 0.5, settings)   # warm-up (numba cache load)
    tic = time.perf_counter()
    phi, _ = propagate(flow, g, START, U, T_END, settings)
    return time.perf_counter() - tic, phi


def main() -> None:
    g = Grid.from_box(BOX, N)
    R = U * T_END
    s_acc = LevelSetSettings.accurate(reinit_every=0, initial_radius_cells=4)
    s_fast = LevelSetSettings.accurate(scheme="eno2", rk_order=2, cfl=0.6, reinit_every=0,
                                       initial_radius_cells=4)
    try:
        hj_first, hj_warm, hj_still = hj_solve("still")
        _, hj_rank_warm, _ = hj_solve("rankine")
        hj_err = radius_error(g, hj_still, R)
        base = ("hj_reachability very_high", hj_rank_warm, hj_err)
        print(f"hj_reachability: compile+first {hj_first:.2f} s, warm still {hj_warm:.2f} s, "
              f"warm rankine {hj_rank_warm:.2f} s, front error (w=0) {hj_err:.4f} m")
    except ImportError:
        print("hj_reachability not installed: baseline = own dense WENO5 numpy path")
        tic = time.perf_counter()
        propagate(ex.rankine_flow(), g, START, U, T_END, s_acc.__class__.accurate(
            use_numba=False, reinit_every=0))
        base = ("numpy WENO5", time.perf_counter() - tic, float("nan"))
    dense_fronts = {}
    for name, s, dense in (("pe_ros WENO5+RK3", s_acc, None),
                           ("pe_ros ENO2+RK2", s_fast, None),
                           ("pe_ros WENO5+RK3 band 8", replace(s_acc, band_cells=8.0),
                            "pe_ros WENO5+RK3"),
                           ("pe_ros ENO2+RK2 band 6", replace(s_fast, band_cells=6.0),
                            "pe_ros ENO2+RK2")):
        t_rank, phi_rank = ours(ex.rankine_flow(), s)
        dense_fronts[name] = phi_rank
        _, phi_still = ours(UniformFlow([0.0, 0.0]), s)
        err = radius_error(g, phi_still, R)
        gap = "" if dense is None else (
            f", {front_gap(g, dense_fronts[dense], phi_rank):.2f} cell from the dense front")
        print(f"{name}: rankine {t_rank:.3f} s ({base[1] / t_rank:.1f}x faster than "
              f"{base[0]}), front error (w=0) {err:.4f} m ({base[2] / err:.1f}x smaller)"
              f"{gap}")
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
              f"{el / 0.3:.2f}x the goal; {base[1] / el:.1f}x faster than one {base[0]} "
              f"front)\n    of which front steps {tm['steps_secs']:.3f} s, capture test "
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
