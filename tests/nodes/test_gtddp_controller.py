"""gtddp_controller started for real: its commands and predicted path are the offline
controller's for the same inputs, every pursuer and optimal evader gets a cmd_vel, and a NaN
state gets no answer."""

import copy
import math

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Path
from pe_ros_interfaces.msg import Assignment, AssignmentArray, FleetState
from rclpy.parameter import Parameter

from pe_ros import conversions as cv
from pe_ros import scenario_file
from pe_ros.core.planners import controller_for
from pe_ros.core.sim.decision import Decision
from pe_ros.core.sim.fleet import Fleet
from pe_ros.nodes import common
from pe_ros.nodes.gtddp_controller import GtddpController, path_topic

pytestmark = pytest.mark.ros

#: the node and the offline controller run the same arithmetic in the same process; the
#: message fields are float64, so only the Twist/Path packing may differ (it does not)
ROUNDING = 1e-12
#: the saddle of 7.4.3 in the paper's flow turns both headings 0.41 rad off the line of
#: sight at t = 0 (Fig. 45: 1.21 rad vs pi/4); a controller that returned its initial guess
#: (the line of sight) would be within rounding of it
FLOW_BEND = 0.3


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
    """Bugs caught: a node that converts the state or the assignments differently from
    :mod:`pe_ros.conversions` (positions, stamps, roles), builds its controller with other
    settings than ``controller_for(scenario)``, publishes another vehicle's command, drops
    the warm start between states, or publishes a path that is not the plan (times,
    positions, headings); a controller that returns its line-of-sight start (the flow bends
    the saddle by 0.41 rad); and an answer to a NaN state (counted up to the next good
    answer, which must be exactly one message per vehicle) or to a state holding a vehicle
    that is not the scenario's (the controller read fleet states unchecked)."""
    ctrl = ros.add(GtddpController(context=ros.context, parameter_overrides=[
        Parameter("scenario", value="gtddp_pursuit")]))
    sc = scenario_file.load("gtddp_pursuit")
    offline = controller_for(sc)              # fed the same messages below, never the node's
    assert offline is not None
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

    def send(state: FleetState) -> AssignmentArray:
        assignments = _assignments(state.header.stamp, {"e1": "p1"}, pursuers)
        state_pub.publish(state)
        assign_pub.publish(assignments)
        return assignments

    def counts() -> dict[str, int]:
        return {vid: len(c) for vid, c in cmds.items()}

    def exchange(state: FleetState, n: dict[str, int] | None = None) -> Decision:
        """Publish, wait for the node's answer; the offline controller's for the same. ``n``:
        the message counts to count answers from (default: now)."""
        n = counts() if n is None else n
        assignments = send(state)
        ros.wait_for(lambda: all(len(c) > n[v] for v, c in cmds.items()),
                     what="controller reply")
        expected = offline.plan(cv.snapshot_from_msg(state), sc.flow,
                                upstream=cv.decision_from_msg(assignments))
        for vid in commanded:
            assert len(cmds[vid]) == n[vid] + 1, vid              # one answer per state
            u = expected.controls.get(vid)
            want = np.zeros(2) if u is None else u
            got = cmds[vid][-1]
            np.testing.assert_allclose([got.linear.x, got.linear.y], want, rtol=0,
                                       atol=ROUNDING, err_msg=vid)
        return expected

    snap = fleet.snapshot()
    first = exchange(cv.fleet_state_msg(snap))
    pos = dict(zip(snap.ids, snap.positions))
    los = math.atan2(*(pos["e1"] - pos["p1"])[::-1])
    for vid in ("p1", "e1"):          # the flow bends the saddle away from the line of sight
        assert abs(math.remainder(_heading(cmds[vid][-1]) - los, 2 * math.pi)) > FLOW_BEND
    for vid in ("p1", "e1", "e2"):
        assert np.hypot(cmds[vid][-1].linear.x, cmds[vid][-1].linear.y) == pytest.approx(
            fleet.max_speeds[snap.ids.index(vid)])
    assert cmds["p2"][-1].linear.x == 0.0 and cmds["p2"][-1].linear.y == 0.0   # unassigned
    away = pos["e2"] - pos["p2"]                                                # e2 flees p2
    assert _heading(cmds["e2"][-1]) == pytest.approx(math.atan2(away[1], away[0]))

    ros.wait_for(lambda: paths, what="predicted path")
    plan = first.paths["p1"]
    path = paths[0]
    assert path.header.frame_id == "world"
    assert len(path.poses) == sc.controller.n_steps + 1 == len(plan.times)
    np.testing.assert_allclose([[p.pose.position.x, p.pose.position.y] for p in path.poses],
                               plan.positions, rtol=0, atol=ROUNDING)
    np.testing.assert_array_equal([cv.stamp_nanos(p.header.stamp) for p in path.poses],
                                  [cv.stamp_nanos(cv.stamp_from_seconds(t))
                                   for t in plan.times])
    yaw = [2 * math.atan2(p.pose.orientation.z, p.pose.orientation.w) for p in path.poses]
    np.testing.assert_allclose(np.remainder(np.subtract(yaw, plan.headings) + np.pi,
                                            2 * np.pi) - np.pi, 0.0, atol=ROUNDING)
    assert np.linalg.norm(plan.positions[-1] - plan.positions[0]) > 1.0      # it moves

    bad = cv.fleet_state_msg(snap)
    bad.header.stamp = cv.stamp_from_seconds(0.025)
    bad.vehicles[0].position.x = math.nan
    before_bad = counts()             # counted before the NaN state is sent
    send(bad)                         # rejected: the next good state must get the only answer
    ghost = cv.fleet_state_msg(snap)  # a stranger in the fleet (it used to be controlled)
    ghost.header.stamp = cv.stamp_from_seconds(0.025)
    extra = copy.deepcopy(ghost.vehicles[0])
    extra.id = "ghost"
    ghost.vehicles.append(extra)
    send(ghost)
    for vid in commanded:
        fleet.set_command(vid, [cmds[vid][-1].linear.x, cmds[vid][-1].linear.y])
    fleet.step()
    # still alive, and the answer matches an offline controller that never saw the NaN
    # state and kept its plan from t = 0 (no re-solve inside the 0.1 s period)
    second = exchange(cv.fleet_state_msg(fleet.snapshot()), before_bad)
    assert second.time == pytest.approx(sc.simulation.dt)
