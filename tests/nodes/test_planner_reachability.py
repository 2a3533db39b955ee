"""The planner in reachability mode, started for real: the ~/solve_capture_game action
gives progress feedback, a result that matches the core solve, and can be cancelled."""

import math

import pytest
from pe_ros_interfaces.action import SolveCaptureGame
from pe_ros_interfaces.msg import Assignment, AssignmentArray, FleetState
from rclpy.action import ActionClient
from rclpy.parameter import Parameter

from pe_ros import scenario_file
from pe_ros.conversions import fleet_state_msg
from pe_ros.core.planners import planner_for
from pe_ros.core.sim.fleet import Fleet
from pe_ros.nodes import common
from pe_ros.nodes.planner import Planner

pytestmark = pytest.mark.ros
SCENARIO = "chapter4_flow107_bearing_pi2"


def test_action_feedback_result_and_cancel(ros) -> None:
    planner = ros.add(Planner(context=ros.context,
                              parameter_overrides=[Parameter("scenario", value=SCENARIO)]))
    sc = scenario_file.load(SCENARIO)
    flow = sc.flow
    snap = Fleet(sc).snapshot()
    node = ros.node("reach_client")
    got: list[AssignmentArray] = []
    node.create_subscription(AssignmentArray, common.ASSIGNMENTS, got.append, common.RELIABLE)
    pub = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
    ros.wait_matched(pub, *ros.endpoints(planner, common.FLEET_STATE),
                     *ros.endpoints(node, common.ASSIGNMENTS))
    pub.publish(fleet_state_msg(snap))
    ros.wait_for(lambda: got, timeout=60, what="planner decision")
    (a,) = got[0].assignments
    assert a.role == Assignment.ROLE_ACTIVE and a.target_id == "e1"
    reference = planner_for(sc).solve(snap, flow, "e1")
    assert a.predicted_capture_time == pytest.approx(reference.capture_time, abs=1e-9)

    client = ActionClient(node, SolveCaptureGame, "/planner/solve_capture_game")
    assert client.wait_for_server(timeout_sec=10)
    feedback: list[float] = []
    future = client.send_goal_async(SolveCaptureGame.Goal(evader_id="e1"),
                                    feedback_callback=lambda f: feedback.append(
                                        f.feedback.progress))
    ros.wait_for(future.done, what="goal accepted")
    result_future = future.result().get_result_async()
    ros.wait_for(result_future.done, timeout=60, what="action result")
    res = result_future.result().result
    assert res.success and res.status == "captured"
    assert res.capture_time == pytest.approx(reference.capture_time, abs=1e-9)
    assert list(res.pursuer_ids) == ["p1"] and list(res.roles) == [Assignment.ROLE_ACTIVE]
    assert feedback and feedback[-1] == pytest.approx(1.0)
    assert feedback == sorted(feedback)

    # a slow solve (accurate preset) cancelled as soon as its first feedback arrives
    feedback.clear()
    future = client.send_goal_async(SolveCaptureGame.Goal(evader_id="e1", preset="accurate"),
                                    feedback_callback=lambda f: feedback.append(
                                        f.feedback.progress))
    ros.wait_for(future.done, what="goal accepted")
    handle = future.result()
    ros.wait_for(lambda: feedback, timeout=60, what="first feedback")
    cancel = handle.cancel_goal_async()
    ros.wait_for(cancel.done, what="cancel accepted")
    result_future = handle.get_result_async()
    ros.wait_for(result_future.done, timeout=60, what="cancelled result")
    res = result_future.result().result
    assert res.status == "cancelled" and not res.success and math.isnan(res.capture_time)

    # bad goals are rejected with a message, the node keeps serving
    future = client.send_goal_async(SolveCaptureGame.Goal(evader_id="nobody"))
    ros.wait_for(future.done)
    result_future = future.result().get_result_async()
    ros.wait_for(result_future.done)
    res = result_future.result().result
    assert not res.success and "nobody" in res.message


def _set(ros, client, **values):  # type: ignore[no-untyped-def]
    from rcl_interfaces.srv import SetParameters

    req = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                            for k, v in values.items()])
    return ros.call(client, req).results


def test_parameters_follow_the_scenario_unless_overridden_and_can_be_set(ros) -> None:
    from pe_ros_interfaces.srv import ResetScenario
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rcl_interfaces.srv import GetParameters, SetParameters

    planner = ros.add(Planner(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=SCENARIO), Parameter("horizon", value=4.0),
        Parameter("allow_reset", value=True)]))
    node = ros.node("param_client")
    names = ["replan_period", "horizon", "guards_join", "level_set_preset"]

    def remote() -> dict:
        res = ros.call(node.create_client(GetParameters, "/planner/get_parameters"),
                       GetParameters.Request(names=names))
        return {n: Parameter.from_parameter_msg(ParameterMsg(name=n, value=v)).value
                for n, v in zip(names, res.values)}

    # start: the scenario's replan period (0.05), the override's horizon
    assert remote() == {"replan_period": 0.05, "horizon": 4.0, "guards_join": False,
                        "level_set_preset": "fast"}
    assert planner.policy.settings.replan_period == 0.05 and planner.policy.settings.horizon == 4.0

    # ~/reset to the same game with another replan period: that follows, the override stays
    text = scenario_file.resolve(SCENARIO).read_text().replace(
        "replan_period: 0.05", "replan_period: 0.2")
    reply = ros.call(node.create_client(ResetScenario, "/planner/reset"),
                     ResetScenario.Request(scenario_yaml=text))
    assert reply.success, reply.message
    assert remote()["replan_period"] == 0.2 and remote()["horizon"] == 4.0
    assert planner.policy.settings.replan_period == 0.2 and planner.policy.settings.horizon == 4.0

    # `ros2 param set`: bad values are refused with the reason and change nothing
    setter = node.create_client(SetParameters, "/planner/set_parameters")
    before = planner.policy
    (r,) = _set(ros, setter, replan_period=-1.0)
    assert not r.successful and "replan_period" in r.reason
    (r,) = _set(ros, setter, level_set_preset="bogus")
    assert not r.successful and "bogus" in r.reason
    (r,) = _set(ros, setter, front_snapshots=0)
    assert not r.successful and "front_snapshots" in r.reason
    (r,) = _set(ros, setter, mode="relay")
    assert not r.successful and "read-only" in r.reason
    assert planner.policy is before and remote()["replan_period"] == 0.2
    # a good one makes a new planner (the next state replans) with the new setting
    (r,) = _set(ros, setter, guards_join=True)
    assert r.successful
    assert planner.policy is not before and planner.policy.settings.guards_join
    assert remote()["guards_join"] is True
