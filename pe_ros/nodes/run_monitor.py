"""run_monitor: watches a run and writes ``summary.json`` when it ends.

Listens to the run status, captures, assignments and fleet state; records every capture
(sim time, pursuer, evader, position) and every change of a target's active pursuer, and
on ``finished`` writes the summary into ``output_dir`` and (``exit_on_finish``) stops.

The summary's ``status`` is the run status's reason up to a ``:``: ``all_captured``,
``time_limit``, ``interrupted`` or ``stalled``; what follows the ``:`` (for ``stalled``: who
was silent, e.g. ``no command for 120 s from planner (p1, p2)``) goes into ``status_detail``.

The run's status, captures and fleet state are taken only from ``run_publishers`` (default
``fleet_sim``), the assignments only from ``assignment_publishers`` (default ``planner``);
``"*"`` accepts anyone (pe_ros/nodes/command_guard.py: the sender is found by publisher GID
and the ROS graph). A stranger's ``finished`` status ended the summary early and its
captures and assignments went into it. A message whose sender the graph does not name yet
is held (up to ``HOLD_SECONDS``, in order) rather than dropped: a latched status is sent
once. What was ignored, per sender, is in the summary's ``ignored_messages``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

from pe_ros_interfaces.msg import AssignmentArray, CaptureEvent, FleetState, RunStatus
from rclpy.node import Node

from .. import conversions as cv
from ..core.sim.decision import AssignmentLog
from . import common
from .command_guard import CommandGuard
from .parameters import parameters_of
from .wall_timers import wall_timer

#: wall seconds a message of a sender the ROS graph does not name yet is held
HOLD_SECONDS = 5.0
#: messages held at most (then the oldest are refused)
MAX_HELD = 1000


class RunMonitor(Node):
    """Node ``run_monitor``: writes ``<output_dir>/summary.json`` when the run ends.

    Records the captures and each change of a target's active pursuer; writes the summary
    (``summary_path``) once ``/pe/run/status`` reports the run finished and, with
    ``exit_on_finish``, then sets ``finished``. Subscribes to ``/pe/run/status``, ``/pe/captures``,
    ``/pe/assignments`` and ``/pe/fleet/state``; ``last_time`` is the latest fleet state's time
    [s].
    """

    def __init__(self, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__("run_monitor", **kwargs)
        p = parameters_of(self).declare
        self.output_dir = Path(p("output_dir", "runs/latest", "where summary.json goes"))
        self.exit_on_finish = p("exit_on_finish", True, "stop the node once the run ended")
        self.scenario_name = p("scenario", "", "scenario name written into the summary")
        sim = p("run_publishers", ["fleet_sim"], "nodes whose /pe/run/status, /pe/captures "
                "and /pe/fleet/state are taken ('*' = anyone)")
        planner = p("assignment_publishers", ["planner"],
                    "nodes whose /pe/assignments are taken ('*' = anyone)")
        self.guard = CommandGuard(self, {
            common.RUN_STATUS: common.node_names(sim), common.CAPTURES: common.node_names(sim),
            common.FLEET_STATE: common.node_names(sim),
            common.ASSIGNMENTS: common.node_names(planner)})
        self.rejected = common.Rejections(self)
        self.held: list[tuple[float, str, object, object, Callable]] = []  # type: ignore[type-arg]
        self.finished = False
        self.pending: RunStatus | None = None
        self.summary_path: Path | None = None
        self.written = False
        self.status: str | None = None    # the summary's status once written
        self._reset_record()
        for msg_type, topic, handler, qos in (
                (RunStatus, common.RUN_STATUS, self._on_status, common.LATCHED),
                (CaptureEvent, common.CAPTURES, self._on_capture, common.LATCHED_LOG),
                (AssignmentArray, common.ASSIGNMENTS, self._on_assignments, common.LATCHED_LOG),
                (FleetState, common.FLEET_STATE, self._on_state, common.RELIABLE)):
            self.create_subscription(msg_type, topic, self._from_publisher(topic, handler), qos)
        wall_timer(self, 0.1, self._release_held)

    def _from_publisher(self, topic: str, handler: Callable):  # type: ignore[no-untyped-def,type-arg]
        """``handler`` for the messages of ``topic``'s assigned publishers only."""
        def on_msg(msg, info) -> None:  # type: ignore[no-untyped-def]
            if any(t == topic for _, t, _, _, _ in self.held):   # keep the order
                self._hold(topic, msg, info, handler)
                return
            verdict = self.guard.verdict(topic, topic, info)
            if verdict is None:
                self._hold(topic, msg, info, handler)
            elif verdict:
                handler(msg)
            else:
                self._refuse(topic, self.guard.sender(topic, info))
        return on_msg

    def _hold(self, topic: str, msg, info, handler) -> None:  # type: ignore[no-untyped-def]
        if len(self.held) >= MAX_HELD:
            _, old_topic, _, _, _ = self.held.pop(0)
            self._refuse(old_topic, None)
        self.held.append((time.monotonic() + HOLD_SECONDS, topic, msg, info, handler))

    def _release_held(self) -> None:
        """Decide the held messages whose senders the graph now names, in order per topic;
        refuse those held longer than ``HOLD_SECONDS``."""
        now, keep, blocked = time.monotonic(), [], set()
        for item in self.held:
            deadline, topic, msg, info, handler = item
            verdict = None if topic in blocked else self.guard.verdict(topic, topic, info)
            if verdict is None and now < deadline:
                keep.append(item)
                blocked.add(topic)
            elif verdict:
                handler(msg)
            else:
                self._refuse(topic, self.guard.sender(topic, info))
        self.held = keep

    def _refuse(self, topic: str, who: str | None) -> None:
        self.rejected(f"{topic} not from its publisher",
                      self.guard.refuse(topic, who, what="a message on"))

    def _reset_record(self) -> None:
        self.captures: dict[str, dict] = {}
        self.log = AssignmentLog()
        self.last_time = 0.0
        self.steps = 0

    def _on_state(self, msg: FleetState) -> None:
        self.last_time = cv.seconds_from_stamp(msg.header.stamp)
        self.steps = msg.step

    def _on_capture(self, msg: CaptureEvent) -> None:
        c = cv.capture_from_msg(msg)
        self.captures.setdefault(c.evader_id, {
            "time": c.time, "pursuer": c.pursuer_id, "evader": c.evader_id,
            "position": list(c.position), "distance": c.distance,
        })

    def _on_assignments(self, msg: AssignmentArray) -> None:
        self.log.update(cv.seconds_from_stamp(msg.header.stamp), cv.active_pursuers(msg))

    def _on_status(self, msg: RunStatus) -> None:
        if msg.reason == "reset":
            self._reset_record()
            return
        if not msg.finished or self.finished or self.pending is not None:
            return
        # Captures and the last assignments travel on other topics and may still be in
        # flight: write the summary a moment later.
        self.pending = msg
        self.write_timer = wall_timer(self, 0.5, self._write_summary)

    def _write_summary(self) -> None:
        self.write_timer.cancel()
        msg = self.pending
        if msg is None:
            return
        captures = sorted(self.captures.values(), key=lambda c: (c["time"], c["evader"]))
        status, _, detail = msg.reason.partition(":")
        summary = {
            "scenario": self.scenario_name,
            "status": status.strip(),
            **({"status_detail": detail.strip()} if detail.strip() else {}),
            "end_time": cv.seconds_from_stamp(msg.header.stamp),
            "steps": int(msg.steps),
            "evaders_left": int(msg.evaders_left),
            "capture_time": max((c["time"] for c in captures), default=None)
            if msg.evaders_left == 0 else None,
            "captures": captures,
            "assignment_changes": [
                {"time": t, "target": tgt, "pursuer": p} for t, tgt, p in self.log.changes],
            **({"ignored_messages": {k.lstrip("/"): n for k, n in self.guard.ignored.items()}}
               if self.guard.ignored else {}),
        }
        self.output_dir.mkdir(parents=True, exist_ok=True)
        self.summary_path = self.output_dir / "summary.json"
        self.summary_path.write_text(json.dumps(summary, indent=2) + "\n")
        self.get_logger().info(f"run {msg.reason}; summary written to {self.summary_path}")
        self.pending = None
        self.written = True
        self.status = msg.reason
        if self.exit_on_finish:
            self.finished = True


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run pe_ros run_monitor`` / ``pe-ros run run_monitor``."""
    return common.run_node(RunMonitor, args)


if __name__ == "__main__":
    raise SystemExit(main())
