"""Capture time below the grid scale (issue 12): the sub-cell margin, the estimate built on
it, and the extremal reference it is measured against.

Each test names the bug it catches. The grids here are coarse enough for the suite; the
201-401 node table against the converged references is benchmarks/capture_time_accuracy.py.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from pe_ros.core.capture_game import reachability_examples as ex
from pe_ros.core.capture_game.extremal_usable_set import certify_empty, extremal_capture
from pe_ros.core.capture_game.problem import problem_from_arrays
from pe_ros.core.capture_game.propagation import (
    ellipse_level,
    run_fronts,
    small_time_ellipse,
)
from pe_ros.core.capture_game.usable_set import usable_margin, usable_margin_subcell
from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.level_set import LevelSetSettings
from pe_ros.core.level_set.grid import Grid
from pe_ros.core.linear_game.linear_flow_value import MinTimeValue

GRID = Grid((0.0, 0.0), (10.0, 10.0), (41, 41))      # h = 0.25 m


def _sdf_disk(grid: Grid, c, radius: float) -> np.ndarray:
    return np.linalg.norm(grid.points - np.asarray(c, float), axis=-1) - radius


def _pockets(rng: np.random.Generator):
    """Sub-cell pockets with a closed-form inradius, on exact signed distances.

    Crescent: the evader's disk (radius 2) inside a pursuer disk that misses it by ``gap``
    on one side: the usable set is a crescent of width ``gap``, margin ``-gap / 2``.
    Triangle: three pursuer disks of radius ``D - eps`` centred ``D`` from a point inside
    the evader's disk: the pocket around that point has inradius ``eps``, margin ``-eps``.
    """
    for _ in range(6):
        c = np.array([5.0, 5.0]) + rng.uniform(-0.3, 0.3, 2)
        e = rng.normal(size=2)
        e /= np.linalg.norm(e)
        gap = rng.uniform(0.004, 0.06)          # 1.6 % to 24 % of a cell
        yield ("crescent", _sdf_disk(GRID, c, 2.0),
               [_sdf_disk(GRID, c - 1.0 * e, 3.0 - gap)], -gap / 2)
    for _ in range(6):
        c = np.array([5.0, 5.0]) + rng.uniform(-0.3, 0.3, 2)
        D, eps = 3.0, rng.uniform(0.004, 0.06)
        a0 = rng.uniform(0, 2 * np.pi)
        pps = [_sdf_disk(GRID, c + D * np.array([np.cos(a), np.sin(a)]), D - eps)
               for a in a0 + np.array([0.0, 2.1, 4.3])]
        yield "triangle", _sdf_disk(GRID, c, 1.0), pps, -eps


def test_subcell_margin_is_the_inradius_of_a_sub_cell_pocket() -> None:
    """Catches a capture test that samples the pocket instead of solving for its minimum:
    the lattice of h/4 of the old test over-estimates the V-shaped minimum by up to ~h/8
    and reports pockets of a few hundredths of a cell as captured. The sub-cell margin is
    the minimax of the Catmull-Rom interpolants; on exact signed distances to circles their
    error is O(h^3 / R^2): below 1e-4 m here (measured 1e-6-3e-5 m), while the lattice
    misses by 2e-3-2e-2 m and reports m >= 0 for some of these open pockets."""
    rng = np.random.default_rng(12)
    worst_new, worst_old, false_captures = 0.0, 0.0, 0
    for kind, pe, pps, exact in _pockets(rng):
        m_new, x_new, polished = usable_margin_subcell(GRID, pe, pps, 0.0)
        m_old, _ = usable_margin(GRID, pe, pps, 0.0)
        assert polished
        worst_new = max(worst_new, abs(m_new - exact))
        worst_old = max(worst_old, abs(m_old - exact))
        false_captures += m_old >= 0.0
        assert m_new < 0.0, kind                        # the pocket is open
        # the minimiser is inside the pocket: inside R_E, outside every pursuer set
        assert GRID.interpolate(pe, x_new) < 0.0
        assert all(GRID.interpolate(p, x_new) > 0.0 for p in pps)
    assert worst_new < 1e-4
    assert worst_old > 20 * worst_new and false_captures >= 1


def test_subcell_margin_in_3d_is_the_half_gap_of_a_spherical_crescent() -> None:
    """Catches a polish that works only in 2D (the LP's vertex enumeration, the tensor
    stencil): two spheres whose gap is 3 % of a cell, margin -gap / 2."""
    g = Grid((0.0, 0.0, 0.0), (6.0, 6.0, 6.0), (25, 25, 25))     # h = 0.25
    c = np.array([3.02, 2.97, 3.05])
    gap = 0.0075
    pe = _sdf_disk(g, c, 1.5)
    pp = _sdf_disk(g, c - [0.6, 0.0, 0.0], 2.1 - gap)
    m, _, polished = usable_margin_subcell(g, pe, [pp], 0.0)
    assert polished and abs(m + gap / 2) < 2e-4
    assert usable_margin(g, pe, [pp], 0.0)[0] > m + 1e-3       # the lattice misses it


def test_small_time_ellipse_is_third_order_in_the_time() -> None:
    """Catches an initial set that is only the drifted disk (second order: its size misses
    the divergence, its shape the strain) or an ellipse with the wrong Jacobian (J^T, or
    J at the start instead of the middle of the drift). In the affine flow (106) the set
    after tau is known exactly: boundary points ``c(tau) + u int_0^tau e^{A (tau - s)}
    n(s) ds`` with ``n(s) = unit(e^{A^T (tau - s)} lambda)`` (Pontryagin for the linear
    system). The ellipse's level function there falls ~8x when tau halves (third order;
    measured 3.1e-3 and 3.8e-4 m at 0.8 and 0.4 s); the disk's is 2e-2 m at 0.4 s."""
    flow = ex.affine_106_flow()
    A = flow.jacobian(np.zeros((1, 2)), 0.0)[0]
    x0, u, xs = np.array([14.0, 14.0]), 1.0, np.array([17.0, 17.0])
    th = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    lam = np.stack([np.cos(th), np.sin(th)], -1)
    errs, disk = [], []
    for tau in (0.8, 0.4):
        s = np.linspace(0.0, tau, 2001)
        # e^{A (tau - s_k)} on the uniform s lattice as powers of one step's e^{A ds}
        # (exact up to rounding; 4000 separate expm calls took 3.6 s)
        step = expm(A * (s[1] - s[0]))
        E = np.empty((len(s), 2, 2))
        E[-1] = np.eye(2)
        for k in range(len(s) - 2, -1, -1):
            E[k] = step @ E[k + 1]                                  # (k, 2, 2)
        n = np.einsum("kji,mj->kmi", E, lam)                        # e^{A^T (tau-s)} lam
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        disp = u * np.trapezoid(np.einsum("kij,kmj->kmi", E, n), s, axis=0)
        pts = xs + expm(A * tau) @ (x0 - xs) + disp
        c, M, rho = small_time_ellipse(flow, x0, u, 0.0, tau)
        errs.append(float(np.max(np.abs(ellipse_level(pts, c, M, rho)))))
        disk.append(float(np.max(np.abs(np.linalg.norm(pts - c, axis=-1) - rho))))
    assert errs[0] / errs[1] > 6.0 and errs[1] < 1e-3
    assert disk[1] > 20 * errs[1]


def _one_on_one(n: int, subcell: bool):
    """Uniform flow, pursuer 3 m behind the evader, 2 vs 1 m/s: T = 3 s exactly, X_f =
    evader start + 3 m along the line + w T (the evader's disk is swallowed from behind,
    the last pocket a crescent at the far side that is sub-cell long before T)."""
    w = np.array([0.3, -0.2])
    prob = problem_from_arrays(UniformFlow(w), Box((0.0, 0.0), (14.0, 14.0)), [(4.0, 7.0)],
                               2.0, (7.0, 7.0), 1.0, horizon=4.0)
    run = run_fronts(prob, LevelSetSettings.default(grid_shape=n), t_stop=4.0,
                     store_history=False, progress=None, cancel=None, subcell=subcell)
    return run.T, run.X_f, np.array([10.0, 7.0]) + 3.0 * w


def test_one_on_one_crescent_capture_time_and_point_below_the_grid_scale() -> None:
    """Catches the early capture of a sub-cell crescent (the old estimate, measured at 61
    nodes: 0.041 s early, X_f 0.6 cells off) and an X_f taken from the step before T
    instead of interpolated: the bound is a twentieth of the time the pursuer needs to
    gain a cell on the evader (0.0117 s), the new estimate measured 0.0021 s."""
    h = 14.0 / 60
    T_new, X_new, X_exact = _one_on_one(61, True)
    T_old, X_old, _ = _one_on_one(61, False)
    bound = h / (2.0 - 1.0) / 20
    assert abs(T_new - 3.0) < bound
    assert abs(T_old - 3.0) > 2 * bound                      # the old estimate fails it
    assert np.linalg.norm(X_new - X_exact) < 0.25 * h
    assert np.linalg.norm(X_old - X_exact) > 0.25 * h


def test_flow_107_value_at_101_nodes_against_chapter_3() -> None:
    """Catches a capture time that is first order in h through the evader's initial disk
    of 0.75 cells (old: 0.0050 s early at 101 nodes) or through the lattice test: the
    affine 1-v-1 game's value from chapter 3 (support functions, no PDE; l = 1e-5, its
    l -> 0 limit is l / k = 3e-6 higher) is met within 1 ms at 101 nodes (measured
    0.0001 s), which the old estimate misses five times over. Paper: 1.08."""
    prob = ex.one_on_one_107(horizon=1.5)
    A = ex.affine_107_flow().jacobian(np.zeros((1, 2)), 0.0)[0]
    k = prob.pursuers[0].max_speed - prob.evader.max_speed
    x = np.subtract(prob.evader.position, prob.pursuers[0].position)
    t3 = MinTimeValue(A, k, 1e-5, horizon=4.0).evaluate(x).time      # 0.977223
    s = LevelSetSettings.default(grid_shape=101)
    new = run_fronts(prob, s, t_stop=1.5, store_history=False, progress=None, cancel=None)
    old = run_fronts(prob, s, t_stop=1.5, store_history=False, progress=None, cancel=None,
                     subcell=False)
    assert abs(new.T - t3) < 1e-3
    assert abs(old.T - t3) > 4e-3


def test_extremal_reference_on_games_with_exact_answers() -> None:
    """Catches a reference that is off by its own discretisation (the older coverage raster
    reports the first covered time on a 0.01 s lattice and misses pockets thinner than its
    raster): on the uniform-flow crescent (T = 3) and the three-pursuer triangle pocket
    (T = D / u = 1.5, X_f the drifted centre) the root of the exact margin is within 1e-6
    s, and its two certificates hold (a point of the usable set before T, the set proven
    empty after)."""
    w = UniformFlow([0.3, -0.2])
    fast = dict(n_headings=120, max_dt=0.05, ds_near=4e-3, ds_far=0.2, near_radius=0.3)
    r = extremal_capture(w, [((4.0, 7.0), 2.0)], ((7.0, 7.0), 1.0), guess=2.95,
                         guess_point=(10.9, 6.4), **fast)
    assert abs(r.capture_time - 3.0) < 1e-6
    assert np.linalg.norm(r.capture_point - [10.9, 6.4]) < 1e-3
    assert r.before_margin < 0 < r.after_lower_bound
    c = np.array([7.0, 7.0])
    P = [tuple(c + 3.0 * np.array([np.cos(a), np.sin(a)])) for a in 0.3 + np.arange(3) * 2.1]
    r = extremal_capture(w, [(p, 2.0) for p in P], (tuple(c), 1.0), guess=1.45,
                         guess_point=(7.4, 6.7), **fast)
    # c is the circumcentre of the pursuers and inside their triangle: the last pocket is
    # the vertex where their three disks (radius 2 t about P_i + w t) meet, at c + w T
    assert abs(r.capture_time - 1.5) < 1e-6
    assert np.linalg.norm(r.capture_point - (c + [0.45, -0.3])) < 1e-5
    assert r.before_margin < 0 < r.after_lower_bound


def test_certificate_proves_coverage_only_when_covered() -> None:
    """Catches a branch and bound that prunes cells it may not (a lower bound above the
    true minimum): a pocket of inradius 1 mm must come out undecided-or-open, and the
    same disks 1 mm past closing must come out proven empty."""
    th = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    circ = np.stack([np.cos(th), np.sin(th)], -1)
    evader = 2.0 * circ + [5.0, 5.0]
    for gap, empty in ((0.002, False), (-0.002, True)):
        pursuer = (3.0 - gap) * circ + [4.0, 5.0]
        lower, upper, x = certify_empty([evader, pursuer], 0.0, rho_min=1e-5)
        assert (lower > 0) == empty
        if not empty:
            # a point of the usable set: inside the evader's circle, outside the pursuer's
            assert upper < 0 and np.hypot(*(x - [5.0, 5.0])) < 2.0
            assert np.hypot(*(x - [4.0, 5.0])) > 3.0 - gap


def test_extremal_reference_matches_chapter_3_in_flow_107() -> None:
    """Catches a reference wrong in a non-uniform flow (costate sign, Jacobian transpose):
    the extremal root for flow (107) equals chapter 3's value of the same affine game to
    1e-5 s (measured 3.5e-6, the l / k of the chapter 3 target radius)."""
    prob = ex.one_on_one_107(horizon=1.5)
    A = ex.affine_107_flow().jacobian(np.zeros((1, 2)), 0.0)[0]
    t3 = MinTimeValue(A, 3.0, 1e-5, horizon=4.0).evaluate(np.array([2.0, 2.0])).time
    r = extremal_capture(prob.flow, [(prob.pursuers[0].position, 4.0)],
                         (prob.evader.position, 1.0), guess=0.977, guess_point=(4.58, 4.72),
                         n_headings=360, max_dt=0.005, ds_near=2e-3)
    assert abs(r.capture_time - t3) < 1e-5


# Rankine {P1} sub-game of Fig. 25 (Prop. 4.1: evader 1 <= pursuer 1.5), capture at T ~ 5.2
# after the pursuer's front has wrapped around the vortex. REFERENCE PIN of an independent
# method, not of this solver: extremal_capture's root (REFERENCE_SETTINGS of
# benchmarks/capture_time_accuracy.py, 193 s, so not recomputed here; the method itself is
# checked on exact answers above). `python benchmarks/capture_time_accuracy.py --cases P1`
# prints it.
RANKINE_P1_T_REF = 5.194449
RANKINE_P1_X_REF = (22.63493, 16.81406)


def test_rankine_p1_sub_game_at_101_nodes_against_the_extremal_reference() -> None:
    """Catches a regression of the sub-cell estimate in a non-uniform flow over a long game
    (a lens pocket between curved fronts, unlike the straight-line games above): at 101
    nodes (h = 0.25 m) T within 0.01 s (the issue's goal at 201) and X_f within half a
    cell of the extremal reference. Measured: sub-cell -0.0050 s, 0.21 cells; the lattice
    estimate (``subcell=False``, not rerun here to keep the test at ~3 s; the benchmark's
    101 row) +0.0146 s, 1.02 cells, so it fails both bounds."""
    prob = ex.rankine_three_pursuers(0.5, pursuers=(1,), horizon=6.0)
    run = run_fronts(prob, LevelSetSettings.accurate(grid_shape=101), t_stop=6.0,
                     store_history=False, progress=None, cancel=None)
    h = 25.0 / 100
    assert abs(run.T - RANKINE_P1_T_REF) < 0.01
    assert np.linalg.norm(run.X_f - RANKINE_P1_X_REF) < 0.5 * h
