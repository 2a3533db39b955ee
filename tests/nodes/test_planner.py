"""planner started for real: answers a fleet state with the relay decision of the core."""

from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from pe_ros_interfaces.msg import Assignment, AssignmentArray, FleetCommand, FleetState
from rclpy.parameter import Parameter

from pe_ros import scenario_file
from pe_ros.conversions import fleet_state_msg
from pe_ros.core.relay.relay_pursuit import relay_assignment
from pe_ros.core.sim.fleet import Fleet
from pe_ros.nodes import common
from pe_ros.nodes.planner import Planner

pytestmark = pytest.mark.ros


def test_relay_commands_and_assignments(ros) -> None:
    """The relay decision goes out as one FleetCommand and, with ``vehicle_commands``, as the
    same commands per pursuer on ``cmd_vel``. Catches a fleet command whose rows are not its
    ids' (ids and velocities built in different orders) or that differs from the Twists."""
    planner = ros.add(Planner(context=ros.context, parameter_overrides=[
        Parameter("scenario", value="chapter2_one_target"),
        Parameter("vehicle_commands", value=True)]))
    sc = scenario_file.load("chapter2_one_target")
    flow = sc.flow
    snap = Fleet(sc).snapshot()
    expected = relay_assignment(snap, flow)

    node = ros.node("planner_client")
    cmds: dict[str, Twist] = {}
    assignments: list[AssignmentArray] = []
    fleet_cmds: list[FleetCommand] = []
    node.create_subscription(FleetCommand, common.FLEET_COMMAND, fleet_cmds.append,
                             common.RELIABLE)
    for v in sc.pursuers:
        node.create_subscription(Twist, common.cmd_vel_topic(v.id),
                                 lambda m, vid=v.id: cmds.__setitem__(vid, m), common.RELIABLE)
    node.create_subscription(AssignmentArray, common.ASSIGNMENTS, assignments.append,
                             common.RELIABLE)
    pub = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
    ros.wait_matched(pub, *ros.endpoints(planner, common.FLEET_STATE),
                     *(e for v in sc.pursuers for n in (node, planner)
                       for e in ros.endpoints(n, common.cmd_vel_topic(v.id))),
                     *ros.endpoints(node, common.ASSIGNMENTS),
                     *ros.endpoints(node, common.FLEET_COMMAND),
                     *ros.endpoints(planner, common.FLEET_COMMAND))
    pub.publish(fleet_state_msg(snap))
    ros.wait_for(lambda: assignments and fleet_cmds and len(cmds) == len(sc.pursuers),
                 what="planner reply")

    active = [a for a in assignments[0].assignments if a.role == Assignment.ROLE_ACTIVE]
    assert [(a.pursuer_id, a.target_id) for a in active] == [("p4", "e1")]
    assert active[0].predicted_capture_time == pytest.approx(
        expected.assignments[3].time_to_intercept)
    for pid, u in expected.controls.items():
        np.testing.assert_allclose([cmds[pid].linear.x, cmds[pid].linear.y], u, atol=1e-12)
    assert np.hypot(cmds["p4"].linear.x, cmds["p4"].linear.y) == pytest.approx(1.2)
    fc = fleet_cmds[0]
    assert fc.step == snap.step and fc.dimension == 2
    assert list(fc.ids) == [v.id for v in sc.pursuers]
    rows = np.asarray(fc.velocities).reshape(-1, 2)
    for pid, u in zip(fc.ids, rows):
        assert u.tolist() == [cmds[pid].linear.x, cmds[pid].linear.y], pid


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


def _planner_link(ros, planner, name: str):  # type: ignore[no-untyped-def]
    """A client node with a fleet-state publisher and an assignments subscriber, matched
    from both ends with the planner (and its cmd_vel topics)."""
    node = ros.node(name)
    got: list[AssignmentArray] = []
    node.create_subscription(AssignmentArray, common.ASSIGNMENTS, got.append, common.RELIABLE)
    pub = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
    ros.wait_matched(pub, *ros.endpoints(planner, common.FLEET_STATE),
                     *ros.endpoints(node, common.ASSIGNMENTS),
                     *ros.endpoints(planner, common.ASSIGNMENTS))
    return node, pub, got


def _stamp(msg) -> int:  # type: ignore[no-untyped-def]
    from pe_ros.conversions import stamp_nanos

    return stamp_nanos(msg.header.stamp)


def _stamp_of(t: float) -> int:
    from pe_ros.conversions import nanos_from_seconds

    return nanos_from_seconds(t)


def _assert_relay_answer(msg: AssignmentArray, snap, flow) -> None:  # type: ignore[no-untyped-def]
    """``msg`` is the relay decision of the core for ``snap`` in ``flow``: every pursuer's
    target and predicted capture time (the state's time plus eq. 7's time to intercept)."""
    expected = relay_assignment(snap, flow)
    got = {a.pursuer_id: (a.target_id, a.predicted_capture_time) for a in msg.assignments}
    assert set(got) == {a.pursuer_id for a in expected.assignments}
    for a in expected.assignments:
        assert got[a.pursuer_id] == (a.target_id, pytest.approx(
            snap.time + a.time_to_intercept, rel=1e-12, nan_ok=True)), a.pursuer_id


def test_malformed_fleet_states_are_refused_and_the_planner_keeps_answering(ros) -> None:
    """A NaN position (it made the relay planner raise "need ... a finite horizon" and the
    exception stopped the node), a wrong dimension, an unknown role, a repeated id and a NaN
    max speed are each refused without an answer; the good state sent after them is still
    answered, with the core's decision. States from one publisher arrive in order, so when
    the good state's assignments are in, every bad state has been handled: had one been
    answered, its assignments (stamped with its own time) would be in ``got`` before."""
    import math
    from dataclasses import replace

    planner = ros.add(Planner(context=ros.context, parameter_overrides=[
        Parameter("scenario", value="chapter2_one_target")]))
    sc = scenario_file.load("chapter2_one_target")
    snap = Fleet(sc).snapshot()
    node, pub, got = _planner_link(ros, planner, "bad_state_client")

    def state(k: int) -> FleetState:
        msg = fleet_state_msg(replace(snap, time=0.05 * k, step=k))
        assert _stamp(msg) == _stamp_of(0.05 * k)
        return msg

    bad = [state(k) for k in range(1, 6)]
    bad[0].vehicles[0].position.x = math.nan
    bad[1].dimension = 3
    bad[2].vehicles[1].role = 7
    bad[3].vehicles[2].id = bad[3].vehicles[0].id
    bad[4].vehicles[0].max_speed = math.nan
    for msg in bad:
        pub.publish(msg)
    good = state(6)
    pub.publish(good)
    ros.wait_for(lambda: got, what="the answer to the good state")
    assert [_stamp(m) for m in got] == [_stamp(good)]
    _assert_relay_answer(got[0], replace(snap, time=0.3, step=6), sc.flow)


def test_checked_snapshot_names_the_problem() -> None:
    """The reasons the planner logs (one line, naming the vehicle), and a good state passes
    unchanged."""
    import math

    from pe_ros.conversions import checked_snapshot, snapshot_from_msg

    sc = scenario_file.load("chapter2_one_target")
    msg = fleet_state_msg(Fleet(sc).snapshot())
    ok = checked_snapshot(msg, 2)
    np.testing.assert_array_equal(ok.positions, snapshot_from_msg(msg).positions)
    with pytest.raises(ValueError, match="dimension 2, the scenario's is 3"):
        checked_snapshot(msg, 3)
    msg.vehicles[4].position.y = math.inf
    with pytest.raises(ValueError, match=f"'{msg.vehicles[4].id}' at the non-finite"):
        checked_snapshot(msg, 2)
    msg.vehicles[4].position.y = 0.0
    msg.vehicles[1].max_speed = -1.0
    with pytest.raises(ValueError, match="max speed -1.0"):
        checked_snapshot(msg, 2)
    msg.vehicles[1].max_speed = 1.0
    msg.vehicles[3].role = 9
    with pytest.raises(ValueError, match="unknown role 9"):
        checked_snapshot(msg, 2)
    msg.vehicles[3].role = 0
    msg.capture_radius = math.nan
    with pytest.raises(ValueError, match="capture radius nan"):
        checked_snapshot(msg, 2)


_OTHER_FLOW = """
name: reset_target
domain: {lower: [-10, -10], upper: [20, 20]}
flow: {model: uniform, velocity: [0.3, 0.0]}
simulation: {dt: 0.05, t_max: 30.0, capture_radius: 0.1, real_time_factor: 0.0}
planner: {mode: relay}
vehicles:
"""


def test_reset_with_a_bad_scenario_keeps_the_old_one(ros, tmp_path) -> None:
    """~/reset with an invalid YAML, a missing file, a file that is not text and a file
    with a bad value: each is refused (success false, the reason in the message) and the
    next state is planned with the old scenario's flow; a good reset to the same vehicles in
    another flow then changes the answer (so the comparison can tell the two apart)."""
    from dataclasses import replace

    from pe_ros_interfaces.srv import ResetScenario

    planner = ros.add(Planner(context=ros.context, parameter_overrides=[
        Parameter("scenario", value="chapter2_one_target"), Parameter("allow_reset", value=True)]))
    sc = scenario_file.load("chapter2_one_target")
    snap = Fleet(sc).snapshot()
    node, pub, got = _planner_link(ros, planner, "reset_client")
    reset = node.create_client(ResetScenario, "/planner/reset")
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\xff\xfe\x00name: x\n")
    bad_value = tmp_path / "bad_value.yaml"
    text = Path(sc.source).read_text()
    bad_value.write_text(text.replace("capture_radius: 0.1", "capture_radius: -1.0"))
    for request, reason in [
            (ResetScenario.Request(scenario_yaml="name: [unclosed"), "not valid YAML"),
            (ResetScenario.Request(scenario=str(tmp_path / "missing.yaml")), "does not exist"),
            (ResetScenario.Request(scenario=str(binary)), "binary.yaml"),
            (ResetScenario.Request(scenario=str(bad_value)), "capture_radius")]:
        reply = ros.call(reset, request)
        assert not reply.success and reason in reply.message, (request, reply.message)

    def answer(k: int, flow) -> None:  # type: ignore[no-untyped-def]
        state = replace(snap, time=float(k), step=k)
        n = len(got)
        pub.publish(fleet_state_msg(state))
        ros.wait_for(lambda: len(got) > n, what=f"the answer to state {k}")
        assert [_stamp(m) for m in got[n:]] == [_stamp_of(k)]
        _assert_relay_answer(got[-1], state, flow)

    answer(1, sc.flow)
    vehicles = text.split("vehicles:", 1)[1]
    other = scenario_file.parse(_OTHER_FLOW + vehicles)
    assert ros.call(reset, ResetScenario.Request(scenario_yaml=_OTHER_FLOW + vehicles)).success
    answer(2, other.flow)
    # the control: at state 2 the two flows give the active pursuer p4 times 0.2 s apart
    at_2 = replace(snap, time=2.0, step=2)
    (old,) = [a for a in relay_assignment(at_2, sc.flow).assignments if a.target_id]
    (new,) = [a for a in relay_assignment(at_2, other.flow).assignments if a.target_id]
    assert old.pursuer_id == new.pursuer_id == "p4"
    assert abs(old.time_to_intercept - new.time_to_intercept) > 0.1


def _closed_form_arrival_times(P, X, max_speed: float, t0: float):  # type: ignore[no-untyped-def]
    """Eq. (7) for chapter2_three_targets' wind w(t) = [-0.2 - 0.2 cos t, 0.3], independent
    of the core (no quadrature, no flow code): W(T) = int_t0^(t0+T) w in closed form and the
    unique root of u T = |X - P - W(T)| (g increases since u > |w|) by bisection. Returns
    (n pursuers, m points) times [s]."""
    Y = np.asarray(X, float)[None, :, :] - np.asarray(P, float)[:, None, :]
    lo = np.zeros(Y.shape[:2])
    hi = np.linalg.norm(Y, axis=-1) / (max_speed - 0.5) + 1e-9
    for _ in range(80):
        T = 0.5 * (lo + hi)
        W = np.stack([-0.2 * T - 0.2 * (np.sin(t0 + T) - np.sin(t0)), 0.3 * T], axis=-1)
        ahead = max_speed * T >= np.linalg.norm(Y - W, axis=-1)
        hi, lo = np.where(ahead, T, hi), np.where(ahead, lo, T)
    return hi


def test_published_zermelo_voronoi_cells_are_the_diagram_of_the_state(ros) -> None:
    """/pe/zvd/cells in zvd mode (Definition 2.1, Prop. 2.1) against references that do not
    use the message: the pursuer ids in order; the polygons equal the core's diagram of the
    same state clipped to the scenario domain (what the message definition promises - the
    node published the diagram of a box around the pursuers, so a target near the domain's
    edge was in no cell); the target cells and the cell holding each point of a 31 x 31 grid
    over the domain equal the pursuer of least arrival time by the closed form above (points
    within 0.02 s of a tie skipped: the polygons sample curved edges every 5 cm); and the
    text's pairing of this scenario (e1, e3 in p2's cell, e2 in p4's)."""
    from matplotlib.path import Path as MplPath
    from pe_ros_interfaces.msg import ZermeloVoronoiCells

    from pe_ros.conversions import zvd_cells_arrays
    from pe_ros.core.relay.zermelo_voronoi import ZermeloVoronoiDiagram

    scenario = "chapter2_three_targets"
    planner = ros.add(Planner(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=scenario)]))
    sc = scenario_file.load(scenario)
    snap = Fleet(sc).snapshot()
    node = ros.node("zvd_client")
    cells: list[ZermeloVoronoiCells] = []
    node.create_subscription(ZermeloVoronoiCells, common.ZVD_CELLS, cells.append,
                             common.RELIABLE)
    pub = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
    ros.wait_matched(pub, *ros.endpoints(planner, common.FLEET_STATE),
                     *ros.endpoints(node, common.ZVD_CELLS),
                     *ros.endpoints(planner, common.ZVD_CELLS))
    pub.publish(fleet_state_msg(snap))
    ros.wait_for(lambda: cells, what="Zermelo-Voronoi cells")
    ids, polygons, target_cells = zvd_cells_arrays(cells[0])
    assert _stamp(cells[0]) == _stamp_of(snap.time)

    p_idx, e_idx = snap.index("pursuer"), snap.index("evader")
    P, E = snap.positions[p_idx], snap.positions[e_idx]
    assert ids == [snap.ids[i] for i in p_idx]
    core = ZermeloVoronoiDiagram(P, 1.2, sc.flow, snap.time, domain=sc.domain, ids=tuple(ids))
    assert len(polygons) == len(core.cells)
    for got, want in zip(polygons, core.cells):
        np.testing.assert_allclose(got, want, atol=1e-5)       # Point32: single precision

    T = _closed_form_arrival_times(P, E, 1.2, snap.time)
    assert target_cells == {snap.ids[e]: ids[k] for e, k in zip(e_idx, T.argmin(0))}
    assert target_cells == {"e1": "p2", "e2": "p4", "e3": "p2"}

    g = np.linspace(-9.95, 19.95, 31)
    X = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    T = np.sort(_closed_form_arrival_times(P, X, 1.2, snap.time), axis=0)
    first = _closed_form_arrival_times(P, X, 1.2, snap.time).argmin(0)
    clear = T[1] - T[0] > 0.02
    inside = np.array([MplPath(poly).contains_points(X) for poly in polygons])
    assert clear.sum() > 0.9 * len(X)
    np.testing.assert_array_equal(inside.sum(0)[clear], 1)     # a partition of the domain
    np.testing.assert_array_equal(inside.argmax(0)[clear], first[clear])
