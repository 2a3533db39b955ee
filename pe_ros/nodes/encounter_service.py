"""The planner's chapter 3 live check: ``~/assess_encounter`` and ``/pe/encounters``.

A pair is judged by the linear-flow game of the affine approximation of the flow around it
(:func:`pe_ros.core.linear_game.encounter_assessment.assess_pair`): capture or escape zone,
time to capture and the pursuer's optimal heading.
"""

from __future__ import annotations

from pe_ros_interfaces.msg import EncounterArray
from pe_ros_interfaces.srv import AssessEncounter

from .. import conversions as cv
from ..core.linear_game.encounter_assessment import assess_pair
from . import common


class EncounterService:
    """Mixin for the planner node: needs ``self.last_snapshot``, ``self.flow`` and
    ``self.rejected`` (a :class:`~pe_ros.nodes.common.Rejections`)."""

    def start_encounter_service(self) -> None:
        self.encounter_pub = self.create_publisher(  # type: ignore[attr-defined]
            EncounterArray, common.ENCOUNTERS, common.RELIABLE)
        self.create_service(AssessEncounter, "~/assess_encounter",  # type: ignore[attr-defined]
                            self._on_assess)

    def _publish_encounters(self, snap, active: dict[str, str], header) -> None:  # type: ignore[no-untyped-def]
        found = []
        for target, pursuer in sorted(active.items()):
            try:
                found.append((pursuer, target, assess_pair(snap, self.flow, pursuer, target)))
            except (KeyError, ValueError) as exc:
                self.get_logger().warning(f"cannot assess {pursuer}->{target}: {exc}",
                                          throttle_duration_sec=10.0)
        self.encounter_pub.publish(cv.encounter_array_msg(header, found))

    def _on_assess(self, req: AssessEncounter.Request,
                   res: AssessEncounter.Response) -> AssessEncounter.Response:
        # every refusal is logged through the node's Rejections, once per cause and then
        # throttled: a flood of bad requests wrote one WARN line each
        cause = None
        if self.last_snapshot is None:
            cause = "assess_encounter: no state"
            cv.assess_response(res, error="no fleet state received yet")
        else:
            try:
                a = assess_pair(self.last_snapshot, self.flow, req.pursuer_id, req.evader_id)
            except KeyError as exc:
                cause = "assess_encounter: unknown vehicle"
                cv.assess_response(res, error=f"unknown vehicle {exc}")
            except ValueError as exc:
                cause = "assess_encounter: invalid pair"
                cv.assess_response(res, error=str(exc))
            else:
                cv.assess_response(res, a)
        if cause is not None:
            self.rejected(cause,  # type: ignore[attr-defined]
                          f"assess_encounter rejected: {common.short(res.message, 300)}")
        return res
