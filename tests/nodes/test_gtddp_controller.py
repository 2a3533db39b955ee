"""gtddp_controller started for real: answers every fleet state with a cmd_vel for every
pursuer and optimal evader, publishes the predicted path, rejects a NaN state."""

import math
import time

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Path
from pe_ros_interfaces.msg import Assignment, AssignmentArray, FleetState
from rclpy.parameter import Parameter

from pe_ros import conversions as cv
from pe_ros import scenario_file
from pe_ros.core.sim.fleet import Fleet
from pe_ros.nodes import common
from pe_ros.nodes.gtddp_controller import GtddpController, path_topic

pytestmark = pytest.mark.ros


def _assignments(stamp, pairs: dict[str, str], pursuers) -> AssignmentArray:
    msg = AssignmentArray(mode="relay")
    msg.header.stamp = stamp
    for p in pursuers:
        target = next((e for e, q in pairs.items() if q == p), "")
        msg.assignments.append(Assignment(
            pursuer_id=p, target_id=target,
            role=Assignment.ROLE_ACTIVE if target else Assignment.ROLE_IDLE))
    return msg


def _heading(t: Twist) -> float:
    return math.atan2(t.linear.y, t.linear.x)


def test_commands_paths_and_nan_state(ros) -> None:
    ctrl = ros.add(GtddpController(context=ros.context, parameter_overrides=[
        Parameter("scenario", value="gtddp_pursuit")]))
    sc = scenario_file.load("gtddp_pursuit")
    fleet = Fleet(sc)
    pursuers = [v.id for v in sc.pursuers]
    commanded = pursuers + list(sc.controller.optimal_evaders)
    node = ros.node("gtddp_client")
    cmds: dict[str, list[Twist]] = {vid: [] for vid in commanded}
    paths: list[Path] = []
    for vid in commanded:
        node.create_subscription(Twist, common.cmd_vel_topic(vid), cmds[vid].append,
                                 common.RELIABLE)
    node.create_subscription(Path, path_topic("p1"), paths.append, common.SENSOR)
    state_pub = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
    assign_pub = node.create_publisher(AssignmentArray, common.ASSIGNMENTS, common.RELIABLE)
    ros.wait_matched(state_pub, assign_pub, *ros.endpoints(ctrl, common.FLEET_STATE),
                     *ros.endpoints(ctrl, common.ASSIGNMENTS),
                     *(e for v in commanded for n in (node, ctrl)
                       for e in ros.endpoints(n, common.cmd_vel_topic(v))),
                     *ros.endpoints(node, path_topic("p1")),
                     *ros.endpoints(ctrl, path_topic("p1")))

    def exchange(state) -> None:
        n = len(cmds["p1"])
        state_pub.publish(state)
        assign_pub.publish(_assignments(state.header.stamp, {"e1": "p1"}, pursuers))
        ros.wait_for(lambda: all(len(c) > n for c in cmds.values()), what="controller reply")

    snap = fleet.snapshot()
    exchange(cv.fleet_state_msg(snap))
    pos = dict(zip(snap.ids, snap.positions))
    los = math.atan2(*(pos["e1"] - pos["p1"])[::-1])
    # the saddle of 7.4.3 is close to the line of sight; the flow bends it (Fig. 45)
    assert abs(math.remainder(_heading(cmds["p1"][-1]) - los, 2 * math.pi)) < 0.6
    assert abs(math.remainder(_heading(cmds["e1"][-1]) - los, 2 * math.pi)) < 0.6
    for vid in ("p1", "e1", "e2"):
        assert np.hypot(cmds[vid][-1].linear.x, cmds[vid][-1].linear.y) == pytest.approx(
            fleet.max_speeds[snap.ids.index(vid)])
    assert cmds["p2"][-1].linear.x == 0.0 and cmds["p2"][-1].linear.y == 0.0   # unassigned
    away = pos["e2"] - pos["p2"]                                                # e2 flees p2
    assert _heading(cmds["e2"][-1]) == pytest.approx(math.atan2(away[1], away[0]))
    ros.wait_for(lambda: paths, what="predicted path")
    assert paths[0].header.frame_id == "world"
    assert len(paths[0].poses) == sc.controller.n_steps + 1
    assert paths[0].poses[0].pose.position.x == pytest.approx(pos["p1"][0])

    bad = cv.fleet_state_msg(snap)
    bad.header.stamp = cv.stamp_from_seconds(0.025)
    bad.vehicles[0].position.x = math.nan
    n = len(cmds["p1"])
    state_pub.publish(bad)
    assign_pub.publish(_assignments(bad.header.stamp, {"e1": "p1"}, pursuers))
    time.sleep(1.0)                                  # longer than the assignment wait
    assert len(cmds["p1"]) == n                      # rejected: no answer
    for vid in commanded:
        fleet.set_command(vid, [cmds[vid][-1].linear.x, cmds[vid][-1].linear.y])
    fleet.step()
    exchange(cv.fleet_state_msg(fleet.snapshot()))   # still alive after the NaN state
