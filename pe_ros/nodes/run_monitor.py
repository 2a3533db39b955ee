"""run_monitor: watches a run and writes ``summary.json`` when it ends.

Listens to the run status, captures, assignments and fleet state; records every capture
(sim time, pursuer, evader, position) and every change of a target's active pursuer, and
on ``finished`` writes the summary into ``output_dir`` and (``exit_on_finish``) stops.

The summary's ``status`` is the run status's reason up to a ``:``: ``all_captured``,
``time_limit``, ``interrupted`` or ``stalled``; what follows the ``:`` (for ``stalled``: who
was silent, e.g. ``no command for 120 s from planner (p1, p2)``) goes into ``status_detail``.
"""

from __future__ import annotations

import json
from pathlib import Path

from pe_ros_interfaces.msg import AssignmentArray, CaptureEvent, FleetState, RunStatus
from rclpy.node import Node

from .. import conversions as cv
from ..core.sim.decision import AssignmentLog
from . import common
from .parameters import parameters_of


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
        self.finished = False
        self.pending: RunStatus | None = None
        self.summary_path: Path | None = None
        self.written = False
        self.status: str | None = None    # the summary's status once written
        self._reset_record()
        self.create_subscription(RunStatus, common.RUN_STATUS, self._on_status, common.LATCHED)
        self.create_subscription(CaptureEvent, common.CAPTURES, self._on_capture,
                                 common.LATCHED_LOG)
        self.create_subscription(AssignmentArray, common.ASSIGNMENTS, self._on_assignments,
                                 common.LATCHED_LOG)
        self.create_subscription(FleetState, common.FLEET_STATE, self._on_state,
                                 common.RELIABLE)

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
        self.write_timer = self.create_timer(0.5, self._write_summary)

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
