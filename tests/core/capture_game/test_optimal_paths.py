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


def test_cropped_snapshots_rebuild_every_field_exactly() -> None:
    """Snapshots keep the box of nodes below the field's maximum: a banded field (clamped
    to +band h away from its front) must come back bit for bit and take less memory; a
    dense field, a field with a NaN and a constant field must come back unchanged too (a
    box one node short, or a fill value other than the maximum, fails here)."""
    from pe_ros.core.capture_game.optimal_paths import Snapshots

    rng = np.random.default_rng(3)
    x = np.linspace(-1, 1, 41)
    X, Y, Z = np.meshgrid(x, x, x, indexing="ij")
    ball = np.sqrt((X - 0.3) ** 2 + (Y + 0.2) ** 2 + Z ** 2) - 0.25
    band = np.minimum(ball, 6 * (x[1] - x[0]))                  # clamped like the band
    dense = ball + 1e-3 * rng.standard_normal(ball.shape)
    nan = dense.copy()
    nan[3, 4, 5] = np.nan
    const = np.full(ball.shape, 0.7)
    snaps = Snapshots(ball.shape)
    for f in (band, dense, nan, const):
        snaps.append(f)
    for k, f in enumerate((band, dense, nan, const)):
        np.testing.assert_array_equal(snaps[k], f.astype(np.float32))
        np.testing.assert_array_equal(snaps[k - 4], f.astype(np.float32))   # negative index
    assert snaps._boxes[0][1].nbytes < 0.5 * band.astype(np.float32).nbytes
    assert len(snaps) == 4
