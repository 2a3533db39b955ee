"""Issue 15: one malformed message never kills a node. Each bad input is injected live (real
DDS) and the node must still answer the next good message; rejections are logged once per
cause, then throttled. The NaN position, wrong dimension and unknown role of a fleet state
are in test_planner.py / test_flow_field_server.py; here are the other findings."""

import math

import pytest
from geometry_msgs.msg import Point, Twist, TwistStamped
from pe_ros_interfaces.msg import AssignmentArray, FleetState
from pe_ros_interfaces.srv import QueryFlow, ResetScenario
from rclpy.parameter import Parameter

from pe_ros import scenario_file
from pe_ros.conversions import fleet_state_msg, stamp_from_seconds, stamp_nanos
from pe_ros.core.sim.fleet import Fleet
from pe_ros.nodes import common
from pe_ros.nodes.fleet_sim import FleetSim
from pe_ros.nodes.flow_field_server import MAX_QUERY_POINTS, FlowFieldServer
from pe_ros.nodes.planner import Planner

pytestmark = pytest.mark.ros

SCENARIO = """
name: malformed
domain: {lower: [-20, -20], upper: [20, 20]}
flow: {model: uniform, velocity: [0.2, 0.1]}
simulation: {dt: 0.05, t_max: 60.0, capture_radius: 0.2, real_time_factor: 0.0,
             lockstep: true, lockstep_timeout: 30.0, command_timeout: 5.0}
planner: {mode: relay}
vehicles:
  - {id: p1, role: pursuer, position: [0, 0], max_speed: 1.0}
  - {id: p2, role: pursuer, position: [0, 5], max_speed: 1.0}
  - {id: e1, role: evader, position: [6, 1], max_speed: 0.3, behaviour: stationary}
"""


@pytest.fixture
def scenario_path(tmp_path):  # type: ignore[no-untyped-def]
    path = tmp_path / "malformed.yaml"
    path.write_text(SCENARIO)
    return str(path)


def _publish_ghosts_then_good(pub, snap) -> FleetState:  # type: ignore[no-untyped-def]
    """Publish :func:`_ghost_states` from t = 1 s, then the scenario's own state at t = 9 s
    on the same publisher (so handled after them); returns that good state."""
    for msg in _ghost_states(snap, 1.0):
        pub.publish(msg)
    good = fleet_state_msg(snap)
    good.header.stamp = stamp_from_seconds(9.0)
    pub.publish(good)
    return good


def _ghost_states(snap, t0: float) -> list[FleetState]:
    """States that are not the scenario's fleet: an id that is no ROS name (``bad id!``:
    the flow server's publisher for it raised InvalidTopicNameException), 2000 unknown ids
    (they steered the planner and put ghost pairs into the summary), a known id with the
    wrong role, and a state that lacks a vehicle."""
    out = []
    bad_name = fleet_state_msg(snap)
    bad_name.vehicles[0].id = "bad id!"
    out.append(bad_name)
    ghosts = fleet_state_msg(snap)
    template = ghosts.vehicles[0]
    for k in range(2000):
        v = type(template)(id=f"ghost{k}", role=template.role, position=template.position,
                           max_speed=1.0)
        ghosts.vehicles.append(v)
    out.append(ghosts)
    swapped = fleet_state_msg(snap)
    swapped.vehicles[0].role = swapped.vehicles[2].role      # pursuer p1 claimed an evader
    out.append(swapped)
    short = fleet_state_msg(snap)
    short.vehicles.pop()
    out.append(short)
    for k, msg in enumerate(out):
        msg.header.stamp = stamp_from_seconds(t0 + k)
    return out


def test_planner_ignores_states_of_another_fleet(ros, scenario_path) -> None:
    """Bug caught: a state with unknown ids, an invalid id, a wrong role or a missing vehicle
    was planned (ghost pairs in /pe/assignments); each must get no answer, and the good state
    sent after them on the same publisher (so handled after them) must be answered."""
    planner = ros.add(Planner(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=scenario_path)]))
    snap = Fleet(scenario_file.load(scenario_path)).snapshot()
    node = ros.node("ghost_feeder")
    got: list[AssignmentArray] = []
    node.create_subscription(AssignmentArray, common.ASSIGNMENTS, got.append, common.RELIABLE)
    pub = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
    ros.wait_matched(pub, *ros.endpoints(planner, common.FLEET_STATE),
                     *ros.endpoints(node, common.ASSIGNMENTS),
                     *ros.endpoints(planner, common.ASSIGNMENTS))
    good = _publish_ghosts_then_good(pub, snap)
    ros.wait_for(lambda: got, what="the answer to the good state")
    assert [stamp_nanos(m.header.stamp) for m in got] == [stamp_nanos(good.header.stamp)]
    assert {a.pursuer_id for a in got[0].assignments} == {"p1", "p2"}


def test_flow_server_ignores_states_of_another_fleet(ros, scenario_path) -> None:
    """Bug caught: ``bad id!`` stopped the flow server (its /<id>/flow publisher raised), and
    every unknown id got a publisher of its own (2000 ids, 2000 publishers). The good state
    after them must still get the flow at e1, and no publisher for a ghost may exist."""
    server = ros.add(FlowFieldServer(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=scenario_path)]))
    snap = Fleet(scenario_file.load(scenario_path)).snapshot()
    node = ros.node("ghost_feeder")
    flows: list[TwistStamped] = []
    node.create_subscription(TwistStamped, common.flow_topic("e1"), flows.append,
                             common.SENSOR)
    pub = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
    ros.wait_matched(pub, *ros.endpoints(server, common.FLEET_STATE),
                     *ros.endpoints(node, common.flow_topic("e1")),
                     *ros.endpoints(server, common.flow_topic("e1")))
    good = _publish_ghosts_then_good(pub, snap)
    ros.wait_for(lambda: flows, what="the flow at the good state")
    assert [stamp_nanos(f.header.stamp) for f in flows] == [stamp_nanos(good.header.stamp)]
    assert set(server.vehicle_pubs) == {"p1", "p2", "e1"}


def test_oversized_flow_query_is_refused_and_the_next_is_answered(ros, scenario_path) -> None:
    """Bug caught: a query of 10^6 points kept the server busy for 29 s. One point over the
    cap is refused at once with a message naming the limit; a query at the cap and a small
    one after it are answered."""
    ros.add(FlowFieldServer(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=scenario_path)]))
    client = ros.node("query_client").create_client(QueryFlow, common.FLOW_QUERY)
    big = QueryFlow.Request(time=0.0, points=[Point()] * (MAX_QUERY_POINTS + 1))
    res = ros.call(client, big, timeout=30)
    assert res.status == QueryFlow.Response.STATUS_INVALID_INPUT
    assert f"{MAX_QUERY_POINTS}" in res.message and not res.velocities
    small = QueryFlow.Request(time=0.0, points=[Point(x=1.0, y=2.0)])
    res = ros.call(client, small)
    assert res.status == QueryFlow.Response.STATUS_OK
    assert [res.velocities[0].x, res.velocities[0].y] == pytest.approx([0.2, 0.1], abs=1e-12)


@pytest.mark.parametrize("yaml_text", [
    SCENARIO.replace("max_speed: 1.0}", "max_speed: " + "9" * 400 + "}", 1),
    SCENARIO.replace("name: malformed", "name: malformed\ndescription: "
                     + "[" * 5000 + "]" * 5000),
    SCENARIO.replace("velocity: [0.2, 0.1]", "velocity: ['1/0', 0.1]"),
], ids=["400_digit_int", "deep_nesting", "expression_1/0"])
def test_fleet_sim_reset_with_a_hostile_scenario_replies_and_keeps_running(
        ros, scenario_path, yaml_text) -> None:
    """Bug caught: only ScenarioError was caught, so ZeroDivisionError / OverflowError /
    RecursionError of the loader escaped ~/reset, the node stopped and the caller never got
    a reply. Each must be answered success=false with a message, and a good reset after it
    must be applied (its new vehicles appear at step 0). (``1/0`` in an expression is now
    refused by the loader itself; the case stays so that the reply is checked for it too.)"""
    ros.add(FleetSim(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=scenario_path), Parameter("lockstep", value="false"),
        Parameter("allow_reset", value=True)]))
    node = ros.node("reset_client")
    states: list[FleetState] = []
    node.create_subscription(FleetState, common.FLEET_STATE, states.append, common.RELIABLE)
    reset = node.create_client(ResetScenario, "/fleet_sim/reset")
    reply = ros.call(reset, ResetScenario.Request(scenario_yaml=yaml_text))
    assert not reply.success and reply.message
    other = SCENARIO.replace("id: p1", "id: q1")
    assert ros.call(reset, ResetScenario.Request(scenario_yaml=other)).success
    ros.wait_for(lambda: any(s.vehicles[0].id == "q1" for s in states), what="the new run")


def test_a_flood_of_nan_commands_is_logged_once_per_cause(ros, scenario_path, capfd) -> None:
    """Bug caught: every rejected command was logged (1814 WARN lines in 2 s at 20 kHz).
    500 NaN commands to p1 then a good one, on one publisher (so handled in order): in
    lockstep the good one completes the step's commands with p2's, and the state of step 1
    is the event up to which the log is counted. At most a handful of lines may name the
    rejection; the first must say why. A NaN to p2 (another cause) after the flood must still
    get its line: rclpy's per-call-site throttle would have swallowed it."""
    ros.add(FleetSim(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=scenario_path), Parameter("wait_for_subscribers", value=1),
        Parameter("pursuer_commanders", value=["flood_client"])]))
    node = ros.node("flood_client")
    states: list[FleetState] = []
    node.create_subscription(FleetState, common.FLEET_STATE, states.append, common.RELIABLE)
    p1 = node.create_publisher(Twist, common.cmd_vel_topic("p1"), common.RELIABLE)
    p2 = node.create_publisher(Twist, common.cmd_vel_topic("p2"), common.RELIABLE)
    sim = ros.nodes[0]
    ros.wait_matched(p1, p2, *ros.endpoints(sim, common.cmd_vel_topic("p1")),
                     *ros.endpoints(sim, common.cmd_vel_topic("p2")))
    ros.wait_for(lambda: states, what="state 0")
    bad = Twist()
    bad.linear.x = math.nan
    for _ in range(500):
        p1.publish(bad)
    p1.publish(Twist())
    p2.publish(bad)          # another cause: logged at once although p1's are being held
    p2.publish(Twist())
    ros.wait_for(lambda: any(s.step >= 1 for s in states), what="step 1")
    lines = [ln for ln in capfd.readouterr().err.splitlines() if "rejected command" in ln]
    p1_lines = [ln for ln in lines if "for p1" in ln]
    assert 1 <= len(p1_lines) <= 3, lines
    assert "is not finite" in p1_lines[0]
    assert len([ln for ln in lines if "for p2" in ln]) == 1, lines


def test_reset_replies_whatever_the_load_raises(ros, scenario_path) -> None:
    """Bug caught: ``serve_reset`` caught only ScenarioError / OSError / UnicodeError, so any
    other exception of a node's load stopped the node without a reply. This does not rely on
    what the loader raises today (it is being hardened): the node's own load raises a
    RuntimeError, the reply must say so, and the service must answer the next request."""
    from rclpy.node import Node

    calls: list[str] = []

    def load(scenario):  # type: ignore[no-untyped-def]
        calls.append(scenario.name)
        if len(calls) == 1:
            raise RuntimeError("the load broke")
        return f"loaded {scenario.name}"

    server = ros.add(Node("reset_server", context=ros.context, parameter_overrides=[
        Parameter("allow_reset", value=True)]))
    server.scenario = scenario_file.load(scenario_path)
    common.serve_reset(server, load)
    reset = ros.node("reset_client").create_client(ResetScenario, "/reset_server/reset")
    reply = ros.call(reset, ResetScenario.Request(scenario=scenario_path))
    assert not reply.success and "RuntimeError: the load broke" in reply.message
    reply = ros.call(reset, ResetScenario.Request(scenario=scenario_path))
    assert reply.success and reply.message == "loaded malformed"


def test_flow_server_survives_a_clock_past_its_gridded_record(ros, tmp_path) -> None:
    """Bug caught: with ``time_outside: error`` a /clock past the wind file's last time made
    sampling the grid raise inside the /clock callback, and the server stopped. The clocks
    beyond the record must be refused (no grid stamped there); a later clock inside it,
    on the same publisher, must still get its grid."""
    from pe_ros_interfaces.msg import FlowGrid
    from rosgraph_msgs.msg import Clock

    from pe_ros.resources import bundled_scenarios

    wind = bundled_scenarios()["chapter5_wind"]
    text = wind.read_text().replace("time_outside: periodic", "time_outside: error").replace(
        "../flows/synthetic_wind.nc", str((wind.parent / "../flows/synthetic_wind.nc").resolve()))
    path = tmp_path / "wind_error.yaml"
    path.write_text(text.replace("shape: [17, 17, 17]", "shape: [5, 5, 5]"))
    server = ros.add(FlowFieldServer(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=str(path))]))
    node = ros.node("clock_feeder")
    grids: list[FlowGrid] = []
    node.create_subscription(FlowGrid, common.FLOW_GRID, grids.append, common.LATCHED)
    clock = node.create_publisher(Clock, common.CLOCK, common.SENSOR)
    ros.wait_matched(clock, *ros.endpoints(server, common.CLOCK))
    ros.wait_for(lambda: grids, what="the grid at t = 0")
    clock.publish(Clock(clock=stamp_from_seconds(1e6)))
    clock.publish(Clock(clock=stamp_from_seconds(1e6 + 1)))
    clock.publish(Clock(clock=stamp_from_seconds(2.0)))
    ros.wait_for(lambda: any(stamp_nanos(g.header.stamp) == stamp_nanos(
        stamp_from_seconds(2.0)) for g in grids), what="the grid at t = 2")
    assert all(stamp_nanos(g.header.stamp) < stamp_nanos(stamp_from_seconds(10.0))
               for g in grids)


_FRAGILE = """
import sys
from rclpy.node import Node
from std_msgs.msg import String
from pe_ros.nodes import common

class Fragile(Node):
    def __init__(self):
        super().__init__("fragile")
        self.pub = self.create_publisher(String, "/fragile/out", 10)
        self.create_subscription(String, "/fragile/in", self.on_msg, 10)

    def on_msg(self, msg):
        if msg.data == "bad":
            raise RuntimeError("boom")
        self.pub.publish(String(data="ok " + msg.data))

sys.exit(common.run_node(Fragile, []))
"""


@pytest.mark.slow      # ~7 s: a fresh interpreter importing the nodes' modules, under load
def test_run_node_survives_a_callback_that_raises(ros, tmp_path) -> None:
    """Bug caught: any exception a check missed ended the node's process (and under
    ``pe-ros launch`` the run). A node run by ``common.run_node`` in its own process whose
    callback raises on "bad" must answer the "good" sent after it, and log the traceback.
    The node's two executor threads may answer "good" before the failed "bad" callback's
    exception reaches the spin loop that logs it, so the test waits for the log line too
    (its stderr read as it comes) before it stops the node."""
    import subprocess
    import sys
    import threading
    import time

    from std_msgs.msg import String

    proc = subprocess.Popen([sys.executable, "-c", _FRAGILE], stderr=subprocess.PIPE,
                            text=True)
    lines: list[str] = []
    pipe = proc.stderr
    assert pipe is not None
    reader = threading.Thread(target=lambda: lines.extend(iter(pipe.readline, "")),
                              daemon=True)
    reader.start()
    try:
        node = ros.node("fragile_client")
        got: list[str] = []
        node.create_subscription(String, "/fragile/out", lambda m: got.append(m.data), 10)
        pub = node.create_publisher(String, "/fragile/in", 10)
        end = time.monotonic() + 30
        while "ok hello" not in got:        # the link, proven both ways
            assert time.monotonic() < end and proc.poll() is None, "no answer to hello"
            pub.publish(String(data="hello"))     # again until the subprocess has matched
            time.sleep(0.2)
        pub.publish(String(data="bad"))
        pub.publish(String(data="good"))
        ros.wait_for(lambda: "ok good" in got or proc.poll() is not None, what="ok good")
        assert proc.poll() is None and "ok good" in got
        ros.wait_for(lambda: "RuntimeError: boom" in "".join(lines) or proc.poll() is not None,
                     what="the callback's traceback on stderr")
        assert proc.poll() is None       # still running after logging it
    finally:
        proc.kill()          # the traceback is written; SIGTERM costs a 2 s flush
        proc.wait(timeout=20)
        reader.join(timeout=20)
        pipe.close()
    err = "".join(lines)
    assert "a callback failed, the node keeps running" in err and "RuntimeError: boom" in err


def test_rejections_limit_per_cause_and_count_what_they_held(ros, capfd) -> None:
    """Bug caught by the rules themselves: a limiter that kept one timer for all causes
    would hide b's first line behind a's flood; one that never reported the held lines
    would hide the size of a flood; one keyed on free text would grow with the input.
    The clock is a list the test advances (no waiting)."""
    now = [0.0]
    log = common.Rejections(ros.node("limited"), period=5.0, max_causes=2,
                            clock=lambda: now[0])
    assert [log("a", f"a{k}") for k in range(4)] == [True, False, False, False]
    assert log("b", "b0")                   # another cause: at once
    now[0] = 5.0
    assert log("a", "a4") and not log("a", "a5")
    assert log("c", "c0") and not log("d", "d0")     # over max_causes: one shared entry
    lines = [ln for ln in capfd.readouterr().err.splitlines() if "[limited]" in ln]
    assert [ln.split("]: ", 1)[1] for ln in lines] == [
        "a0", "b0", "a4 (3 more of this kind not logged)", "c0"]


def _in_bursts(ros, send, n: int, size: int = 10) -> list:  # type: ignore[no-untyped-def,type-arg]
    """``n`` calls of ``send()`` (each returns a future), ``size`` at a time, each burst
    waited for: a service's request queue keeps the last 10 (QoS depth), so a larger burst
    loses requests in DDS before any node sees them."""
    done: list = []  # type: ignore[type-arg]
    for _ in range(n // size):
        burst = [send() for _ in range(size)]
        ros.wait_for(lambda b=burst: all(f.done() for f in b), what="a burst of replies")
        done += burst
    return done


def test_floods_of_bad_planner_requests_are_logged_once_per_cause(ros, scenario_path,
                                                                   capfd) -> None:
    """Bug caught: ``~/assess_encounter`` and ``~/solve_capture_game`` logged every refusal
    (a 20 kHz flood of bad requests: one WARN line each). 500 assessments before any fleet
    state and 50 goals for an unknown evader, every one answered with its error, must give at
    most a handful of lines per cause; the first of a cause says why, and an assessment of an
    unknown pair after the flood (another cause) still gets its line at once."""
    from pe_ros_interfaces.action import SolveCaptureGame
    from pe_ros_interfaces.srv import AssessEncounter
    from rclpy.action import ActionClient

    planner = ros.add(Planner(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=scenario_path)]))
    node = ros.node("flood_client")
    assess = node.create_client(AssessEncounter, "/planner/assess_encounter")
    ros.wait_for(assess.service_is_ready, what="assess_encounter")
    req = AssessEncounter.Request(pursuer_id="p1", evader_id="e1")
    replies = _in_bursts(ros, lambda: assess.call_async(req), 500)
    assert all(not f.result().success and "no fleet state" in f.result().message
               for f in replies)

    snap = Fleet(scenario_file.load(scenario_path)).snapshot()
    pub = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
    ros.wait_matched(pub, *ros.endpoints(planner, common.FLEET_STATE))
    pub.publish(fleet_state_msg(snap))
    ros.wait_for(lambda: planner.last_snapshot is not None, what="a planned state")
    solve = ActionClient(node, SolveCaptureGame, "/planner/solve_capture_game")
    assert solve.wait_for_server(timeout_sec=10)
    goal = SolveCaptureGame.Goal(evader_id="nobody")
    goals = _in_bursts(ros, lambda: solve.send_goal_async(goal), 50)
    results = []
    for g in goals:
        results.append(g.result().get_result_async())
        if len(results) % 10 == 0:
            ros.wait_for(lambda r=results[-10:]: all(f.done() for f in r), what="results")
    assert all(not r.result().result.success and "nobody" in r.result().result.message
               for r in results)
    reply = ros.call(assess, AssessEncounter.Request(pursuer_id="p1", evader_id="ghost"))
    assert not reply.success and "ghost" in reply.message
    lines = capfd.readouterr().err.splitlines()
    no_state = [ln for ln in lines if "assess_encounter rejected: no fleet state" in ln]
    goal_lines = [ln for ln in lines if "solve_capture_game rejected" in ln]
    unknown = [ln for ln in lines if "assess_encounter rejected: unknown vehicle" in ln]
    assert 1 <= len(no_state) <= 3, no_state
    assert 1 <= len(goal_lines) <= 3 and "nobody" in goal_lines[0], goal_lines
    assert len(unknown) == 1 and "ghost" in unknown[0], unknown
