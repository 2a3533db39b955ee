"""rerun_bridge started for real: messages in, an .rrd out, read back with the Rerun SDK."""

from dataclasses import replace

import numpy as np
import pytest
from pe_ros_interfaces.msg import (
    AssignmentArray,
    CaptureEvent,
    Encounter,
    EncounterArray,
    FleetState,
    FlowGrid,
    ReachabilityPlan,
)
from rclpy.parameter import Parameter

from pe_ros import conversions as cv
from pe_ros import scenario_file, topics
from pe_ros.core.capture_game.front_snapshots import front_snapshots
from pe_ros.core.capture_game.problem import problem_from_arrays
from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_grid import sample_on_grid
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.level_set import LevelSetSettings
from pe_ros.core.relay.relay_pursuit import relay_assignment
from pe_ros.core.sim.closed_loop import simulate
from pe_ros.core.sim.fleet import Fleet
from pe_ros.nodes import common
from pe_ros.nodes.rerun_bridge import RerunBridge
from pe_ros.viz.message_sink import MessageSink
from pe_ros.viz.rerun_logger import RerunLogger
from pe_ros.viz.rerun_sinks import SinkSettings, open_recording
from pe_ros.viz.rrd_reader import read_rrd

pytestmark = pytest.mark.ros
PLAN_ENTITIES = ("/world/fronts/P1", "/world/fronts/E", "/world/usable_set",
                 "/world/predicted_paths/P1", "/world/capture_point")


@pytest.fixture(scope="module")
def game():  # type: ignore[no-untyped-def]
    """A small one-on-one capture game in still water (chapter 4) and its 4 snapshots."""
    prob = problem_from_arrays(UniformFlow([0.0, 0.0]), Box((0.0, 0.0), (14.0, 14.0)),
                               [(4.0, 7.0)], 2.0, (7.0, 7.0), 1.0, horizon=5.0)
    res = solve_capture_game(prob, LevelSetSettings.fast(grid_shape=61))
    assert res.captured
    return res, front_snapshots(res, count=4)


def test_reachability_plan_message_round_trips(game) -> None:
    res, snaps = game
    msg = cv.reachability_plan_msg(res, "E", 0.5, snaps)
    assert len(msg.front_ids) == len(msg.front_times) == len(msg.front_segments) == 8
    assert list(msg.usable_times) == [s.time for s in snaps]
    back, paths = cv.reachability_plan_arrays(msg)
    assert [s.time for s in back] == [s.time for s in snaps]
    for a, b in zip(snaps, back):
        assert list(b.fronts) == list(a.fronts)
        for pid in a.fronts:
            np.testing.assert_array_equal(b.fronts[pid], a.fronts[pid])
        np.testing.assert_array_equal(b.usable, a.usable)
    assert back[-1].usable.shape == (0, 2, 2) and len(back[0].usable) > 0
    assert set(paths) == set(res.paths)
    for pid, path in res.paths.items():
        np.testing.assert_array_equal(paths[pid], path.positions)
    assert cv.seconds_from_stamp(msg.header.stamp) == 0.5
    assert msg.capture_time == res.capture_time and msg.status == "captured"


def test_a_new_plan_clears_the_entities_the_old_one_had(game, tmp_path) -> None:
    res, snaps = game
    rrd = tmp_path / "plans.rrd"
    rec, _ = open_recording("pe_ros_test", "plans", SinkSettings(rrd_path=str(rrd)))
    sink = MessageSink(RerunLogger(rec))
    sink.handle(topics.REACHABILITY_PLAN, cv.reachability_plan_msg(res, "E", 0.0, snaps))
    # a replan whose evader path is no longer unique (eq. 103): its old path must go
    assert "E" in res.paths
    later = replace(res, paths={"P1": res.paths["P1"]})
    sink.handle(topics.REACHABILITY_PLAN, cv.reachability_plan_msg(later, "E", 0.5, snaps))
    rec.flush()
    rec.disconnect()
    contents = read_rrd(rrd)
    for entity in PLAN_ENTITIES:
        assert contents.rows[entity] == 2, entity
        assert "rerun.archetypes.Clear" not in contents.archetypes[entity], entity
    assert "rerun.archetypes.LineStrips2D" in contents.archetypes["/world/usable_set"]
    assert "rerun.archetypes.Clear" in contents.archetypes["/world/predicted_paths/E"]


def test_bridge_writes_expected_entities(ros, tmp_path, game) -> None:
    rrd = tmp_path / "bridge.rrd"
    bridge = ros.add(RerunBridge(context=ros.context,
                                 parameter_overrides=[Parameter("rrd_path", value=str(rrd))]))
    sc = scenario_file.load("chapter2_one_target")
    flow = sc.flow
    node = ros.node("bridge_feeder")
    pubs = {
        "state": node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE),
        "assign": node.create_publisher(AssignmentArray, common.ASSIGNMENTS, common.LATCHED_LOG),
        "cap": node.create_publisher(CaptureEvent, common.CAPTURES, common.LATCHED_LOG),
        "grid": node.create_publisher(FlowGrid, common.FLOW_GRID, common.LATCHED),
        "enc": node.create_publisher(EncounterArray, common.ENCOUNTERS, common.RELIABLE),
        "plan": node.create_publisher(ReachabilityPlan, common.REACHABILITY_PLAN,
                                      common.LATCHED),
    }
    # the bridge takes fleet states only once it has the (latched) flow grid
    origin, spacing, values = sample_on_grid(flow, sc.domain, (11, 11), 0.0)
    pubs["grid"].publish(cv.flow_grid_msg(0.0, flow.name, origin, spacing, values, 0.5))
    fed = {p.topic_name for p in pubs.values()}
    # matched from both ends: a volatile reader that matches a writer after the writer
    # matched it skips what was sent meanwhile (seen: the one encounter message lost)
    ros.wait_for(lambda: all(p.get_subscription_count() for p in pubs.values())
                 and bridge.state_sub is not None
                 and all(s.get_publisher_count() > 0 for s in bridge.subscriptions
                         if s.topic_name in fed),
                 what="bridge subscriptions")
    fleet = Fleet(sc)
    n_steps = 20
    for k in range(n_steps):
        snap = fleet.snapshot()
        decision = relay_assignment(snap, flow)
        stamp = cv.stamp_from_seconds(snap.time)
        pubs["state"].publish(cv.fleet_state_msg(snap))
        # the distance metric is drawn from the positions the bridge holds when an
        # assignment arrives: the state first (topics are taken in no fixed order; a run
        # that took all assignments before any state logged no distance)
        ros.wait_for(lambda k=k: bridge.logger.trail_points.get("e1", 0) > k,
                     what=f"state {k}")
        pubs["assign"].publish(cv.assignment_array_msg(decision, stamp, "relay"))
        for pid, u in decision.controls.items():
            fleet.set_command(pid, u)
        fleet.step()
    # an encounter is drawn at its evader's last position: only once the states are in
    # (the bridge takes its topics in no fixed order)
    ros.wait_for(lambda: bridge.logger.trail_points["e1"] >= n_steps, what="all states")
    enc = EncounterArray(encounters=[Encounter(pursuer_id="p4", evader_id="e1", capture=True,
                                               capture_time=3.0, heading=0.0)])
    enc.header.stamp = cv.stamp_from_seconds(fleet.time)
    pubs["enc"].publish(enc)
    result = simulate(sc)
    pubs["cap"].publish(cv.capture_msg(result.captures[0]))
    res, snaps = game
    pubs["plan"].publish(cv.reachability_plan_msg(res, "E", fleet.time, snaps))
    ros.wait_for(lambda: bridge.logger.capture_points and bridge.logger.zones
                 and bridge.logger.plan_entities, what="bridge to log everything")
    ros.remove(bridge, close=True)

    contents = read_rrd(rrd)
    for entity in ("/world/pursuers", "/world/evaders", "/world/flow", "/world/assignments",
                   "/world/captures", "/world/trails", "/events",
                   "/metrics/distance/e1", "/metrics/predicted_capture_time/e1",
                   "/world/encounters", "/metrics/linear_game_capture_time/e1",
                   *PLAN_ENTITIES):
        assert entity in contents.entity_paths, entity
    assert contents.rows["/world/pursuers"] == n_steps
    assert "sim_time" in contents.timelines
    assert "rerun.archetypes.Arrows2D" in contents.archetypes["/world/flow"]
    assert "rerun.archetypes.LineStrips2D" in contents.archetypes["/world/usable_set"]
    assert contents.blueprints == 1


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_served_web_viewer_binds_the_configured_address_and_stops(ros, tmp_path) -> None:
    import urllib.request

    web, grpc = _free_port(), _free_port()
    bridge = ros.add(RerunBridge(context=ros.context, parameter_overrides=[
        Parameter("rrd_path", value=str(tmp_path / "served.rrd")),
        Parameter("serve", value=True), Parameter("bind_address", value="127.0.0.1"),
        Parameter("web_port", value=web), Parameter("grpc_port", value=grpc)]))
    ros.wait_for(lambda: _http_ok(f"http://127.0.0.1:{web}/"), what="web viewer")
    server = bridge.server
    assert server is not None
    ros.remove(bridge, close=True)
    assert server.poll() is not None
    try:
        urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=1)
        raise AssertionError("viewer still serving after close()")
    except OSError:
        pass


def _http_ok(url: str) -> bool:
    import urllib.request

    try:
        return urllib.request.urlopen(url, timeout=1).status == 200
    except OSError:
        return False


def test_guards_and_redundant_pursuers_are_labelled_and_logged(tmp_path) -> None:
    """Chapter 4 roles from /pe/assignments: events on change, labels on the pursuers."""
    import rerun as rr

    from pe_ros.core.sim.decision import Assignment, Decision, Role
    from pe_ros.viz.message_sink import MessageSink
    from pe_ros.viz.rerun_logger import RerunLogger
    from pe_ros.viz.rrd_reader import read_column

    sc = scenario_file.load("chapter4_rankine_three")
    fleet = Fleet(sc)
    rec = rr.RecordingStream("roles_test")
    rec.save(str(tmp_path / "roles.rrd"))
    sink = MessageSink(RerunLogger(rec))
    nan3 = (float("nan"),) * 2

    def assign(t, roles):  # type: ignore[no-untyped-def]
        dec = Decision(t, tuple(Assignment(p, "E", Role(r), 1.0, nan3)
                                for p, r in roles.items()), {}, ("E",))
        sink.handle(topics.ASSIGNMENTS, cv.assignment_array_msg(
            dec, cv.stamp_from_seconds(t), "reachability"))

    ids = [v.id for v in sc.pursuers]
    assign(0.0, dict(zip(ids, ["active", "guard", "redundant"])))
    sink.handle(topics.FLEET_STATE, cv.fleet_state_msg(fleet.snapshot()))
    assign(0.5, dict(zip(ids, ["active", "active", "redundant"])))
    rec.flush()
    rec.disconnect()
    texts = [t for row in read_column(tmp_path / "roles.rrd", "/events", "TextLog:text")
             for t in row if t.endswith("(ch. 4)")]
    assert texts == [f"t=0.00s: {ids[1]} is guard (ch. 4)",
                     f"t=0.00s: {ids[2]} is redundant (ch. 4)",
                     f"t=0.50s: {ids[1]} is no longer guard (ch. 4)"]
    (labels,) = read_column(tmp_path / "roles.rrd", "/world/pursuers", "Points2D:labels")
    assert labels == [ids[0], f"{ids[1]} (guard)", f"{ids[2]} (redundant)"]


def test_bridge_takes_fleet_states_only_after_the_flow_grid(ros, tmp_path) -> None:
    """So that fleet_sim (which waits for its subscribers) cannot run a short scenario to
    its end before the bridge has matched the flow server: the grid would be missing.

    No sleep: the bridge's own wait timer is counted, and "no fleet-state subscription" is
    checked after it has run 10 times with the grid topic matched - each run was a chance
    for a bridge that subscribes without the grid (the bug) to do so."""
    bridge = ros.add(RerunBridge(context=ros.context, parameter_overrides=[
        Parameter("rrd_path", value=str(tmp_path / "wait.rrd")),
        Parameter("flow_wait", value=60.0)]))
    node = ros.node("grid_feeder")
    grid = node.create_publisher(FlowGrid, common.FLOW_GRID, common.LATCHED)
    states = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
    ros.wait_matched(grid, *ros.endpoints(bridge, common.FLOW_GRID))
    (timer,) = bridge.timers
    runs: list[int] = []
    callback = timer.callback

    def counted() -> None:
        callback()
        runs.append(1)

    timer.callback = counted
    ros.wait_for(lambda: len(runs) >= 10 or bridge.state_sub is not None,
                 what="10 runs of the bridge's wait timer")
    assert bridge.state_sub is None and ros.endpoints(bridge, common.FLEET_STATE) == []
    flow = UniformFlow([0.3, 0.0])
    origin, spacing, values = sample_on_grid(flow, Box((0.0, 0.0), (1.0, 1.0)), (3, 3), 0.0)
    grid.publish(cv.flow_grid_msg(0.0, flow.name, origin, spacing, values, 0.3))
    ros.wait_for(lambda: states.get_subscription_count() > 0, what="fleet-state subscription")
    assert bridge.has_flow
