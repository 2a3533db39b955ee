"""Backtracked time-optimal paths (eqs. 99-102) against straight-line analytic paths."""

from __future__ import annotations

import numpy as np

from pe_ros.core.capture_game.problem import problem_from_arrays
from pe_ros.core.capture_game.solve import optimal_control, solve_capture_game
from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.level_set import LevelSetSettings


def test_one_on_one_paths_are_straight_lines_in_still_water() -> None:
    prob = problem_from_arrays(UniformFlow([0.0, 0.0]), Box((0.0, 0.0), (12.0, 12.0)),
                               [(2.0, 6.0)], 2.0, (5.0, 6.0), 1.0, horizon=5.0)
    res = solve_capture_game(prob, LevelSetSettings(grid_shape=101, reinit_every=0))
    assert res.captured and res.evader_path_unique
    for pid, start in (("P1", [2.0, 6.0]), ("E", [5.0, 6.0])):
        path = res.paths[pid]
        np.testing.assert_allclose(path.positions[0], start, atol=1e-12)
        assert np.max(np.abs(path.positions[:, 1] - 6.0)) < 0.15     # on the line y = 6
        assert abs(path.positions[-1][0] - res.capture_point[0]) < 1e-9
    u = optimal_control(res, "P1")
    assert u is not None and abs(np.linalg.norm(u) - 2.0) < 1e-9 and u[0] > 1.95


def test_history_gradient_is_the_interpolated_grid_gradient_linear_in_time() -> None:
    """The local gradient of the snapshots (only the point's cell is differentiated)
    equals interpolating the full-grid second-order gradient, bit for bit, in 2D and 3D."""
    from pe_ros.core.capture_game.optimal_paths import FieldHistory
    from pe_ros.core.level_set.grid import Grid

    rng = np.random.default_rng(4)
    for shape in ((15, 12), (9, 10, 11)):
        d = len(shape)
        g = Grid((0.0,) * d, tuple(float(v) for v in rng.uniform(1.0, 3.0, size=d)), shape)
        hist = FieldHistory(g)
        for t in (0.0, 0.1, 0.3):
            hist.append(t, {"P1": rng.normal(size=shape)})
        snaps = [g.gradient(f.astype(float)) for f in hist.fields["P1"]]
        for t in (0.0, 0.05, 0.1, 0.2, 0.3, 0.4):
            k = 0 if t <= 0.1 else 1
            a = float(np.clip((t - hist.times[k]) / (hist.times[k + 1] - hist.times[k]), 0, 1))
            for x in rng.uniform(-0.2, 3.2, size=(50, d)):
                ref = (1 - a) * g.interpolate(snaps[k], x) + a * g.interpolate(snaps[k + 1], x)
                np.testing.assert_array_equal(hist.gradient("P1", t, x), ref)
