"""Many serialized messages of one type decoded at once, as columns (numpy), for bag -> .rrd.

A long bag holds one FleetState and one AssignmentArray per simulation step, and from one
step to the next only their numbers change: the strings (ids, frame, mode), counts and
roles - the bytes that place every field - stay the same for long runs of messages. So one
message of a run is parsed with ``struct`` to find where each field lies (a *layout*), the
run's messages are viewed as one ``(messages, bytes)`` uint8 matrix, checked to have the
layout's structural bytes (string lengths and contents, counts, roles, dimension) equal to
the parsed message's, and each number column is read for the whole run with one numpy view.
A message whose structural bytes differ starts the next run.

Layouts (little-endian XCDR1, alignment counted from the end of the 4-byte encapsulation
header; offsets below are into the payload, header included):

* ``FleetState``: ``header`` (``int32 sec, uint32 nanosec, string frame_id``), ``uint8
  dimension``, ``uint64 step``, ``float64 capture_radius``, ``VehicleState[]`` (``string id,
  uint8 role``, then ``position, velocity, control`` as 9 float64, ``float64 max_speed``,
  ``bool captured``).
* ``AssignmentArray``: ``header``, ``string mode``, ``Assignment[]`` (``string pursuer_id,
  string target_id, uint8 role, float64 predicted_capture_time, Point
  predicted_capture_point``).
* ``FlowGrid``: ``header``, ``string model``, ``uint8 dimension``, ``float64[3] origin,
  spacing``, ``uint32[3] shape``, ``float64 speed_bound``, ``float64[] u, v, w``, ``uint32
  noise_dimension``, ``float64[] diffusion``; the grid (origin, spacing, shape) and every
  count are structure, so a run's messages share their grid points. An empty float64
  sequence has no alignment padding (rosbags and Fast-CDR align only before an element).

A parse returns None for anything it does not expect (big-endian data, another definition,
a cut message, more than rmw's end padding): the caller then decodes that message with the
rosbags typestore, which also reports the errors.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .typestore import END_SLACK

_U32 = struct.Struct("<I")
_HEADER = 4                       # encapsulation header: the CDR body starts after it


class _Cursor:
    """Reads a CDR body front to back, noting the byte positions that fix the layout."""

    def __init__(self, data: bytes | memoryview) -> None:
        self.data = memoryview(data)
        self.pos = _HEADER
        self.structure: list[int] = []

    def align(self, n: int) -> None:
        self.pos += -(self.pos - _HEADER) % n

    def skip(self, n: int, size: int) -> int:
        """Offset of a field of ``n``-byte alignment and ``size`` bytes, then past it."""
        self.align(n)
        at = self.pos
        self.pos += size
        if self.pos > len(self.data):
            raise IndexError("message cut")
        return at

    def u32(self) -> int:
        at = self.skip(4, 4)
        self.structure.extend(range(at, at + 4))
        return int(_U32.unpack_from(self.data, at)[0])

    def fixed(self, n: int, size: int) -> None:
        """A field of ``n``-byte alignment and ``size`` bytes that is structure."""
        at = self.skip(n, size)
        self.structure.extend(range(at, at + size))

    def u8(self) -> int:
        at = self.skip(1, 1)
        self.structure.append(at)
        return int(self.data[at])

    def string(self) -> str:
        n = self.u32()
        at = self.skip(1, n)
        self.structure.extend(range(at, at + n))
        if n == 0 or self.data[at + n - 1] != 0:
            raise ValueError("string without its NUL")
        return bytes(self.data[at:at + n - 1]).decode()

    def header(self) -> tuple[int, int]:
        """Past a std_msgs/Header: the offsets of its stamp's ``sec`` and ``nanosec``."""
        sec, nanosec = self.skip(4, 4), self.skip(4, 4)
        self.string()                               # frame_id
        return sec, nanosec

    def end(self) -> None:
        if len(self.data) - self.pos > END_SLACK:          # rmw pads at most END_SLACK bytes
            raise ValueError("bytes past the message")


def _little_endian(data: bytes | memoryview) -> bool:
    return len(data) >= 8 and bytes(data[:2]) == b"\x00\x01"


@dataclass(frozen=True)
class FleetLayout:
    """Where the numbers of a FleetState lie: stamp (``sec``, ``nanosec``), each vehicle's 10
    float64 (``floats[v]``: position, velocity, control, max_speed) and ``captured[v]``."""

    structure: NDArray[np.intp]
    dimension: int
    ids: tuple[str, ...]
    roles: tuple[int, ...]
    sec: int
    nanosec: int
    floats: tuple[int, ...]
    captured: tuple[int, ...]


def fleet_layout(data: bytes | memoryview) -> FleetLayout | None:
    """The :class:`FleetLayout` of one serialized FleetState, or None (see the module)."""
    if not _little_endian(data):
        return None
    try:
        c = _Cursor(data)
        sec, nanosec = c.header()
        dim = c.u8()
        c.skip(8, 8)                                # step
        c.skip(8, 8)                                # capture_radius
        ids, roles, floats, captured = [], [], [], []
        for _ in range(c.u32()):
            ids.append(c.string())
            roles.append(c.u8())
            floats.append(c.skip(8, 80))
            captured.append(c.skip(1, 1))
        c.end()
    except (struct.error, IndexError, ValueError, UnicodeDecodeError):
        return None
    if dim not in (2, 3):
        return None
    return FleetLayout(np.array(c.structure, dtype=np.intp), dim, tuple(ids), tuple(roles),
                       sec, nanosec, tuple(floats), tuple(captured))


@dataclass(frozen=True)
class AssignmentLayout:
    """Where the numbers of an AssignmentArray lie: stamp, and per assignment (in message
    order) its ``pursuer_ids``, ``target_ids``, ``roles`` and the offsets of its predicted
    capture time (``times``) and point (``points``, 3 float64)."""

    structure: NDArray[np.intp]
    sec: int
    nanosec: int
    pursuer_ids: tuple[str, ...]
    target_ids: tuple[str, ...]
    roles: tuple[int, ...]
    times: tuple[int, ...]
    points: tuple[int, ...]


def assignment_layout(data: bytes | memoryview) -> AssignmentLayout | None:
    """The :class:`AssignmentLayout` of one serialized AssignmentArray, or None."""
    if not _little_endian(data):
        return None
    try:
        c = _Cursor(data)
        sec, nanosec = c.header()
        c.string()                                  # mode
        pursuers, targets, roles, times, points = [], [], [], [], []
        for _ in range(c.u32()):
            pursuers.append(c.string())
            targets.append(c.string())
            roles.append(c.u8())
            times.append(c.skip(8, 8))
            points.append(c.skip(8, 24))
        c.end()
    except (struct.error, IndexError, ValueError, UnicodeDecodeError):
        return None
    return AssignmentLayout(np.array(c.structure, dtype=np.intp), sec, nanosec,
                            tuple(pursuers), tuple(targets), tuple(roles), tuple(times),
                            tuple(points))


@dataclass(frozen=True)
class FlowLayout:
    """Where the numbers of a FlowGrid lie: stamp, and the ``nodes`` float64 of each velocity
    component (``components``: offsets of u, v and, in 3D, w)."""

    structure: NDArray[np.intp]
    dimension: int
    sec: int
    nanosec: int
    nodes: int
    components: tuple[int, ...]


def flow_layout(data: bytes | memoryview) -> FlowLayout | None:
    """The :class:`FlowLayout` of one serialized FlowGrid, or None (also for u, v, w not of
    the grid's node count, or w given in 2D: the typestore path decides those)."""
    if not _little_endian(data):
        return None
    try:
        c = _Cursor(data)
        sec, nanosec = c.header()
        c.string()                                  # model
        dim = c.u8()
        c.fixed(8, 48)                              # origin, spacing
        shape = [c.u32() for _ in range(3)]
        c.skip(8, 8)                                # speed_bound
        comps, counts = [], []
        for _ in range(3):                          # u, v, w
            n = c.u32()
            counts.append(n)
            comps.append(c.skip(8, 8 * n) if n else c.pos)
        c.u32()                                     # noise_dimension
        n = c.u32()                                 # diffusion
        if n:
            c.skip(8, 8 * n)
        c.end()
    except (struct.error, IndexError, ValueError, UnicodeDecodeError):
        return None
    nodes = shape[0] * shape[1] * (shape[2] if dim == 3 else 1)
    if dim not in (2, 3) or counts != [nodes, nodes, nodes if dim == 3 else 0]:
        return None
    return FlowLayout(np.array(c.structure, dtype=np.intp), dim, sec, nanosec, nodes,
                      tuple(comps[:dim]))


def runs(payloads: Sequence[bytes], parse: Callable[[bytes], object | None]
         ) -> Iterator[tuple[int, int, object | None, NDArray[np.uint8] | None]]:
    """``(start, stop, layout, matrix)`` over ``payloads`` in order: messages ``start:stop``
    share ``layout`` (the parse of ``payloads[start]``) and their bytes are the rows of
    ``matrix``; a message that does not parse comes alone with ``layout`` None."""
    n = len(payloads)
    if not n:
        return
    lengths = np.fromiter((len(p) for p in payloads), dtype=np.int64, count=n)
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    buf = np.frombuffer(b"".join(payloads), dtype=np.uint8)
    i = 0
    while i < n:
        layout = parse(payloads[i])
        if layout is None:
            yield i, i + 1, None, None
            i += 1
            continue
        size = int(lengths[i])
        differs = np.flatnonzero(lengths[i:] != size)
        stop = i + (int(differs[0]) if len(differs) else n - i)
        block = buf[offsets[i]:offsets[stop]].reshape(stop - i, size)
        cols = layout.structure  # type: ignore[attr-defined]
        bad = np.flatnonzero((block[:, cols] != block[0, cols]).any(axis=1))
        stop = i + (int(bad[0]) if len(bad) else stop - i)
        yield i, stop, layout, block[:stop - i]
        i = stop


def column(matrix: NDArray[np.uint8], offset: int, dtype: str, count: int = 1
           ) -> NDArray[np.generic]:
    """``count`` values of ``dtype`` at byte ``offset`` of every row: shape (rows, count)."""
    size = np.dtype(dtype).itemsize * count
    return np.ascontiguousarray(matrix[:, offset:offset + size]).view(dtype)
