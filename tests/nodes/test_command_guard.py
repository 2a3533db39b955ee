"""Issue 15, "anyone on the domain can take over a run": fleet_sim takes a vehicle's cmd_vel
only from the node the run assigned (pe_ros/nodes/command_guard.py), and ``~/reset`` is off
unless ``allow_reset`` is set at start. Live over real DDS; the stranger is a node of its own
with its own publishers."""

import json
import threading
import time
from pathlib import Path

import pytest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from pe_ros_interfaces.msg import FleetCommand, FleetState, RunStatus
from pe_ros_interfaces.srv import ResetScenario
from rclpy.parameter import Parameter

from pe_ros import scenario_file
from pe_ros.core.planners import planner_for
from pe_ros.core.sim.closed_loop import simulate
from pe_ros.launch import LaunchOptions, launched_nodes
from pe_ros.nodes import common
from pe_ros.nodes.command_guard import StallWatch, assigned_commanders
from pe_ros.nodes.fleet_sim import FleetSim
from pe_ros.nodes.planner import Planner
from pe_ros.nodes.run_monitor import RunMonitor
from pe_ros.resources import bundled_scenarios

pytestmark = pytest.mark.ros

# lockstep as fast as the answers come, and a lockstep timeout far longer than the run: every
# step is taken on fresh commands, never on a timeout
SCENARIO = """
name: guarded
domain: {lower: [-20, -20], upper: [20, 20]}
flow: {model: uniform, velocity: [0.2, 0.1]}
simulation: {dt: 0.05, t_max: 15.0, capture_radius: 0.2, real_time_factor: 0.0,
             lockstep: true, lockstep_timeout: 30.0, command_timeout: 5.0}
planner: {mode: relay}
vehicles:
  - {id: p1, role: pursuer, position: [0, 0], max_speed: 1.0}
  - {id: p2, role: pursuer, position: [0, 5], max_speed: 1.0}
  - {id: e1, role: evader, position: [3, 1], max_speed: 0.3, behaviour: stationary}
"""


class Flood:
    """A stranger node publishing ``u`` on the given cmd_vel topics from its own thread, one
    message per topic every ``period`` wall seconds, until stopped. (Not a flood that
    saturates fleet_sim: that denial of service is outside what a guard without security
    can stop, docs/threat_model.md; this is the issue's stranger sending valid commands.)"""

    def __init__(self, ros, topics: list[str], u: tuple[float, float],  # type: ignore[no-untyped-def]
                 period: float = 0.01, fleet_ids: tuple[str, ...] = ()) -> None:
        self.period = period
        self.node = ros.node("stranger")
        self.msg: Twist | FleetCommand
        if fleet_ids:     # one FleetCommand for these vehicles on /pe/fleet/command instead
            self.pubs = [self.node.create_publisher(FleetCommand, common.FLEET_COMMAND,
                                                    common.RELIABLE)]
            self.msg = FleetCommand(dimension=2, ids=list(fleet_ids),
                                    velocities=[float(c) for _ in fleet_ids for c in u])
        else:
            self.pubs = [self.node.create_publisher(Twist, t, common.RELIABLE) for t in topics]
            self.msg = Twist()
            self.msg.linear.x, self.msg.linear.y = u
        self.sent = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            for pub in self.pubs:
                pub.publish(self.msg)
                self.sent += 1
            time.sleep(self.period)

    def __enter__(self) -> "Flood":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:  # type: ignore[no-untyped-def]
        self._stop.set()
        self._thread.join(timeout=5)


@pytest.mark.parametrize("path", ["cmd_vel", "fleet_command"])
def test_a_strangers_zero_commands_no_longer_change_the_result(ros, tmp_path, path) -> None:
    """The issue's finding: valid zero commands from another node to every pursuer gave 0
    captures and status time_limit. At twice real time a step is 25 ms of wall time and the
    stranger sends a zero to each pursuer every 10 ms, so with the old fleet_sim the command
    in force at every step was the stranger's (the planner answers each state at once).
    With the stranger on from before step 0 to the end, the live run must end all_captured
    with the offline closed loop's capture (same pursuer, within one step) in summary.json,
    and the stranger's commands must have reached fleet_sim and been counted as ignored (so
    they were really there). ``fleet_command``: the stranger sends the zeros as one
    FleetCommand for both pursuers (the planner's own path): catches a fleet-wide command
    path that bypasses the guard."""
    fleet_ids = ("p1", "p2") if path == "fleet_command" else ()
    path = tmp_path / "guarded.yaml"
    path.write_text(SCENARIO.replace("real_time_factor: 0.0", "real_time_factor: 2.0"))
    sc = scenario_file.load(str(path))
    ref = simulate(sc, planner=planner_for(sc))
    assert [c.evader_id for c in ref.captures] == ["e1"]
    monitor = ros.add(RunMonitor(context=ros.context, parameter_overrides=[
        Parameter("output_dir", value=str(tmp_path / "run")),
        Parameter("scenario", value="guarded")]))
    ros.add(Planner(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=str(path))]))
    # step 0 waits for the "starter" listener, which subscribes only once the stranger's
    # publishers have matched fleet_sim's subscriptions: the flood is on from state 0
    sim = ros.add(FleetSim(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=str(path)), Parameter("wait_for_subscribers", value=3),
        Parameter("wait_for_nodes", value=["planner", "run_monitor", "starter"])]))
    with Flood(ros, [common.cmd_vel_topic("p1"), common.cmd_vel_topic("p2")],
               (0.0, 0.0), fleet_ids=fleet_ids) as flood:
        topics = ([common.FLEET_COMMAND] if fleet_ids
                  else [common.cmd_vel_topic("p1"), common.cmd_vel_topic("p2")])
        ros.wait_matched(*flood.pubs, *(e for t in topics for e in ros.endpoints(sim, t)))
        ros.node("starter").create_subscription(FleetState, common.FLEET_STATE,
                                                lambda m: None, common.RELIABLE)
        ros.wait_for(lambda: monitor.written, timeout=60, what="summary.json")
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["status"] == "all_captured", summary
    (live,) = summary["captures"]
    assert live["pursuer"] == ref.captures[0].pursuer_id
    assert abs(live["time"] - ref.captures[0].time) <= sc.simulation.dt + 1e-9
    assert sim.guard.ignored.get("/stranger", 0) > 0, sim.guard.ignored


def test_an_external_evader_obeys_only_its_named_commander(ros, tmp_path) -> None:
    """``evader_commanders`` names the node steering an external evader; a stranger's flood
    to the same topic must not move it. The flood is counted as ignored before the driver
    sends its one command (the positive event up to which "x never changed" is checked): with
    the old fleet_sim the flood overwrote the driver's command and the evader ran along -x."""
    path = tmp_path / "evader.yaml"
    path.write_text("""
name: driven_evader
domain: {lower: [-20, -20], upper: [20, 20]}
flow: {model: uniform, velocity: [0.0, 0.0]}
simulation: {dt: 0.05, t_max: 60.0, capture_radius: 0.2, real_time_factor: 0.0,
             lockstep: false, command_timeout: 5.0}
vehicles:
  - {id: p1, role: pursuer, position: [-10, -10], max_speed: 1.0}
  - {id: e1, role: evader, position: [3, 0], max_speed: 0.5, behaviour: {type: external}}
""")
    sim = ros.add(FleetSim(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=str(path)), Parameter("real_time_factor", value=2.0),
        Parameter("evader_commanders", value=["evader_driver"])]))
    odom: list[Odometry] = []
    driver = ros.node("evader_driver")
    driver.create_subscription(Odometry, common.odom_topic("e1"), odom.append, common.SENSOR)
    driver.create_subscription(FleetState, common.FLEET_STATE, lambda m: None, common.RELIABLE)
    cmd = driver.create_publisher(Twist, common.cmd_vel_topic("e1"), common.RELIABLE)
    ros.wait_matched(cmd, *ros.endpoints(sim, common.cmd_vel_topic("e1")))
    ros.wait_for(lambda: odom, what="e1's odometry")
    with Flood(ros, [common.cmd_vel_topic("e1")], (-0.5, 0.0)):
        ros.wait_for(lambda: sim.guard.ignored.get("/stranger", 0) > 10,
                     what="the stranger's commands ignored")
        go = Twist()
        go.linear.y = 0.5
        cmd.publish(go)
        ros.wait_for(lambda: odom[-1].pose.pose.position.y > 0.5, what="e1 driven along +y")
    assert all(o.pose.pose.position.x == 3.0 for o in odom)


def test_reset_is_refused_unless_enabled_at_start(ros, tmp_path) -> None:
    """Bug caught: ~/reset was served to anyone on the domain (another valid scenario was
    accepted and the summary came out wrong). Off by default: the reply says how to enable
    it, the run goes on (its steps keep counting from the same run, checked up to a later
    state), and turning ``allow_reset`` on live (``ros2 param set`` is a service too) is
    refused, so the next reset is still refused."""
    from rcl_interfaces.srv import SetParameters

    path = tmp_path / "guarded.yaml"
    path.write_text(SCENARIO.replace("lockstep: true", "lockstep: false"))
    ros.add(FleetSim(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=str(path)), Parameter("real_time_factor", value=2.0)]))
    node = ros.node("reset_client")
    states: list[FleetState] = []
    node.create_subscription(FleetState, common.FLEET_STATE, states.append, common.RELIABLE)
    reset = node.create_client(ResetScenario, "/fleet_sim/reset")
    other = SCENARIO.replace("id: p1", "id: q1")
    reply = ros.call(reset, ResetScenario.Request(scenario_yaml=other))
    assert not reply.success and "allow_reset:=true" in reply.message, reply.message
    setp = node.create_client(SetParameters, "/fleet_sim/set_parameters")
    (res,) = ros.call(setp, SetParameters.Request(parameters=[
        Parameter("allow_reset", value=True).to_parameter_msg()])).results
    assert not res.successful and "read-only" in res.reason
    assert not ros.call(reset, ResetScenario.Request(scenario_yaml=other)).success
    n = len(states)
    ros.wait_for(lambda: len(states) > n + 3, what="states after the refused resets")
    assert all(s.vehicles[0].id == "p1" for s in states)
    steps = [s.step for s in states]
    assert steps == list(range(steps[0], steps[0] + len(steps)))     # no restart


def test_every_assigned_commander_is_a_node_the_launch_starts() -> None:
    """Bug caught: a mapping naming a node ``pe-ros launch`` does not start (the run would
    wait for it, or refuse the commands of the node that does steer), or still naming the
    planner where the scenario says ``planner.commands: false`` (the GT-DDP scenario's
    pursuers and optimal evaders are the controller's). Checked on every bundled scenario."""
    opts = LaunchOptions(output_dir=Path("."))
    for name, path in sorted(bundled_scenarios().items()):
        sc = scenario_file.load(str(path))
        started = set(launched_nodes(sc, opts))
        got = assigned_commanders(sc)
        assert set(got) == {v.id for v in sc.vehicles
                            if v.role == "pursuer" or v.behaviour.kind == "external"}, name
        for vid, names in got.items():
            assert set(names) <= started, (name, vid, names)
        for v in sc.pursuers:
            assert got[v.id], (name, v.id)      # every pursuer has a commander
            assert ("planner" in got[v.id]) == sc.planner.commands, name
    gt = assigned_commanders(scenario_file.load("gtddp_pursuit"))
    assert set(gt.values()) == {("gtddp_controller",)}
    assert assigned_commanders(scenario_file.load("chapter4_flow106"))["e1"] == ()
    over = assigned_commanders(scenario_file.load("demo"), pursuers=["ns/mine"])
    assert over["p1"] == ("ns/mine",)


def test_stall_is_measured_from_the_first_unanswered_state() -> None:
    """Bug caught: silence measured from a vehicle's last command would call a slow but
    answering run stalled (a state every 100 s at a low real-time factor, answered at once);
    a watch that reset on any vehicle's answer would miss one silent vehicle among answering
    ones. Wall times are passed in (no waiting)."""
    w = StallWatch(10.0, ["p1", "p2"])
    w.published(0.0)
    w.command("p1")
    w.command("p2")
    w.published(100.0)                       # the next state, 100 s later
    assert w.silent(100.0) == ()
    w.command("p1")
    w.command("p2")
    w.published(101.0)
    w.command("p1")                          # p2 goes silent from t = 101
    w.published(102.0)
    w.command("p1")
    assert w.silent(110.9) == ()
    assert w.silent(111.0) == ("p2",)
    assert StallWatch(0.0, ["p1"]).silent(1e9) == ()      # 0 = never


def test_run_monitor_takes_the_run_status_only_from_fleet_sim(ros, tmp_path) -> None:
    """Bug caught: run_monitor took /pe/run/status and /pe/captures from anyone, so a
    stranger's ``finished`` status wrote the summary (and stopped ``pe-ros launch``) with its
    reason and captures. Here the run's publisher is the test's ``sim_stand_in`` node
    (``run_publishers``); the stranger's capture and finished status must be counted as
    ignored (the positive event waited for) before the stand-in's status is sent, and the
    summary must hold the stand-in's reason, no capture, and the stranger's two messages."""
    from pe_ros_interfaces.msg import CaptureEvent

    from pe_ros.conversions import run_status_msg

    monitor = ros.add(RunMonitor(context=ros.context, parameter_overrides=[
        Parameter("output_dir", value=str(tmp_path / "run")),
        Parameter("run_publishers", value=["sim_stand_in"])]))
    stranger = ros.node("stranger")
    fake_status = stranger.create_publisher(RunStatus, common.RUN_STATUS, common.LATCHED)
    fake_capture = stranger.create_publisher(CaptureEvent, common.CAPTURES, common.LATCHED_LOG)
    fake_capture.publish(CaptureEvent(pursuer_id="p1", evader_id="e1"))
    fake_status.publish(run_status_msg(1.0, True, "all_captured", 0, 20))
    ros.wait_for(lambda: monitor.guard.ignored.get("/stranger", 0) == 2,
                 what="the stranger's two messages ignored")
    real = ros.node("sim_stand_in").create_publisher(RunStatus, common.RUN_STATUS,
                                                     common.LATCHED)
    real.publish(run_status_msg(30.0, True, "time_limit", 1, 600))
    ros.wait_for(lambda: monitor.written, what="summary.json")
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["status"] == "time_limit" and summary["steps"] == 600
    assert summary["captures"] == [] and summary["ignored_messages"] == {"stranger": 2}
