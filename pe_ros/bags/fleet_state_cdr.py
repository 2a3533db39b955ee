"""``pe_ros_interfaces/msg/FleetState`` straight from its CDR bytes into a FleetSnapshot.

A bag of a long run is mostly fleet states, and decoding each through the rosbags typestore
(one generated Python call per nested message, per string) was most of a bag -> .rrd
conversion. This reads the fields with ``struct`` in one pass. Layout (little-endian XCDR1,
alignment counted from the end of the 4-byte encapsulation header): ``header`` (``int32 sec,
uint32 nanosec, string frame_id``), ``uint8 dimension``, ``uint64 step``, ``float64
capture_radius``, ``uint32`` count of ``VehicleState`` (``string id, uint8 role``, then
``position, velocity, control`` as 9 float64, ``float64 max_speed``, ``bool captured``).

:func:`fleet_snapshot_from_cdr` returns what ``conversions.snapshot_from_msg`` returns for the
decoded message, value for value, or None for anything it does not expect (big-endian data,
another definition, a cut message): the caller then takes the rosbags path, which also
reports the errors.
"""

from __future__ import annotations

import struct
from types import SimpleNamespace

import numpy as np

from .. import conversions as cv
from ..core.sim.fleet import FleetSnapshot
from ..core.sim.scenario import EVADER, PURSUER

_HEAD = struct.Struct("<iII")          # sec, nanosec, frame_id length (after the 4-byte header)
_U32 = struct.Struct("<I")
_U64_F64 = struct.Struct("<Qd")
_VEHICLE = struct.Struct("<10dB")      # position, velocity, control, max_speed, captured
_ROLES = {0: PURSUER, 1: EVADER}       # VehicleState.ROLE_PURSUER / ROLE_EVADER


def _align(pos: int, n: int) -> int:
    return pos + (-pos % n)


def fleet_snapshot_from_cdr(data: bytes | memoryview) -> FleetSnapshot | None:
    """The FleetSnapshot of one serialized FleetState (with its encapsulation header), or None
    when the bytes are not a little-endian FleetState of this layout."""
    if bytes(data[:2]) != b"\x00\x01" or len(data) < 16:
        return None
    try:
        view = memoryview(data)[4:]
        sec, nanosec, n = _HEAD.unpack_from(view, 0)
        pos = 12 + n                                   # frame_id with its NUL
        dim = view[pos]
        pos = _align(pos + 1, 8)
        step, capture_radius = _U64_F64.unpack_from(view, pos)
        (count,) = _U32.unpack_from(view, pos + 16)
        pos += 20
        ids, roles, rows = [], [], []
        for _ in range(count):
            (n,) = _U32.unpack_from(view, _align(pos, 4))
            pos = _align(pos, 4) + 4
            ids.append(bytes(view[pos:pos + n - 1]).decode())
            pos += n
            roles.append(_ROLES[view[pos]])
            pos = _align(pos + 1, 8)
            rows.append(_VEHICLE.unpack_from(view, pos))
            pos += _VEHICLE.size
        if len(view) - pos > 16 or dim not in (2, 3):      # rmw pads at most 16 bytes
            return None
    except (struct.error, IndexError, KeyError, UnicodeDecodeError):
        return None
    vals = np.array(rows, dtype=float).reshape(count, 11)
    return FleetSnapshot(
        time=cv.seconds_from_stamp(SimpleNamespace(sec=sec, nanosec=nanosec)),  # type: ignore[arg-type]
        step=step, ids=tuple(ids), roles=tuple(roles),
        positions=np.ascontiguousarray(vals[:, 0:dim]),
        velocities=np.ascontiguousarray(vals[:, 3:3 + dim]),
        controls=np.ascontiguousarray(vals[:, 6:6 + dim]),
        max_speeds=vals[:, 9].copy(), captured=vals[:, 10] != 0.0,
        capture_radius=capture_radius,
    )
