"""planner: decides who chases whom and steers the pursuers.

For every fleet state it asks the planner of its mode (:mod:`pe_ros.core.planners`:
``relay``, ``zvd``, ``reachability``) for a :class:`~pe_ros.core.sim.decision.Decision` and
publishes what the decision holds: one ``/pe/fleet/command`` (FleetCommand: every pursuer's
velocity in one array) unless a controller steers - and with ``vehicle_commands`` also a
``/<id>/cmd_vel`` per pursuer, for a simulator that takes no FleetCommand -,
``/pe/assignments`` stamped with that state's time, and the payloads
present - Zermelo-Voronoi cells (``diagram``) every ``cells_period``, a new capture-game
plan (``plan``, ``new_plan``) - plus the decision's notes and error as log lines.

Chapter 3 live check (:mod:`.encounter_service`): ``~/assess_encounter`` judges a pair; with
``assess_pairs`` every assigned pair is judged every ``assess_period`` sim seconds on
``/pe/encounters``. Action ``~/solve_capture_game``: :mod:`.capture_game_action`.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Twist
from pe_ros_interfaces.msg import (
    AssignmentArray,
    FleetCommand,
    FleetState,
    ReachabilityPlan,
    ZermeloVoronoiCells,
)
from rclpy.node import Node
from rclpy.qos import QoSProfile

from .. import conversions as cv
from ..core.capture_game.front_snapshots import front_snapshots
from ..core.planners import planner_for, stochastic_note
from ..core.relay.capture_guarantee import check_scenario
from ..core.relay.zermelo_voronoi import ZermeloVoronoiDiagram
from ..core.sim.scenario import PURSUER, Scenario
from ..core.stochastic.stochastic_planner import diffusion_refusal
from ..scenario_file import ScenarioError
from ..viz.front_meshes import front_meshes
from . import common
from .capture_game_action import CaptureGameAction
from .encounter_service import EncounterService
from .fleet_arrays import (
    FleetStateLayout,
    assignment_array_cdr,
    fleet_command_msg,
    header_and_step,
    snapshot_from_cdr,
)
from .parameters import at_least, parameters_of
from .reach_parameters import ReachParameters


class Planner(CaptureGameAction, EncounterService, Node):
    """Node ``planner``: assignments and pursuit commands for every fleet state.

    Mode ``relay`` | ``zvd`` | ``reachability``. Subscribes to ``/pe/fleet/state`` (read from its
    CDR bytes, :mod:`.fleet_arrays`); publishes ``/pe/assignments`` (latched history),
    ``/pe/fleet/command`` (unless a controller steers; per pursuer ``/<id>/cmd_vel`` too with
    ``vehicle_commands``),
    ``/pe/zvd/cells``, ``/pe/reachability/plan`` and, with ``assess_pairs``, ``/pe/encounters``;
    serves ``~/reset`` (refused unless ``allow_reset`` is true at start), ``~/assess_encounter``
    and the action ``~/solve_capture_game`` (bad requests logged once per cause, then
    throttled).
    Reachability settings and ``front_snapshots`` can be set live.
    """

    def __init__(self, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__("planner", **kwargs)
        scenario = common.declare_scenario(self)
        params = self.params = parameters_of(
            self, apply=self._apply_live,
            restart_hint="restart the node; ~/reset loads another scenario")
        self.mode_override = params.declare("mode", "", "planner mode; empty = the scenario's")
        self.assess_pairs = params.declare(
            "assess_pairs", False, "judge every assigned pair by the chapter 3 linear-flow game")
        self.assess_period = params.declare("assess_period", 0.5,
                                            "sim seconds between assessments",
                                            check=at_least(0.0))
        self.cells_period = params.declare(
            "cells_period", 0.25, "sim seconds between Zermelo-Voronoi cell publications",
            check=at_least(0.0))
        self.reach = ReachParameters(params, scenario)
        self.front_count = params.declare(
            "front_snapshots", 5, "reachability: number of predicted times (evenly from the "
            "fronts' start to capture) at which the plan carries every front and the usable "
            "set", check=at_least(1), live=True)
        self.vehicle_commands = bool(params.declare(
            "vehicle_commands", False, "also publish each pursuer's command on /<id>/cmd_vel "
            "(Twist), for a simulator that takes no /pe/fleet/command"))
        # two threads by default: measured, the loop ran 2x faster than on the events
        # executor, whose own threads take the GIL from a 5 ms decision (docs/live_loop.md);
        # the capture-game solve runs in a thread of its own (_execute) on any executor
        common.declare_executor(self, "multi")
        self.next_assessment = self.next_cells = 0.0
        self.rejected = common.Rejections(self)
        self.last_snapshot = None
        self.last_step = -1
        self._commands0 = None     # state 0's FleetCommand, sent again if state 0 is re-sent
        self.cmd_pubs: dict[str, object] = {}
        self.layout: FleetStateLayout | None = None
        self.command_pub = self.create_publisher(FleetCommand, common.FLEET_COMMAND,
                                                 common.RELIABLE)
        self.cells_pub = self.create_publisher(ZermeloVoronoiCells, common.ZVD_CELLS,
                                               common.RELIABLE)
        # one plan per team (chapter 5) may go out at one state: keep one per evader
        self.plan_pub = self.create_publisher(
            ReachabilityPlan, common.REACHABILITY_PLAN,
            QoSProfile(depth=max(1, len(scenario.evaders)),
                       reliability=common.LATCHED.reliability, history=common.LATCHED.history,
                       durability=common.LATCHED.durability))
        # latched history: a listener whose match with us completes a few steps late (the
        # monitor, the bridge) still gets every decision from t = 0
        self.assign_pub = self.create_publisher(AssignmentArray, common.ASSIGNMENTS,
                                                common.LATCHED_LOG)
        self.create_subscription(FleetState, common.FLEET_STATE, self._on_state,
                                 common.RELIABLE, raw=True)
        common.serve_reset(self, self._reset)
        self._load(scenario)
        self.start_capture_game_action()
        self.start_encounter_service()

    async def _execute(self, handle):  # type: ignore[no-untyped-def,override]
        """The ``~/solve_capture_game`` goal (:meth:`CaptureGameAction._execute`) solved in a
        thread of its own and awaited: fleet states keep being planned, and a cancel request
        served, during a solve of seconds on any executor, the one-threaded events executor
        too (a solve run in the executor's thread held both back until it ended)."""
        import threading

        from rclpy.task import Future

        done: Future = Future()

        def solve() -> None:
            try:
                done.set_result(CaptureGameAction._execute(self, handle))
            except BaseException as exc:  # noqa: BLE001 - re-raised by the await below
                done.set_exception(exc)

        threading.Thread(target=solve, name="solve_capture_game", daemon=True).start()
        return await done

    # -- scenario and settings ---------------------------------------------------------
    def _load(self, scenario: Scenario) -> None:
        """Take ``scenario``; raises ScenarioError with nothing changed if it cannot be."""
        mode = self.mode_override or scenario.planner.mode
        refusal = diffusion_refusal(scenario, mode)
        if refusal:     # issue 14: refused, not planned on the mean
            raise ScenarioError(scenario.source, "flow.diffusion", refusal)
        try:
            settings = self.reach.settings_for(scenario)
        except ValueError as exc:
            raise ScenarioError(scenario.source, "planner", str(exc)) from None
        try:
            policy = planner_for(scenario, mode=mode, reachability=settings)
        except ValueError as exc:
            raise ScenarioError(scenario.source, "planner.mode", str(exc)) from None
        self.scenario, self.flow, self.mode = scenario, scenario.flow, mode
        self.roles = {v.id: v.role for v in scenario.vehicles}
        self.reach_settings, self.policy = settings, policy
        self.last_step, self.next_cells = -1, 0.0
        self.layout = None
        self.reach.report(settings)
        note = stochastic_note(scenario, mode, confidence=settings.confidence)
        if note:     # only a mode that plays Prop. 6.1's game gets here with a noisy flow
            self.get_logger().info(note)
        for v in scenario.pursuers if self.vehicle_commands else ():
            if v.id not in self.cmd_pubs:
                self.cmd_pubs[v.id] = common.vehicle_publisher(
                    self, Twist, common.cmd_vel_topic(v.id), common.RELIABLE)
        # Prop. 2.3 / Cor. 2.3: capture is guaranteed iff q_bar < u_bar - w_bar (eq. 32)
        guarantee = check_scenario(scenario, scenario.flow)
        if not guarantee.guaranteed:
            self.get_logger().warning(f"capture not guaranteed: {guarantee.message}")

    def _apply_live(self, changes: dict[str, object]) -> str | None:
        """``ros2 param set`` (values already checked): reachability settings and
        ``front_snapshots`` apply from the next fleet state, by a new planner."""
        try:
            settings = self.reach.change(self.scenario, changes)
        except (ValueError, TypeError) as exc:
            self.get_logger().error(f"parameter change refused: {exc}")
            return str(exc)
        self.front_count = int(changes.get("front_snapshots", self.front_count))  # type: ignore[call-overload]
        if settings != self.reach_settings:
            self.policy = planner_for(self.scenario, mode=self.mode, reachability=settings)
            self.reach_settings = settings
        return None

    def _reset(self, scenario: Scenario) -> str:
        self._load(scenario)
        return f"planning for {scenario.name}"

    # -- decisions ---------------------------------------------------------------------
    def _on_state(self, data: bytes) -> None:
        header, step = header_and_step(data)
        # fleet_sim re-sends state 0 until someone answers: plan each step only once, but send
        # the commands of state 0 again - a re-sent state 0 means they did not arrive (a
        # publisher matched after its first message; seen in-process under load)
        if step == self.last_step and step == 0:
            if self._commands0 is not None:
                self.command_pub.publish(self._commands0)
            return
        try:
            snap = snapshot_from_cdr(data, self.scenario.dimension, self.roles, self.layout)
        except cv.MalformedMessage as exc:
            # refused before planning, and the node keeps running (an exception here would
            # stop it: a NaN position made the relay planner raise)
            self.rejected(exc.cause, f"rejected fleet state {step}: {exc}")
            return
        if self.layout is None:       # the scenario's fleet, checked: later states read fast
            self.layout = FleetStateLayout(snap.ids, snap.roles, header.frame_id,
                                           self.scenario.dimension)
        try:
            decision = self.policy.plan(snap, self.flow)
        except Exception as exc:  # noqa: BLE001 - a state the checks let through must not stop us
            self.rejected("planning", f"fleet state {step} not planned: "
                          f"{type(exc).__name__}: {common.short(str(exc), 300)}")
            return
        self.last_step = step
        log = self.get_logger()
        for note in decision.notes:
            log.warning(f"{self.mode}: {note}", throttle_duration_sec=10.0)
        if decision.error:
            log.warning(f"{self.mode} replan failed, pursuers intercept: {decision.error}",
                        throttle_duration_sec=5.0)
        if self.scenario.planner.commands:          # else a controller node steers
            self._publish_commands(snap, decision, header, step)
        self.assign_pub.publish(assignment_array_cdr(decision, header.stamp, self.mode))
        self.last_snapshot = snap
        if decision.new_plan and decision.plan is not None:
            # a team plan (chapter 5) holds one plan per team; 3D fronts go out as meshes
            fronts = front_meshes if snap.positions.shape[1] == 3 else front_snapshots
            for p in getattr(decision.plan, "new_plans", (decision.plan,)):
                self.plan_pub.publish(self._plan_msg(p, fronts(
                    p.result, self.front_count, p.capture_radius, evader_id=p.evader_id)))
        if decision.diagram is not None and snap.time >= self.next_cells - 1e-9:
            self.next_cells = snap.time + self.cells_period
            where = dict(zip(snap.ids, snap.positions))
            self.cells_pub.publish(cv.zvd_cells_msg(
                self._in_domain(decision.diagram), header,
                {t: where[t] for t in decision.target_ids}))
        if self.assess_pairs and snap.time >= self.next_assessment - 1e-9:
            self.next_assessment = snap.time + self.assess_period
            self._publish_encounters(snap, decision.active_pursuer_of(), header)

    def _publish_commands(self, snap, decision, header, step: int) -> None:  # type: ignore[no-untyped-def]
        """Every pursuer's command of ``decision`` in one FleetCommand (u = 0 where the
        decision holds None), and per pursuer on ``/<id>/cmd_vel`` with ``vehicle_commands``."""
        d = snap.positions.shape[1]
        ids = [vid for vid, role in zip(snap.ids, snap.roles)
               if role == PURSUER and vid in decision.controls]
        u = np.zeros((len(ids), d))
        for k, vid in enumerate(ids):
            if decision.controls[vid] is not None:
                u[k] = np.asarray(decision.controls[vid], dtype=float)[:d]
        msg = fleet_command_msg(ids, u, header.stamp, step)
        self._commands0 = msg if step == 0 else None
        self.command_pub.publish(msg)
        for vid in ids:
            if vid in self.cmd_pubs:
                self.cmd_pubs[vid].publish(  # type: ignore[attr-defined]
                    cv.twist_msg(decision.controls[vid]))

    @staticmethod
    def _plan_msg(p, fronts):  # type: ignore[no-untyped-def]
        """The plan message of ``p`` (a ``Plan``); chapter 6's fields when it holds Prop.
        6.1's game (augmented sets at the fronts' times, ellipses at T)."""
        sto = getattr(p, "stochastic", None)
        if sto is None:
            return cv.reachability_plan_msg(p.result, p.evader_id, p.time, fronts)
        from ..core.stochastic.stochastic_planner import augmented_snapshots, vehicle_ellipses

        return cv.reachability_plan_msg(
            p.result, p.evader_id, p.time, fronts, stochastic=sto.result,
            augmented=augmented_snapshots(p.result, sto, fronts),
            ellipses=vehicle_ellipses(p.result, sto))

    def _in_domain(self, diagram: ZermeloVoronoiDiagram) -> ZermeloVoronoiDiagram:
        """The same diagram with its cells clipped to the scenario domain, as the message
        promises: a planner does not know the domain, so the decision's cells are clipped to
        a box around the pursuers, and a target near the domain's edge was in no cell."""
        return ZermeloVoronoiDiagram(diagram.generators, diagram.max_speed, diagram.flow,
                                     diagram.t, domain=self.scenario.domain, ids=diagram.ids,
                                     edge_step=diagram.edge_step)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run pe_ros planner`` / ``pe-ros run planner``."""
    return common.run_node(Planner, args)


if __name__ == "__main__":
    raise SystemExit(main())
