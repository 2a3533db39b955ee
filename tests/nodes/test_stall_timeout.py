"""Issue 15, "faults without an ending": a SIGKILLed planner left fleet_sim stepping once per
lockstep timeout for ever, with no terminal run status. With ``stall_timeout`` the run ends
``stalled`` naming who was silent, and the summary says so."""

import json
import re
import signal
import subprocess
import sys

import pytest
from pe_ros_interfaces.msg import FleetState, RunStatus
from rclpy.parameter import Parameter

from pe_ros.nodes import common
from pe_ros.nodes.fleet_sim import FleetSim
from pe_ros.nodes.run_monitor import RunMonitor

pytestmark = pytest.mark.ros

# real time and an evader far away: the run would last 60 s of wall time; a short lockstep
# timeout keeps fleet_sim stepping after the kill, as in the issue
SCENARIO = """
name: stall
domain: {lower: [-40, -40], upper: [40, 40]}
flow: {model: uniform, velocity: [0.2, 0.1]}
simulation: {dt: 0.05, t_max: 60.0, capture_radius: 0.2, real_time_factor: 1.0,
             lockstep: true, lockstep_timeout: 0.2, command_timeout: 5.0}
planner: {mode: relay}
vehicles:
  - {id: p1, role: pursuer, position: [0, 0], max_speed: 1.0}
  - {id: p2, role: pursuer, position: [0, 5], max_speed: 1.0}
  - {id: e1, role: evader, position: [30, 30], max_speed: 0.3, behaviour: stationary}
"""


@pytest.mark.slow      # ~8 s: the planner is a process of its own (a fresh interpreter)
def test_a_killed_planner_ends_the_run_stalled(ros, tmp_path) -> None:
    """Bug caught: no terminal status after the planner's death (the old fleet_sim: the
    summary is never written and the wait times out). The planner runs as its own process
    and answers states (the run is under way: at least 10 states with a pursuer
    commanded) before it is SIGKILLed; within the stall timeout (1.5 s) plus slack the
    status must say ``stalled`` and name the planner and its silent pursuers, summary.json must
    carry status ``stalled`` with that detail, and no state may follow the end."""
    path = tmp_path / "stall.yaml"
    path.write_text(SCENARIO)
    monitor = ros.add(RunMonitor(context=ros.context, parameter_overrides=[
        Parameter("output_dir", value=str(tmp_path / "run")),
        Parameter("scenario", value="stall")]))
    sim = ros.add(FleetSim(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=str(path)), Parameter("stall_timeout", value=1.5),
        Parameter("wait_for_subscribers", value=3),
        Parameter("wait_for_nodes", value=["planner", "run_monitor", "watcher"])]))
    states: list[FleetState] = []
    status: list[RunStatus] = []
    watcher = ros.node("watcher")
    watcher.create_subscription(FleetState, common.FLEET_STATE, states.append, common.RELIABLE)
    watcher.create_subscription(RunStatus, common.RUN_STATUS, status.append, common.LATCHED)
    planner = subprocess.Popen([sys.executable, "-m", "pe_ros.nodes.planner", "--ros-args",
                                "-p", f"scenario:={path}"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        answered = lambda: [s.step for s in states if any(  # noqa: E731
            abs(v.control.x) + abs(v.control.y) > 0 for v in s.vehicles[:2])]
        ros.wait_for(lambda: len(answered()) >= 10 or planner.poll() is not None,
                     timeout=60, what="10 states steered by the planner")
        assert planner.poll() is None, planner.communicate()[1]
        planner.send_signal(signal.SIGKILL)
        planner.wait(timeout=10)
        ros.wait_for(lambda: monitor.written, timeout=30, what="summary.json after the kill")
    finally:
        if planner.poll() is None:
            planner.kill()
        planner.communicate(timeout=10)
    end = status[-1]
    assert end.finished and end.reason.startswith("stalled: "), end.reason
    # both pursuers, or the one of them whose command for the last state the kill cut off
    # (it went silent one state earlier than the other, so it alone reached the timeout)
    named = re.fullmatch(r"stalled: no command for 1\.5 s from planner \((.*)\)", end.reason)
    assert named and named.group(1) in ("p1, p2", "p1", "p2"), end.reason
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["status"] == "stalled"
    assert summary["status_detail"] == end.reason.partition(": ")[2]
    assert summary["steps"] == end.steps == states[-1].step
    assert sim.ended
