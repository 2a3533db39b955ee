"""Methods I and II (section 2.6) and the planner callables."""

import numpy as np
import pytest

from pe_ros import scenario_file
from pe_ros.core.flow.flow_models import UniformTimeVaryingFlow
from pe_ros.core.relay.method_comparison import compare_methods
from pe_ros.core.relay.multi_target_assignment import (
    AssignmentSettings,
    assign_targets,
    make_planner,
    run_sequential_pursuit,
)
from pe_ros.core.relay.relay_pursuit import relay_assignment
from pe_ros.core.relay.zermelo import time_to_intercept
from pe_ros.core.sim.closed_loop import simulate
from pe_ros.core.sim.fleet import Fleet

CH2_WIND = UniformTimeVaryingFlow(["-0.2 - 0.2*cos(t)", "0.3"], speed_bound=0.5)


@pytest.fixture(scope="module")
def three():
    sc = scenario_file.load("chapter2_three_targets")
    return sc, sc.flow


def test_pairing_of_the_shipped_scenario_is_the_texts(three) -> None:
    sc, flow = three
    P = np.array([v.position for v in sc.pursuers])
    E = np.array([v.position for v in sc.evaders])
    # independent reference of "which cell holds the target": scalar brentq on eq. (7)
    ref = [int(np.argmin([time_to_intercept(p, e, 1.2, flow, 0.0).time for p in P]))
           for e in E]
    a1 = assign_targets(P, np.full(12, 1.2), E, flow, 0.0, method="I")
    a2 = assign_targets(P, np.full(12, 1.2), E, flow, 0.0, method="II")
    assert a1.paired_with.tolist() == ref == [1, 3, 1]    # e1, e3 in Z_2; e2 in Z_4
    assert a1.chased_by.tolist() == [1, 3, -1]              # Method I: e3 not pursued
    assert a2.chased_by.tolist() == [1, 3, 4] and a2.rounds == 2   # Method II: p5 -> e3


def test_method_ii_never_slower_on_the_shipped_scenario(three) -> None:
    sc, flow = three
    r1 = run_sequential_pursuit(sc, method="I")
    r2 = run_sequential_pursuit(sc, method="II")
    assert r1.success and r2.success
    assert r2.capture_time <= r1.capture_time
    assert r2.capture_time < r1.capture_time                # strictly, as in the text
    assert {o.target_id: o.pursuer_id for o in r2.targets} == {"e1": "p2", "e2": "p4",
                                                               "e3": "p5"}
    # Method I: e3 becomes actively pursued (by p5) only after a switch at t > 0
    late = [(t, p) for t, e, p in r1.switches if e == "e3"]
    assert late and late[0][0] > 0 and late[0][1] == "p5"


def test_rols_law_also_captures(three) -> None:
    sc, flow = three
    r = run_sequential_pursuit(sc, method="II", law="rols")
    assert r.success


def test_pruning_changes_nothing() -> None:
    rng = np.random.default_rng(5)
    P, E = rng.uniform(0, 30, (300, 2)), rng.uniform(0, 30, (40, 2))
    u = np.full(300, 1.2)
    for method in ("I", "II"):
        a = assign_targets(P, u, E, CH2_WIND, 0.4, method=method, prune=True)
        b = assign_targets(P, u, E, CH2_WIND, 0.4, method=method, prune=False)
        assert a.chased_by.tolist() == b.chased_by.tolist()
        assert a.solved_pairs < b.solved_pairs
        ok = ~np.isnan(a.time)
        np.testing.assert_allclose(a.time[ok], b.time[ok], atol=1e-12)


def test_method_ii_gives_every_target_a_pursuer_until_pursuers_run_out() -> None:
    P = np.array([[0.0, 0.0], [0.5, 0.0], [10.0, 10.0]])
    E = np.array([[1.0, 1.0], [1.2, 1.0], [1.4, 1.0], [1.6, 1.0]])
    a = assign_targets(P, np.full(3, 1.2), E, CH2_WIND, 0.0, method="II")
    assert sorted(a.chases.tolist()) == sorted(set(a.chases.tolist()))   # one target each
    assert np.count_nonzero(a.chased_by >= 0) == 3 and a.rounds == 3
    b = assign_targets(P, np.full(3, 1.2), E, CH2_WIND, 0.0, method="I")
    assert np.count_nonzero(b.chased_by >= 0) == 1          # all four in one pursuer's cell


def test_planner_matches_relay_assignment_on_one_target() -> None:
    sc = scenario_file.load("chapter2_one_target")
    flow = sc.flow
    snap = Fleet(sc).snapshot()
    a = make_planner("I").plan(snap, flow)
    b = relay_assignment(snap, flow)
    assert a.active_pursuer_of() == b.active_pursuer_of()
    for pid in a.controls:
        np.testing.assert_allclose(a.controls[pid], b.controls[pid], atol=1e-9)
    assert a.diagram is not None and len(a.diagram.cells) == 12
    assert b.diagram is None
    relay = simulate(sc, planner=make_planner("II", diagram=False))
    assert relay.success and relay.capture_time == simulate(sc).capture_time


def test_settings_reject_unknown_names() -> None:
    with pytest.raises(ValueError, match="method"):
        AssignmentSettings(method="III")
    with pytest.raises(ValueError, match="law"):
        AssignmentSettings(law="pn")


def test_random_comparison_runs_and_is_finite(three) -> None:
    sc, flow = three
    cmp = compare_methods(sc, 2, seed=1)
    assert np.all(np.isfinite(cmp.time_I)) and np.all(np.isfinite(cmp.time_II))
    assert "scenarios" in cmp.summary()
