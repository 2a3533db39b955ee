"""Mode ``predictive``: the fallback is eq. (7)'s decision exactly, the active pursuer is the
brute force's fastest to the predicted point, and the prediction comes true in closed loop."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pe_ros import scenario_file
from pe_ros.core.planners import planner_for
from pe_ros.core.relay.multi_target_assignment import AssignmentSettings, sequential_assignment
from pe_ros.core.relay.predictive_intercept import predictive_time_to_intercept_brute_force
from pe_ros.core.relay.predictive_planner import (
    PredictivePlanner,
    PredictiveSettings,
    assign_by_times,
)
from pe_ros.core.relay.relay_pursuit import relay_assignment
from pe_ros.core.sim.closed_loop import simulate
from pe_ros.core.sim.decision import Decision, Role
from pe_ros.core.sim.fleet import Fleet, FleetSnapshot


@pytest.fixture(scope="module")
def ch2():  # type: ignore[no-untyped-def]
    return scenario_file.load("chapter2_one_target")


def _same(a: Decision, b: Decision) -> None:
    """Equal decisions, bit for bit (NaN equal to NaN for idle pursuers)."""
    assert [(x.pursuer_id, x.target_id, x.role) for x in a.assignments] == [
        (x.pursuer_id, x.target_id, x.role) for x in b.assignments]
    np.testing.assert_array_equal([x.time_to_intercept for x in a.assignments],
                                  [x.time_to_intercept for x in b.assignments])
    np.testing.assert_array_equal([x.intercept_point for x in a.assignments],
                                  [x.intercept_point for x in b.assignments])
    assert a.controls.keys() == b.controls.keys()
    for k in a.controls:
        np.testing.assert_array_equal(a.controls[k], b.controls[k])


def _states(sc, steps: int) -> list[FleetSnapshot]:  # type: ignore[no-untyped-def]
    """The fleet's states with every pursuer holding still (the target moves as given)."""
    fleet = Fleet(sc)
    out = [fleet.snapshot()]
    for _ in range(steps):
        fleet.step()
        out.append(fleet.snapshot())
    return out


def test_fallback_without_an_estimate_is_the_relay_decision(ch2) -> None:
    """Before min_samples observations the decision must be eq. (7)'s (RelayPlanner) to the
    bit, with a note saying so; from the 5th state on it is predictive. Catches a planner that
    extrapolates from 1-4 samples or whose fallback differs from the relay (another solver,
    another tie rule)."""
    planner = PredictivePlanner()
    for k, snap in enumerate(_states(ch2, 6)):
        d = planner.plan(snap, ch2.flow)
        if k < 4:
            _same(d, relay_assignment(snap, ch2.flow))
            assert any("eq. (7) fallback for e1 (too few samples" in n for n in d.notes)
        else:
            assert d.notes == ()
            a = next(a for a in d.assignments if a.role == Role.ACTIVE)
            assert a.intercept_point != tuple(snap.positions[snap.ids.index("e1")])


def test_fallback_when_the_target_turns_is_the_relay_decision(ch2) -> None:
    """The target turns by 90 degrees at t = 0.5 s; the next decision must be eq. (7)'s
    exactly (and say "target turns"), then prediction resumes on the new leg. Catches a turn
    test that never fires and a fallback that keeps the stale velocity."""
    sc = replace(ch2, vehicles=tuple(
        replace(v, behaviour=replace(v.behaviour, kind="external")) if v.id == "e1" else v
        for v in ch2.vehicles))
    fleet = Fleet(sc)
    planner = PredictivePlanner()
    statuses = []
    for k in range(30):
        fleet.set_command("e1", [-0.4, -0.5] if k < 10 else [0.5, -0.4])
        snap = fleet.snapshot()
        d = planner.plan(snap, sc.flow)
        if any("target turns" in n for n in d.notes):
            _same(d, relay_assignment(snap, sc.flow))
            statuses.append((k, "turn"))
        elif not d.notes:
            statuses.append((k, "predictive"))
        for pid, u in d.controls.items():
            fleet.set_command(pid, u)
        fleet.step()
    turns = [k for k, s in statuses if s == "turn"]
    assert turns and 10 <= turns[0] <= 11               # flagged at the first bent state
    assert any(s == "predictive" and k > turns[-1] for k, s in statuses)


def test_method_II_fallback_is_the_zvd_decision() -> None:
    """With method II the fallback is Method II on eq. (7) (sequential_assignment), not the
    relay rule: on the three-target scenario they differ (p5 takes e3 only in II)."""
    sc = scenario_file.load("chapter2_three_targets")
    snap = Fleet(sc).snapshot()
    d = PredictivePlanner(PredictiveSettings(method="II")).plan(snap, sc.flow)
    _same(d, sequential_assignment(snap, sc.flow, AssignmentSettings("II", diagram=False)))
    assert len(d.notes) == 3


def test_active_pursuer_is_the_brute_force_fastest_to_the_predicted_point(ch2) -> None:
    """Once the velocity is estimated, the active pursuer must be the one with the smallest
    brute-force (P) time for the target's true velocity, with that time. Catches the
    assignment made on eq. (7)'s times or on a biased velocity."""
    planner = PredictivePlanner()
    states = _states(ch2, 8)
    for snap in states:
        d = planner.plan(snap, ch2.flow)
    e = snap.ids.index("e1")
    v = snap.velocities[e]              # [-0.4, -0.5] clamped to q_bar = 0.64 by the fleet
    ref = {snap.ids[i]: predictive_time_to_intercept_brute_force(
        snap.positions[i], snap.positions[e], v, 1.2, ch2.flow, snap.time, horizon=40.0,
        samples=40_001) for i in snap.index("pursuer")}
    best = min(ref, key=ref.get)
    (a,) = [a for a in d.assignments if a.role == Role.ACTIVE]
    assert a.pursuer_id == best
    assert a.time_to_intercept == pytest.approx(ref[best], abs=1e-4)
    np.testing.assert_allclose(a.intercept_point, snap.positions[e] + v * a.time_to_intercept,
                               atol=1e-9)


def test_the_prediction_comes_true_in_closed_loop(ch2) -> None:
    """A straight-moving target: the capture happens when and where the last predictive
    decision said (within one step and the capture radius), and earlier than the relay's.
    Catches steering that does not follow the Zermelo law to the predicted point (the
    capture would come later or elsewhere)."""
    seen: list[Decision] = []

    class Spy(PredictivePlanner):
        def plan(self, snapshot, flow, *, upstream=None):  # type: ignore[no-untyped-def]
            seen.append(super().plan(snapshot, flow, upstream=upstream))
            return seen[-1]

    res = simulate(ch2, planner=Spy())
    relay = simulate(ch2)
    (cap,) = res.captures
    d = next(d for d in reversed(seen[:-3]) if not d.notes)
    (a,) = [a for a in d.assignments if a.role == Role.ACTIVE]
    assert a.pursuer_id == cap.pursuer_id
    assert abs(d.time + a.time_to_intercept - cap.time) <= ch2.simulation.dt
    assert np.linalg.norm(np.array(a.intercept_point) - cap.position) <= 0.1
    assert res.capture_time < relay.capture_time


def test_assign_by_times_is_method_I_and_II() -> None:
    """Method I leaves a target unpursued when its best pursuer is busy; Method II gives it
    the next best free pursuer. Catches rounds applied in Method I or missing in II."""
    T = np.array([[1.0, 2.0, 9.0], [5.0, 6.0, 9.0], [9.0, 9.0, 1.0]])
    np.testing.assert_array_equal(assign_by_times(T, "I"), [0, -1, 2])
    np.testing.assert_array_equal(assign_by_times(T, "II"), [0, 1, 2])


def test_mode_is_registered_with_the_scenario_method(ch2) -> None:
    """planner.mode: predictive builds this planner with the scenario's method (the node
    gets its policy from planner_for)."""
    sc = replace(ch2, planner=replace(ch2.planner, mode="predictive", method="I"))
    p = planner_for(sc)
    assert isinstance(p, PredictivePlanner) and p.settings.method == "I"
