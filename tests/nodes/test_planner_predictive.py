"""planner started for real in mode predictive: over DDS it answers fleet states with the core
PredictivePlanner's decisions - eq. (7) until the target's velocity is estimated, then the
predicted intercept time and point in the AssignmentArray."""

import math

import numpy as np
import pytest
from pe_ros_interfaces.msg import Assignment, AssignmentArray, FleetState
from rclpy.parameter import Parameter

from pe_ros import scenario_file
from pe_ros.conversions import fleet_state_msg
from pe_ros.core.relay.predictive_planner import PredictivePlanner
from pe_ros.core.relay.relay_pursuit import relay_assignment
from pe_ros.core.sim.fleet import Fleet
from pe_ros.nodes import common
from pe_ros.nodes.planner import Planner

pytestmark = pytest.mark.ros


def test_predictive_mode_over_dds(ros) -> None:
    """Six fleet states, one at a time (each answered before the next). Catches the mode not
    reaching the node (its decisions would be the relay's at every state), a planner rebuilt
    per message (it would never collect 5 observations and stay on eq. 7), and predicted
    points lost between the Decision and the message."""
    planner = ros.add(Planner(context=ros.context, parameter_overrides=[
        Parameter("scenario", value="chapter2_one_target"),
        Parameter("mode", value="predictive")]))
    sc = scenario_file.load("chapter2_one_target")
    fleet, core = Fleet(sc), PredictivePlanner()

    node = ros.node("predictive_client")
    got: list[AssignmentArray] = []
    node.create_subscription(AssignmentArray, common.ASSIGNMENTS, got.append, common.RELIABLE)
    pub = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
    ros.wait_matched(pub, *ros.endpoints(planner, common.FLEET_STATE),
                     *ros.endpoints(node, common.ASSIGNMENTS))
    for k in range(6):
        snap = fleet.snapshot()
        want = core.plan(snap, sc.flow)
        pub.publish(fleet_state_msg(snap))
        ros.wait_for(lambda k=k: len(got) == k + 1, what=f"assignments for state {k}")
        msg = got[k]
        assert msg.mode == "predictive"
        (a,) = [a for a in msg.assignments if a.role == Assignment.ROLE_ACTIVE]
        (w,) = [x for x in want.assignments if x.target_id]
        assert (a.pursuer_id, a.target_id) == (w.pursuer_id, w.target_id)
        assert a.predicted_capture_time == pytest.approx(snap.time + w.time_to_intercept,
                                                         abs=1e-9)
        point = [a.predicted_capture_point.x, a.predicted_capture_point.y]
        np.testing.assert_allclose(point, w.intercept_point, atol=1e-9)
        target = snap.positions[snap.ids.index("e1")]
        if k < 4:        # eq. (7): the relay's decision, the target where it is
            relay = relay_assignment(snap, sc.flow)
            (r,) = [x for x in relay.assignments if x.target_id]
            assert a.predicted_capture_time == pytest.approx(snap.time + r.time_to_intercept)
            np.testing.assert_allclose(point, target, atol=1e-12)
        else:            # predicted: ahead of the target on its path
            assert math.dist(point, target) > 0.5
        fleet.step()             # pursuers hold still; the target moves on
