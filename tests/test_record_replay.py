"""Record a live chapter 2 run to rosbag2/MCAP, read it with three independent readers,
replay it into a fresh planner, convert it to .rrd, and lose nothing on signals."""

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pe_ros_interfaces.msg import AssignmentArray, FlowGrid
from rclpy.parameter import Parameter

from pe_ros.bags import BagError
from pe_ros.bags.bag_reader import BagReader
from pe_ros.nodes import common
from pe_ros.nodes.planner import Planner
from pe_ros.nodes.replayer import Replayer
from pe_ros.viz.rrd_reader import read_rrd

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


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_signals_lose_nothing_or_only_the_last_chunk(ros, tmp_path: Path, sig) -> None:
    from pe_ros.nodes.fleet_sim import FleetSim

    bag = tmp_path / f"bag-{sig.name}"
    rec = _start_recording(bag, flush=0.2)
    ros.add(FleetSim(context=ros.context, parameter_overrides=[
        Parameter("scenario", value="chapter2_one_target"),
        Parameter("lockstep", value="false"), Parameter("real_time_factor", value=5.0),
        Parameter("wait_for_subscribers", value=2)]))   # the watcher and the recorder
    watcher = ros.node("state_counter")
    seen = []
    from pe_ros_interfaces.msg import FleetState

    watcher.create_subscription(FleetState, common.FLEET_STATE, seen.append, common.RELIABLE)
    ros.wait_for(lambda: len(seen) > 40, timeout=60, what="fleet states")
    time.sleep(0.6)                    # more than one flush period
    sent_before_signal = len(seen)
    rec.send_signal(sig)
    _, stderr = rec.communicate(timeout=30)
    if sig != signal.SIGKILL:
        assert "Traceback" not in stderr
        n = _count(bag)
        assert n >= sent_before_signal - 2    # only what was in flight at the signal
        return
    with pytest.raises(BagError, match="recover"):
        BagReader(bag)
    out = subprocess.run([sys.executable, "-m", "pe_ros.cli", "bag", "recover", str(bag)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    recovered = bag.with_name(bag.name + "-recovered")
    n = _count(recovered)
    # everything up to the last flush: at most flush_period of messages (+ margin) lost
    assert n >= sent_before_signal - 0.2 * 5.0 / 0.05 - 5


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
    out = replay(str(truncated), "--to-rrd", str(tmp_path / "t.rrd"))
    assert out.returncode == 2 and "recover" in out.stderr and "Traceback" not in out.stderr
    fixed = subprocess.run([sys.executable, "-m", "pe_ros.cli", "bag", "recover", str(truncated)],
                           capture_output=True, text=True, timeout=60)
    assert fixed.returncode == 0 and "truncated" in fixed.stdout
    assert _count(truncated.with_name("truncated-recovered")) == expected
