"""The fleet-wide fast path of the live loop: FleetState and AssignmentArray as CDR bytes, and
FleetCommand (ids + one flat array) in place of one ``cmd_vel`` per vehicle.

Building a FleetState of 1000 vehicles as rclpy objects (4000 nested messages) took ~145 ms and
reading one back ~160 ms; the loop's budget at 10 Hz is 100 ms for everything. The messages and
their types are unchanged - every subscriber, the recorder and the bag tools see the same
FleetState - only the nodes of the loop write and read its bytes directly:

- :class:`FleetStateLayout` lays out the CDR (little-endian XCDR1, the layout of
  :mod:`pe_ros.bags.fleet_state_cdr`) of a fleet once - ids and roles do not change during a
  run - and per step writes the stamp, step and the ten float64 of each vehicle with one numpy
  scatter; ``publisher.publish(bytes)`` sends it as is.
- :func:`snapshot_from_cdr` reads one (raw subscription) with the bag tools' one-pass decoder,
  falling back to rclpy's deserialisation for bytes it does not expect, and applies the checks
  of :func:`pe_ros.conversions.checked_snapshot` to the arrays.
- :func:`assignment_array_cdr` writes an AssignmentArray with ``struct`` (one pass, no message
  objects): what rclpy serialises for :func:`pe_ros.conversions.assignment_array_msg`.
- :func:`fleet_command_msg` / :func:`command_arrays`: FleetCommand to and from ``(ids, (n, d))``.
- :class:`TransformsLayout`: the fleet's ``/tf`` (tf2_msgs/TFMessage) as bytes, the same way.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping, Sequence

import numpy as np
from builtin_interfaces.msg import Time
from numpy.typing import NDArray
from pe_ros_interfaces.msg import FleetCommand, FleetState, VehicleState
from std_msgs.msg import Header

from .. import conversions as cv
from ..core.sim.decision import Decision
from ..core.sim.fleet import FleetSnapshot
from ..core.sim.scenario import EVADER, PURSUER

#: CDR encapsulation header: little-endian plain CDR, no options
_ENCAPSULATION = b"\x00\x01\x00\x00"
_ROLE = {PURSUER: VehicleState.ROLE_PURSUER, EVADER: VehicleState.ROLE_EVADER}
_STAMP = struct.Struct("<iI")
_U32 = struct.Struct("<I")


def _align(pos: int, n: int) -> int:
    return pos + (-pos % n)


class _Writer:
    """CDR bytes after the encapsulation header; alignment counted from the start of the body."""

    def __init__(self) -> None:
        self.buf = bytearray()
        self.fixed: list[tuple[int, int]] = []     # body ranges of lengths, strings, enums

    def pad(self, n: int) -> None:
        self.buf += b"\x00" * (-len(self.buf) % n)

    def _fixed(self, data: bytes) -> None:
        self.fixed.append((len(self.buf), len(self.buf) + len(data)))
        self.buf += data

    def string(self, text: str) -> None:
        data = text.encode() + b"\x00"
        self.pad(4)
        self._fixed(_U32.pack(len(data)) + data)

    def u32(self, v: int) -> None:
        self.pad(4)
        self._fixed(_U32.pack(v))

    def byte(self, v: int) -> None:
        self._fixed(bytes([v]))

    def stamp(self, stamp: Time) -> None:
        self.pad(4)
        self.buf += _STAMP.pack(stamp.sec, stamp.nanosec)

    def done(self) -> bytes:
        return _ENCAPSULATION + bytes(self.buf)


class FleetStateLayout:
    """The CDR layout of the FleetState messages of one fleet (fixed ids, roles, frame and
    dimension, in this order). :meth:`encode` gives the bytes rclpy serialises for
    :func:`pe_ros.conversions.fleet_state_msg` (padding bytes aside, which rmw leaves
    undefined); :meth:`decode` reads a message of this layout back with one numpy gather, and
    says None for any other (another fleet, order or frame: the caller takes the general
    path)."""

    def __init__(self, ids: Sequence[str], roles: Sequence[str], frame_id: str,
                 dimension: int) -> None:
        self.ids, self.roles, self.dimension = tuple(ids), tuple(roles), int(dimension)
        w = _Writer()
        w.stamp(Time())
        w.string(frame_id)
        w.byte(self.dimension)
        w.pad(8)
        self._step_at = len(w.buf)
        w.buf += struct.pack("<Qd", 0, 0.0)
        w.u32(len(self.ids))
        floats, flags = [], []
        for vid, role in zip(self.ids, self.roles):
            w.string(vid)
            w.byte(_ROLE[role])
            w.pad(8)
            floats.append(len(w.buf) // 8)
            w.buf += b"\x00" * 80          # position, velocity, control, max_speed
            flags.append(len(w.buf))
            w.buf.append(0)                # captured
        self._template = bytearray(w.done())
        self._fixed_at = np.concatenate(
            [np.arange(a, b, dtype=np.intp) for a, b in w.fixed]) + 4
        self._fixed_bytes = np.frombuffer(self._template, dtype=np.uint8)[self._fixed_at].copy()
        # offsets in the body (4 bytes into the message): the body is 8-aligned there
        self._floats = (np.array(floats, dtype=np.intp)[:, None]
                        + np.arange(10, dtype=np.intp)[None, :])
        self._flags = np.array(flags, dtype=np.intp) + 4

    def encode(self, snap: FleetSnapshot) -> bytes:
        """The serialized FleetState of ``snap`` (its ids and roles must be this fleet's)."""
        buf = bytearray(self._template)
        stamp = cv.stamp_from_seconds(snap.time)
        _STAMP.pack_into(buf, 4, stamp.sec, stamp.nanosec)
        struct.pack_into("<Qd", buf, 4 + self._step_at, snap.step, snap.capture_radius)
        n, d = len(self.ids), self.dimension
        vals = np.zeros((n, 10))
        vals[:, 0:d] = snap.positions
        vals[:, 3:3 + d] = snap.velocities
        vals[:, 6:6 + d] = snap.controls
        vals[:, 9] = snap.max_speeds
        body = np.frombuffer(buf, dtype="<f8", offset=4, count=(len(buf) - 4) // 8)
        body[self._floats] = vals
        np.frombuffer(buf, dtype=np.uint8)[self._flags] = np.asarray(snap.captured, dtype=bool)
        return bytes(buf)

    def decode(self, data: bytes) -> FleetSnapshot | None:
        """The FleetSnapshot of a serialized FleetState of this layout (what
        :func:`pe_ros.conversions.snapshot_from_msg` gives for it), None for any other."""
        if len(data) != len(self._template) or bytes(data[:2]) != _ENCAPSULATION[:2]:
            return None
        raw = np.frombuffer(data, dtype=np.uint8)
        if not np.array_equal(raw[self._fixed_at], self._fixed_bytes):
            return None
        sec, nanosec = _STAMP.unpack_from(data, 4)
        step, radius = struct.unpack_from("<Qd", data, 4 + self._step_at)
        body = np.frombuffer(data, dtype="<f8", offset=4, count=(len(data) - 4) // 8)
        vals = body[self._floats]
        d = self.dimension
        return FleetSnapshot(
            time=cv.seconds_from_stamp(Time(sec=sec, nanosec=nanosec)), step=step,
            ids=self.ids, roles=self.roles, positions=np.ascontiguousarray(vals[:, 0:d]),
            velocities=np.ascontiguousarray(vals[:, 3:3 + d]),
            controls=np.ascontiguousarray(vals[:, 6:6 + d]), max_speeds=vals[:, 9].copy(),
            captured=raw[self._flags] != 0, capture_radius=radius)


def header_and_step(data: bytes) -> tuple[Header, int | str]:
    """The header and step of a serialized FleetState (for its log lines and replies before
    it is checked); ``(Header(), "?")`` for bytes too short or garbled for them."""
    try:
        sec, nanosec, n = struct.unpack_from("<iII", data, 4)
        frame = bytes(data[16:16 + n - 1]).decode()
        (step,) = struct.unpack_from("<Q", data, 4 + _align(12 + n + 1, 8))
    except (struct.error, UnicodeDecodeError, ValueError):
        return Header(), "?"
    return Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame), int(step)


def snapshot_from_cdr(data: bytes, dimension: int, roles: Mapping[str, str] | None = None,
                      layout: FleetStateLayout | None = None) -> FleetSnapshot:
    """The checked FleetSnapshot of a serialized FleetState: the checks (and the
    :class:`~pe_ros.conversions.MalformedMessage` causes) of
    :func:`pe_ros.conversions.checked_snapshot`, on arrays read in one pass; bytes the one-pass
    decoder does not take (another layout, an unknown role) go through rclpy's
    deserialisation and :func:`~pe_ros.conversions.checked_snapshot` itself. ``layout``: the
    scenario's fleet, read with one gather when the message has its layout."""
    from rclpy.serialization import deserialize_message

    from ..bags.fleet_state_cdr import fleet_snapshot_from_cdr

    snap = layout.decode(data) if layout is not None else None
    if snap is None:
        snap = fleet_snapshot_from_cdr(data)
    if snap is None:
        try:
            msg = deserialize_message(data, FleetState)
        except Exception as exc:  # noqa: BLE001 - anyone may publish bytes on the topic
            raise cv.MalformedMessage("encoding", f"not a FleetState ({type(exc).__name__})"
                                      ) from None
        return cv.checked_snapshot(msg, dimension, roles)
    bad = cv.MalformedMessage
    # the layout's fleet is the scenario's (ids unique, roles its own): nothing to check there
    known = layout is not None and snap.ids is layout.ids
    if snap.positions.shape[1] != dimension:
        raise bad("dimension", f"dimension {snap.positions.shape[1]}, the scenario's is "
                               f"{dimension}")
    ids = snap.ids
    if roles is not None and not known:
        if len(ids) != len(roles):
            raise bad("vehicle count", f"{len(ids)} vehicles, the scenario has {len(roles)}")
        for vid, role in zip(ids, snap.roles):
            if vid not in roles:
                raise bad("unknown id", f"vehicle {_quoted(vid)} is not in the scenario")
            if role != roles[vid]:
                raise bad("role", f"vehicle {_quoted(vid)} is a {role}, the scenario's is a "
                                  f"{roles[vid]}")
    if not known and len(set(ids)) != len(ids):
        raise bad("repeated id", "repeated vehicle id "
                  + _quoted(next(i for i in ids if ids.count(i) > 1)))
    if not (math.isfinite(snap.capture_radius) and snap.capture_radius >= 0):
        raise bad("capture radius", f"capture radius {snap.capture_radius}")
    finite = np.isfinite(snap.positions).all(axis=1)
    speed_ok = np.isfinite(snap.max_speeds) & (snap.max_speeds >= 0)
    for k in np.flatnonzero(~(finite & speed_ok))[:1]:
        if not finite[k]:
            raise bad("position", f"vehicle {_quoted(ids[k])} at the non-finite position "
                                  f"{snap.positions[k].tolist()}")
        raise bad("max speed", f"vehicle {_quoted(ids[k])} has the max speed "
                               f"{snap.max_speeds[k]}")
    return snap


def _quoted(vid: str) -> str:
    return repr(vid if len(vid) <= 40 else vid[:37] + "...")


_ASSIGNMENT_TAIL = struct.Struct("<4d")       # predicted_capture_time, point x y z


def assignment_array_cdr(decision: Decision, stamp: Time, mode: str) -> bytes:
    """The serialized AssignmentArray of :func:`pe_ros.conversions.assignment_array_msg`
    (same arguments), written without message objects."""
    w = _Writer()
    w.stamp(stamp)
    w.string("world")
    w.string(mode)
    w.u32(len(decision.assignments))
    nan = math.nan
    for a in decision.assignments:
        known = bool(a.target_id) and math.isfinite(a.time_to_intercept)
        w.string(a.pursuer_id)
        w.string(a.target_id)
        w.buf.append(cv.ROLE_TO_MSG[a.role])
        w.pad(8)
        if known:
            x = [float(v) for v in a.intercept_point] + [0.0] * (3 - len(a.intercept_point))
            w.buf += _ASSIGNMENT_TAIL.pack(decision.time + a.time_to_intercept, *x)
        else:
            w.buf += _ASSIGNMENT_TAIL.pack(nan, nan, nan, nan)
    return w.done()


def fleet_command_msg(ids: Sequence[str], controls: NDArray[np.float64], stamp: Time,
                      step: int) -> FleetCommand:
    """FleetCommand: u [m/s] (relative to the flow) of ``ids`` (rows of ``controls``, (n, d)),
    answering the fleet state of ``stamp`` and ``step``."""
    u = np.asarray(controls, dtype=float).reshape(len(ids), -1)
    msg = FleetCommand(step=int(step), dimension=int(u.shape[1]) if len(ids) else 0,
                       ids=list(ids))
    msg.header.stamp = stamp
    msg.velocities = u.ravel().tolist()
    return msg


def command_arrays(msg: FleetCommand, dimension: int) -> tuple[tuple[str, ...],
                                                                NDArray[np.float64]]:
    """``(ids, u (n, dimension))`` of a FleetCommand; :class:`~pe_ros.conversions.MalformedMessage`
    if its dimension is not the scenario's or its arrays do not fit together."""
    n = len(msg.ids)
    if n and msg.dimension != dimension:
        raise cv.MalformedMessage("dimension", f"fleet command of dimension {msg.dimension}, "
                                               f"the scenario's is {dimension}")
    if len(msg.velocities) != n * dimension:
        raise cv.MalformedMessage("command size", f"fleet command with {n} ids and "
                                                  f"{len(msg.velocities)} velocity components "
                                                  f"(needs {n * dimension})")
    u = np.asarray(msg.velocities, dtype=float)
    return tuple(msg.ids), u.reshape(n, dimension)



class TransformsLayout:
    """The CDR of tf2_msgs/TFMessage on ``/tf`` for one fleet: one TransformStamped per
    vehicle, ``parent`` -> ``children[i]``, all stamped with the step's time; the translation
    is the position, the rotation the heading along the horizontal ground velocity (0 when
    still), as in the vehicle's odometry (:func:`pe_ros.conversions.odometry_msg`)."""

    def __init__(self, parent: str, children: Sequence[str]) -> None:
        w = _Writer()
        w.u32(len(children))
        stamps, floats = [], []
        for child in children:
            w.pad(4)
            stamps.append(len(w.buf) // 4)
            w.buf += b"\x00" * 8              # stamp: sec, nanosec
            w.string(parent)
            w.string(child)
            w.pad(8)
            floats.append(len(w.buf) // 8)
            w.buf += b"\x00" * 56             # translation xyz, rotation xyzw
        self.count = len(children)
        self._template = bytearray(w.done())
        self._stamps = np.array(stamps, dtype=np.intp)
        self._floats = (np.array(floats, dtype=np.intp)[:, None]
                        + np.arange(7, dtype=np.intp)[None, :])

    def encode(self, snap: FleetSnapshot) -> bytes:
        """The serialized TFMessage of ``snap`` (its vehicles in this layout's order)."""
        buf = bytearray(self._template)
        stamp = cv.stamp_from_seconds(snap.time)
        words = np.frombuffer(buf, dtype="<u4", offset=4, count=(len(buf) - 4) // 4)
        words[self._stamps] = stamp.sec
        words[self._stamps + 1] = stamp.nanosec
        n, d = self.count, snap.positions.shape[1]
        vel = np.asarray(snap.velocities, dtype=float)
        moving = np.hypot(vel[:, 0], vel[:, 1]) > 0
        yaw = np.where(moving, np.arctan2(vel[:, 1], vel[:, 0]), 0.0)
        vals = np.zeros((n, 7))
        vals[:, 0:d] = snap.positions
        vals[:, 5] = np.sin(yaw / 2)
        vals[:, 6] = np.cos(yaw / 2)
        body = np.frombuffer(buf, dtype="<f8", offset=4, count=(len(buf) - 4) // 8)
        body[self._floats] = vals
        return bytes(buf)
