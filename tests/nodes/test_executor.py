"""The executors :func:`pe_ros.nodes.common.run_node` spins a node with (parameter
``executor``, issue 17): rclpy's C++ events executor for the planner and the flow server. The
nodes run as processes (``python -m pe_ros.nodes.<node>``, i.e. ``run_node``) over real DDS;
the test process talks to them with the ``ros`` fixture's nodes."""

import math
import re
import signal
import subprocess
import sys
import time

import pytest
from geometry_msgs.msg import Point, TwistStamped
from pe_ros_interfaces.action import SolveCaptureGame
from pe_ros_interfaces.msg import AssignmentArray, FleetState, FlowGrid
from pe_ros_interfaces.srv import QueryFlow
from rclpy.action import ActionClient
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from pe_ros import scenario_file
from pe_ros.conversions import fleet_state_msg, seconds_from_stamp, stamp_from_seconds
from pe_ros.core.sim.fleet import Fleet
from pe_ros.nodes import common
from pe_ros.nodes.flow_field_server import FlowFieldServer

pytestmark = pytest.mark.ros


def _start(node: str, **params: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", f"pe_ros.nodes.{node}", "--ros-args"]
    for k, v in params.items():
        cmd += ["-p", f"{k}:={v}"]
    return subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, start_new_session=True)


def _until(ros, what: str, cond, again=lambda: None, timeout: float = 30.0,  # type: ignore[no-untyped-def]
           proc: subprocess.Popen | None = None) -> None:
    """``again()`` every 0.1 s until ``cond()`` (a message sent until the link has matched);
    fails at once if ``proc`` exited."""
    end = time.monotonic() + timeout
    while not cond():
        assert proc is None or proc.poll() is None, f"the node exited waiting for {what}"
        assert time.monotonic() < end, f"timed out after {timeout} s waiting for {what}"
        again()
        time.sleep(0.1)


def _stop(proc: subprocess.Popen) -> str:
    """SIGINT, as ``pe-ros launch`` stops a node: exit 0 and no traceback or C++ abort (an
    events executor destroyed after the context aborted the process: "terminate called")."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        pytest.fail(f"no exit 20 s after SIGINT:\n{err}")
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "terminate called" not in err, err
    return err


@pytest.mark.slow      # ~8 s: a node process (interpreter start, imports) under load
def test_flow_server_on_the_events_executor(ros) -> None:
    """Bugs caught: an executor that does not serve what the flow server relies on - the
    latched grid, the query service, a /clock subscription (the grid re-published at the new
    time), the raw FleetState subscription with the per-vehicle flow publishers (this
    events executor refuses subscriptions that take a MessageInfo, and guard conditions) -
    and a stop by SIGINT that does not exit cleanly."""
    proc = _start("flow_field_server", scenario="chapter2_one_target", executor="events")
    try:
        node = ros.node("events_flow_client")
        grids: list[FlowGrid] = []
        node.create_subscription(FlowGrid, common.FLOW_GRID, grids.append, common.LATCHED)
        _until(ros, "the latched grid", lambda: grids, proc=proc)
        client = node.create_client(QueryFlow, common.FLOW_QUERY)
        res = ros.call(client, QueryFlow.Request(time=1.0, points=[Point(x=3.0, y=-4.0)]),
                       timeout=20)
        assert res.status == QueryFlow.Response.STATUS_OK
        assert res.velocities[0].x == pytest.approx(-0.2 - 0.2 * math.cos(1.0))

        clock = node.create_publisher(Clock, common.CLOCK, common.SENSOR)
        _until(ros, "the grid at /clock t = 1", lambda: any(
            seconds_from_stamp(g.header.stamp) == 1.0 for g in grids),
            lambda: clock.publish(Clock(clock=stamp_from_seconds(1.0))), proc=proc)

        flows: list[TwistStamped] = []
        node.create_subscription(TwistStamped, common.flow_topic("p1"), flows.append,
                                 common.SENSOR)
        state = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
        snap = Fleet(scenario_file.load("chapter2_one_target")).snapshot()
        _until(ros, "p1's flow for a fleet state", lambda: flows,
               lambda: state.publish(fleet_state_msg(snap)), proc=proc)
        assert flows[0].twist.linear.x == pytest.approx(-0.4)     # -0.2 - 0.2 cos(0)
        assert flows[0].twist.linear.y == pytest.approx(0.3)
    finally:
        _stop(proc)


@pytest.mark.slow      # ~10 s: a planner process and a level-set solve cancelled
def test_planner_plans_beside_a_capture_game_solve_on_the_events_executor(ros) -> None:
    """Bug caught: the capture-game action's solve run in the executor's only thread (the
    events executor has one): the fleet state sent during the solve was answered only after
    it, and the cancel request not served at all (the solve ran to its end). Here state 1 is
    answered while the goal of state 0 is still running, and the goal is then cancelled."""
    scenario = "chapter4_flow107_bearing_pi2"
    proc = _start("planner", scenario=scenario, mode="relay", executor="events")
    try:
        fleet = Fleet(scenario_file.load(scenario))
        node = ros.node("events_planner_client")
        answers: list[tuple[float, bool]] = []       # (stamp, goal result there yet)
        result: list = []  # type: ignore[type-arg]
        node.create_subscription(
            AssignmentArray, common.ASSIGNMENTS,
            lambda m: answers.append((seconds_from_stamp(m.header.stamp), bool(result))),
            common.LATCHED_LOG)
        state = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
        snap0 = fleet.snapshot()
        _until(ros, "the answer to state 0", lambda: answers,
               lambda: state.publish(fleet_state_msg(snap0)), proc=proc)

        client = ActionClient(node, SolveCaptureGame, "/planner/solve_capture_game")
        assert client.wait_for_server(timeout_sec=20)
        feedback: list[float] = []
        sent = client.send_goal_async(SolveCaptureGame.Goal(evader_id="e1", preset="accurate"),
                                      feedback_callback=lambda f: feedback.append(
                                          f.feedback.progress))
        ros.wait_for(sent.done, what="goal accepted")
        handle = sent.result()
        done = handle.get_result_async()
        done.add_done_callback(lambda f: result.append(f.result()))
        ros.wait_for(lambda: feedback, timeout=30, what="first feedback")

        fleet.step()
        snap1 = fleet.snapshot()
        state.publish(fleet_state_msg(snap1))
        ros.wait_for(lambda: any(t == snap1.time for t, _ in answers), timeout=30,
                     what="the answer to state 1 during the solve")
        assert [there for t, there in answers if t == snap1.time] == [False]
        cancel = handle.cancel_goal_async()
        ros.wait_for(cancel.done, what="cancel accepted")
        ros.wait_for(lambda: result, timeout=60, what="the cancelled result")
        assert result[0].result.status == "cancelled" and not result[0].result.success
    finally:
        _stop(proc)


def test_an_unknown_executor_is_refused(ros) -> None:
    """Bug caught: a misspelt ``executor`` value running some default instead of the one-line
    refusal (``run_node`` prints a ValueError as ``error: ...``, exit 2)."""
    with pytest.raises(ValueError, match=re.escape(
            "executor must be one of events | single | multi, got 'evnets'")):
        FlowFieldServer(context=ros.context, parameter_overrides=[
            Parameter("scenario", value="chapter2_one_target"),
            Parameter("executor", value="evnets")])
