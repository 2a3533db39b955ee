"""gtddp_controller: steers assigned pursuers (and optimal evaders) by GT-DDP (chapter 7).

For every fleet state it takes the planner's assignments of that state (or, if they do not
come within ``assignment_wait`` wall seconds, the latest ones), updates the receding-
horizon game of every assigned pursuer-evader pair (section 7.4.3 in the scenario's flow,
:mod:`pe_ros.core.gtddp.flow_pursuit_game`) and publishes ``/<id>/cmd_vel`` for every pursuer
(u = 0 when unassigned) and every evader of ``controller.optimal_evaders`` (the maximising
heading; an unchased one flees its nearest pursuer), so a lockstep fleet always gets an
answer. Predicted trajectories go to ``/pe/gtddp/<pursuer>/path`` (``nav_msgs/Path``) after
each re-solve.
"""

from __future__ import annotations

import math
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Path
from rclpy.node import Node

from pe_ros_interfaces.msg import AssignmentArray, FleetState

from .. import conversions as cv
from ..core.gtddp.flow_pursuit_game import FlowFieldPursuitGame
from ..core.gtddp.receding_horizon import (
    RecedingHorizonPursuit, RecedingHorizonSettings, flee_heading,
)
from ..core.gtddp.gtddp import GTDDPResult, GTDDPSettings, solve_gtddp
from . import common


def path_topic(pursuer_id: str) -> str:
    return f"/pe/gtddp/{pursuer_id}/path"


class GtddpController(Node):
    def __init__(self, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__("gtddp_controller", **kwargs)
        self.scenario = sc = common.declare_scenario(self)
        c = sc.controller

        def param(name: str, default: float, text: str) -> float:
            value = float(self.declare_parameter(name, -1.0, common.describe(
                f"{text}; negative = scenario value ({default})")).value)
            return default if value < 0 else value

        iterations = int(self.declare_parameter("iterations", -1, common.describe(
            f"GT-DDP iterations per solve; negative = scenario value ({c.iterations})")).value)
        self.settings = RecedingHorizonSettings(
            horizon=param("horizon", c.horizon, "horizon [s]"),
            period=param("period", c.period, "sim seconds between re-solves"),
            solver=GTDDPSettings(n_steps=c.n_steps, gamma=param("gamma", c.gamma, "gamma"),
                                 max_iterations=iterations if iterations > 0 else c.iterations))
        self.assignment_wait = 0.5
        flow = sc.flow
        self.core = RecedingHorizonPursuit(
            flow, self.settings, in_flow={v.id: v.affected_by_flow for v in sc.vehicles})
        self._warm_up(flow)
        self.optimal_evaders = tuple(c.optimal_evaders)
        self.speeds = {v.id: v.max_speed for v in sc.vehicles}
        self.cmd_pubs = {vid: self.create_publisher(Twist, common.cmd_vel_topic(vid),
                                                    common.RELIABLE)
                         for vid in [v.id for v in sc.pursuers] + list(self.optimal_evaders)}
        self.path_pubs = {v.id: self.create_publisher(Path, path_topic(v.id), common.SENSOR)
                          for v in sc.pursuers}
        self.assignments: AssignmentArray | None = None
        self.pending: FleetState | None = None
        self.pending_since = 0.0
        self.create_subscription(AssignmentArray, common.ASSIGNMENTS, self._on_assignments,
                                 common.RELIABLE)
        self.create_subscription(FleetState, common.FLEET_STATE, self._on_state,
                                 common.RELIABLE)
        self.create_timer(0.1, self._on_timer)
        self.get_logger().info(
            f"GT-DDP controller: horizon {self.settings.horizon} s, period "
            f"{self.settings.period} s, {c.n_steps} steps, "
            f"{self.settings.solver.max_iterations} iterations, optimal evaders "
            f"{list(self.optimal_evaders)}")

    def _warm_up(self, flow) -> GTDDPResult:  # type: ignore[no-untyped-def]
        """Load (or compile) the numba kernels before the fleet starts waiting for us."""
        game = FlowFieldPursuitGame(flow, pursuer_speed=1.0, evader_speed=0.5)
        return solve_gtddp(game, [0.0, 0.0, 1.0, 1.0], 0.0, 0.5, u_init=0.78, v_init=0.78,
                           settings=GTDDPSettings(n_steps=4, max_iterations=1))

    # -- inputs ------------------------------------------------------------------------
    def _on_assignments(self, msg: AssignmentArray) -> None:
        self.assignments = msg
        if self.pending is not None and _same_stamp(self.pending, msg):
            self._act(self.pending, msg)

    def _on_state(self, msg: FleetState) -> None:
        if self.pending is not None:     # the previous state never got its assignments
            self._act(self.pending, self.assignments)
        self.pending, self.pending_since = msg, time.monotonic()
        if self.assignments is not None and _same_stamp(msg, self.assignments):
            self._act(msg, self.assignments)

    def _on_timer(self) -> None:
        if self.pending is not None and time.monotonic() - self.pending_since > \
                self.assignment_wait:
            self.get_logger().warning("no assignments for the latest state: using older ones")
            self._act(self.pending, self.assignments)

    # -- control -----------------------------------------------------------------------
    def _act(self, msg: FleetState, assignments: AssignmentArray | None) -> None:
        self.pending = None
        snap = cv.snapshot_from_msg(msg)
        if not (np.all(np.isfinite(snap.positions)) and math.isfinite(snap.time)):
            self.get_logger().error(f"rejected fleet state {msg.step}: non-finite data")
            return
        active_of = cv.active_pursuers(assignments) if assignments is not None else {}
        try:
            commands = self.core.update(snap, active_of)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            self.get_logger().error(f"GT-DDP failed at t={snap.time:.3f}: {exc}; u = 0")
            commands = []
        headings: dict[str, float | None] = {v.id: None for v in self.scenario.pursuers}
        for ev in self.optimal_evaders:
            free = ev in snap.ids and not snap.captured[snap.ids.index(ev)]
            headings[ev] = flee_heading(snap, ev) if free else None
        for pc in commands:
            headings[pc.pursuer_id] = pc.u
            if pc.evader_id in self.optimal_evaders:
                headings[pc.evader_id] = pc.v
            if pc.resolved and pc.plan is not None:
                self.path_pubs[pc.pursuer_id].publish(_path(pc.plan, msg.header.frame_id))
            elif pc.resolved:
                self.get_logger().debug(f"{pc.pursuer_id}: no saddle point, line of sight")
        for vid, pub in self.cmd_pubs.items():
            twist = Twist()
            h = headings.get(vid)
            if h is not None and math.isfinite(h):
                twist.linear.x = self.speeds[vid] * math.cos(h)
                twist.linear.y = self.speeds[vid] * math.sin(h)
            pub.publish(twist)


def _same_stamp(state: FleetState, assignments: AssignmentArray) -> bool:
    return cv.stamp_nanos(state.header.stamp) == cv.stamp_nanos(assignments.header.stamp)


def _path(plan: GTDDPResult, frame_id: str) -> Path:
    """Predicted pursuer positions ``plan.x[:, :2]`` at the plan's times."""
    msg = Path()
    msg.header.stamp = cv.stamp_from_seconds(float(plan.t[0]))
    msg.header.frame_id = frame_id or "world"
    for t, x, u in zip(plan.t, plan.x, plan.u[:, 0]):
        pose = PoseStamped()
        pose.header.stamp = cv.stamp_from_seconds(float(t))
        pose.header.frame_id = msg.header.frame_id
        pose.pose.position = cv.point((float(x[0]), float(x[1])))
        pose.pose.orientation.z, pose.pose.orientation.w = math.sin(u / 2), math.cos(u / 2)
        msg.poses.append(pose)
    return msg


def main(args: list[str] | None = None) -> int:
    return common.run_node(GtddpController, args)


if __name__ == "__main__":
    raise SystemExit(main())
