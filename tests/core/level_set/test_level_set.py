"""Level-set fronts against analytic solutions, the numpy reference and invariances."""

from __future__ import annotations

import numpy as np
import pytest

from pe_ros.core.domain import Box, DiskObstacle, obstacle_distance
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.level_set import (
    FrontPropagator,
    LevelSetFallbackWarning,
    LevelSetSettings,
    propagate,
)
from pe_ros.core.level_set.accuracy import front_error
from pe_ros.core.level_set.boundary import pad, pad_2d
from pe_ros.core.level_set.grid import Grid
from pe_ros.core.level_set.hamiltonian import numerical_hamiltonian, rhs_2d
from pe_ros.core.level_set.reinitialization import reinit_2d, reinitialize
from pe_ros.core.level_set.upwind import SCHEME_CODE, one_sided

BOX = Box((0.0, 0.0), (25.0, 25.0))
C = np.array([12.5, 12.5])


@pytest.mark.parametrize("w", [(0.0, 0.0), (0.3, -0.2)])
@pytest.mark.parametrize("scheme,order", [("eno2", 2), ("weno5", 3)])
def test_front_is_translated_circle_within_one_cell(w, scheme, order) -> None:
    g = Grid.from_box(BOX, 101)
    s = LevelSetSettings(grid_shape=101, scheme=scheme, rk_order=order, reinit_every=0)
    phi, _ = propagate(UniformFlow(w), g, C, 1.5, 3.0, s)
    err = front_error(g, phi, C + np.array(w) * 3.0, 4.5)
    assert err < g.min_spacing


def test_front_error_shrinks_under_refinement() -> None:
    """The default scheme (WENO5 + RK3) converges faster than second order on a smooth
    front (measured: order 2.83 from 51 to 101 nodes, 3.97 from 101 to 201); a first- or
    second-order stencil, or a time step that dominates the error, fails this."""
    errs = []
    for n in (51, 101):
        g = Grid.from_box(BOX, n)
        s = LevelSetSettings(grid_shape=n, reinit_every=0)
        # the same exact initial disk (t_init fixed in seconds) on both grids
        phi, _ = propagate(UniformFlow([0.3, -0.2]), g, C, 1.5, 3.0, s, t_init=0.5)
        errs.append(front_error(g, phi, C + np.array([0.3, -0.2]) * 3.0, 4.5))
    order = float(np.log2(errs[0] / errs[1]))
    assert order > 2.5, (errs, order)


@pytest.mark.parametrize("scheme", ["first", "eno2", "weno5"])
@pytest.mark.parametrize("ham", ["upwind", "lax_friedrichs"])
def test_numba_kernel_matches_numpy_reference(scheme, ham) -> None:
    rng = np.random.default_rng(3)
    phi = rng.normal(size=(17, 13)).cumsum(axis=0)
    w = rng.normal(size=(17, 13, 2))
    speed = rng.uniform(0.2, 2.0, size=(17, 13))
    h = np.array([0.3, 0.2])
    p = pad(phi, "state_constraint")
    dm, dp = zip(*[one_sided(p, ax, h[ax], scheme) for ax in range(2)])
    ref = -numerical_hamiltonian(list(dm), list(dp), speed, w, ham)
    buf = np.empty((23, 19))
    pad_2d(phi, 0, buf)
    np.testing.assert_allclose(buf[3:-3, :], p[3:-3, :], atol=1e-12)
    out = np.empty_like(phi)
    rhs_2d(buf, speed, w[..., 0].copy(), w[..., 1].copy(), h[0], h[1], SCHEME_CODE[scheme],
           0 if ham == "upwind" else 1, np.ones(phi.shape, bool), out)
    np.testing.assert_allclose(out, ref, rtol=1e-9, atol=1e-9)


def test_reinitialization_keeps_front_and_restores_distance() -> None:
    g = Grid.from_box(Box((-2.0, -2.0), (2.0, 2.0)), 81)
    r = np.linalg.norm(g.points, axis=-1)
    phi = (r - 1.0) * (1.0 + 0.5 * g.points[..., 0] ** 2)   # same zero set, |grad| != 1
    out = reinit_2d(phi.copy(), *g.spacing, 40, np.inf)
    ref = reinitialize(phi.copy(), g.spacing, 40)
    near = np.abs(r - 1.0) < 0.3
    assert np.max(np.abs(out - (r - 1.0))[near]) < 0.02
    np.testing.assert_allclose(out, ref, atol=1e-9)


def test_strong_flow_set_drifts_away_from_start() -> None:
    """|w| > u_bar: the set reachable at exactly t leaves the start (arrival-time shortcut
    invalid); eq. (94) gives the disk of radius u t centred at X0 + w t."""
    g = Grid.from_box(BOX, 101)
    start = np.array([5.0, 12.5])
    phi, _ = propagate(UniformFlow([1.0, 0.0]), g, start, 0.5, 4.0,
                       LevelSetSettings(grid_shape=101, reinit_every=0))
    assert g.interpolate(phi, start) > 1.0        # the start is no longer reachable
    assert front_error(g, phi, start + [4.0, 0.0], 2.0) < g.min_spacing


def test_obstacle_blocks_front_and_wall_invents_no_inflow() -> None:
    g = Grid.from_box(Box((0.0, 0.0), (10.0, 5.0)), (101, 51))
    obs = (DiskObstacle((5.0, 2.5), 1.0),)
    od = obstacle_distance(obs, g.points)
    phi, _ = propagate(UniformFlow([0.5, 0.0]), g, np.array([2.5, 2.5]), 1.0, 3.0,
                       LevelSetSettings(grid_shape=(101, 51), reinit_every=0),
                       obstacle_distance=od)
    assert np.all(phi[od <= 0] > 0)               # never inside the island
    # straight through the island the point [6.2, 2.5] is 3.7 m away (< 1.5 t): but the
    # way around is longer, so it is not reachable at t = 3
    assert g.interpolate(phi, np.array([6.2, 2.5])) > 0
    # walls are state constraints that invent no inflow: the free-space set is the disk of
    # radius 3 about (4, 2.5); its leftmost point is x = 1, so the left wall is never
    # reached, and on the bottom wall (y = 0) only |x - 4| <= sqrt(9 - 2.5^2) = 1.66 is
    # (an extrapolating or inflow boundary condition would widen both)
    x = g.axes[0]
    assert np.all(phi[0, :] > 0)
    reached = x[phi[:, 0] <= 0]
    assert len(reached) and np.all(np.abs(reached - 4.0) <= np.sqrt(9 - 2.5**2) + g.min_spacing)


@pytest.mark.parametrize("scheme,order,band", [("eno2", 2, 6.0), ("weno5", 3, 8.0)])
def test_narrow_band_front_agrees_with_the_dense_solver_in_the_rankine_flow(scheme, order,
                                                                            band) -> None:
    from pe_ros.core.capture_game.reachability_examples import rankine_flow
    from pe_ros.core.level_set.grid import Grid as G

    flow = rankine_flow()
    g = G.from_box(BOX, 101)
    dense = LevelSetSettings(grid_shape=101, scheme=scheme, rk_order=order)
    phi_d, _ = propagate(flow, g, np.array([13.0, 13.0]), 1.5, 2.0, dense)
    phi_b, _ = propagate(flow, g, np.array([13.0, 13.0]), 1.5, 2.0,
                         LevelSetSettings(grid_shape=101, scheme=scheme, rk_order=order,
                                          band_cells=band))
    h = g.min_spacing
    # where the dense front is, the band's phi is within half a cell of zero (and signs agree
    # away from the front)
    near = np.abs(phi_d) < 0.5 * h
    assert near.sum() > 50
    assert np.max(np.abs(phi_b[near] - phi_d[near])) < 0.5 * h
    far = np.abs(phi_d) > 2 * h
    assert np.all(np.sign(phi_b[far]) == np.sign(phi_d[far]))


# --- 3D (the compiled path by default; tests/core/level_set/test_level_set_3d.py) ------
BOX3 = Box((-2.0,) * 3, (2.0,) * 3)


@pytest.mark.parametrize("w", [(0.0, 0.0, 0.0), (0.3, -0.2, 0.1)])
@pytest.mark.parametrize("scheme,order,n", [("eno2", 2, 41), ("weno5", 3, 33)])
def test_3d_front_is_translated_sphere_within_one_cell(w, scheme, order, n) -> None:
    """Eq. (94) in 3D: with w constant the set at t is the ball of radius u t about
    X0 + w t (the compiled 3D path, dense)."""
    g = Grid.from_box(BOX3, n)
    s = LevelSetSettings(grid_shape=n, scheme=scheme, rk_order=order, reinit_every=0)
    phi, _ = propagate(UniformFlow(w), g, np.zeros(3), 1.0, 1.2, s)
    assert front_error(g, phi, np.array(w) * 1.2, 1.2) < g.min_spacing


def test_3d_time_varying_uniform_flow_moves_the_ball_by_its_integral() -> None:
    """w = w(t) (section 2.7 form, 3 components): the ball of radius u t about
    X0 + int_0^t w; the flow is evaluated on the grid at every RK stage time."""
    from pe_ros.core.flow.flow_models import build_flow

    flow = build_flow("uniform_time_varying", {"velocity": ["0.4*cos(t)", "0.2", "-0.2*t"]})
    g = Grid.from_box(BOX3, 41)
    phi, _ = propagate(flow, g, np.zeros(3), 1.0, 1.2, LevelSetSettings(
        grid_shape=41, scheme="eno2", rk_order=2, reinit_every=0))
    assert front_error(g, phi, flow.displacement(0.0, 1.2), 1.2) < g.min_spacing


def test_3d_rigid_rotation_carries_the_ball_without_deforming_it() -> None:
    """w = Omega x (X - X_s) (eq. 98 with a skew A): e^{At} is a rotation, so the set is
    the ball of radius u t about the rotated start - a space-dependent flow, exact."""
    from pe_ros.core.flow.flow_models import AffineFlow

    om = 0.3
    flow = AffineFlow.about([[0.0, -om, 0.0], [om, 0.0, 0.0], [0.0, 0.0, 0.0]], [0.0] * 3)
    g = Grid.from_box(BOX3, 41)
    x0, t = np.array([0.6, 0.0, 0.1]), 1.0
    phi, _ = propagate(flow, g, x0, 1.0, t, LevelSetSettings(grid_shape=41, scheme="eno2",
                                                              rk_order=2, reinit_every=0))
    c, s_ = np.cos(om * t), np.sin(om * t)
    center = np.array([c * x0[0] - s_ * x0[1], s_ * x0[0] + c * x0[1], x0[2]])
    assert front_error(g, phi, center, t) < g.min_spacing


def test_3d_runs_the_compiled_path_and_the_band_falls_back_loudly_only_on_numpy() -> None:
    """3D picks the compiled kernels (dense or band) by itself; the numpy path has no band
    and says so. Catches a 3D request silently left on the numpy path, and a fallback that
    drops the band without a warning or runs anything but the dense numpy scheme."""
    g = Grid.from_box(BOX3, 17)
    flow = UniformFlow([0.2, 0.0, -0.1])
    dense = LevelSetSettings(grid_shape=17, scheme="eno2", rk_order=2)
    assert FrontPropagator(g, flow, dense).backend == "numba-3d"
    assert FrontPropagator(g, flow, LevelSetSettings.fast(grid_shape=17)).backend == \
        "numba-3d-band"
    numpy = LevelSetSettings(grid_shape=17, scheme="eno2", rk_order=2, use_numba=False)
    assert FrontPropagator(g, flow, numpy).backend == "numpy"
    with pytest.warns(LevelSetFallbackWarning, match="use_numba=False"):
        c, _ = propagate(flow, g, np.zeros(3), 1.0, 0.6, LevelSetSettings.fast(
            grid_shape=17, use_numba=False))
    ref, _ = propagate(flow, g, np.zeros(3), 1.0, 0.6, LevelSetSettings.fast(
        grid_shape=17, band_cells=float("inf"), use_numba=False))
    np.testing.assert_array_equal(c, ref)       # dense, as the warning says
    with pytest.warns(LevelSetFallbackWarning, match="use_numba=False"):
        FrontPropagator(Grid.from_box(BOX, 11), UniformFlow([0.0, 0.0]),
                        LevelSetSettings.fast(use_numba=False))
    assert FrontPropagator(Grid.from_box(BOX, 11), UniformFlow([0.0, 0.0]),
                           LevelSetSettings.fast()).backend == "numba-2d-band"


def test_3d_reinitialization_keeps_front_and_restores_distance() -> None:
    g = Grid.from_box(Box((-1.5,) * 3, (1.5,) * 3), 31)
    r = np.linalg.norm(g.points, axis=-1)
    phi = (r - 1.0) * (1.0 + 0.5 * g.points[..., 0] ** 2)   # same zero set, |grad| != 1
    out = reinitialize(phi.copy(), g.spacing, 30)
    near = np.abs(r - 1.0) < 0.25
    assert np.max(np.abs(out - (r - 1.0))[near]) < 0.03
    assert np.max(np.abs(out - (r - 1.0))[near]) < 0.3 * np.max(np.abs(phi - (r - 1.0))[near])
    assert np.all(np.sign(out[np.abs(r - 1.0) > g.min_spacing])
                  == np.sign(phi[np.abs(r - 1.0) > g.min_spacing]))


def test_3d_state_constraint_ghosts_grow_away_from_every_wall() -> None:
    rng = np.random.default_rng(5)
    phi = rng.normal(size=(9, 8, 10))
    p = pad(phi, "state_constraint")
    np.testing.assert_array_equal(p[3:-3, 3:-3, 3:-3], phi)
    # along x (the first padding pass): phi_ghost_k = phi_wall + k |phi_wall - phi_inner|
    lo = p[:3, 3:-3, 3:-3]
    for k in (1, 2, 3):
        np.testing.assert_allclose(lo[3 - k], phi[0] + k * np.abs(phi[0] - phi[1]))
    hi = p[-3:, 3:-3, 3:-3]
    for k in (1, 2, 3):
        np.testing.assert_allclose(hi[k - 1], phi[-1] + k * np.abs(phi[-1] - phi[-2]))
    # and along z on the interior rows
    for k in (1, 2, 3):
        np.testing.assert_allclose(p[3:-3, 3:-3, 3 - k],
                                   phi[..., 0] + k * np.abs(phi[..., 0] - phi[..., 1]))


def test_3d_obstacle_blocks_front_and_wall_invents_no_inflow() -> None:
    """The 2D island test with a ball: nothing inside it is ever reachable, the point just
    behind it is not reached in time, and the upstream wall (inflow) stays outside."""
    g = Grid.from_box(Box((0.0, 0.0, 0.0), (10.0, 5.0, 5.0)), (51, 26, 26))
    obs = (DiskObstacle((5.0, 2.5, 2.5), 1.0),)
    od = obstacle_distance(obs, g.points)
    s = LevelSetSettings(grid_shape=(51, 26, 26), scheme="eno2", rk_order=2, reinit_every=0)
    phi, _ = propagate(UniformFlow([0.5, 0.0, 0.0]), g, np.array([2.5, 2.5, 2.5]), 1.0, 3.0,
                       s, obstacle_distance=od)
    assert np.all(phi[od <= 0] > 0)
    assert g.interpolate(phi, np.array([6.2, 2.5, 2.5])) > 0    # 3.7 m straight, blocked
    assert g.interpolate(phi, np.array([5.0, 2.5, 4.2])) < 0    # over the top: reachable
    assert np.all(phi[0] > 0)


# --- compiled fast paths against their references -----------------------------------------
@pytest.mark.parametrize("shape", [(13, 9), (9, 11, 8)])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_compiled_sampling_is_bit_identical_to_interpolate(shape, dtype) -> None:
    """:meth:`Grid.sample` / :meth:`Grid.sample_gradient` repeat the reference's operations
    in order: equal bits (so the capture test and the paths do not move), inside the box,
    on nodes, at the walls and clamped outside."""
    rng = np.random.default_rng(7)
    d = len(shape)
    g = Grid(tuple([-1.0] * d), tuple(rng.uniform(1.0, 3.0, size=d)), shape)
    v = rng.normal(size=shape).astype(dtype)
    x = rng.uniform(np.array(g.lower) - 0.3, np.array(g.upper) + 0.3, size=(3000, d))
    x[:40] = g.points.reshape(-1, d)[:40]
    x[40:80] = np.array(g.upper)
    np.testing.assert_array_equal(g.sample(v, x), g.interpolate(v, x))
    grad = g.gradient(v.astype(float))
    for q in x[:600]:
        np.testing.assert_array_equal(g.sample_gradient(v, q), g.interpolate(grad, q))


def test_reinit_2d_on_a_band_matches_the_reference_and_leaves_the_rest() -> None:
    g = Grid.from_box(Box((-2.0, -2.0), (2.0, 2.0)), 81)
    r = np.linalg.norm(g.points, axis=-1)
    phi = (r - 1.0) * (1.0 + 0.5 * g.points[..., 0] ** 2)
    band = 6 * g.min_spacing
    out = reinit_2d(phi.copy(), *g.spacing, 20, band)
    np.testing.assert_allclose(out, reinitialize(phi.copy(), g.spacing, 20, band), atol=1e-9)
    far = np.abs(phi) >= band
    np.testing.assert_array_equal(out[far], phi[far])
    assert reinit_2d(np.full((9, 9), 3.0), 0.1, 0.1, 5, 0.5)[4, 4] == 3.0   # empty band


def test_sign_change_box_holds_every_new_inside_node_of_the_band() -> None:
    """Nodes that enter a band front's set in a step lie in :meth:`sign_change_box` (the
    game's arrival times scan only that box)."""
    from pe_ros.core.capture_game.reachability_examples import rankine_flow

    g = Grid.from_box(BOX, 101)
    for obstacles in (None, obstacle_distance((DiskObstacle((16.0, 13.0), 1.0),), g.points)):
        prop = FrontPropagator(g, rankine_flow(), LevelSetSettings.fast(), obstacles)
        phi = prop.initial(np.array([13.0, 13.0]), 0.5)
        u = prop.speed_field(1.5)
        t, boxes = 0.3, 0
        while t < 2.0:
            (new,), dt = prop.step([phi], [u], t, 2.0)
            box = prop.sign_change_box(0)
            entered = (new <= 0) & (phi > 0)
            if box is not None:
                boxes += 1
                outside = np.ones(g.shape, bool)
                outside[box] = False
                assert not np.any(entered & outside)
            phi, t = new, t + dt
        assert boxes > 10
