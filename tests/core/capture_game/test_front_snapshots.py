"""Fronts over time (eq. 93) and the usable set (Definition 4.3) of a solved capture game,
against the analytic one-on-one game in a uniform flow: the reachable set of a player that
starts at X0 with speed u at t0 is the disk of radius u (t - t0) about X0 + w (t - t0)."""

from __future__ import annotations

import numpy as np
import pytest

from pe_ros.core.capture_game.front_snapshots import FrontSnapshot, front_snapshots, usable_field
from pe_ros.core.capture_game.problem import CaptureGameResult, problem_from_arrays
from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.level_set import LevelSetSettings
from pe_ros.core.level_set.contour import zero_contour
from pe_ros.core.level_set.grid import Grid

SETTINGS = LevelSetSettings.fast(grid_shape=61)
BOX = Box((0.0, 0.0), (14.0, 14.0))
H = 14.0 / 60
P0, E0, U, V = np.array([4.0, 7.0]), np.array([7.0, 7.0]), 2.0, 1.0


def solve(w=(0.0, 0.0), r: float = 0.0, *, horizon: float = 5.0, t0: float = 0.0,
          paths: bool = True) -> CaptureGameResult:
    prob = problem_from_arrays(UniformFlow(w), BOX, [P0], U, E0, V, capture_radius=r, t0=t0,
                               horizon=horizon)
    return solve_capture_game(prob, SETTINGS, classify=False, paths=paths)


def ends(segs: np.ndarray) -> np.ndarray:
    return segs.reshape(-1, 2)


@pytest.mark.parametrize("w", [(0.0, 0.0), (0.3, -0.2)])
def test_fronts_are_the_drifting_disks_and_times_span_the_solve(w) -> None:
    res = solve(w)
    assert res.captured
    snaps = front_snapshots(res, count=6)
    times = [s.time for s in snaps]
    assert len(snaps) == 6 and all(isinstance(s, FrontSnapshot) for s in snaps)
    assert np.all(np.diff(times) > 0)
    assert times[0] == res.t_init and times[-1] == res.capture_time
    np.testing.assert_allclose(times, np.linspace(res.t_init, res.capture_time, 6))
    for s in snaps:
        assert set(s.fronts) == {"P1", "E"}
        for pid, x0, speed in (("P1", P0, U), ("E", E0, V)):
            c = x0 + np.array(w) * s.time
            dist = np.linalg.norm(ends(s.fronts[pid]) - c, axis=1)
            assert len(dist) and np.max(np.abs(dist - speed * s.time)) < H, (pid, s.time)


@pytest.mark.parametrize("r", [0.0, 0.5])
def test_usable_set_is_the_evader_disk_outside_the_capture_disk_until_capture(r) -> None:
    res = solve(r=r)
    # closed form T = (d - r) / (u - v) on the line of centres; half the time to cross a
    # cell (measured: 0.12 and 0.16 of it at 61 nodes, fast preset)
    assert res.captured and abs(res.capture_time - (3.0 - r) / (U - V)) < 0.5 * H / (U - V)
    snaps = front_snapshots(res, count=5, capture_radius=r)
    for s in snaps[:-1]:
        assert len(s.usable) > 0, s.time
        x = ends(s.usable)
        d_e = np.linalg.norm(x - E0, axis=1)
        d_p = np.linalg.norm(x - P0, axis=1)
        assert np.all(d_e <= V * s.time + H)              # inside R_E(t)
        assert np.all(d_p >= U * s.time + r - H)          # outside {phi_P <= r}
        # every boundary point lies on the evader's front or on the capture circle
        on = np.minimum(np.abs(d_e - V * s.time), np.abs(d_p - U * s.time - r))
        assert np.max(on) < H
    assert snaps[-1].usable.shape == (0, 2, 2)           # Theorem 4.1: empty at T
    # the zero level at T of the last stored fields is empty too (or a sub-cell sliver)
    psi = usable_field(res.fields["E"], [res.fields["P1"]], r)
    sliver = zero_contour(*res.grid.axes, psi)
    assert len(sliver) == 0 or np.max(np.linalg.norm(ends(sliver) - res.capture_point,
                                                      axis=1)) < 2 * H


def test_starting_later_shifts_the_snapshots_in_time() -> None:
    """Invariance: starting later by 1 s gives the same fronts at times 1 s later."""
    a = front_snapshots(solve(), count=4)
    b = front_snapshots(solve(t0=1.0), count=4)
    np.testing.assert_allclose([s.time for s in b], [s.time + 1.0 for s in a], atol=1e-9)
    for sa, sb in zip(a, b):
        for pid in ("P1", "E"):
            np.testing.assert_allclose(sb.fronts[pid], sa.fronts[pid], atol=1e-6)
        np.testing.assert_allclose(sb.usable, sa.usable, atol=1e-6)


def test_escape_needs_the_evader_id_and_ends_at_the_horizon_with_a_usable_set() -> None:
    res = solve(horizon=1.0)
    assert res.status == "escaped" and res.roles == {}
    with pytest.raises(ValueError, match="evader_id"):
        front_snapshots(res)
    snaps = front_snapshots(res, count=3, evader_id="E")
    assert snaps[-1].time == res.t_end and len(snaps) == 3
    assert all(len(s.usable) > 0 for s in snaps)


def test_without_history_only_the_end_fronts() -> None:
    res = solve(paths=False)
    assert res.captured and res.history is None
    (only,) = front_snapshots(res, count=5)
    assert only.time == res.capture_time and only.usable.shape == (0, 2, 2)
    for pid in ("P1", "E"):
        np.testing.assert_array_equal(only.fronts[pid],
                                      zero_contour(*res.grid.axes, res.fields[pid]))
    (last,) = front_snapshots(solve(), count=1)
    assert last.time == res.capture_time


def test_three_dimensions_and_bad_count() -> None:
    grid = Grid((0.0,) * 3, (1.0,) * 3, (9,) * 3)
    phi = np.linalg.norm(grid.points - 0.5, axis=-1) - 0.3
    res = CaptureGameResult(True, "captured", "", 1.0, np.full(3, 0.5), roles={"P1": "active"},
                            grid=grid, fields={"P1": phi, "E": phi})
    assert front_snapshots(res) == ()
    with pytest.raises(ValueError, match="count"):
        front_snapshots(res, count=0)
