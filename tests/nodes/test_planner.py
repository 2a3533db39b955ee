"""planner started for real: answers a fleet state with the relay decision of the core."""

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from pe_ros_interfaces.msg import Assignment, AssignmentArray, FleetState
from rclpy.parameter import Parameter

from pe_ros import scenario_file
from pe_ros.conversions import fleet_state_msg
from pe_ros.core.relay.relay_pursuit import relay_assignment
from pe_ros.core.sim.fleet import Fleet
from pe_ros.nodes import common
from pe_ros.nodes.planner import Planner

pytestmark = pytest.mark.ros


def test_relay_commands_and_assignments(ros) -> None:
    planner = ros.add(Planner(context=ros.context, parameter_overrides=[
        Parameter("scenario", value="chapter2_one_target")]))
    sc = scenario_file.load("chapter2_one_target")
    flow = sc.flow
    snap = Fleet(sc).snapshot()
    expected = relay_assignment(snap, flow)

    node = ros.node("planner_client")
    cmds: dict[str, Twist] = {}
    assignments: list[AssignmentArray] = []
    for v in sc.pursuers:
        node.create_subscription(Twist, common.cmd_vel_topic(v.id),
                                 lambda m, vid=v.id: cmds.__setitem__(vid, m), common.RELIABLE)
    node.create_subscription(AssignmentArray, common.ASSIGNMENTS, assignments.append,
                             common.RELIABLE)
    pub = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
    ros.wait_matched(pub, *ros.endpoints(planner, common.FLEET_STATE),
                     *(e for v in sc.pursuers for n in (node, planner)
                       for e in ros.endpoints(n, common.cmd_vel_topic(v.id))),
                     *ros.endpoints(node, common.ASSIGNMENTS))
    pub.publish(fleet_state_msg(snap))
    ros.wait_for(lambda: assignments and len(cmds) == len(sc.pursuers), what="planner reply")

    active = [a for a in assignments[0].assignments if a.role == Assignment.ROLE_ACTIVE]
    assert [(a.pursuer_id, a.target_id) for a in active] == [("p4", "e1")]
    assert active[0].predicted_capture_time == pytest.approx(
        expected.assignments[3].time_to_intercept)
    for pid, u in expected.controls.items():
        np.testing.assert_allclose([cmds[pid].linear.x, cmds[pid].linear.y], u, atol=1e-12)
    assert np.hypot(cmds["p4"].linear.x, cmds["p4"].linear.y) == pytest.approx(1.2)


def test_assess_encounter_service_and_published_encounters(ros) -> None:
    from pe_ros_interfaces.msg import EncounterArray
    from pe_ros_interfaces.srv import AssessEncounter

    from pe_ros.core.linear_game.encounter_assessment import assess_pair

    planner = ros.add(Planner(context=ros.context, parameter_overrides=[
        Parameter("scenario", value="chapter3_case2"), Parameter("assess_pairs", value=True)]))
    sc = scenario_file.load("chapter3_case2")
    flow = sc.flow
    snap = Fleet(sc).snapshot()
    node = ros.node("assess_client")
    client = node.create_client(AssessEncounter, "/planner/assess_encounter")
    res = ros.call(client, AssessEncounter.Request(pursuer_id="p1", evader_id="e1"))
    assert not res.success and "no fleet state" in res.message   # nothing seen yet

    encounters: list[EncounterArray] = []
    node.create_subscription(EncounterArray, common.ENCOUNTERS, encounters.append,
                             common.RELIABLE)
    pub = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
    ros.wait_matched(pub, *ros.endpoints(planner, common.FLEET_STATE),
                     *ros.endpoints(node, common.ENCOUNTERS),
                     *ros.endpoints(planner, common.ENCOUNTERS))
    pub.publish(fleet_state_msg(snap))
    ros.wait_for(lambda: encounters, what="encounter assessment")
    (enc,) = encounters[0].encounters
    expected = assess_pair(snap, flow, "p1", "e1")
    # Fig. 17(b) start: inside case 2's small capture zone
    assert enc.capture and expected.capture
    assert enc.capture_time == pytest.approx(expected.capture_time, rel=1e-9)

    res = ros.call(client, AssessEncounter.Request(pursuer_id="p1", evader_id="e1"))
    assert res.success and res.capture
    assert res.capture_time == pytest.approx(expected.capture_time, rel=1e-9)
    assert list(res.flow_jacobian) == pytest.approx([1.4020, -1.0772, 1.4770, 0.7756])
    res = ros.call(client, AssessEncounter.Request(pursuer_id="p1", evader_id="nobody"))
    assert not res.success and "unknown" in res.message


def test_reachability_plan_carries_fronts_over_time_and_the_usable_set(ros) -> None:
    """The chapter 4 plan on /pe/reachability/plan: `front_snapshots` times from the fronts'
    start to the predicted capture, the same as the core's snapshots of the same solve."""
    from pe_ros_interfaces.msg import ReachabilityPlan

    from pe_ros.conversions import reachability_plan_arrays
    from pe_ros.core.capture_game.front_snapshots import front_snapshots
    from pe_ros.core.planners import planner_for

    scenario = "chapter4_flow107_bearing_pi2"
    planner = ros.add(Planner(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=scenario), Parameter("front_snapshots", value=3)]))
    sc = scenario_file.load(scenario)
    flow = sc.flow
    snap = Fleet(sc).snapshot()
    node = ros.node("plan_client")
    plans: list[ReachabilityPlan] = []
    node.create_subscription(ReachabilityPlan, common.REACHABILITY_PLAN, plans.append,
                             common.LATCHED)
    pub = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
    ros.wait_matched(pub, *ros.endpoints(planner, common.FLEET_STATE),
                     *ros.endpoints(node, common.REACHABILITY_PLAN))
    pub.publish(fleet_state_msg(snap))
    ros.wait_for(lambda: plans, timeout=60, what="reachability plan")

    planner = planner_for(sc)
    ref = planner.solve(snap, flow, "e1")
    expected = front_snapshots(ref, 3, planner.capture_radius, evader_id="e1")
    snaps, paths = reachability_plan_arrays(plans[0])
    assert plans[0].evader_id == "e1" and plans[0].capture_time == ref.capture_time
    assert [s.time for s in snaps] == [s.time for s in expected]
    assert snaps[0].time == ref.t_init and snaps[-1].time == ref.capture_time
    assert sorted(plans[0].front_ids) == sorted(["p1", "e1"] * 3)
    for got, want in zip(snaps, expected):
        assert set(got.fronts) == {"p1", "e1"}
        for pid in got.fronts:
            np.testing.assert_allclose(got.fronts[pid], want.fronts[pid], atol=1e-12)
        np.testing.assert_allclose(got.usable, want.usable, atol=1e-12)
    assert len(snaps[0].usable) > 0 and snaps[-1].usable.shape == (0, 2, 2)
    assert "p1" in paths


def test_front_snapshots_parameter_must_be_positive(ros) -> None:
    with pytest.raises(ValueError, match="front_snapshots"):
        Planner(context=ros.context, parameter_overrides=[
            Parameter("scenario", value="chapter4_flow107_bearing_pi2"),
            Parameter("front_snapshots", value=0)])
