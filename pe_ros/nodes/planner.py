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
from rclpy.node import Node

from geometry_msgs.msg import Point32, Polygon
from pe_ros_interfaces.msg import (
    AssignmentArray, Encounter, EncounterArray, FleetState, ReachabilityPlan,
    ZermeloVoronoiCells,
)
from pe_ros_interfaces.srv import AssessEncounter

from .. import conversions as cv
from ..core.encounter_assessment import assess_pair, flow_jacobian_row_major
from ..core.capture_guarantee import check_scenario
from ..core.planning import planner_for, reachability_settings
from ..core.front_snapshots import front_snapshots
from ..core.reachability_planner import ReachabilityPlanner
from .capture_game_action import CaptureGameAction
from ..core.scenario import PURSUER, Scenario
from ..scenario_file import ScenarioError, flow_of
from . import common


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
        self.reach_settings = replace(
            d,
            replan_period=float(p("replan_period", d.replan_period, common.describe(
                "reachability: sim seconds between replans")).value),
            deviation_tolerance=float(p("deviation_tolerance", d.deviation_tolerance,
                                        common.describe("reachability: evader off its "
                                                        "predicted path [m] -> replan")).value),
            guards_join=bool(p("guards_join", d.guards_join, common.describe(
                "reachability: guards intercept the evader too (else they hold)")).value),
            preset=str(p("level_set_preset", d.preset, common.describe(
                "reachability: fast | default | accurate")).value),
            horizon=float(p("horizon", d.horizon, common.describe(
                "reachability: solve horizon [s]")).value),
        )
        self.front_count = int(p("front_snapshots", 5, common.describe(
            "reachability: number of predicted times (>= 1, evenly from the fronts' start to "
            "capture) at which the plan carries every front and the usable set")).value)
        if self.front_count < 1:
            raise ValueError(f"front_snapshots must be >= 1, got {self.front_count}")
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
        self.published_plan = None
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
        self.scenario = scenario
        self.last_step = -1
        self.flow = flow_of(scenario)
        self.mode = self.mode_override or scenario.planner.mode
        # the end game looks one simulation step ahead of the scenario now running
        self.reach_settings = replace(self.reach_settings,
                                      intercept_within=scenario.simulation.dt)
        try:
            self.plan = planner_for(scenario, self.flow, mode=self.mode,
                                    reachability=self.reach_settings)
        except ValueError as exc:
            raise ScenarioError(scenario.source, "planner.mode", str(exc)) from None
        self.next_cells = 0.0
        for v in scenario.pursuers:
            if v.id not in self.cmd_pubs:
                self.cmd_pubs[v.id] = self.create_publisher(
                    Twist, common.cmd_vel_topic(v.id), common.RELIABLE)
        self._warn_guarantee()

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
