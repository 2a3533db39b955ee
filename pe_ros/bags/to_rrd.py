"""Convert a recorded bag into a Rerun recording offline (no ROS graph needed).

The per-step streams (fleet states: vehicles, trails; assignments: lines, metrics, predicted
intercepts) are decoded as columns straight from their CDR bytes (:mod:`.cdr_columns`) and
sent to Rerun as columns, one call per entity, which is what makes the conversion much
faster than real time; a message those decoders do not expect, and a bag recorded with
another definition of the type, take the rosbags typestore instead. The sparse topics (flow
grids, sent as columns too, captures, encounters, ZV cells, reachability plans) are decoded
by the typestore and go through the same :class:`MessageSink` as the live bridge, drawn at
the vehicles' positions of the last fleet state before them. The entities and the default
blueprint are those of a live run.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
from numpy.typing import NDArray

from .. import conversions as cv
from ..core.sim.decision import Role
from ..time_units import NANOS_PER_SEC
from ..topics import ASSIGNMENTS, FLEET_STATE, FLOW_GRID
from ..viz.message_sink import TOPICS, MessageSink
from ..viz.rerun_logger import RerunLogger, default_blueprint
from .bag_reader import BagReader
from .cdr_columns import (
    AssignmentLayout,
    FleetLayout,
    FlowLayout,
    assignment_layout,
    column,
    fleet_layout,
    flow_layout,
    runs,
)
from .fleet_state_cdr import fleet_snapshot_from_cdr


@dataclass(frozen=True)
class Conversion:
    """Result of :func:`bag_to_rrd`: the .rrd written, messages converted, simulated seconds
    covered and wall seconds taken; ``truncated``: the bag's .mcap was cut and was converted up
    to its last complete record."""

    output: Path
    messages: int
    sim_duration: float        # simulated seconds covered by the fleet states
    wall_time: float           # seconds the conversion took (reading included)
    truncated: bool = False


@dataclass(frozen=True)
class FleetColumns:
    """Every fleet state of a bag: ``times`` (n,) [s], the fleet's ``ids`` and ``roles``,
    ``positions`` (n, V, d) [m] and ``captured`` (n, V)."""

    times: NDArray[np.float64]
    ids: tuple[str, ...]
    roles: tuple[str, ...]
    positions: NDArray[np.float64]
    captured: NDArray[np.bool_]


@dataclass(frozen=True)
class AssignmentColumns:
    """Every assignment message, one entry each: ``times`` [s], ``actives`` (target ->
    active pursuer), ``predicted`` (target -> predicted capture time), ``points`` (target ->
    predicted capture point (3,)) and ``standby`` (pursuer -> guard/redundant), as
    :mod:`pe_ros.conversions` reads them from a decoded message."""

    times: NDArray[np.float64]
    actives: list[dict[str, str]]
    predicted: list[dict[str, float]]
    points: list[dict[str, NDArray[np.float64]]]
    standby: list[dict[str, str]]


def bag_namespace(topics: Mapping[str, object]) -> str:
    """``/<ns>`` when the bag's fleet state is ``/<ns>/pe/fleet/state`` (a namespaced run),
    else "" (also for a bag without a fleet state)."""
    if FLEET_STATE in topics:
        return ""
    for name in topics:
        if name.endswith(FLEET_STATE) and name != FLEET_STATE:
            return name[:-len(FLEET_STATE)]
    return ""


def bag_to_rrd(bag: str | Path, output: str | Path, *, trail_every: int = 5,
               progress: Callable[[int, int], None] | None = None,
               columnar: bool = True) -> Conversion:
    """Convert the bag folder ``bag`` into the Rerun recording ``output`` (.rrd) with the entities
    and blueprint of a live run; a trail point every ``trail_every`` fleet states; ``progress(done,
    total)`` every 100 messages read. ``columnar=False``: decode every fleet state and
    assignment message with the rosbags typestore (the reference the fast decoders are tested
    against). Raises BagError for a bag that cannot be read."""
    start = time.perf_counter()
    out = Path(output)
    out.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("pe_ros", recording_id=Path(bag).name)
    rec.save(str(out), default_blueprint=default_blueprint())
    logger = RerunLogger(rec, trail_every=trail_every)
    sink = MessageSink(logger)
    states: list[bytes] = []
    assignment_msgs: list[bytes] = []
    sparse: list[tuple[str, str, bytes, int]] = []       # topic, type, bytes, states before it
    count = 0
    with BagReader(bag) as reader:
        truncated = reader.truncated
        # a run under a namespace (pe-ros launch --namespace) recorded /<ns>/pe/...: read its
        # topics under the default names the sink knows
        ns = bag_namespace(reader.topics())
        info = {t[len(ns):]: i for t, i in reader.topics().items() if t.startswith(ns + "/")} \
            if ns else reader.topics()
        topics = [t for t in TOPICS if t in info]
        total = sum(info[t].count for t in topics)
        types = {t: info[t].msgtype for t in topics}
        # the bytes are read as this build lays the types out only when the bag's definition
        # is this build's; anything else takes the typestore
        direct = {t: columnar and info[t].same_definition
                  for t in (FLEET_STATE, ASSIGNMENTS, FLOW_GRID) if t in info}
        for topic, msgtype, _, data in reader.raw([ns + t for t in topics]):
            topic = topic[len(ns):]
            count += 1
            if topic == FLEET_STATE:
                states.append(data)
            elif topic == ASSIGNMENTS:
                assignment_msgs.append(data)
            else:
                sparse.append((topic, msgtype, data, len(states)))
            if progress is not None and count % 100 == 0:
                progress(count, total)
        fleet = _fleet_columns(reader, types.get(FLEET_STATE, ""), states,
                               direct.get(FLEET_STATE, False))
        flows: tuple[list, list, list] = ([], [], [])  # type: ignore[type-arg]
        grids = iter(_flow_grids(reader, types.get(FLOW_GRID, ""), [
            data for topic, _, data, _ in sparse if topic == FLOW_GRID],
            direct.get(FLOW_GRID, False)))
        for topic, msgtype, data, seen in sparse:
            grid = next(grids) if topic == FLOW_GRID else None
            msg = reader.decode(msgtype, data) if grid is None else None
            if fleet is not None and seen:
                logger.dim = fleet.positions.shape[2]
                logger.positions.update(zip(fleet.ids, fleet.positions[seen - 1]))
            if grid is not None:          # as the sink's flow_grid, sent as columns below
                logger.set_dimension(grid[0])
                for arrays, a in zip(flows, grid[1:]):
                    arrays.append(a)
            else:
                sink.handle(topic, msg)
        logger.log_flow_history(np.array(flows[0]), flows[1], flows[2], scale=sink.arrow_scale)
        assignments = _assignment_columns(reader, types.get(ASSIGNMENTS, ""), assignment_msgs,
                                          direct.get(ASSIGNMENTS, False))
    if fleet is not None:
        logger.log_fleet_history(fleet.times, fleet.ids, fleet.roles, fleet.positions,
                                 fleet.captured)
    if assignments is not None:
        _log_assignments(logger, sink, assignments, fleet)
    rec.flush()
    rec.disconnect()
    sim = float(fleet.times[-1] - fleet.times[0]) if fleet is not None else 0.0
    if progress is not None:
        progress(count, count)
    return Conversion(out, count, sim, time.perf_counter() - start, truncated)


def _log_assignments(logger: RerunLogger, sink: MessageSink, a: AssignmentColumns,
                     fleet: FleetColumns | None) -> None:
    # positions by vehicle at each assignment's time: the last fleet state of that time (as
    # a dict keeps it), built only for the assignment times
    by_time = {} if fleet is None else {t: i for i, t in enumerate(fleet.times.tolist())}
    at = [by_time.get(t) for t in a.times.tolist()]
    positions_at = [{} if i is None or fleet is None else dict(zip(fleet.ids, fleet.positions[i]))
                    for i in at]
    logger.log_assignment_history(a.times, a.actives, a.predicted, positions_at, a.points)
    last_standby: dict[str, str] | None = None
    for t, active, standby in zip(a.times.tolist(), a.actives, a.standby):
        for time_, tgt, p in sink.log.update(t, active):
            logger.log_assignment_change(time_, tgt, p)
        if standby != last_standby:       # it logs only changes: equal roles add nothing
            logger.log_standby_roles(t, standby)
            last_standby = standby


def _seconds(matrix: NDArray[np.uint8], sec: int, nanosec: int) -> NDArray[np.float64]:
    """``conversions.seconds_from_stamp`` of every row's stamp (the same float arithmetic)."""
    s = column(matrix, sec, "<i4")[:, 0].astype(np.float64)
    ns = column(matrix, nanosec, "<u4")[:, 0].astype(np.float64)
    return s + ns / NANOS_PER_SEC


_ROLES = {0: "pursuer", 1: "evader"}      # VehicleState.ROLE_PURSUER / ROLE_EVADER


def _fleet_columns(reader: BagReader, msgtype: str, payloads: list[bytes], direct: bool
                   ) -> FleetColumns | None:
    if not payloads:
        return None
    if direct:
        parts: list[tuple[int, int, FleetLayout, NDArray[np.uint8]]] = []
        for start, stop, layout, matrix in runs(payloads, fleet_layout):
            if layout is None or matrix is None or (parts and (
                    layout.ids != parts[0][2].ids or layout.roles != parts[0][2].roles
                    or layout.dimension != parts[0][2].dimension)) \
                    or any(r not in _ROLES for r in layout.roles):  # type: ignore[attr-defined]
                break
            parts.append((start, stop, layout, matrix))  # type: ignore[arg-type]
        else:
            lay = parts[0][2]
            d = lay.dimension
            times = np.concatenate([_seconds(m, p.sec, p.nanosec) for _, _, p, m in parts])
            pos = np.concatenate([np.stack([column(m, off, "<f8", d) for off in p.floats],
                                           axis=1) for _, _, p, m in parts])
            cap = np.concatenate([np.stack([column(m, off, "u1")[:, 0] for off in p.captured],
                                           axis=1) for _, _, p, m in parts]) != 0
            return FleetColumns(times, lay.ids, tuple(_ROLES[r] for r in lay.roles), pos, cap)
    snaps = [(fleet_snapshot_from_cdr(data) if direct else None)
             or cv.snapshot_from_msg(reader.decode(msgtype, data)) for data in payloads]
    return FleetColumns(np.array([s.time for s in snaps]), snaps[-1].ids, snaps[-1].roles,
                        np.array([s.positions for s in snaps]),
                        np.array([s.captured for s in snaps]))


def _flow_grids(reader: BagReader, msgtype: str, payloads: list[bytes], direct: bool
                ) -> list[tuple[int, float, NDArray[np.float64], NDArray[np.float64]]]:
    """(dimension, time [s], points (n, d), velocities (n, d)) of each flow grid, as the
    sink's ``flow_grid`` reads them from a decoded message: a run of one layout (same grid)
    has its points from its first message, decoded, and its velocities as columns."""
    out = []
    for start, _, layout, matrix in (runs(payloads, flow_layout) if direct
                                     else ((i, i + 1, None, None)
                                           for i in range(len(payloads)))):
        msg = reader.decode(msgtype, payloads[start])
        points, velocities = cv.flow_grid_arrays(msg)  # type: ignore[arg-type]
        if layout is None or matrix is None:
            out.append((int(msg.dimension), cv.seconds_from_stamp(msg.header.stamp),  # type: ignore[attr-defined]
                        points, velocities))
            continue
        lay: FlowLayout = layout  # type: ignore[assignment]
        rows = np.stack([column(matrix, off, "<f8", lay.nodes) for off in lay.components],
                        axis=-1)
        out.extend((lay.dimension, t, points, v)
                   for t, v in zip(_seconds(matrix, lay.sec, lay.nanosec).tolist(), rows))
    return out


_ACTIVE = cv.ROLE_TO_MSG[Role.ACTIVE]
_STANDBY = {cv.ROLE_TO_MSG[Role.GUARD]: Role.GUARD.value,
            cv.ROLE_TO_MSG[Role.REDUNDANT]: Role.REDUNDANT.value}


def _assignment_columns(reader: BagReader, msgtype: str, payloads: list[bytes], direct: bool
                        ) -> AssignmentColumns | None:
    if not payloads:
        return None
    out = AssignmentColumns(np.empty(len(payloads)), [], [], [], [])
    for start, stop, layout, matrix in (runs(payloads, assignment_layout) if direct
                                        else ((i, i + 1, None, None)
                                              for i in range(len(payloads)))):
        if layout is None or matrix is None:
            msg = reader.decode(msgtype, payloads[start])
            out.times[start] = cv.seconds_from_stamp(msg.header.stamp)  # type: ignore[attr-defined]
            out.actives.append(cv.active_pursuers(msg))          # type: ignore[arg-type]
            out.predicted.append(cv.predicted_capture_times(msg))  # type: ignore[arg-type]
            out.points.append(cv.predicted_capture_points(msg))  # type: ignore[arg-type]
            out.standby.append(cv.standby_roles(msg))            # type: ignore[arg-type]
            continue
        _assignment_run(out, start, stop, layout, matrix)  # type: ignore[arg-type]
    return out


def _assignment_run(out: AssignmentColumns, start: int, stop: int, lay: AssignmentLayout,
                    matrix: NDArray[np.uint8]) -> None:
    """The rows of one run: the dicts as conversions' comprehensions build them (a later
    assignment of the same key wins), values per message, keys once."""
    out.times[start:stop] = _seconds(matrix, lay.sec, lay.nanosec)
    active = {t: p for p, t, r in zip(lay.pursuer_ids, lay.target_ids, lay.roles)
              if r == _ACTIVE and t}
    standby = {p: _STANDBY[r] for p, r in zip(lay.pursuer_ids, lay.roles) if r in _STANDBY}
    timed = {t: k for k, t in enumerate(lay.target_ids) if t}
    pointed = {t: k for k, (t, r) in enumerate(zip(lay.target_ids, lay.roles))
               if r == _ACTIVE and t}
    times = np.stack([column(matrix, lay.times[k], "<f8")[:, 0] for k in timed.values()],
                     axis=1) if timed else np.empty((stop - start, 0))
    points = [column(matrix, lay.points[k], "<f8", 3) for k in pointed.values()]
    names, pnames = list(timed), list(pointed)
    # rows of the (rows, 3) columns, not copies: nothing downstream writes into them
    point_rows = list(zip(*points)) if points else [()] * (stop - start)
    for row_times, row_points in zip(times.tolist(), point_rows):
        out.actives.append(dict(active))
        out.standby.append(standby)
        out.predicted.append(dict(zip(names, row_times)))
        out.points.append(dict(zip(pnames, row_points)))
