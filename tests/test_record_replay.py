"""Record a live chapter 2 run to rosbag2/MCAP, read it with three independent readers,
replay it into a fresh planner, convert it to .rrd, and lose nothing on signals."""

import json
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from pe_ros_interfaces.msg import AssignmentArray, FlowGrid
from rclpy.parameter import Parameter

from pe_ros.bags import BagError
from pe_ros.bags.bag_reader import BagReader
from pe_ros.nodes import common
from pe_ros.nodes.planner import Planner
from pe_ros.nodes.replayer import Replayer
from pe_ros.topics import FLEET_STATE
from pe_ros.viz.rrd_reader import read_column, read_rrd

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("rec") / "run"
    bag = out / "bag"
    proc = subprocess.run(
        [sys.executable, "-m", "pe_ros.cli", "launch", "chapter2_one_target", "--output",
         str(out), "--record", str(bag), "--quiet", "--no-rerun", "--timeout", "240"],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out


def test_bag_opens_with_rosbags_and_mcap_readers(recorded: Path) -> None:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.rosbag2 import Reader

    from pe_ros.bags.typestore import typestore

    bag = recorded / "bag"
    assert sorted(p.name for p in bag.iterdir()) == ["bag.mcap", "metadata.yaml"]
    store = typestore()
    counts: dict[str, int] = {}
    steps = set()
    with Reader(bag) as reader:               # rosbags, via metadata.yaml
        for conn, _, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/pe/fleet/state":
                steps.add(msg.step)
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    assert qos["/pe/flow/grid"][0].durability.name == "TRANSIENT_LOCAL"
    summary = json.loads((recorded / "summary.json").read_text())
    assert steps == set(range(summary["steps"] + 1))     # every step, t = 0 included
    decoded = 0
    with (bag / "bag.mcap").open("rb") as f:  # mcap + mcap-ros2-support, via embedded schemas
        for _, channel, _, msg in make_reader(
                f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            decoded += 1
            if channel.topic == "/pe/fleet/state":
                assert len(msg.vehicles) == 13
    assert decoded == sum(counts.values())


def _recorded_assignments(bag: Path) -> list[tuple[int, dict[str, str]]]:
    from pe_ros import conversions as cv

    with BagReader(bag) as reader:
        return [(cv.stamp_nanos(m.header.stamp), cv.active_pursuers(m))
                for _, _, m in reader.decoded(["/pe/assignments"])]


def test_replay_into_a_fresh_planner_gives_the_same_assignments(ros, recorded: Path) -> None:
    from pe_ros import conversions as cv

    bag = recorded / "bag"
    ros.add(Planner(context=ros.context, parameter_overrides=[
        Parameter("scenario", value="chapter2_one_target")]))
    node = ros.node("replay_watcher")
    got: list[AssignmentArray] = []
    node.create_subscription(AssignmentArray, common.ASSIGNMENTS, got.append, common.RELIABLE)
    ros.wait_for(lambda: node.count_publishers(common.ASSIGNMENTS) > 0)
    replayer = ros.add(Replayer(context=ros.context, parameter_overrides=[
        Parameter("bag", value=str(bag)), Parameter("rate", value=2.0),
        Parameter("topics", value=["/pe/fleet/state", "/pe/flow/grid", "/clock"])]))
    expected = _recorded_assignments(bag)
    ros.wait_for(lambda: replayer.finished and len(got) >= len(expected), timeout=60,
                 what=f"replay and planner answers (expected {len(expected)})")
    live = [(cv.stamp_nanos(m.header.stamp), cv.active_pursuers(m)) for m in got]
    assert live == expected
    # the latched flow grid reaches a subscriber that joins after it was replayed
    late: list[FlowGrid] = []
    node.create_subscription(FlowGrid, common.FLOW_GRID, late.append, common.LATCHED)
    ros.wait_for(lambda: late, what="latched flow grid for a late subscriber")


def test_bag_to_rrd(recorded: Path, tmp_path: Path) -> None:
    out = tmp_path / "converted.rrd"
    proc = subprocess.run([sys.executable, "-m", "pe_ros.cli", "replay", str(recorded / "bag"),
                           "--to-rrd", str(out), "--quiet"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    contents = read_rrd(out)
    for entity in ("/world/pursuers", "/world/evaders", "/world/trails", "/world/flow",
                   "/world/assignments", "/world/captures", "/events",
                   "/metrics/distance/e1"):
        assert entity in contents.entity_paths, entity
    # one row per fleet state, plus the static row with labels and radii
    assert contents.rows["/world/pursuers"] == _count(recorded / "bag") + 1
    assert contents.blueprints == 1


def _start_recording(bag: Path, flush: float) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "pe_ros.cli", "record", "--output",
                             str(bag), "--flush-period", str(flush), "--topics",
                             "/pe/fleet/state", "/pe/flow/grid"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _count(bag: Path) -> int:
    with BagReader(bag) as reader:
        return sum(1 for _ in reader.raw(["/pe/fleet/state"]))


def _steps(bag: Path) -> list[int]:
    with BagReader(bag) as reader:
        return [m.step for _, _, m in reader.decoded(["/pe/fleet/state"])]


def _steps_on_disk(mcap: Path) -> list[int]:
    """Fleet-state steps in the complete records of an MCAP file that is still being written
    (what a SIGKILL now would leave): the stream reader stops at the first incomplete one."""
    import io
    import struct

    from mcap.exceptions import McapError
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    from pe_ros.bags.typestore import typestore

    data = mcap.read_bytes() if mcap.exists() else b""
    store, topics, steps = typestore(), {}, []
    try:
        for record in StreamReader(io.BytesIO(data)).records:
            if isinstance(record, Channel):
                topics[record.id] = record.topic
            elif isinstance(record, Message) and topics.get(record.channel_id) == \
                    FLEET_STATE:
                steps.append(store.deserialize_cdr(
                    record.data, "pe_ros_interfaces/msg/FleetState").step)
    except (McapError, EOFError, ValueError, OSError, struct.error):
        pass                              # the chunk being written
    return steps


def _contiguous(steps: list[int]) -> bool:
    return steps == list(range(steps[0], steps[0] + len(steps))) if steps else False


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_signal_loses_nothing_sent_before_it(ros, tmp_path: Path, sig) -> None:
    """SIGINT / SIGTERM while fleet_sim is still publishing: the bag is closed properly and
    holds every state from the first one recorded up to the last one the watcher had seen
    when the signal was sent (the bug: a stop that drops what was queued or in flight). The
    states arrive in order from one publisher, so a loss shows as a gap or a short tail,
    whatever the speed of the machine; up to 10 first states may be missed while the
    recorder's side of the match completes (volatile topic)."""
    from pe_ros_interfaces.msg import FleetState

    from pe_ros.nodes.fleet_sim import FleetSim

    bag = tmp_path / f"bag-{sig.name}"
    rec = _start_recording(bag, flush=0.2)
    sim = ros.add(FleetSim(context=ros.context, parameter_overrides=[
        Parameter("scenario", value="chapter2_one_target"),
        Parameter("lockstep", value="false"), Parameter("real_time_factor", value=5.0),
        Parameter("wait_for_subscribers", value=2),     # the watcher and the recorder,
        Parameter("wait_for_nodes", value=["recorder"])]))  # by name: it must be ours
    seen: list[int] = []
    ros.node("state_counter").create_subscription(
        FleetState, common.FLEET_STATE, lambda m: seen.append(m.step), common.RELIABLE)
    ros.wait_for(lambda: len(seen) > 40, timeout=60, what="fleet states")
    last_seen = seen[-1]
    rec.send_signal(sig)
    # then the publisher stops (as `pe-ros launch` stops fleet_sim first), so the
    # recorder's drain ends after its quiet time instead of its 5 s budget
    ros.remove(sim)
    _, stderr = rec.communicate(timeout=30)
    assert "Traceback" not in stderr, stderr
    steps = _steps(bag)                   # opens only if the bag was closed properly
    assert _contiguous(steps) and steps[0] < 10, steps[:12]
    assert steps[-1] >= last_seen


def test_sigkill_keeps_every_flushed_chunk(ros, tmp_path: Path) -> None:
    """SIGKILL: what the recorder had flushed survives, via ``pe-ros bag recover``. The run
    is short (t_max 2 s) so that traffic stops: then only the recorder's periodic flush (not
    a full 1 MiB chunk) can put the last states on disk, and the test waits for that
    (the bug: no flush - the wait times out); the recovered bag must hold every state that
    was on disk at the kill (the bug: recovery dropping complete chunks)."""
    from pe_ros_interfaces.msg import FleetState, RunStatus

    from pe_ros.nodes.fleet_sim import FleetSim
    from pe_ros.scenario_file import resolve

    short = tmp_path / "short.yaml"
    text = resolve("chapter2_one_target").read_text()
    assert "t_max: 30.0" in text
    short.write_text(text.replace("t_max: 30.0", "t_max: 2.0"))
    bag = tmp_path / "bag-SIGKILL"
    rec = _start_recording(bag, flush=0.2)
    ros.add(FleetSim(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=str(short)),
        Parameter("lockstep", value="false"), Parameter("real_time_factor", value=5.0),
        Parameter("wait_for_subscribers", value=2),     # the watcher and the recorder,
        Parameter("wait_for_nodes", value=["recorder"])]))  # by name: it must be ours
    status: list[RunStatus] = []
    ros.node("status_watcher").create_subscription(RunStatus, common.RUN_STATUS,
                                                   status.append, common.LATCHED)
    ros.node("state_counter").create_subscription(FleetState, common.FLEET_STATE,
                                                  lambda m: None, common.RELIABLE)
    ros.wait_for(lambda: status and status[-1].finished, timeout=60, what="the run's end")
    last = status[-1].steps
    on_disk: list[int] = []

    def flushed() -> bool:
        on_disk[:] = _steps_on_disk(bag / f"{bag.name}.mcap")
        return bool(on_disk) and on_disk[-1] == last

    ros.wait_for(flushed, timeout=30, what=f"states up to {last} flushed to disk")
    rec.send_signal(signal.SIGKILL)
    rec.communicate(timeout=30)
    assert _contiguous(on_disk) and on_disk[0] < 10, on_disk[:12]
    with pytest.raises(BagError, match="recover"):
        BagReader(bag)
    out = subprocess.run([sys.executable, "-m", "pe_ros.cli", "bag", "recover", str(bag)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert _steps(bag.with_name(bag.name + "-recovered")) == on_disk


def test_bad_bags_give_clear_errors(recorded: Path, tmp_path: Path) -> None:
    def replay(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "pe_ros.cli", "replay", *args],
                              capture_output=True, text=True, timeout=60)

    out = replay(str(tmp_path / "missing"))
    assert out.returncode == 2 and "no such bag" in out.stderr and "Traceback" not in out.stderr
    out = replay(str(recorded / "bag"), "--topics", "/no/such/topic", "--to-rrd",
                 str(tmp_path / "x.rrd"))
    assert out.returncode == 0        # --to-rrd ignores --topics: converts the viewer topics
    with BagReader(recorded / "bag") as reader, pytest.raises(BagError, match="no topic"):
        reader.select(["/no/such/topic"])
    truncated = tmp_path / "truncated"
    shutil.copytree(recorded / "bag", truncated)
    mcap = truncated / "bag.mcap"
    # cut just after a complete chunk (the recorder closes one every flush_period): every
    # message up to that chunk's end time must survive, nothing after it can
    from mcap.reader import make_reader

    with mcap.open("rb") as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 2
    keep = chunks[-2]
    mcap.write_bytes(mcap.read_bytes()[: keep.chunk_start_offset + keep.chunk_length + 7])
    with BagReader(recorded / "bag") as reader:
        expected = sum(1 for _, _, t, _ in reader.raw(["/pe/fleet/state"])
                       if t <= keep.message_end_time)
    # issue 15: the cut bag converts up to its last complete chunk (it was refused)
    out = replay(str(truncated), "--to-rrd", str(tmp_path / "t.rrd"))
    assert out.returncode == 0 and "truncated" in out.stdout and "Traceback" not in out.stderr
    times = read_column(tmp_path / "t.rrd", "/world/pursuers", "sim_time")
    assert len([t for t in times if t is not None]) == expected
    fixed = subprocess.run([sys.executable, "-m", "pe_ros.cli", "bag", "recover", str(truncated)],
                           capture_output=True, text=True, timeout=60)
    assert fixed.returncode == 0 and "truncated" in fixed.stdout
    assert _count(truncated.with_name("truncated-recovered")) == expected


def test_player_services_under_rosbag2s_names(ros, recorded: Path) -> None:
    """~/is_paused, ~/play_next, ~/resume, ~/pause, ~/toggle_paused as `ros2 bag play` names
    them, over DDS: a paused replay publishes exactly one message per play_next and refuses
    play_next while playing (a service under another name, or a step that publishes more than
    one message or none, fails)."""
    from std_srvs.srv import Trigger

    replayer = ros.add(Replayer(context=ros.context, parameter_overrides=[
        Parameter("bag", value=str(recorded / "bag")), Parameter("start_paused", value=True),
        Parameter("topics", value=["/pe/fleet/state"])]))
    client = ros.node("player_client")
    srv = {n: client.create_client(Trigger, f"/replayer/{n}")
           for n in ("is_paused", "play_next", "resume", "pause", "toggle_paused")}
    assert ros.call(srv["is_paused"], Trigger.Request()).success
    for k in range(3):
        before = replayer.published
        assert ros.call(srv["play_next"], Trigger.Request()).success
        assert replayer.published == before + 1, k
    assert ros.call(srv["resume"], Trigger.Request()).success
    assert not ros.call(srv["is_paused"], Trigger.Request()).success
    assert not ros.call(srv["play_next"], Trigger.Request()).success   # playing: refused
    assert ros.call(srv["toggle_paused"], Trigger.Request()).success
    assert ros.call(srv["is_paused"], Trigger.Request()).success
    assert ros.call(srv["toggle_paused"], Trigger.Request()).success
    assert ros.call(srv["pause"], Trigger.Request()).success
    assert ros.call(srv["is_paused"], Trigger.Request()).success
