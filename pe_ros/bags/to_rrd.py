"""Convert a recorded bag into a Rerun recording offline (no ROS graph needed).

Decodes the topics the viewer shows (fleet state, flow grid, assignments, captures,
encounters) with the rosbags typestore. The per-step streams (vehicles, trails, assignment
lines, metrics) are sent as columns in one call each, which is what makes the conversion
much faster than real time; the sparse ones (flow grids, captures, assignment changes,
encounters) go through the same :class:`MessageSink` as the live bridge. The entities and
the default blueprint are those of a live run.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr

from .. import conversions as cv
from ..topics import ASSIGNMENTS, FLEET_STATE
from ..viz.message_sink import TOPICS, MessageSink
from ..viz.rerun_logger import RerunLogger, default_blueprint
from .bag_reader import BagReader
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


def bag_to_rrd(bag: str | Path, output: str | Path, *, trail_every: int = 5,
               progress: Callable[[int, int], None] | None = None) -> Conversion:
    """Convert the bag folder ``bag`` into the Rerun recording ``output`` (.rrd) with the entities
    and blueprint of a live run; a trail point every ``trail_every`` fleet states; ``progress(done,
    total)`` every 100 messages. Raises BagError for a bag that cannot be read."""
    start = time.perf_counter()
    out = Path(output)
    out.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("pe_ros", recording_id=Path(bag).name)
    rec.save(str(out), default_blueprint=default_blueprint())
    logger = RerunLogger(rec, trail_every=trail_every)
    sink = MessageSink(logger)
    snaps, assignments = [], []
    count = 0
    with BagReader(bag) as reader:
        truncated = reader.truncated
        info = reader.topics()
        topics = [t for t in TOPICS if t in info]
        total = sum(info[t].count for t in topics)
        # fleet states (most of a bag) are read straight from their bytes when the bag's
        # definition is this build's; anything unexpected takes the typestore path
        direct = FLEET_STATE in info and info[FLEET_STATE].same_definition
        for topic, msgtype, _, data in reader.raw(topics):
            count += 1
            if topic == FLEET_STATE:
                snap = fleet_snapshot_from_cdr(data) if direct else None
                snaps.append(snap if snap is not None
                             else cv.snapshot_from_msg(reader.decode(msgtype, data)))
            elif topic == ASSIGNMENTS:
                assignments.append(reader.decode(msgtype, data))
            else:
                msg = reader.decode(msgtype, data)
                sparse_time = cv.seconds_from_stamp(msg.header.stamp)  # type: ignore[attr-defined]
                _positions_at(logger, snaps, sparse_time)
                sink.handle(topic, msg)
            if progress is not None and count % 100 == 0:
                progress(count, total)
    if snaps:
        logger.log_fleet_history(np.array([s.time for s in snaps]), snaps[-1].ids,
                                 snaps[-1].roles, np.array([s.positions for s in snaps]),
                                 np.array([s.captured for s in snaps]))
    if assignments:
        # the last fleet state of each time (as a dict would keep it), positions by vehicle
        # built only for the assignment times: one dict per fleet state was 5 % of a long bag
        by_time = {s.time: i for i, s in enumerate(snaps)}
        times = np.array([cv.seconds_from_stamp(m.header.stamp) for m in assignments])
        actives = [cv.active_pursuers(m) for m in assignments]
        at = [by_time.get(t) for t in times]
        logger.log_assignment_history(
            times, actives,
            [cv.predicted_capture_times(m) for m in assignments],
            [{} if i is None else dict(zip(snaps[i].ids, snaps[i].positions)) for i in at])
        for t, active, m in zip(times, actives, assignments):
            for time_, tgt, p in sink.log.update(float(t), active):
                logger.log_assignment_change(time_, tgt, p)
            logger.log_standby_roles(float(t), cv.standby_roles(m))
    rec.flush()
    rec.disconnect()
    sim = snaps[-1].time - snaps[0].time if snaps else 0.0
    if progress is not None:
        progress(count, count)
    return Conversion(out, count, sim, time.perf_counter() - start, truncated)


def _positions_at(logger: RerunLogger, snaps: list, t: float) -> None:  # type: ignore[type-arg]
    """Sparse messages (captures, encounters) are drawn at the vehicles' positions then."""
    if snaps:
        s = snaps[-1]
        logger.dim = s.positions.shape[1]
        logger.positions.update(zip(s.ids, s.positions))
