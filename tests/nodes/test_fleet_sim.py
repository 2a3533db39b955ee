"""fleet_sim started for real: commands move vehicles, bad commands are rejected, capture
events fire, /clock advances."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from pe_ros_interfaces.msg import CaptureEvent, FleetState, RunStatus
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from pe_ros.conversions import seconds_from_stamp
from pe_ros.nodes import common
from pe_ros.nodes.fleet_sim import FleetSim

pytestmark = pytest.mark.ros

SCENARIO = """
name: fleet_test
domain: {lower: [-20, -20], upper: [20, 20]}
flow: {model: uniform, velocity: [0.0, 0.0]}
simulation: {dt: 0.05, t_max: 60.0, capture_radius: 0.2, real_time_factor: 0.0,
             lockstep: false, command_timeout: 5.0}
vehicles:
  - {id: p1, role: pursuer, position: [0, 0], max_speed: 1.0}
  - {id: e1, role: evader, position: [3, 0], max_speed: 0.5, behaviour: stationary}
"""


def test_commands_rejection_and_capture(ros, tmp_path) -> None:
    path = tmp_path / "fleet.yaml"
    path.write_text(SCENARIO)
    ros.add(FleetSim(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=str(path)), Parameter("real_time_factor", value=2.0)]))
    node = ros.node("fleet_client")
    odom: list[Odometry] = []
    states: list[FleetState] = []
    captures: list[CaptureEvent] = []
    clocks: list[float] = []
    status: list[RunStatus] = []
    node.create_subscription(Odometry, "/p1/odom", odom.append, common.SENSOR)
    node.create_subscription(FleetState, common.FLEET_STATE, states.append, common.RELIABLE)
    node.create_subscription(CaptureEvent, common.CAPTURES, captures.append, common.LATCHED_LOG)
    node.create_subscription(Clock, common.CLOCK, lambda m: clocks.append(
        seconds_from_stamp(m.clock)), common.SENSOR)
    node.create_subscription(RunStatus, common.RUN_STATUS, status.append, common.LATCHED)
    cmd = node.create_publisher(Twist, "/p1/cmd_vel", common.RELIABLE)
    ros.wait_for(lambda: len(states) > 2, what="fleet state")

    # a NaN command is rejected (logged) and the node keeps running with u = 0
    bad = Twist()
    bad.linear.x = math.nan
    cmd.publish(bad)
    n = len(states)
    ros.wait_for(lambda: len(states) > n + 10)
    assert states[-1].vehicles[0].position.x == 0.0

    # an over-speed command towards the evader is clamped to 1 m/s and leads to capture
    go = Twist()
    go.linear.x = 10.0
    cmd.publish(go)
    ros.wait_for(lambda: captures, timeout=30, what="capture event")
    assert captures[0].pursuer_id == "p1" and captures[0].evader_id == "e1"
    assert captures[0].distance < 0.2
    t_cap = seconds_from_stamp(captures[0].header.stamp)
    ros.wait_for(lambda: status and status[-1].finished, what="run finished")
    assert status[-1].reason == "all_captured"
    speeds = [np.hypot(o.twist.twist.linear.x, o.twist.twist.linear.y) for o in odom]
    assert max(speeds) == pytest.approx(1.0, abs=1e-9)
    assert clocks == sorted(clocks) and clocks[-1] >= t_cap
    assert states[-1].vehicles[1].captured


def test_waits_for_the_named_listeners_not_just_for_enough_of_them(ros, tmp_path) -> None:
    """An outside listener (here `watcher`) must not let the run start before a named node
    has subscribed: that node would miss the first states (seen under load in CI: the
    bridge, which subscribes late on purpose, lost the run's first 0.5 s)."""
    import time

    path = tmp_path / "fleet.yaml"
    path.write_text(SCENARIO)
    ros.add(FleetSim(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=str(path)), Parameter("real_time_factor", value=1.0),
        Parameter("start_delay", value=0.1), Parameter("wait_for_subscribers", value=1),
        Parameter("wait_for_nodes", value=["late_listener"])]))
    early: list[FleetState] = []
    ros.node("watcher").create_subscription(FleetState, common.FLEET_STATE, early.append,
                                            common.RELIABLE)
    time.sleep(1.5)                        # enough for the count of 1 to have started it
    assert early == []
    late: list[FleetState] = []
    ros.node("late_listener").create_subscription(FleetState, common.FLEET_STATE,
                                                  late.append, common.RELIABLE)
    ros.wait_for(lambda: len(late) > 3, what="states once late_listener subscribed")
    assert late[0].step == 0 and early[0].step == 0
