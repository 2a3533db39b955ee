"""pe_ros messages -> :class:`RerunLogger`, shared by the live bridge and bag conversion.

Works on any object with the fields of the pe_ros_interfaces messages: rclpy messages in
the live bridge, rosbags-decoded messages when a bag is converted offline.
"""

from __future__ import annotations

from .. import conversions as cv
from ..core.sim.decision import AssignmentLog
from ..topics import (
    ASSIGNMENTS,
    CAPTURES,
    ENCOUNTERS,
    FLEET_STATE,
    FLOW_GRID,
    REACHABILITY_PLAN,
    ZVD_CELLS,
)
from .rerun_logger import RerunLogger

TOPICS = (FLEET_STATE, FLOW_GRID, ASSIGNMENTS, CAPTURES, ENCOUNTERS, ZVD_CELLS,
          REACHABILITY_PLAN)


class MessageSink:
    """Draws pe_ros messages through a :class:`RerunLogger`: ``handle(topic, msg)`` dispatches by
    topic (:data:`TOPICS`; others are ignored) and logs each change of a target's active pursuer;
    ``flow_arrow_scale``: arrow length per m/s of flow [m]."""

    def __init__(self, logger: RerunLogger, *, flow_arrow_scale: float = 1.0) -> None:
        self.logger = logger
        self.arrow_scale = flow_arrow_scale
        self.log = AssignmentLog()
        self.handlers = {
            FLEET_STATE: self.fleet_state, FLOW_GRID: self.flow_grid,
            ASSIGNMENTS: self.assignments, CAPTURES: self.capture, ENCOUNTERS: self.encounters,
            ZVD_CELLS: self.zvd_cells, REACHABILITY_PLAN: self.reachability_plan,
        }

    def handle(self, topic: str, msg: object) -> None:
        handler = self.handlers.get(topic)
        if handler is not None:
            handler(msg)

    def fleet_state(self, msg) -> None:  # type: ignore[no-untyped-def]
        self.logger.log_fleet(cv.snapshot_from_msg(msg))

    def flow_grid(self, msg) -> None:  # type: ignore[no-untyped-def]
        self.logger.set_dimension(int(msg.dimension))
        pts, vel = cv.flow_grid_arrays(msg)
        self.logger.log_flow(cv.seconds_from_stamp(msg.header.stamp), pts, vel,
                             scale=self.arrow_scale)

    def assignments(self, msg) -> None:  # type: ignore[no-untyped-def]
        t = cv.seconds_from_stamp(msg.header.stamp)
        active = cv.active_pursuers(msg)
        self.logger.log_assignments(t, active, cv.predicted_capture_times(msg),
                                    cv.predicted_capture_points(msg))
        self.logger.log_standby_roles(t, cv.standby_roles(msg))
        self.logger.log_teams({a.pursuer_id: a.target_id for a in msg.assignments
                               if a.target_id})
        for time_, tgt, p in self.log.update(t, active):
            self.logger.log_assignment_change(time_, tgt, p)

    def capture(self, msg) -> None:  # type: ignore[no-untyped-def]
        self.logger.log_capture(cv.capture_from_msg(msg))

    def encounters(self, msg) -> None:  # type: ignore[no-untyped-def]
        self.logger.log_encounters(cv.seconds_from_stamp(msg.header.stamp),
                                   cv.encounters_from_msg(msg))

    def zvd_cells(self, msg) -> None:  # type: ignore[no-untyped-def]
        self.logger.log_zvd(cv.seconds_from_stamp(msg.header.stamp), *cv.zvd_cells_arrays(msg))

    def reachability_plan(self, msg) -> None:  # type: ignore[no-untyped-def]
        d = self.logger.dim         # known from the flow grid or the fleet state before
        snapshots, paths = cv.reachability_plan_arrays(msg, d)
        xf = cv.xyz(msg.capture_point, d)
        conf, prob, augmented, ellipses = (cv.stochastic_plan_arrays(msg) if d == 2
                                           else (float("nan"), float("nan"), (), {}))
        self.logger.log_reachability_plan(cv.seconds_from_stamp(msg.header.stamp), snapshots,
                                          paths, xf, evader_id=msg.evader_id,
                                          augmented=augmented, ellipses=ellipses,
                                          confidence=conf, probability=prob)
