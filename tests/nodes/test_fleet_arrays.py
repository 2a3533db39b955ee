"""The live loop's fast path (pe_ros/nodes/fleet_arrays.py) against rclpy's own serialiser:
the bytes it writes are the messages rclpy would send, the arrays it reads are what
conversions.snapshot_from_msg reads, and it refuses what checked_snapshot refuses."""

import math

import numpy as np
import pytest
from pe_ros_interfaces.msg import AssignmentArray, FleetCommand, FleetState
from rclpy.serialization import deserialize_message, serialize_message

from pe_ros import conversions as cv
from pe_ros.core.sim.decision import Assignment, Decision, Role
from pe_ros.core.sim.fleet import FleetSnapshot
from pe_ros.nodes import fleet_arrays as fa


def _snapshot(n: int, d: int, seed: int = 0) -> FleetSnapshot:
    rng = np.random.default_rng(seed)
    # ids of 1..4 repeats: every alignment of the 8-byte block after an id occurs
    ids = tuple(f"v{i}" * (i % 4 + 1) for i in range(n))
    return FleetSnapshot(
        time=12.345678912 + seed, step=7 + seed, ids=ids,
        roles=tuple("evader" if i % 3 == 0 else "pursuer" for i in range(n)),
        positions=rng.normal(size=(n, d)), velocities=rng.normal(size=(n, d)),
        controls=rng.normal(size=(n, d)), max_speeds=rng.uniform(0.1, 2.0, n),
        captured=rng.random(n) < 0.5, capture_radius=0.1)


def _same(a: FleetSnapshot, b: FleetSnapshot) -> None:
    assert (a.time, a.step, a.ids, a.roles, a.capture_radius) == (
        b.time, b.step, b.ids, b.roles, b.capture_radius)
    for f in ("positions", "velocities", "controls", "max_speeds", "captured"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)


@pytest.mark.parametrize(("n", "d", "frame"), [(25, 2, "world"), (9, 3, "map_x"), (0, 2, "w"),
                                               (5, 2, "")])
def test_encoded_fleet_state_is_what_rclpy_sends_and_reads_back(n, d, frame) -> None:
    """rclpy deserialises the encoder's bytes to exactly fleet_state_msg(snap) (catches a wrong
    offset, alignment or field order: e.g. the 8-byte block of a vehicle after an id of
    another length), the bytes are as long as rclpy's own, and decoding rclpy's bytes gives
    snapshot_from_msg's arrays."""
    snap = _snapshot(n, d)
    msg = cv.fleet_state_msg(snap, frame)
    layout = fa.FleetStateLayout(snap.ids, snap.roles, frame, d)
    data = layout.encode(snap)
    assert deserialize_message(data, FleetState) == msg
    ref = serialize_message(msg)
    assert len(data) == len(ref)
    _same(layout.decode(ref), cv.snapshot_from_msg(msg))
    _same(fa.snapshot_from_cdr(ref, d, dict(zip(snap.ids, snap.roles)), layout),
          cv.snapshot_from_msg(msg))


def test_a_layout_refuses_another_fleet() -> None:
    """Another fleet, order or frame is not read with the layout (None): catches a decoder
    that checks only the length (an id renamed to one of the same length)."""
    snap = _snapshot(6, 2)
    layout = fa.FleetStateLayout(snap.ids, snap.roles, "world", 2)
    renamed = FleetSnapshot(**{**snap.__dict__, "ids": ("x0",) + snap.ids[1:]})
    assert layout.decode(serialize_message(cv.fleet_state_msg(renamed, "world"))) is None
    assert layout.decode(serialize_message(cv.fleet_state_msg(snap, "earth"))) is None
    assert layout.decode(serialize_message(cv.fleet_state_msg(snap, "world"))) is not None


def _bad(snap: FleetSnapshot, **change) -> bytes:
    return serialize_message(cv.fleet_state_msg(FleetSnapshot(**{**snap.__dict__, **change})))


@pytest.mark.parametrize("case", ["position", "max speed", "unknown id", "repeated id",
                                  "vehicle count", "role", "capture radius", "dimension"])
def test_the_fast_read_refuses_what_checked_snapshot_refuses(case) -> None:
    """Each malformed state gets checked_snapshot's cause from the array path too (with and
    without a layout): catches a fast path that lets a NaN position or a stranger's id
    through to the planner."""
    snap = _snapshot(6, 2)
    roles = dict(zip(snap.ids, snap.roles))
    pos = snap.positions.copy()
    pos[2, 1] = math.nan
    speeds = snap.max_speeds.copy()
    speeds[1] = -1.0
    data = {
        "position": lambda: _bad(snap, positions=pos),
        "max speed": lambda: _bad(snap, max_speeds=speeds),
        "unknown id": lambda: _bad(snap, ids=("zz",) + snap.ids[1:]),
        "repeated id": lambda: _bad(snap, ids=(snap.ids[1],) + snap.ids[1:]),
        "vehicle count": lambda: serialize_message(cv.fleet_state_msg(FleetSnapshot(**{
            **snap.__dict__, **{f: getattr(snap, f)[:5] for f in (
                "ids", "roles", "positions", "velocities", "controls", "max_speeds",
                "captured")}}))),
        "role": lambda: _bad(snap, roles=("pursuer",) + snap.roles[1:]),
        "capture radius": lambda: _bad(snap, capture_radius=math.inf),
        "dimension": lambda: serialize_message(cv.fleet_state_msg(_snapshot(6, 3))),
    }[case]()
    # a repeated id in a fleet of the scenario's size is a role or unknown-id refusal with
    # the scenario's roles: checked without them, like a node that has none
    roles_used = None if case == "repeated id" else roles
    expected = case
    with pytest.raises(cv.MalformedMessage) as ref:
        cv.checked_snapshot(deserialize_message(data, FleetState), 2, roles_used)
    for layout in (None, fa.FleetStateLayout(snap.ids, snap.roles, "world", 2)):
        with pytest.raises(cv.MalformedMessage) as got:
            fa.snapshot_from_cdr(data, 2, roles_used, layout)
        assert got.value.cause == ref.value.cause == expected
        assert str(got.value) == str(ref.value)


def test_bytes_that_are_no_fleet_state_are_refused_not_raised() -> None:
    """Garbage on the topic (raw bytes from anyone) is a MalformedMessage, and the header
    reader does not raise either: catches a planner callback that dies on a cut message."""
    with pytest.raises(cv.MalformedMessage) as exc:
        fa.snapshot_from_cdr(b"\x00\x01\x00\x00\xff\xff", 2)
    assert exc.value.cause == "encoding"
    assert fa.header_and_step(b"\x00\x01")[1] == "?"
    snap = _snapshot(3, 2)
    header, step = fa.header_and_step(serialize_message(cv.fleet_state_msg(snap, "world")))
    assert step == snap.step and header.frame_id == "world"
    assert cv.stamp_nanos(header.stamp) == cv.nanos_from_seconds(snap.time)


def test_assignment_array_bytes_are_rclpys_message() -> None:
    """assignment_array_cdr is assignment_array_msg as rclpy reads it (NaN where unknown, 2D
    points with z = 0): catches a field out of order or a NaN written where a time is known."""
    decision = Decision(3.25, (
        Assignment("p1", "e1", Role.ACTIVE, 1.5, (1.0, 2.0)),
        Assignment("p22", "", Role.IDLE, math.nan, (math.nan, math.nan)),
        Assignment("p333", "e22", Role.GUARD, 0.25, (-1.0, 0.5)),
    ), {}, ("e1", "e22"))
    stamp = cv.stamp_from_seconds(3.25)
    got = deserialize_message(fa.assignment_array_cdr(decision, stamp, "relay"),
                              AssignmentArray)
    ref = cv.assignment_array_msg(decision, stamp, "relay")
    assert (got.header, got.mode) == (ref.header, ref.mode)
    assert len(got.assignments) == len(ref.assignments)
    for a, b in zip(got.assignments, ref.assignments):
        assert (a.pursuer_id, a.target_id, a.role) == (b.pursuer_id, b.target_id, b.role)
        np.testing.assert_array_equal(
            [a.predicted_capture_time, a.predicted_capture_point.x,
             a.predicted_capture_point.y, a.predicted_capture_point.z],
            [b.predicted_capture_time, b.predicted_capture_point.x,
             b.predicted_capture_point.y, b.predicted_capture_point.z])


def test_fleet_command_round_trip_and_refusals() -> None:
    """Rows stay with their ids through a serialised FleetCommand; a size or dimension that
    does not fit is refused by cause (catches a reshape that silently shifts rows)."""
    u = np.array([[0.1, 0.2], [0.3, -0.4], [1e-300, 5.0]])
    msg = fa.fleet_command_msg(["a", "b", "c"], u, cv.stamp_from_seconds(1.0), 20)
    back = deserialize_message(serialize_message(msg), FleetCommand)
    ids, got = fa.command_arrays(back, 2)
    assert ids == ("a", "b", "c") and back.step == 20
    np.testing.assert_array_equal(got, u)
    back.velocities = back.velocities[:-1]
    with pytest.raises(cv.MalformedMessage, match="needs 6") as exc:
        fa.command_arrays(back, 2)
    assert exc.value.cause == "command size"
    with pytest.raises(cv.MalformedMessage) as exc:
        fa.command_arrays(msg, 3)
    assert exc.value.cause == "dimension"


@pytest.mark.parametrize("d", [2, 3])
def test_tf_bytes_are_the_vehicles_odometry_poses(d) -> None:
    """Each transform of the encoded TFMessage is frame_id -> <id>/base_link with the pose of
    that vehicle's odometry (odometry_msg: position, heading along the ground velocity, 0 when
    still), stamped with the step's time: catches a vehicle's pose under another's child
    frame, a heading from the flow-relative control instead of the ground velocity, or a
    still vehicle with a NaN rotation."""
    from tf2_msgs.msg import TFMessage

    snap = _snapshot(7, d)
    vel = snap.velocities.copy()
    vel[2] = 0.0                                       # a vehicle at rest: yaw 0
    snap = FleetSnapshot(**{**snap.__dict__, "velocities": vel})
    children = [cv.BASE_FRAME.replace("{id}", vid) for vid in snap.ids]
    msg = deserialize_message(fa.TransformsLayout("world", children).encode(snap), TFMessage)
    assert len(msg.transforms) == len(snap.ids)
    for i, tf in enumerate(msg.transforms):
        odom = cv.odometry_msg(snap, i, "world", cv.BASE_FRAME)
        assert (tf.header, tf.child_frame_id) == (odom.header, odom.child_frame_id)
        p, q = odom.pose.pose.position, odom.pose.pose.orientation
        t, r = tf.transform.translation, tf.transform.rotation
        assert (t.x, t.y, t.z) == (p.x, p.y, p.z)
        np.testing.assert_allclose([r.x, r.y, r.z, r.w], [q.x, q.y, q.z, q.w], rtol=0,
                                   atol=1e-15)
