"""Core <-> message conversion: round trips, stamps exact to the nanosecond, and the rule
that time changes unit in one module only (pe_ros.time_units) and offline tools load no
rclpy."""

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from std_msgs.msg import Header

from pe_ros import conversions as cv
from pe_ros.core.sim.fleet import Capture, FleetSnapshot
from pe_ros.time_units import (
    NANOS_PER_SEC,
    join_nanos,
    nanos_from_seconds,
    seconds_from_nanos,
    split_nanos,
)

ROOT = Path(__file__).resolve().parents[1]


def test_time_units_and_stamps() -> None:
    assert nanos_from_seconds(1.5) == 1_500_000_000 and seconds_from_nanos(250_000_000) == 0.25
    assert nanos_from_seconds(0.1) == 100_000_000            # rounded, not truncated
    nanos = 1_734_000_000_123_456_789                         # an epoch time: exact
    assert split_nanos(nanos) == (1_734_000_000, 123_456_789)
    assert join_nanos(*split_nanos(nanos)) == nanos
    assert cv.stamp_nanos(cv.stamp_from_nanos(nanos)) == nanos
    stamp = cv.stamp_from_seconds(2.75)
    assert (stamp.sec, stamp.nanosec) == (2, 750_000_000)
    assert cv.seconds_from_stamp(stamp) == 2.75 and cv.NANOS_PER_SEC == NANOS_PER_SEC
    assert cv.clock_msg(stamp).clock == stamp


def _snapshot() -> FleetSnapshot:
    return FleetSnapshot(
        time=1.25, step=25, ids=("p1", "e1"), roles=("pursuer", "evader"),
        positions=np.array([[1.0, 2.0], [3.0, 4.0]]),
        velocities=np.array([[0.0, 1.0], [0.0, 0.0]]), controls=np.zeros((2, 2)),
        max_speeds=np.array([1.0, 0.5]), captured=np.array([False, False]),
        capture_radius=0.1)


def test_odometry_heads_along_the_velocity() -> None:
    snap = _snapshot()
    moving, still = (cv.odometry_msg(snap, i, "map") for i in (0, 1))
    assert moving.header.frame_id == "map" and moving.child_frame_id == "p1/base_link"
    assert cv.seconds_from_stamp(moving.header.stamp) == 1.25
    assert (moving.pose.pose.position.x, moving.pose.pose.position.y) == (1.0, 2.0)
    q = moving.pose.pose.orientation
    assert 2 * math.atan2(q.z, q.w) == pytest.approx(math.pi / 2)
    # REP 105: the twist is in the body frame, here the velocity (0, 1) seen from a body
    # heading +y: (1, 0) - the world-frame (0, 1) it used to be fails
    assert (moving.twist.twist.linear.x, moving.twist.twist.linear.y) == \
        pytest.approx((1.0, 0.0), abs=1e-15)
    assert (still.pose.pose.orientation.z, still.pose.pose.orientation.w) == (0.0, 1.0)


def test_capture_and_run_status_round_trip() -> None:
    c = Capture(3.5, 70, "p2", "e1", (1.0, 2.0, 0.0), 0.05)
    assert cv.capture_from_msg(cv.capture_msg(c)) == Capture(3.5, 0, "p2", "e1",
                                                             (1.0, 2.0, 0.0), 0.05)
    msg = cv.run_status_msg(4.0, True, "all_captured", 0, 80, "world")
    assert (msg.finished, msg.reason, msg.evaders_left, msg.steps) == (True, "all_captured",
                                                                        0, 80)
    assert cv.seconds_from_stamp(msg.header.stamp) == 4.0


class _Diagram:
    ids = ("p1", "p2")
    cells = (np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]),
             np.array([[1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0]]))

    def locate(self, points):  # type: ignore[no-untyped-def]
        return [1 if 1.0 <= p[0] <= 2.0 else -1 for p in points]


def test_zvd_cells_round_trip() -> None:
    header = Header(frame_id="world", stamp=cv.stamp_from_seconds(0.5))
    msg = cv.zvd_cells_msg(_Diagram(), header, {"e1": np.array([1.5, 0.5]),
                                                "e2": np.array([9.0, 9.0])})
    assert msg.header == header
    ids, cells, holders = cv.zvd_cells_arrays(msg)
    assert ids == ["p1", "p2"] and holders == {"e1": "p2", "e2": ""}
    for got, want in zip(cells, _Diagram.cells):
        np.testing.assert_array_equal(got, want)
    assert cv.zvd_cells_msg(_Diagram(), header, {}).target_ids == []


def test_path_poses_carry_time_position_and_heading() -> None:
    msg = cv.path_msg([0.0, 0.1, 0.2], [[0.0, 0.0], [0.1, 0.0], [0.1, 0.1]],
                      [0.0, math.pi / 2, math.pi], frame_id="world")
    assert cv.seconds_from_stamp(msg.header.stamp) == 0.0 and len(msg.poses) == 3
    last = msg.poses[-1]
    assert cv.seconds_from_stamp(last.header.stamp) == 0.2
    assert (last.pose.position.x, last.pose.position.y) == (0.1, 0.1)
    assert 2 * math.atan2(last.pose.orientation.z, last.pose.orientation.w) == \
        pytest.approx(math.pi)


def test_time_changes_unit_only_in_time_units() -> None:
    by_hand = re.compile(r"[*/]\s*1e-?9\b|\b1_?000_?000_?000\b|\b10\s*\*\*\s*9\b")
    offenders = [f"{p.relative_to(ROOT)}:{n}" for folder in ("pe_ros", "tools", "benchmarks")
                 for p in sorted((ROOT / folder).rglob("*.py")) if p.name != "time_units.py"
                 for n, line in enumerate(p.read_text().splitlines(), 1)
                 if by_hand.search(line)]
    assert offenders == []


def test_offline_tools_load_no_rclpy() -> None:
    code = ("import sys, pe_ros.bags.to_rrd, pe_ros.bags.recover, pe_ros.viz.message_sink, "
            "pe_ros.cli, pe_ros.nodes.registry\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'rclpy'))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"


def test_odometry_twist_rotated_by_the_pose_is_the_world_velocity() -> None:
    """REP 105's contract, checked independently of the code's rotation: the body-frame twist
    rotated by the pose's own quaternion (scipy) gives back the world-frame ground velocity,
    in 2D and in 3D; a twist left in the world frame, or rotated the wrong way, fails."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(5)
    for d in (2, 3):
        vel = rng.normal(size=(6, d))
        snap = FleetSnapshot(time=0.0, step=0, ids=tuple(f"v{i}" for i in range(6)),
                             roles=("pursuer",) * 6, positions=np.zeros((6, d)),
                             velocities=vel, controls=np.zeros((6, d)),
                             max_speeds=np.ones(6), captured=np.zeros(6, bool),
                             capture_radius=0.1)
        for i in range(6):
            m = cv.odometry_msg(snap, i, base_frame="{id}_body")
            assert m.child_frame_id == f"v{i}_body"
            q = m.pose.pose.orientation
            t = m.twist.twist.linear
            world = Rotation.from_quat([q.x, q.y, q.z, q.w]).apply([t.x, t.y, t.z])
            np.testing.assert_allclose(world[:d], vel[i], atol=1e-12)
