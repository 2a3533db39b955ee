"""Offline closed loop: the fleet (:mod:`fleet`) driven by a planner, without ROS.

Follows the live system step for step: at each step time the planner decides from the
current fleet state, its commands are held for one dt, the fleet advances and captures are
tested. Run live in lockstep, the ROS nodes perform exactly this sequence.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .fleet import Capture, Fleet, FleetSnapshot
from ..flow.flow_field import FlowField
from ..relay.relay_pursuit import AssignmentLog, RelayDecision, relay_assignment
from .scenario import Scenario

Planner = Callable[[FleetSnapshot, FlowField], RelayDecision]


@dataclass(frozen=True)
class PursuitResult:
    success: bool                         # every evader captured before t_max
    status: str                           # "captured" | "time_limit"
    message: str
    captures: tuple[Capture, ...]
    assignment_changes: tuple[tuple[float, str, str], ...]   # (time, target, pursuer)
    times: NDArray[np.float64]            # (steps + 1,)
    positions: NDArray[np.float64]        # (steps + 1, n, d)
    ids: tuple[str, ...]
    steps: int
    wall_time: float = field(default=0.0)

    @property
    def capture_time(self) -> float:
        """Time the last evader was captured; inf if not all were."""
        return max(c.time for c in self.captures) if self.success else float("inf")


def simulate(
    scenario: Scenario,
    flow: FlowField,
    *,
    planner: Planner = relay_assignment,
    progress: Callable[[float], None] | None = None,
) -> PursuitResult:
    """Run the scenario to capture of all evaders or ``t_max``.

    To let a subset of pursuers play alone, pass ``scenario.with_pursuers(ids)``.
    """
    start = _time.perf_counter()
    fleet = Fleet(scenario, flow)
    log = AssignmentLog()
    times, positions = [fleet.time], [fleet.positions.copy()]
    while not fleet.done:
        snap = fleet.snapshot()
        decision = planner(snap, flow)
        log.update(snap.time, decision.active_pursuer_of())
        for pid, u in decision.controls.items():
            fleet.set_command(pid, u)
        fleet.step()
        times.append(fleet.time)
        positions.append(fleet.positions.copy())
        if progress is not None:
            progress(fleet.time)
    ok = fleet.evaders_left == 0
    msg = (f"all {len(scenario.evaders)} evaders captured by t = {fleet.time:.3f} s" if ok
           else f"{fleet.evaders_left} evader(s) free at the time limit t = {fleet.time:.3f} s")
    return PursuitResult(
        success=ok, status="captured" if ok else "time_limit", message=msg,
        captures=tuple(fleet.captures), assignment_changes=tuple(log.changes),
        times=np.array(times), positions=np.array(positions), ids=fleet.ids,
        steps=fleet.step_index, wall_time=_time.perf_counter() - start,
    )
