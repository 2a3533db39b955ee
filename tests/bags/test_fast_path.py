"""The fast bag -> .rrd path (columns decoded from CDR bytes, chunks read through their
message indexes) against independent references: the rosbags typestore with
``pe_ros.conversions``, the ``mcap`` library's reader, and the whole conversion through the
typestore, on a bag recorded live (issue 17)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from pe_ros import conversions as cv
from pe_ros.bags.bag_reader import BagReader
from pe_ros.bags.to_rrd import _assignment_columns, _fleet_columns, bag_to_rrd
from pe_ros.bags.typestore import deserialize, typestore
from pe_ros.viz.rrd_reader import entity_rows

AA = "pe_ros_interfaces/msg/AssignmentArray"
FS = "pe_ros_interfaces/msg/FleetState"
_DECODER = SimpleNamespace(decode=lambda msgtype, data: deserialize(typestore(), data, msgtype))


def _assignment_array(rng: np.random.Generator, rows: list[tuple[str, str, int]], mode: str):  # noqa: ANN202
    T = typestore().types
    return T[AA](
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
            sec=int(rng.integers(0, 2**31)), nanosec=int(rng.integers(0, 10**9))),
            frame_id="world"),
        mode=mode,
        assignments=[T["pe_ros_interfaces/msg/Assignment"](
            pursuer_id=p, target_id=t, role=r,
            predicted_capture_time=float("nan") if k == 1 else float(rng.uniform(0, 99)),
            predicted_capture_point=T["geometry_msgs/msg/Point"](*rng.normal(size=3)))
            for k, (p, t, r) in enumerate(rows)])


def test_assignment_columns_equal_conversions_of_the_typestore_decode() -> None:
    """Catches a misaligned field (ids of every length mod 4, an empty target), a run that
    goes on past a message with other ids or roles (its dicts would keep the old keys), a
    duplicate target not won by the later assignment as conversions' dicts do, standby roles
    or NaN times mishandled, and rmw's end padding or big-endian data not falling back."""
    rng = np.random.default_rng(7)
    layouts = [
        [("p1", "e1", 0), ("p2", "e2", 0), ("p3", "", 1)],
        [("p1", "e1", 0), ("p2", "e1", 0), ("p333", "e2", 2), ("p4", "e2", 3)],
        [("pp", "ee3", 0), ("p1", "ee3", 1), ("p55555", "", 3)],
        [],
    ]
    payloads = []
    for k in range(40):                       # runs of 1..5 messages of one layout
        rows = layouts[(k // 5 + k % 2 * (k % 7 == 0)) % len(layouts)]
        data = bytes(typestore().serialize_cdr(_assignment_array(rng, rows, "relay"), AA))
        if k == 17:
            data += bytes(8)                  # rmw's size estimate past the last field
        payloads.append(data)
    payloads.append(bytes(typestore().serialize_cdr(
        _assignment_array(rng, layouts[0], "r"), AA, little_endian=False)))
    got = _assignment_columns(_DECODER, AA, payloads, True)         # type: ignore[arg-type]
    assert got is not None
    for k, data in enumerate(payloads):
        msg = deserialize(typestore(), data, AA)
        assert got.times[k] == cv.seconds_from_stamp(msg.header.stamp), k  # type: ignore[attr-defined]
        assert got.actives[k] == cv.active_pursuers(msg), k     # type: ignore[arg-type]
        assert got.standby[k] == cv.standby_roles(msg), k       # type: ignore[arg-type]
        want = cv.predicted_capture_times(msg)                  # type: ignore[arg-type]
        assert list(got.predicted[k]) == list(want), k
        for tgt, tc in want.items():
            assert got.predicted[k][tgt] == tc or math.isnan(got.predicted[k][tgt]) == \
                math.isnan(tc), k
        want_pts = cv.predicted_capture_points(msg)             # type: ignore[arg-type]
        assert list(got.points[k]) == list(want_pts), k
        for tgt, p in want_pts.items():
            np.testing.assert_array_equal(got.points[k][tgt], p)


def _fleet_state(rng: np.random.Generator, ids: list[str], step: int):  # noqa: ANN202
    T = typestore().types
    return T[FS](
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
            sec=step // 20, nanosec=(step % 20) * 50_000_000), frame_id="world"),
        dimension=2, step=step, capture_radius=0.1,
        vehicles=[T["pe_ros_interfaces/msg/VehicleState"](
            id=v, role=int(v.startswith("e")),
            position=T["geometry_msgs/msg/Point"](*rng.normal(size=3)),
            velocity=T["geometry_msgs/msg/Vector3"](*rng.normal(size=3)),
            control=T["geometry_msgs/msg/Vector3"](*rng.normal(size=3)),
            max_speed=1.0, captured=bool(rng.integers(0, 2))) for v in ids])


@pytest.mark.parametrize("renamed", [None, 6])
def test_fleet_columns_equal_snapshots_of_the_typestore_decode(renamed: int | None) -> None:
    """Catches a swapped or misplaced column (positions, captured, stamps to seconds) and a
    fleet whose ids change mid-bag read with the first message's layout (``renamed``: one
    message names a vehicle differently; the per-message path must take over)."""
    rng = np.random.default_rng(3)
    ids = ["p1", "p22", "e1", "p333"]
    payloads = [bytes(typestore().serialize_cdr(_fleet_state(
        rng, ids if k != renamed else ["p1", "p23", "e1", "p333"], k), FS)) for k in range(12)]
    got = _fleet_columns(_DECODER, FS, payloads, True)             # type: ignore[arg-type]
    snaps = [cv.snapshot_from_msg(deserialize(typestore(), d, FS)) for d in payloads]  # type: ignore[arg-type]
    assert got is not None and got.ids == snaps[-1].ids and got.roles == snaps[-1].roles
    np.testing.assert_array_equal(got.times, [s.time for s in snaps])
    np.testing.assert_array_equal(got.positions, np.array([s.positions for s in snaps]))
    np.testing.assert_array_equal(got.captured, np.array([s.captured for s in snaps]))


@pytest.fixture(scope="module")
def live_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The demo run recorded live (captures, flow grids, assignment changes)."""
    out = tmp_path_factory.mktemp("demo") / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "pe_ros.cli", "demo", "--rtf", "0", "--quiet", "--no-rerun",
         "--no-markers", "--output", str(out), "--record", "--timeout", "240"],
        capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out / "bag"


@pytest.mark.ros
@pytest.mark.slow
def test_fast_conversion_writes_what_the_typestore_path_writes(live_bag: Path,
                                                               tmp_path: Path) -> None:
    """Catches any entity, component or row of the fast path that differs from the reference
    path on a real bag (every fleet state and assignment decoded by rosbags, one message at a
    time): a wrong column, a dropped or reordered message, sparse messages drawn at other
    positions, a standby event lost when only changes are logged. The recording's wall-clock
    start time is the only thing allowed to differ."""
    fast = entity_rows(bag_to_rrd(live_bag, tmp_path / "fast.rrd").output)
    ref = entity_rows(bag_to_rrd(live_bag, tmp_path / "ref.rrd", columnar=False).output)
    for rows in (fast, ref):
        rows.pop(("/__properties", "RecordingInfo:start_time"))
    assert sorted(fast) == sorted(ref)
    for key, rows in ref.items():
        assert fast[key] == rows, key
    for key in (("/world/pursuers", "Points2D:positions"), ("/world/assignments",
                "LineStrips2D:strips"), ("/world/captures", "Points2D:positions"),
                ("/world/flow", "Arrows2D:vectors"), ("/events", "TextLog:text")):
        assert ref[key], key                  # the comparison covered every kind of stream


@pytest.mark.ros
@pytest.mark.slow
def test_indexed_chunk_reading_equals_the_mcap_library(live_bag: Path) -> None:
    """Catches a message lost, duplicated or out of order when chunks are read through their
    message indexes (and chunks without a wanted channel skipped): the ``mcap`` library's
    own reader, in log-time order, gives the same messages for every topic and for a few;
    and a field of the summary (chunk indexes parsed with struct) that differs from the
    mcap library's parse."""
    from mcap.reader import make_reader

    from pe_ros.bags.bag_reader import _read_summary

    with (live_bag / "bag.mcap").open("rb") as f:
        ours = _read_summary(f)
        f.seek(0)
        theirs = make_reader(f).get_summary()
    assert ours is not None and theirs is not None and len(theirs.chunk_indexes) > 1
    assert ours.chunk_indexes == theirs.chunk_indexes and ours.schemas == theirs.schemas
    assert ours.channels == theirs.channels and ours.statistics == theirs.statistics
    with BagReader(live_bag) as reader:
        for topics in (None, ["/pe/fleet/state", "/pe/flow/grid", "/pe/captures"]):
            names = reader.select(topics)
            got = [(t, s, bytes(d)) for t, _, s, d in reader.raw(names)]
            want = [(c.topic, int(m.log_time), bytes(m.data)) for _, c, m in
                    reader._reader.iter_messages(topics=names, log_time_order=True)]
            assert got == want


@pytest.mark.ros
@pytest.mark.slow
def test_cold_command_imports_neither_numba_nor_pandas(live_bag: Path, tmp_path: Path) -> None:
    """Catches the cold ``pe-ros replay BAG --to-rrd`` importing the level-set stages (numba)
    through a package ``__init__`` again, or pyarrow importing pandas at Rerun's first
    ``pa.array`` (seconds of a cold conversion); the .rrd must still be written."""
    out = tmp_path / "cold.rrd"
    args = ["replay", str(live_bag), "--to-rrd", str(out), "--quiet"]
    heavy = ("numba", "pandas", "pe_ros.core.level_set.front_propagator")
    probe = (f"import sys\nfrom pe_ros.cli import main\nassert main({args!r}) == 0\n"
             f"print(sorted(m for m in {heavy!r} if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "[]"
    assert out.stat().st_size > 0


@pytest.mark.parametrize("dim", [2, 3])
def test_flow_history_shows_what_per_message_flow_logs(tmp_path: Path, dim: int) -> None:
    """Catches the columnar flow arrows of a conversion differing from what the live bridge's
    ``log_flow`` draws: another subsampling (grids above ``max_arrows``), scale, partition
    between grids, or a lost colour / radius (static there, on every row live)."""
    import rerun as rr

    from pe_ros.viz.rerun_logger import RerunLogger

    rng = np.random.default_rng(dim)
    times = np.array([0.0, 0.5, 1.0])
    grids = [rng.normal(size=(n, dim)) for n in (40, 40, 9)]
    flows = [rng.normal(size=g.shape) for g in grids]
    rows = {}
    for how in ("live", "history"):
        rec = rr.RecordingStream("pe_ros", recording_id=how)
        rec.save(str(tmp_path / f"{how}.rrd"))
        logger = RerunLogger(rec)
        if how == "live":
            for t, p, v in zip(times, grids, flows):
                logger.log_flow(float(t), p, v, scale=2.0, max_arrows=15)
        else:
            logger.log_flow_history(times, grids, flows, scale=2.0, max_arrows=15)
        rec.flush()
        rec.disconnect()
        rows[how] = {k[1]: v for k, v in entity_rows(tmp_path / f"{how}.rrd").items()
                     if k[0] == "/world/flow"}
    live, hist = rows["live"], rows["history"]
    assert sorted(live) == sorted(hist)
    for name, values in live.items():
        static = [v for t, v in hist[name] if t is None]
        if static:                              # one static row must equal every live row
            assert len(static) == 1 and all(v == static[0] for _, v in values), name
        else:
            assert hist[name] == values, name
    arrows = "Arrows2D" if dim == 2 else "Arrows3D"
    assert [len(v) for _, v in live[f"{arrows}:origins"]] == [14, 14, 9]
