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


def _start(ros, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """fleet_sim on SCENARIO at twice real time, commanded by the test's ``fleet_client``
    node, with ``~/reset`` enabled."""
    path = tmp_path / "fleet.yaml"
    path.write_text(SCENARIO)
    ros.add(FleetSim(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=str(path)), Parameter("real_time_factor", value=2.0),
        Parameter("pursuer_commanders", value=["fleet_client"]),
        Parameter("allow_reset", value=True)]))


def test_commands_rejection_and_capture(ros, tmp_path) -> None:
    _start(ros, tmp_path)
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

    # a NaN command is rejected (logged) and the node keeps running; an over-speed command
    # towards the evader, sent after it on the same topic (so handled after it), is clamped
    # to 1 m/s and leads to capture. Had the NaN been applied, a position would be NaN.
    bad = Twist()
    bad.linear.x = math.nan
    cmd.publish(bad)
    go = Twist()
    go.linear.x = 10.0
    cmd.publish(go)
    ros.wait_for(lambda: captures, timeout=30, what="capture event")
    assert all(math.isfinite(v.position.x) for s in states for v in s.vehicles)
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
    bridge, which subscribes late on purpose, lost the run's first 0.5 s).

    No sleep: the late listener subscribes only once the node itself has seen the watcher
    (the count of 1 met) on its own ticks for longer than ``start_delay`` - by then a node
    that waited for the count alone has published state 0, which the late listener (not
    there yet, volatile) can never get; so ``late[0].step == 0`` fails for that bug however
    slow the machine."""
    import time

    path = tmp_path / "fleet.yaml"
    path.write_text(SCENARIO)
    sim = ros.add(FleetSim(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=str(path)), Parameter("real_time_factor", value=1.0),
        Parameter("start_delay", value=0.1), Parameter("wait_for_subscribers", value=1),
        Parameter("wait_for_nodes", value=["late_listener"])]))
    count_met: list[float] = []            # wall times of the node's ticks with the count met
    gate = sim._everyone_there

    def spied_gate() -> bool:
        if common.subscribed(sim, common.FLEET_STATE, 1):
            count_met.append(time.monotonic())
        return gate()

    sim._everyone_there = spied_gate       # type: ignore[method-assign]
    early: list[FleetState] = []
    ros.node("watcher").create_subscription(FleetState, common.FLEET_STATE, early.append,
                                            common.RELIABLE)
    ros.wait_for(lambda: sim.pacer.started or (
        len(count_met) > 5 and count_met[-1] - count_met[0] > 0.1 + 0.05),
        what="the node's ticks with the watcher seen for longer than start_delay")
    assert not sim.pacer.started, "started with the count met but late_listener missing"
    late: list[FleetState] = []
    ros.node("late_listener").create_subscription(FleetState, common.FLEET_STATE,
                                                  late.append, common.RELIABLE)
    ros.wait_for(lambda: len(late) > 3, what="states once late_listener subscribed")
    assert late[0].step == 0 and early[0].step == 0


def test_reset_with_a_bad_scenario_keeps_the_old_one(ros, tmp_path) -> None:
    """~/reset with invalid YAML, a missing file, a file that is not text (its
    UnicodeDecodeError escaped the service and stopped the node) and a bad value: each is
    refused with the reason, and the run goes on with the old scenario - its states keep
    coming with steps counting up from the same run. A good reset then restarts at step 0
    with the new vehicles: that later state is the event up to which "no restart" is
    checked (one publisher, so every state of the old run arrives before it)."""
    from pe_ros_interfaces.srv import ResetScenario

    _start(ros, tmp_path)
    node = ros.node("reset_client")
    states: list[FleetState] = []
    node.create_subscription(FleetState, common.FLEET_STATE, states.append, common.RELIABLE)
    reset = node.create_client(ResetScenario, "/fleet_sim/reset")
    ros.wait_for(lambda: len(states) > 2, what="fleet state")
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\xff\xfe\x00name: x\n")
    bad_value = tmp_path / "bad_value.yaml"
    bad_value.write_text(SCENARIO.replace("dt: 0.05", "dt: -0.05"))
    for request, reason in [
            (ResetScenario.Request(scenario_yaml="name: [unclosed"), "not valid YAML"),
            (ResetScenario.Request(scenario=str(tmp_path / "missing.yaml")), "does not exist"),
            (ResetScenario.Request(scenario=str(binary)), "binary.yaml"),
            (ResetScenario.Request(scenario=str(bad_value)), "simulation.dt")]:
        reply = ros.call(reset, request)
        assert not reply.success and reason in reply.message, (request, reply.message)
    n = len(states)
    ros.wait_for(lambda: len(states) > n + 3, what="states after the refused resets")
    other = SCENARIO.replace("name: fleet_test", "name: fleet_other").replace(
        "id: p1", "id: q1").replace("id: e1", "id: f1")
    assert ros.call(reset, ResetScenario.Request(scenario_yaml=other)).success
    ros.wait_for(lambda: any(s.vehicles[0].id == "q1" for s in states), what="the new run")
    first_new = next(k for k, s in enumerate(states) if s.vehicles[0].id == "q1")
    old = states[:first_new]
    assert all([v.id for v in s.vehicles] == ["p1", "e1"] for s in old)
    steps = [s.step for s in old]
    assert steps == list(range(steps[0], steps[0] + len(steps)))    # no restart, no gap
    assert len(old) > n + 3
    assert states[first_new].step == 0 and seconds_from_stamp(states[first_new].header.stamp) == 0


def test_tf_carries_every_vehicle_at_the_state_positions(ros, tmp_path) -> None:
    """/tf (issue 16): one TFMessage per step with ``frame_id`` -> ``{id}/base_link`` for every
    vehicle, stamped like the fleet state of that step, translated to its positions. Catches a
    vehicle left out, the bare id as child frame, a stamp or position of another step, and a
    /tf that starts only for subscribers present at step 0 (this one joins late)."""
    from tf2_msgs.msg import TFMessage

    from pe_ros.conversions import snapshot_from_msg, stamp_nanos

    _start(ros, tmp_path)
    node = ros.node("tf_listener")
    states: dict[int, FleetState] = {}
    tfs: list[TFMessage] = []
    node.create_subscription(FleetState, common.FLEET_STATE,
                             lambda m: states.__setitem__(stamp_nanos(m.header.stamp), m),
                             common.RELIABLE)
    ros.wait_for(lambda: len(states) > 2, what="fleet state")
    node.create_subscription(TFMessage, "/tf", tfs.append, common.SENSOR)
    ros.wait_for(lambda: any(stamp_nanos(t.transforms[0].header.stamp) in states
                             for t in tfs), what="/tf matching a fleet state")
    tf = next(t for t in tfs if stamp_nanos(t.transforms[0].header.stamp) in states)
    snap = snapshot_from_msg(states[stamp_nanos(tf.transforms[0].header.stamp)])
    assert [t.child_frame_id for t in tf.transforms] == [f"{v}/base_link" for v in snap.ids]
    assert {t.header.frame_id for t in tf.transforms} == {"world"}
    got = np.array([[t.transform.translation.x, t.transform.translation.y]
                    for t in tf.transforms])
    assert np.array_equal(got, np.asarray(snap.positions, float))
    for t in tf.transforms:
        q = t.transform.rotation
        assert math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0)
