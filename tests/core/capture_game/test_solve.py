"""The capture game of chapter 4: analytic capture times, classification, statuses, errors."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pe_ros.core.capture_game import reachability_examples as ex
from pe_ros.core.capture_game.problem import (
    CaptureOnDomainBoundaryWarning,
    FlowFasterThanVehicleWarning,
    problem_from_arrays,
)
from pe_ros.core.capture_game.solve import optimal_control, solve_capture_game
from pe_ros.core.capture_game.zermelo_extremals import extremal_capture_time
from pe_ros.core.domain import Box, DiskObstacle, Domain
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.level_set import LevelSetSettings

FAST = LevelSetSettings(grid_shape=101, reinit_every=0)


@pytest.mark.parametrize("w", [(0.0, 0.0), (0.3, -0.2)])
def test_one_on_one_capture_time_is_distance_over_speed_difference(w) -> None:
    # the evader runs straight away: T = 3 / (2 - 1); a constant flow changes nothing
    prob = problem_from_arrays(UniformFlow(w), Box((0.0, 0.0), (25.0, 25.0)), [(7, 12.5)],
                               2.0, (10, 12.5), 1.0, horizon=5.0)
    res = solve_capture_game(prob, FAST, classify=False, paths=False)
    assert res.captured and abs(res.capture_time - 3.0) < 0.1
    assert abs(res.capture_point[0] - (13.0 + 3 * w[0])) < 0.5


def test_redundant_pursuers_are_removed_one_at_a_time() -> None:
    """Fig. 23 in miniature: P2 and P3 are twins, each redundant, not both."""
    prob = problem_from_arrays(UniformFlow([0.0, 0.0]), Box((-6.0, -6.0), (6.0, 6.0)),
                               [(3, 0), (-3, 0), (-3, 0)], 2.0, (0, 0), 1.0, horizon=4.0)
    res = solve_capture_game(prob, FAST, paths=False)
    assert abs(res.capture_time - np.sqrt(3.0)) < 0.08
    assert sorted(res.roles.values()) == ["active", "active", "redundant"]
    assert res.roles["P1"] == "active"


def test_escape_is_reported_as_escape() -> None:
    res = solve_capture_game(ex.faster_evader(with_flow=False, horizon=2.5),
                             LevelSetSettings(grid_shape=101, reinit_every=0))
    assert res.status == "escaped" and res.capture_time is None and res.success


def test_rankine_all_fast_pursuers_agrees_with_extremals() -> None:
    """Fig. 26 setting (text: T = 1.31). Converged level set ~1.52, extremals ~1.50."""
    res = solve_capture_game(ex.rankine_three_pursuers(2.0), FAST, paths=False)
    t_ext, _ = extremal_capture_time(ex.rankine_flow(),
                                     [((13, 13), 1.5), ((16, 14), 1.2), ((14, 17), 2.0)],
                                     ((14, 15), 1.0), t_max=1.7, dt_scan=0.02,
                                     n_headings=240, raster=0.04)
    assert abs(res.capture_time - 1.52) < 0.03
    assert t_ext is not None and abs(res.capture_time - t_ext) < 0.06
    assert res.roles["P3"] == "active" and not res.evader_path_unique


def test_faster_evader_is_captured_in_flow_106() -> None:
    """Fig. 28 setting (text: T = 1.71): the flow lets slower pursuers catch the evader.

    Only the structure is asserted here, on a coarse grid: the converged capture time
    (1.541 s at 161 nodes) is asserted under refinement in test_section_4_5_examples.py,
    and the roles change with resolution there, so none are pinned.
    """
    res = solve_capture_game(ex.faster_evader(True, horizon=2.5), FAST, paths=False)
    assert res.captured and res.capture_time < 2.5
    assert "active" in res.roles.values()


def test_progress_and_cancel_hooks() -> None:
    seen: list[float] = []
    prob = ex.one_on_one_107()
    res = solve_capture_game(prob, LevelSetSettings.fast(), progress=lambda f, m: seen.append(f))
    assert res.captured and seen and seen[-1] == 1.0
    res = solve_capture_game(prob, LevelSetSettings.fast(), cancel=lambda: True)
    assert res.status == "cancelled" and not res.success


def test_bad_input_gives_clear_errors() -> None:
    flow, box = UniformFlow([0.0, 0.0]), Box((0.0, 0.0), (10.0, 10.0))
    with pytest.raises(ValueError, match="outside the domain"):
        problem_from_arrays(flow, box, [(11, 1)], 2.0, (5, 5), 1.0)
    with pytest.raises(ValueError, match="inside an obstacle"):
        problem_from_arrays(flow, Domain.of(box, (DiskObstacle((5.0, 5.0), 1.0),)), [(5, 5)],
                            2.0, (1, 1), 1.0)
    prob = problem_from_arrays(flow, box, [(1, 1)], 2.0, (5, 5), 1.0, capture_radius=0.01)
    with pytest.raises(ValueError, match="too coarse for the capture radius"):
        solve_capture_game(prob, FAST)
    strong = problem_from_arrays(UniformFlow([3.0, 0.0]), box, [(1, 1)], 2.0, (5, 5), 1.0,
                                 horizon=0.2)
    with pytest.warns(FlowFasterThanVehicleWarning):
        solve_capture_game(strong, LevelSetSettings.fast(), classify=False, paths=False)


@pytest.mark.parametrize("d", [2, 3])
def test_usable_margin_is_bit_identical_to_the_numpy_reference(d) -> None:
    """The compiled capture test reproduces the numpy formulation exactly (value and
    point), also with flat (clamped, tied) fields as the narrow band makes them."""
    from pe_ros.core.capture_game.usable_set import usable_margin, usable_margin_reference
    from pe_ros.core.level_set.grid import Grid

    rng = np.random.default_rng(11)
    for trial in range(40):
        shape = tuple(int(n) for n in rng.integers(8, 16, size=d))
        g = Grid((0.0,) * d, tuple(rng.uniform(1.0, 4.0, size=d)), shape)
        pe = rng.normal(size=shape)
        pps = [rng.normal(size=shape) for _ in range(1 + trial % 3)]
        if trial % 4 == 0:
            pe, pps = np.clip(pe, -0.4, 0.4), [np.clip(p, -0.4, 0.4) for p in pps]
        r = 0.1 * (trial % 2)
        m, x = usable_margin(g, pe, pps, r)
        m_ref, x_ref = usable_margin_reference(g, pe, pps, r)
        assert m == m_ref
        np.testing.assert_array_equal(x, x_ref)


BOX3 = Box((0.0, 0.0, 0.0), (4.0, 3.0, 3.0))
S3 = LevelSetSettings(grid_shape=(41, 31, 31), scheme="eno2", rk_order=2, cfl=0.6,
                      reinit_every=0, history_interval=0.1)


@pytest.mark.parametrize("w,r", [((0.0, 0.0, 0.0), 0.0), ((0.2, -0.1, 0.1), 0.25)])
def test_3d_one_on_one_capture_time_is_distance_minus_radius_over_speed_difference(w, r):
    """1 pursuer (2 m/s) vs 1 evader (1 m/s) 1 m apart in 3D: T = (|d| - r) / (u - v) for
    any constant flow; the 3D solve equals the 2D solve of the same game in the plane
    z = 1.5 (a dimension invariance), and the paths are the straight line."""
    from pe_ros.core.flow.flow_models import build_flow

    flow = build_flow("uniform", {"velocity": list(w)})
    prob = problem_from_arrays(flow, BOX3, [(0.8, 1.5, 1.5)], 2.0, (1.8, 1.5, 1.5), 1.0,
                               horizon=3.0, capture_radius=r)
    res = solve_capture_game(prob, S3)
    T_exact = (1.0 - r) / (2.0 - 1.0)
    # first order in h (docs/reachability.md): within one cell of relative motion
    assert res.captured and abs(res.capture_time - T_exact) < 0.1 / (2.0 - 1.0)
    x_exact = 1.8 + T_exact + w[0] * T_exact
    assert abs(res.capture_point[0] - x_exact) < 0.25
    assert res.roles == {"P1": "active"}
    flat = problem_from_arrays(UniformFlow(w[:2]), Box((0.0, 0.0), (4.0, 3.0)), [(0.8, 1.5)],
                               2.0, (1.8, 1.5), 1.0, horizon=3.0, capture_radius=r)
    res2 = solve_capture_game(flat, replace(S3, grid_shape=(41, 31)), paths=False)
    assert abs(res.capture_time - res2.capture_time) < 0.01
    for pid, start in (("P1", [0.8, 1.5, 1.5]), ("E", [1.8, 1.5, 1.5])):
        path = res.paths[pid]
        np.testing.assert_allclose(path.positions[0], start, atol=1e-12)
        drift = np.array(w) * (path.times - path.times[0])[:, None]
        off = path.positions - drift - np.array(start)
        assert np.max(np.abs(off[:, 1:])) < 0.25          # along the x axis
    u = optimal_control(res, "P1")
    assert u is not None and u.shape == (3,) and u[0] > 1.9


def test_3d_evader_between_nodes_is_not_captured_at_the_start() -> None:
    """In 3D a node can be h sqrt(3) / 2 away: the evader's initial ball is sized for
    that (in 2D, 0.75 h covered h sqrt(2) / 2 only), else the usable set started empty."""
    prob = problem_from_arrays(UniformFlow([0.0, 0.0, 0.0]), BOX3, [(0.8, 1.5, 1.5)], 2.0,
                               (1.85, 1.55, 1.55), 1.0, horizon=3.0)   # a cell centre
    res = solve_capture_game(prob, S3, paths=False)
    T_exact = float(np.linalg.norm([1.05, 0.05, 0.05]))
    assert res.captured and abs(res.capture_time - T_exact) < 0.1
    # an empty usable set at the start is reported as capture at t_init (0.225 s here:
    # under Prop. 4.1 every initial set is 2.25 cells, propagation.PLAYER_MIN_RADIUS_CELLS)
    assert res.capture_time > res.t_init + 0.5


def test_3d_twin_pursuers_one_redundant_and_capture_on_the_circle() -> None:
    """Fig. 23 in miniature, in 3D: the geometry is symmetric about the x axis, so T is the
    2D value sqrt(3) and X_f lies on the circle |(y, z)| = sqrt(3) in the plane x = 0."""
    prob = problem_from_arrays(UniformFlow([0.0, 0.0, 0.0]), Box((-4.0,) * 3, (4.0,) * 3),
                               [(3, 0, 0), (-3, 0, 0), (-3, 0, 0)], 2.0, (0, 0, 0), 1.0,
                               horizon=3.0)
    res = solve_capture_game(prob, replace(S3, grid_shape=33), paths=False)
    h = 8.0 / 32
    assert abs(res.capture_time - np.sqrt(3.0)) < h / (2.0 - 1.0)
    assert sorted(res.roles.values()) == ["active", "active", "redundant"]
    assert res.roles["P1"] == "active"
    assert abs(res.capture_point[0]) < h
    assert abs(np.linalg.norm(res.capture_point[1:]) - np.sqrt(3.0)) < 2 * h


def test_capture_on_the_domain_wall_is_flagged() -> None:
    """A flow faster than both players sweeps them against the right wall, where the sets
    pile up: the "capture" there is the domain's doing, and the solve says so."""
    prob = problem_from_arrays(UniformFlow([2.0, 0.0]), Box((0.0, 0.0), (10.0, 10.0)),
                               [(2.0, 5.0)], 1.5, (5.0, 5.0), 1.0, horizon=4.0)
    with pytest.warns(UserWarning) as got:
        res = solve_capture_game(prob, LevelSetSettings.fast(grid_shape=61), paths=False)
    kinds = {type(w.message) for w in got}
    assert kinds == {FlowFasterThanVehicleWarning, CaptureOnDomainBoundaryWarning}
    assert res.captured and res.capture_point[0] == pytest.approx(10.0, abs=10 / 60)
    assert "domain boundary" in res.message
