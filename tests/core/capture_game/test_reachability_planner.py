"""The receding-horizon policy of chapter 4 (ReachabilityPlanner) on a fleet snapshot."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pe_ros.core.capture_game.interception import interception_time
from pe_ros.core.capture_game.reachability_planner import (
    ReachabilityPlanner,
    ReachabilityPlannerSettings,
)
from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.level_set import LevelSetSettings
from pe_ros.core.sim.fleet import Fleet
from pe_ros.core.sim.scenario import (
    EVADER,
    PURSUER,
    Behaviour,
    Scenario,
    SimulationSettings,
    VehicleSpec,
)

BOX = Box((0.0, 0.0), (10.0, 10.0))
FLOW = UniformFlow([0.2, 0.0])
LS = LevelSetSettings.fast(grid_shape=61)


def _fleet(evader=(5.0, 5.0), p1=(2.0, 5.0)) -> Fleet:
    vehicles = (VehicleSpec("p1", PURSUER, p1, 2.0),
                VehicleSpec("p2", PURSUER, (9.5, 0.5), 1.2),       # far: redundant
                VehicleSpec("e1", EVADER, evader, 1.0,
                            Behaviour("constant_bearing", bearing=np.pi / 2)))
    sc = Scenario("t", 2, BOX, FLOW, vehicles,
                  SimulationSettings(dt=0.05, capture_radius=0.1))
    return Fleet(sc)


def _planner(**kw) -> ReachabilityPlanner:
    return ReachabilityPlanner(BOX, 0.1, ReachabilityPlannerSettings(**kw), level_set=LS)


def test_roles_commands_and_replans() -> None:
    fleet, plan = _fleet(), _planner(replan_period=0.5)
    snap = fleet.snapshot()
    dec = plan.plan(snap, FLOW)
    roles = {a.pursuer_id: a.role for a in dec.assignments}
    assert roles == {"p1": "active", "p2": "redundant"} and plan.solves == 1
    # the active pursuer flies its backtracked control at full speed (eq. 100), the
    # redundant one holds; the prediction is the solve's
    assert np.linalg.norm(dec.controls["p1"]) == pytest.approx(2.0)
    assert np.allclose(dec.controls["p2"], 0.0)
    a = next(a for a in dec.assignments if a.pursuer_id == "p1")
    assert a.time_to_intercept == pytest.approx(plan.current.result.capture_time)
    # uniform flow: the game's optimal play is flight and chase along the line of sight
    # (the planner plays against the optimal evader, not the one it sees)
    los = snap.positions[2] - snap.positions[0]
    u = dec.controls["p1"]
    assert float(los @ u) / (np.linalg.norm(los) * 2.0) > np.cos(np.radians(2.0))
    # within the period the plan is kept; after it (or on deviation) it is re-solved
    fleet.set_command("p1", dec.controls["p1"])
    fleet.step()
    plan.plan(fleet.snapshot(), FLOW)
    assert plan.solves == 1
    for _ in range(10):
        fleet.step()
    plan.plan(fleet.snapshot(), FLOW)
    assert plan.solves == 2


def test_deviation_from_the_predicted_path_forces_a_replan() -> None:
    fleet, plan = _fleet(), _planner(replan_period=10.0, deviation_tolerance=0.05)
    plan.plan(fleet.snapshot(), FLOW)
    # the evader's optimal path is not "straight north at full speed" in general; moving
    # it by hand far off any prediction must trigger a re-solve
    fleet.positions[2] += [0.0, -0.5]
    plan.plan(fleet.snapshot(), FLOW)
    assert plan.solves == 2


def test_end_game_intercepts_in_the_frozen_flow() -> None:
    fleet, plan = _fleet(p1=(4.6, 5.0)), _planner()       # 0.4 m: inside three cells
    snap = fleet.snapshot()
    dec = plan.plan(snap, FLOW)
    # no replan in the end game; without any plan every pursuer chases
    assert plan.solves == 0 and plan.intercepting == {"p1", "p2"}
    d = snap.positions[2] - snap.positions[0]
    q = snap.velocities[2] - FLOW.velocity(snap.positions[0], 0.0)
    tau = interception_time(d, q, 2.0, 0.1)
    aim = (d + q * tau) / np.linalg.norm(d + q * tau)
    assert np.allclose(dec.controls["p1"], 2.0 * aim)
    # heading there for tau really closes to the capture radius (constant flow: exact)
    gap = (snap.positions[2] + snap.velocities[2] * tau) - (
        snap.positions[0] + (dec.controls["p1"] + FLOW.velocity(snap.positions[0], 0)) * tau)
    assert np.linalg.norm(gap) == pytest.approx(0.1, abs=1e-9)


def test_guards_hold_or_join() -> None:
    fleet = _fleet()
    snap = fleet.snapshot()
    for join in (False, True):
        plan = _planner(guards_join=join)
        plan.plan(snap, FLOW)
        res = plan.current.result
        res.roles["p2"] = "guard"              # force the role to see the two behaviours
        dec = plan.plan(snap, FLOW)
        u = dec.controls["p2"]
        assert (np.linalg.norm(u) == pytest.approx(1.2)) if join else np.allclose(u, 0.0)


def test_unsolvable_replan_is_reported_and_the_pursuers_chase() -> None:
    fleet, plan = _fleet(), _planner()
    snap = fleet.snapshot()
    out = replace(snap, positions=snap.positions + np.array([[0, 0], [0, 0], [6.0, 0]]))
    dec = plan.plan(out, FLOW)                      # evader at x = 11 m: outside the domain
    assert plan.error is not None and "outside the domain" in plan.error
    assert all(a.role == "idle" for a in dec.assignments)
    assert np.linalg.norm(dec.controls["p1"]) == pytest.approx(2.0)
    plan.plan(snap, FLOW)                           # back inside: solved again, error cleared
    assert plan.error is None and plan.current is not None


def test_bad_settings() -> None:
    with pytest.raises(ValueError, match="preset"):
        ReachabilityPlannerSettings(preset="fastest")
    with pytest.raises(ValueError, match="end_game_cells"):
        ReachabilityPlannerSettings(end_game_cells=-1.0)
