"""gtddp_controller: steers assigned pursuers (and optimal evaders) by GT-DDP (chapter 7).

For every fleet state it takes the planner's assignments of that state (or, if they do not
come within ``assignment_wait`` wall seconds, the latest ones) as the upstream decision of
the scenario's controller (:func:`pe_ros.core.planners.controller_for`,
:class:`~pe_ros.core.gtddp.receding_horizon.GtddpSteering`) and publishes its decision: a
``/<id>/cmd_vel`` for every pursuer and every evader of ``controller.optimal_evaders`` (u = 0
where the decision has none), so a lockstep fleet always gets an answer, and each predicted
trajectory on ``/pe/gtddp/<pursuer>/path`` (``nav_msgs/Path``).
"""

from __future__ import annotations

import math
import time

from geometry_msgs.msg import Twist
from nav_msgs.msg import Path
from pe_ros_interfaces.msg import AssignmentArray, FleetState
from rclpy.node import Node

from .. import conversions as cv
from ..core.planners import controller_for
from . import common
from .parameters import parameters_of
from .wall_timers import wall_timer


def path_topic(pursuer_id: str) -> str:
    """``/pe/gtddp/<pursuer>/path``: the pursuer's predicted GT-DDP trajectory (nav_msgs/Path)."""
    return f"/pe/gtddp/{pursuer_id}/path"


class GtddpController(Node):
    """Node ``gtddp_controller``: receding-horizon GT-DDP steering (chapter 7).

    The planner's assignments are the upstream decision of the scenario's controller. Subscribes to
    ``/pe/fleet/state`` and ``/pe/assignments``; publishes ``/<id>/cmd_vel`` for every pursuer and
    optimal evader, and :func:`path_topic` per pursuer. Raises ValueError if the scenario has no
    controller.
    """

    def __init__(self, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__("gtddp_controller", **kwargs)
        self.scenario = sc = common.declare_scenario(self)
        c = sc.controller
        params = parameters_of(self)
        overrides = {}
        for name, text in (("horizon", "horizon [s]"), ("period", "sim seconds between "
                           "re-solves"), ("gamma", "gamma"), ("iterations", "GT-DDP "
                           "iterations per solve")):
            default = getattr(c, name)
            value = params.declare(name, -1 if name == "iterations" else -1.0,
                                   f"{text}; negative = scenario value ({default})")
            if value > 0 or (value == 0 and name != "iterations"):
                overrides[name] = value
        self.steering = controller_for(sc, **overrides)
        if self.steering is None:
            raise ValueError(f"scenario {sc.name} has no controller (controller.type: none)")
        self.assignment_wait = 0.5
        self.roles = {v.id: v.role for v in sc.vehicles}
        self.rejected = common.Rejections(self)
        self.steering.warm_up(sc.flow)    # compile before the fleet starts waiting for us
        self.cmd_pubs = {vid: self.create_publisher(Twist, common.cmd_vel_topic(vid),
                                                    common.RELIABLE)
                         for vid in [v.id for v in sc.pursuers] + list(c.optimal_evaders)}
        self.path_pubs = {v.id: self.create_publisher(Path, path_topic(v.id), common.SENSOR)
                          for v in sc.pursuers}
        self.assignments: AssignmentArray | None = None
        self.pending: FleetState | None = None
        self.pending_since = 0.0
        self.create_subscription(AssignmentArray, common.ASSIGNMENTS, self._on_assignments,
                                 common.RELIABLE)
        self.create_subscription(FleetState, common.FLEET_STATE, self._on_state,
                                 common.RELIABLE)
        wall_timer(self, 0.1, self._on_timer)      # a watchdog on wall time (time.monotonic)
        s = self.steering.settings
        self.get_logger().info(
            f"GT-DDP controller: horizon {s.horizon} s, period {s.period} s, "
            f"{s.solver.n_steps} steps, {s.solver.max_iterations} iterations, optimal "
            f"evaders {list(c.optimal_evaders)}")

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
        try:        # the planner's checks: the scenario's fleet, finite, known roles
            snap = cv.checked_snapshot(msg, self.scenario.dimension, self.roles)
            if not math.isfinite(snap.time):
                raise cv.MalformedMessage("time", "non-finite time")
        except cv.MalformedMessage as exc:
            self.rejected(exc.cause, f"rejected fleet state {msg.step}: {exc}")
            return
        try:
            upstream = (cv.decision_from_msg(assignments) if assignments is not None
                        else None)
            decision = self.steering.plan(snap, self.scenario.flow, upstream=upstream)
        except Exception as exc:  # noqa: BLE001 - a state the checks let through must not stop us
            self.rejected("control", f"fleet state {msg.step} not controlled: "
                          f"{type(exc).__name__}: {common.short(str(exc), 300)}")
            return
        if decision.error:
            self.get_logger().error(decision.error)
        for note in decision.notes:
            self.get_logger().debug(note)
        frame = msg.header.frame_id or "world"
        for pid, path in decision.paths.items():
            self.path_pubs[pid].publish(cv.path_msg(path.times, path.positions,
                                                    path.headings, frame))
        for vid, pub in self.cmd_pubs.items():
            pub.publish(cv.twist_msg(decision.controls.get(vid)))


def _same_stamp(state: FleetState, assignments: AssignmentArray) -> bool:
    return cv.stamp_nanos(state.header.stamp) == cv.stamp_nanos(assignments.header.stamp)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run pe_ros gtddp_controller`` / ``pe-ros run gtddp_controller``."""
    return common.run_node(GtddpController, args)


if __name__ == "__main__":
    raise SystemExit(main())
