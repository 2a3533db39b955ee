"""planner: decides who chases whom and steers the pursuers.

Mode ``relay`` (chapter 2, section 2.3): for each free target the pursuer with the smallest
Zermelo time-to-intercept (eq. 7) is active and steered by the Zermelo law (eqs. 8-9);
all other pursuers get u = 0 (eq. 11). Mode ``zvd`` (sections 2.4-2.6): Method I or II
with the Zermelo or ROLS law, and the Zermelo-Voronoi cells on ``/pe/zvd/cells``.
For every fleet state received it publishes a ``/<id>/cmd_vel`` for every pursuer, then
``/pe/assignments`` stamped with that state's time.

Chapter 3 live check: ``~/assess_encounter`` judges a pair by the linear-flow game of the
affine approximation of the flow around it; with ``assess_pairs`` every assigned pair is
judged every ``assess_period`` sim seconds on ``/pe/encounters``.
"""

from __future__ import annotations

import math
from dataclasses import replace

from geometry_msgs.msg import Twist
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from geometry_msgs.msg import Point32, Polygon
from pe_ros_interfaces.msg import (
    AssignmentArray, Encounter, EncounterArray, FleetState, ReachabilityPlan, ZermeloVoronoiCells,
)
from pe_ros_interfaces.srv import AssessEncounter

from .. import conversions as cv
from ..core.linear_game.encounter_assessment import assess_pair, flow_jacobian_row_major
from ..core.relay.capture_guarantee import check_scenario
from ..core.planners import planner_for, reachability_settings
from ..core.capture_game.front_snapshots import front_snapshots
from ..core.capture_game.reachability_planner import ReachabilityPlanner
from .capture_game_action import CaptureGameAction
from ..core.sim.scenario import PURSUER, Scenario
from ..scenario_file import ScenarioError, flow_of
from . import common

#: planner parameter -> (ReachabilityPlannerSettings field, description)
REACH_PARAMETERS = {
    "replan_period": ("replan_period", "sim seconds between replans"),
    "deviation_tolerance": ("deviation_tolerance",
                            "evader off its predicted path [m] -> replan"),
    "guards_join": ("guards_join", "guards intercept the evader too (else they hold)"),
    "level_set_preset": ("preset", "fast | default | accurate"),
    "horizon": ("horizon", "solve horizon [s]"),
}


class Planner(CaptureGameAction, Node):
    def __init__(self, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__("planner", **kwargs)
        scenario = common.declare_scenario(self)
        self.mode_override = str(self.declare_parameter(
            "mode", "", common.describe("planner mode; empty = the scenario's")).value)
        self.assess_pairs = bool(self.declare_parameter(
            "assess_pairs", False, common.describe(
                "judge every assigned pair by the chapter 3 linear-flow game")).value)
        self.assess_period = float(self.declare_parameter(
            "assess_period", 0.5, common.describe("sim seconds between assessments")).value)
        self.cells_period = float(self.declare_parameter(
            "cells_period", 0.25, common.describe(
                "sim seconds between Zermelo-Voronoi cell publications (zvd mode)")).value)
        p = self.declare_parameter
        d = reachability_settings(scenario)
        # reachability parameters: default = the scenario's value; one given another value
        # (at start or by `ros2 param set`) is an override and survives ~/reset, the others
        # follow the scenario loaded
        for name, (field, text) in REACH_PARAMETERS.items():
            p(name, getattr(d, field), common.describe(f"reachability: {text}"))
        self.reach_overrides = {
            field: self.get_parameter(name).value
            for name, (field, _) in REACH_PARAMETERS.items()
            if self.get_parameter(name).value != getattr(d, field)}
        self.reach_settings = self._reach_settings_for(scenario, self.reach_overrides)
        self.front_count = int(p("front_snapshots", 5, common.describe(
            "reachability: number of predicted times (>= 1, evenly from the fronts' start to "
            "capture) at which the plan carries every front and the usable set")).value)
        if self.front_count < 1:
            raise ValueError(f"front_snapshots must be >= 1, got {self.front_count}")
        self._syncing = False
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.next_assessment = 0.0
        self.next_cells = 0.0
        self.last_snapshot = None
        self.last_step = -1
        self.cmd_pubs: dict[str, object] = {}
        self.encounter_pub = self.create_publisher(EncounterArray, common.ENCOUNTERS,
                                                   common.RELIABLE)
        self.cells_pub = self.create_publisher(ZermeloVoronoiCells, common.ZVD_CELLS,
                                               common.RELIABLE)
        self.plan_pub = self.create_publisher(ReachabilityPlan, common.REACHABILITY_PLAN,
                                              common.LATCHED)
        self.create_service(AssessEncounter, "~/assess_encounter", self._on_assess)
        # latched history: a listener whose match with us completes a few steps late (the
        # monitor, the bridge) still gets every decision from t = 0
        self.assign_pub = self.create_publisher(AssignmentArray, common.ASSIGNMENTS,
                                                common.LATCHED_LOG)
        self.create_subscription(FleetState, common.FLEET_STATE, self._on_state,
                                 common.RELIABLE)
        common.serve_reset(self, self._reset)
        self._load(scenario)
        self.start_capture_game_action()

    def _load(self, scenario: Scenario) -> None:
        """Take ``scenario``; raises ScenarioError with nothing changed if it cannot be."""
        flow = flow_of(scenario)
        mode = self.mode_override or scenario.planner.mode
        try:
            settings = self._reach_settings_for(scenario, self.reach_overrides)
        except ValueError as exc:
            raise ScenarioError(scenario.source, "planner", str(exc)) from None
        plan = self._plan_for(scenario, flow, mode, settings)
        self.scenario, self.flow, self.mode = scenario, flow, mode
        self.reach_settings, self.plan = settings, plan
        self.published_plan = None
        self.last_step = -1
        self._sync_reach_parameters()
        self.next_cells = 0.0
        for v in scenario.pursuers:
            if v.id not in self.cmd_pubs:
                self.cmd_pubs[v.id] = self.create_publisher(
                    Twist, common.cmd_vel_topic(v.id), common.RELIABLE)
        self._warn_guarantee()

    @staticmethod
    def _reach_settings_for(scenario: Scenario, overrides: dict[str, object]):  # type: ignore[no-untyped-def]
        """The scenario's reachability settings with the overridden fields replaced; the end
        game looks one simulation step ahead of the scenario now running."""
        return replace(reachability_settings(scenario), **overrides)

    @staticmethod
    def _plan_for(scenario: Scenario, flow, mode: str, settings):  # type: ignore[no-untyped-def]
        try:
            return planner_for(scenario, flow, mode=mode, reachability=settings)
        except ValueError as exc:
            raise ScenarioError(scenario.source, "planner.mode", str(exc)) from None

    def _sync_reach_parameters(self) -> None:
        """Report the values in force (``ros2 param get``) after a scenario (re)load."""
        self._syncing = True
        try:
            self.set_parameters([
                Parameter(name, value=getattr(self.reach_settings, field))
                for name, (field, _) in REACH_PARAMETERS.items()
                if self.get_parameter(name).value != getattr(self.reach_settings, field)])
        finally:
            self._syncing = False

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """``ros2 param set``: reachability settings and ``front_snapshots`` apply from the
        next fleet state (a new receding-horizon planner, so the next state replans);
        invalid values, and the parameters read at start only, are refused with the reason
        and change nothing."""
        if self._syncing:
            return SetParametersResult(successful=True)
        overrides = dict(self.reach_overrides)
        front_count = self.front_count
        for prm in params:
            if prm.name in REACH_PARAMETERS:
                overrides[REACH_PARAMETERS[prm.name][0]] = prm.value
            elif prm.name == "front_snapshots":
                front_count = int(prm.value)
            elif prm.name != "use_sim_time":
                return SetParametersResult(successful=False, reason=(
                    f"{prm.name} is read at start only (restart the node; ~/reset loads "
                    "another scenario)"))
        if front_count < 1:
            return SetParametersResult(successful=False,
                                       reason=f"front_snapshots must be >= 1, got {front_count}")
        try:
            settings = self._reach_settings_for(self.scenario, overrides)
        except (ValueError, TypeError) as exc:
            self.get_logger().error(f"parameter change refused: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        default = reachability_settings(self.scenario)
        self.reach_overrides = {k: v for k, v in overrides.items() if v != getattr(default, k)}
        self.front_count = front_count
        if settings != self.reach_settings:
            self.plan = self._plan_for(self.scenario, self.flow, self.mode, settings)
            self.reach_settings = settings
            self.published_plan = None
        return SetParametersResult(successful=True)

    def _warn_guarantee(self) -> None:
        """Prop. 2.3 / Cor. 2.3: capture is guaranteed iff q_bar < u_bar - w_bar (eq. 32)."""
        guarantee = check_scenario(self.scenario, self.flow)
        if not guarantee.guaranteed:
            self.get_logger().warning(f"capture not guaranteed: {guarantee.message}")

    def _on_state(self, msg: FleetState) -> None:
        # fleet_sim re-sends state 0 until someone answers: answer each step only once
        if msg.step == self.last_step and msg.step == 0:
            return
        self.last_step = msg.step
        snap = cv.snapshot_from_msg(msg)
        decision = self.plan(snap, self.flow)
        for note in getattr(self.plan, "notes", ()):
            self.get_logger().warning(f"reachability: {note}", throttle_duration_sec=10.0)
        error = getattr(self.plan, "error", None)
        if error:
            self.get_logger().warning(f"reachability replan failed, pursuers intercept: "
                                      f"{error}", throttle_duration_sec=5.0)
        for vid, role in zip(snap.ids, snap.roles):
            if not self.scenario.planner.commands:
                break                     # a controller node steers the pursuers
            if role != PURSUER or vid not in self.cmd_pubs:
                continue
            twist = Twist()
            twist.linear = cv.vector3(decision.controls[vid])
            self.cmd_pubs[vid].publish(twist)  # type: ignore[attr-defined]
        self.assign_pub.publish(cv.assignment_array_msg(decision, msg.header.stamp, self.mode))
        self.last_snapshot = snap
        plan = getattr(self.plan, "plan", None) if isinstance(self.plan,
                                                              ReachabilityPlanner) else None
        if plan is not None and plan is not self.published_plan:
            self.published_plan = plan
            self.plan_pub.publish(cv.reachability_plan_msg(
                plan.result, plan.evader_id, plan.time, front_snapshots(
                    plan.result, self.front_count, self.plan.capture_radius,
                    evader_id=plan.evader_id)))
        if decision.diagram is not None and snap.time >= self.next_cells - 1e-9:
            self.next_cells = snap.time + self.cells_period
            self._publish_cells(decision, msg.header)
        if self.assess_pairs and snap.time >= self.next_assessment - 1e-9:
            self.next_assessment = snap.time + self.assess_period
            self._publish_encounters(snap, decision.active_pursuer_of(), msg.header)

    def _publish_cells(self, decision, header) -> None:  # type: ignore[no-untyped-def]
        zvd = decision.diagram
        out = ZermeloVoronoiCells(header=header, pursuer_ids=list(zvd.ids))
        out.cells = [Polygon(points=[Point32(x=float(p[0]), y=float(p[1])) for p in cell])
                     for cell in zvd.cells]
        targets = list(decision.target_ids)
        if targets:
            pos = {vid: p for vid, p in zip(self.last_snapshot.ids,
                                            self.last_snapshot.positions)}
            owner = zvd.locate([pos[t] for t in targets])
            out.target_ids = targets
            out.target_cells = [zvd.ids[k] if k >= 0 else "" for k in owner]
        self.cells_pub.publish(out)

    def _publish_encounters(self, snap, active: dict[str, str], header) -> None:  # type: ignore[no-untyped-def]
        out = EncounterArray(header=header)
        for target, pursuer in sorted(active.items()):
            try:
                a = assess_pair(snap, self.flow, pursuer, target)
            except (KeyError, ValueError) as exc:
                self.get_logger().warning(f"cannot assess {pursuer}->{target}: {exc}",
                                          throttle_duration_sec=10.0)
                continue
            out.encounters.append(Encounter(pursuer_id=pursuer, evader_id=target,
                                            capture=a.capture, capture_time=a.capture_time,
                                            heading=a.heading))
        self.encounter_pub.publish(out)

    def _on_assess(self, req: AssessEncounter.Request,
                   res: AssessEncounter.Response) -> AssessEncounter.Response:
        res.capture_time, res.heading = math.inf, math.nan
        if self.last_snapshot is None:
            res.success, res.message = False, "no fleet state received yet"
            return res
        try:
            a = assess_pair(self.last_snapshot, self.flow, req.pursuer_id, req.evader_id)
        except KeyError as exc:
            res.success, res.message = False, f"unknown vehicle {exc}"
        except ValueError as exc:
            res.success, res.message = False, str(exc)
        else:
            res.success, res.message = True, a.message
            res.capture, res.capture_time, res.heading = a.capture, a.capture_time, a.heading
            res.flow_jacobian = flow_jacobian_row_major(a)
        if not res.success:
            self.get_logger().warning(f"assess_encounter rejected: {res.message}")
        return res

    def _reset(self, scenario: Scenario) -> str:
        self._load(scenario)
        return f"planning for {scenario.name}"


def main(args: list[str] | None = None) -> int:
    return common.run_node(Planner, args)


if __name__ == "__main__":
    raise SystemExit(main())
