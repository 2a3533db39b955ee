"""The live logger's .rrd and memory grow linearly with the run (issue 15: the bridge re-logged
every trail in full at each step, so the .rrd grew with the square of the run length)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr

from pe_ros.core.sim.fleet import FleetSnapshot
from pe_ros.core.sim.scenario import EVADER, PURSUER
from pe_ros.viz.rerun_logger import RerunLogger
from pe_ros.viz.rrd_reader import read_column

V = 30


def _snapshot(k: int, dt: float = 0.1) -> FleetSnapshot:
    """Every vehicle on its own circle, a new position at every step."""
    t = k * dt
    phase = np.arange(V) * 0.3 + 0.05 * k
    pos = np.column_stack([np.cos(phase) * (5 + np.arange(V)), np.sin(phase) * 5.0])
    ids = tuple(f"p{i}" for i in range(V - 3)) + ("e1", "e2", "e3")
    roles = tuple(PURSUER if i.startswith("p") else EVADER for i in ids)
    z = np.zeros((V, 2))
    return FleetSnapshot(t, k, ids, roles, pos, z, z, np.ones(V), np.zeros(V, bool), 0.1)


def _write(path: Path, steps: int, trail_every: int = 1) -> RerunLogger:
    rec = rr.RecordingStream("pe_ros_test", recording_id=path.stem)
    rec.save(str(path))
    logger = RerunLogger(rec, trail_every=trail_every)
    for k in range(steps):
        logger.log_fleet(_snapshot(k))
    rec.flush()
    rec.disconnect()
    return logger


def test_rrd_grows_linearly_with_the_number_of_steps(tmp_path) -> None:
    """Catches trails re-logged in full at each step: N -> 2N steps then grows the file ~4x
    (measured with the old logger: 7.6x here); logging each step's new segment gives ~2x."""
    n = 150
    small = _write(tmp_path / "n.rrd", n)
    big = _write(tmp_path / "2n.rrd", 2 * n)
    ratio = (tmp_path / "2n.rrd").stat().st_size / (tmp_path / "n.rrd").stat().st_size
    assert ratio < 2.5, ratio
    # the logger itself keeps only the unlogged end of each trail (memory bounded per step)
    assert max(len(p) for p in big.pending.values()) <= 1
    assert small.trail_points["e1"] == n and big.trail_points["e1"] == 2 * n


def test_the_logged_segments_join_into_each_whole_trail(tmp_path) -> None:
    """Catches a lost or doubled segment: the rows of /world/trails, joined end to end per
    vehicle, must give every position the vehicle had (here every 3rd state is logged)."""
    steps, every = 40, 3
    _write(tmp_path / "t.rrd", steps, trail_every=every)
    rows = read_column(tmp_path / "t.rrd", "/world/trails", "LineStrips2D:strips")
    # each row holds one strip per vehicle that moved, in declaration order
    joined = [np.array(rows[0][i]) for i in range(V)]
    for row in rows[1:]:
        assert len(row) == V
        for i, strip in enumerate(row):
            strip = np.array(strip)
            np.testing.assert_allclose(strip[0], joined[i][-1])   # starts where the last ended
            joined[i] = np.vstack([joined[i], strip[1:]])
    last = (steps - 1) // every * every
    for i in range(V):
        want = np.array([_snapshot(k).positions[i] for k in range(last + 1)])
        np.testing.assert_allclose(joined[i], want, rtol=1e-6)


def test_the_blueprint_shows_the_whole_past_of_the_trails(tmp_path) -> None:
    """Catches trails drawn as their latest segment only: each row of /world/trails holds just
    the new segments, so the 2D and 3D layouts must give that entity a visible time range from
    the start of sim_time to the cursor (and no other entity one)."""
    from rerun.chunk import RrdReader

    from pe_ros.viz.rerun_logger import default_blueprint

    path = tmp_path / "bp.rrd"
    rec = rr.RecordingStream("pe_ros_test", recording_id="bp")
    rec.save(str(path), default_blueprint=default_blueprint(2))
    rec.send_blueprint(default_blueprint(3))
    rec.flush()
    rec.disconnect()
    reader = RrdReader(str(path))
    found = []
    for store in reader.blueprints():
        for chunk in reader.stream(store=store):
            batch = chunk.to_record_batch()
            if "VisibleTimeRanges:ranges" in batch.schema.names:
                found.append((chunk.entity_path,
                              batch.column("VisibleTimeRanges:ranges").to_pylist()))
    assert len(found) == 2                              # one per layout (2D, 3D)
    for entity, ranges in found:
        assert entity.split("/overrides", 1)[1].startswith("/world/trails/"), entity
        # start: the Infinite union arm (read back as None); end: cursor-relative 0
        assert ranges == [[{"timeline": "sim_time", "range": {"start": None, "end": 0}}]]
