"""The planner's ``~/solve_capture_game`` action (chapter 4): a level-set solve of the
current fleet state with progress feedback; cancelling it stops the solve."""

from __future__ import annotations

import math
import time
from dataclasses import replace

from pe_ros_interfaces.action import SolveCaptureGame
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup

from .. import conversions as cv
from ..core.capture_game.reachability_planner import ReachabilityPlanner
from ..core.level_set.settings import preset as level_set_preset
from ..core.sim.scenario import EVADER
from . import common


class CaptureGameAction:
    """Mixin for the planner node: needs ``self.last_snapshot``, ``self.flow``,
    ``self.scenario``, ``self.reach_settings`` and ``self.rejected`` (a
    :class:`~pe_ros.nodes.common.Rejections`: bad goals are logged once per cause, then
    throttled)."""

    def start_capture_game_action(self) -> None:
        self._action = ActionServer(
            self, SolveCaptureGame, "~/solve_capture_game", self._execute,
            goal_callback=lambda goal: GoalResponse.ACCEPT,
            cancel_callback=lambda handle: CancelResponse.ACCEPT,
            callback_group=ReentrantCallbackGroup())

    def _execute(self, handle):  # type: ignore[no-untyped-def]
        goal = handle.request
        result = SolveCaptureGame.Result(capture_time=math.nan, status="error")
        snap = self.last_snapshot
        cause = "solve"
        try:
            cause = "no state"
            if snap is None:
                raise ValueError("no fleet state received yet")
            cause = "preset"
            preset = goal.preset or self.reach_settings.preset
            level_set_preset(preset)      # an unknown name: ValueError with the known ones
            cause = "evader"
            evader = goal.evader_id or next(
                (snap.ids[i] for i in snap.index(EVADER) if not snap.captured[i]), "")
            if evader not in snap.ids:
                raise ValueError(f"unknown or no free evader {common.short(goal.evader_id)!r}")
            cause = "pursuers"
            if goal.pursuer_ids:
                unknown = set(goal.pursuer_ids) - set(snap.ids)
                if unknown:
                    raise ValueError(
                        f"unknown pursuer(s) {common.short(str(sorted(unknown)))}")
                keep = {*goal.pursuer_ids, *(snap.ids[i] for i in snap.index(EVADER))}
                snap = snap.restricted(keep)
            cause = "solve"

            def progress(fraction: float, message: str) -> None:
                handle.publish_feedback(SolveCaptureGame.Feedback(
                    progress=float(fraction), message=message))

            planner = ReachabilityPlanner(self.scenario.domain,
                                          self.scenario.simulation.capture_radius,
                                          replace(self.reach_settings, preset=preset),
                                          progress=progress)
            tic = time.perf_counter()
            res = planner.solve(snap, self.flow, evader,
                                cancel=lambda: handle.is_cancel_requested)
            cv.capture_game_result(result, res, solve_secs=time.perf_counter() - tic)
        except ValueError as exc:
            result.success, result.message = False, str(exc)
            # once per cause, then throttled: a flood of bad goals wrote one line each
            self.rejected(f"solve_capture_game: {cause}",  # type: ignore[attr-defined]
                          f"solve_capture_game rejected: {common.short(str(exc), 300)}")
            handle.abort()
            return result
        if handle.is_cancel_requested or res.status == "cancelled":
            handle.canceled()
        else:
            handle.succeed()
        return result
