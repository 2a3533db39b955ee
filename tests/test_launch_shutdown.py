"""Ctrl-C on `pe-ros launch` stops every node cleanly and keeps what was recorded."""

import signal
import subprocess
import sys
from pathlib import Path

import pytest
from pe_ros_interfaces.msg import FleetState

from pe_ros.nodes import common
from pe_ros.viz.rrd_reader import read_rrd

pytestmark = pytest.mark.ros


def test_sigint_stops_all_nodes_and_keeps_the_recording(ros, tmp_path: Path) -> None:
    out = tmp_path / "interrupted"
    states: list[FleetState] = []
    ros.node("watcher").create_subscription(FleetState, common.FLEET_STATE, states.append,
                                            common.RELIABLE)
    # at 0.25x real time the demo's 7.7 s of simulation take 31 s of wall time
    proc = subprocess.Popen(
        [sys.executable, "-m", "pe_ros.cli", "launch", "demo", "--rtf", "0.25",
         "--output", str(out), "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    try:
        ros.wait_for(lambda: len(states) >= 20, timeout=90, what="the run to be under way")
    finally:
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    seen = len(states)
    assert proc.returncode == 1, stdout + stderr          # interrupted, not finished
    assert "interrupted" in stdout
    assert "Traceback" not in stderr
    leftovers = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True)
    assert leftovers.stdout.strip() == ""
    contents = read_rrd(out / "demo.rrd")                 # closed properly: has a footer
    assert contents.rows["/world/pursuers"] >= seen - 2   # nothing received was lost
