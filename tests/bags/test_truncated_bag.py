"""Bags cut short or not bags at all (issue 15: a bag whose .mcap was cut in half failed
``bag info``, ``replay`` and ``--to-rrd`` with ``cannot read bag_ref.mcap ()``; an empty folder
was reported as "the recorder was killed"; ``bag info | head`` ended in a BrokenPipeError)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader
from rclpy.serialization import serialize_message

from pe_ros import conversions as cv
from pe_ros import scenario_file
from pe_ros.bags import BagError
from pe_ros.bags.bag_reader import BagReader
from pe_ros.bags.bag_writer import BagWriter
from pe_ros.bags.to_rrd import bag_to_rrd
from pe_ros.cli import main
from pe_ros.core.sim.fleet import Fleet
from pe_ros.topics import FLEET_STATE
from pe_ros.viz.rrd_reader import read_column

STEPS, FLUSH_EVERY = 60, 10
FLEET_TYPE = "pe_ros_interfaces/msg/FleetState"


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    """A closed bag of STEPS fleet states of a real scenario, one chunk per FLUSH_EVERY."""
    path = tmp_path_factory.mktemp("bags") / "full"
    fleet = Fleet(scenario_file.load("chapter2_one_target"))
    w = BagWriter(path)
    w.add_topic(FLEET_STATE, FLEET_TYPE)
    for k in range(STEPS):
        snap = fleet.snapshot()
        w.write(FLEET_STATE, int(round(snap.time * 1e9)),
                serialize_message(cv.fleet_state_msg(snap)))
        fleet.step()
        if (k + 1) % FLUSH_EVERY == 0:
            w.flush()
    w.close()
    return path


def _cut_in_half(bag: Path, out: Path) -> int:
    """Copy ``bag`` to ``out`` with its .mcap cut at half its size; returns how many messages
    lie in the chunks that end before the cut (from the intact file's own index)."""
    out.mkdir()
    (out / "metadata.yaml").write_bytes((bag / "metadata.yaml").read_bytes())
    (mcap,) = bag.glob("*.mcap")
    data = mcap.read_bytes()
    cut = len(data) // 2
    (out / mcap.name).write_bytes(data[:cut])
    with mcap.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    whole = [c for c in summary.chunk_indexes if c.chunk_start_offset + c.chunk_length <= cut]
    assert 0 < len(whole) < len(summary.chunk_indexes)     # the cut is inside the file's data
    with BagReader(bag) as reader:
        end = max(c.message_end_time for c in whole)
        return sum(1 for _, _, t, _ in reader.raw([FLEET_STATE]) if t <= end)


def test_a_bag_cut_in_half_reads_up_to_its_last_complete_chunk(bag, tmp_path) -> None:
    """Catches the reader refusing a summary-less .mcap, or reading a partial chunk: every
    message of the whole chunks before the cut comes back, in order, and nothing else."""
    want = _cut_in_half(bag, tmp_path / "cut")
    with BagReader(tmp_path / "cut") as reader:
        assert reader.truncated
        assert reader.topics()[FLEET_STATE].count == want
        steps = [m.step for _, _, m in reader.decoded([FLEET_STATE])]
    assert steps == list(range(want))
    with BagReader(bag) as reader:
        assert not reader.truncated and reader.topics()[FLEET_STATE].count == STEPS


def test_a_cut_bag_converts_and_bag_info_says_it_is_truncated(bag, tmp_path, capsys) -> None:
    """Catches ``--to-rrd`` and ``bag info`` failing on a cut bag: the .rrd holds one vehicle
    row per readable fleet state; info counts them and names the truncation."""
    want = _cut_in_half(bag, tmp_path / "cut")
    conv = bag_to_rrd(tmp_path / "cut", tmp_path / "cut.rrd")
    assert conv.truncated and conv.messages == want
    times = [t for t in read_column(conv.output, "/world/pursuers", "sim_time") if t is not None]
    assert len(times) == want              # (the static labels row has no time)
    assert main(["bag", "info", str(tmp_path / "cut")]) == 0
    out = capsys.readouterr()
    assert f"{FLEET_STATE}" in out.out and f" {want}" in out.out
    assert "truncated" in out.err


def test_bag_errors_name_their_cause(bag, tmp_path, capsys) -> None:
    """Catches the empty folder reported as a killed recorder, an empty cause in ``()``, and a
    non-MCAP file read as a bag."""
    (tmp_path / "empty").mkdir()
    assert main(["bag", "info", str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err
    assert "the folder is empty" in err and "killed" not in err
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "metadata.yaml").write_text("x: 1\n")
    (junk / "bag.mcap").write_bytes(b"this is not mcap")
    with pytest.raises(BagError, match=r"junk: cannot read bag.mcap: .*\(\w+"):
        BagReader(junk)
    with pytest.raises(BagError, match="not a bag folder"):
        BagReader(junk / "bag.mcap")


def test_bag_info_into_a_closed_pipe_ends_quietly(bag) -> None:
    """Catches ``pe-ros bag info ... | head`` ending in a BrokenPipeError traceback: the read
    end is closed before the command writes, so its every write fails with EPIPE."""
    proc = subprocess.Popen([sys.executable, "-m", "pe_ros.cli", "bag", "info", str(bag)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read()
    proc.stderr.close()
    assert proc.wait(timeout=60) == 0, err
    assert "Traceback" not in err and "BrokenPipe" not in err, err


@pytest.mark.ros
def test_a_cut_bag_replays_live_up_to_its_last_complete_chunk(ros, bag, tmp_path) -> None:
    """Catches the replayer refusing a cut bag (``cannot read ... ()``) or stopping early: a
    subscriber gets exactly the fleet states of the whole chunks before the cut, in order."""
    from pe_ros_interfaces.msg import FleetState
    from rclpy.parameter import Parameter

    from pe_ros.nodes import common
    from pe_ros.nodes.replayer import Replayer

    want = _cut_in_half(bag, tmp_path / "cut")
    node = ros.node("cut_bag_watcher")
    got: list[FleetState] = []
    node.create_subscription(FleetState, FLEET_STATE, got.append, common.RELIABLE)
    replayer = ros.add(Replayer(context=ros.context, parameter_overrides=[
        Parameter("bag", value=str(tmp_path / "cut")), Parameter("rate", value=5.0)]))
    ros.wait_for(lambda: replayer.finished and len(got) >= want, timeout=60,
                 what=f"replay of the cut bag ({want} fleet states)")
    assert replayer.published == want
    assert [m.step for m in got] == list(range(want))
