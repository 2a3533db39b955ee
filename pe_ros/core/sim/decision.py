"""What a planner decides at one fleet state: one :class:`Decision` type for every mode.

Every planning mode (relay, zvd, reachability) and the GT-DDP controller return a
:class:`Decision` (the contract is :class:`pe_ros.core.planners.Planner`): velocity commands
for the vehicles the planner steers, one :class:`Assignment` per pursuer with its
:class:`Role`, what the planner wants reported (``notes``, ``error``) and optional payloads
that a viewer or a node publishes as they are (``diagram``, ``plan``, ``paths``). The fleet,
the offline closed loop and the ROS nodes read these fields and nothing else.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np
from numpy.typing import NDArray


class Role(str, Enum):
    """A pursuer's role in a decision (section 2.3 relay, section 4.4.2 classification).

    ``ACTIVE``: chasing its target. ``IDLE``: no target, holds u = 0 (eq. 11).
    ``GUARD``: in the game but not at X_f (its front touches the evader's usable set
    elsewhere). ``REDUNDANT``: removing it does not change the capture time (Def. 4.5).
    The values are the strings used in messages, JSON and logs.
    """

    ACTIVE = "active"
    IDLE = "idle"
    GUARD = "guard"
    REDUNDANT = "redundant"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class Assignment:
    """One pursuer's part in a decision."""

    pursuer_id: str
    target_id: str                       # "" when idle
    role: Role
    time_to_intercept: float             # [s] from the decision time; nan when idle
    intercept_point: tuple[float, ...]   # [m] predicted intercept / capture point; nan if idle

    @classmethod
    def idle(cls, pursuer_id: str, dimension: int) -> Assignment:
        return cls(pursuer_id, "", Role.IDLE, float("nan"), (float("nan"),) * dimension)


@dataclass(frozen=True)
class PredictedPath:
    """A trajectory a planner predicts for one vehicle: ``times`` (n,) [s], ``positions``
    (n, d) [m] and, where the planner has them, ``headings`` (n,) [rad]."""

    times: NDArray[np.float64]
    positions: NDArray[np.float64]
    headings: NDArray[np.float64] | None = None


@dataclass(frozen=True)
class Decision:
    """A planner's answer to one fleet state at simulation time ``time`` [s].

    * ``controls``: vehicle id -> u [m/s] (relative to the flow) for every vehicle the
      planner steers; a vehicle without an entry is not this planner's to command.
    * ``assignments``: one per pursuer, in the snapshot's order.
    * ``target_ids``: the free evaders the decision considered.
    * ``notes``: warnings of the solve behind the decision (for the caller to log);
      ``error``: why the planner could not solve and fell back (None if it did not).
    * payloads (None / empty when the mode has none): ``diagram``, the Zermelo-Voronoi
      diagram of the pursuers (:class:`~pe_ros.core.relay.zermelo_voronoi.ZermeloVoronoiDiagram`,
      zvd mode); ``plan``, the capture-game plan in force (reachability mode) with
      ``new_plan`` True when it was made at this call; ``paths``, trajectories predicted at
      this call (GT-DDP).
    """

    time: float
    assignments: tuple[Assignment, ...]
    controls: Mapping[str, NDArray[np.float64]]
    target_ids: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    error: str | None = None
    diagram: Any = None
    plan: Any = None
    new_plan: bool = False
    paths: Mapping[str, PredictedPath] = field(default_factory=dict)

    def active_pursuer_of(self) -> dict[str, str]:
        """target id -> active pursuer id."""
        return {a.target_id: a.pursuer_id for a in self.assignments if a.role == Role.ACTIVE}


class AssignmentLog:
    """Records every change of a target's active pursuer (the switches of section 2.7)."""

    def __init__(self) -> None:
        self.current: dict[str, str] = {}
        self.changes: list[tuple[float, str, str]] = []   # (time, target id, pursuer id)

    def update(self, time: float, active_of: dict[str, str]) -> list[tuple[float, str, str]]:
        new = [(time, tgt, p) for tgt, p in sorted(active_of.items())
               if self.current.get(tgt) != p]
        self.current.update(active_of)
        self.changes.extend(new)
        return new
