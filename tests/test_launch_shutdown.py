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
    """SIGINT mid-run: exit status 1, no traceback, no node left, and the .rrd closed with
    every state fleet_sim published (the bug: the bridge, stopped last, losing what was
    still queued or in flight). The reference is fleet_sim's own count: on the signal it
    publishes the latched status "interrupted" with the steps taken, so the check does not
    depend on how far a watcher had got (a slow watcher made the old bound weaker)."""
    from pe_ros_interfaces.msg import RunStatus

    from pe_ros import scenario_file
    from pe_ros.viz.rrd_reader import read_column

    out = tmp_path / "interrupted"
    states: list[FleetState] = []
    status: list[RunStatus] = []
    watcher = ros.node("watcher")
    watcher.create_subscription(FleetState, common.FLEET_STATE, states.append, common.RELIABLE)
    watcher.create_subscription(RunStatus, common.RUN_STATUS, status.append, common.LATCHED)
    # at 0.25x real time the demo's 7.7 s of simulation take 31 s of wall time
    proc = subprocess.Popen(
        [sys.executable, "-m", "pe_ros.cli", "launch", "demo", "--rtf", "0.25",
         "--output", str(out), "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    try:
        ros.wait_for(lambda: len(states) >= 20, timeout=90, what="the run to be under way")
    finally:
        seen = max((m.step for m in states), default=0)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 1, stdout + stderr          # interrupted, not finished
    assert "interrupted" in stdout
    assert "Traceback" not in stderr
    leftovers = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True)
    assert leftovers.stdout.strip() == ""
    ros.wait_for(lambda: status and status[-1].reason == "interrupted",
                 what="fleet_sim's last status")
    last = status[-1].steps
    assert last >= seen
    dt = scenario_file.load("demo").simulation.dt
    read_rrd(out / "demo.rrd")                            # closed properly: has a footer
    times = read_column(out / "demo.rrd", "/world/pursuers", "sim_time")
    steps = {round(t.total_seconds() / dt) for t in times if t is not None}
    assert steps == set(range(last + 1))                  # nothing published was lost
