"""The planner of a scenario: one decision function per ``planner.mode``.

* ``relay`` - section 2.3 (eq. 7 and the Zermelo law);
* ``zvd`` - sections 2.4-2.6: Method I or II with the Zermelo or ROLS law, with the
  Zermelo-Voronoi diagram attached to each decision;
* ``reachability`` - chapter 4: receding-horizon level-set capture game.

Each is called as ``plan(snapshot, flow) -> RelayDecision``; the offline closed loop and the
planner node get theirs here, so both run the same arithmetic.
"""

from __future__ import annotations

from collections.abc import Callable

from .sim.fleet import FleetSnapshot
from .flow.flow_field import FlowField
from .relay.multi_target_assignment import make_planner
from .capture_game.reachability_planner import ReachabilityPlanner, ReachabilityPlannerSettings
from .relay.relay_pursuit import RelayDecision, relay_assignment
from .sim.scenario import Scenario

MODES = ("relay", "zvd", "reachability")
Planner = Callable[[FleetSnapshot, FlowField], RelayDecision]


def planner_for(scenario: Scenario, flow: FlowField, *, mode: str | None = None,
                reachability: ReachabilityPlannerSettings | None = None,
                progress: Callable[[float, str], None] | None = None) -> Planner:
    mode = mode or scenario.planner.mode
    if mode == "relay":
        return relay_assignment
    if mode == "zvd":
        return make_planner(scenario.planner.method, scenario.planner.law, diagram=True)
    if mode == "reachability":
        return ReachabilityPlanner(scenario.domain, scenario.simulation.capture_radius,
                                   reachability or reachability_settings(scenario),
                                   obstacles=tuple(getattr(flow, "obstacles", ())),
                                   progress=progress)
    raise ValueError(f"unknown planner mode {mode!r} (known: {', '.join(MODES)})")


def reachability_settings(scenario: Scenario) -> ReachabilityPlannerSettings:
    p = scenario.planner
    return ReachabilityPlannerSettings(
        replan_period=p.replan_period, deviation_tolerance=p.deviation_tolerance,
        guards_join=p.guards_join, preset=p.level_set_preset, horizon=p.horizon,
        intercept_within=scenario.simulation.dt)
