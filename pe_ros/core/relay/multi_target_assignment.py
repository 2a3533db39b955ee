"""Sequential (relay) assignment of pursuers to targets, sections 2.4 and 2.6.

The Zermelo-Voronoi cell that holds a target is, by Definition 2.1, the cell of the
pursuer with the smallest time-to-intercept (eq. 7) of the target's current position; the
assignment therefore works on the TTI matrix T[i, j] and never needs the cell polygons
(:mod:`pe_ros.core.relay.zermelo_voronoi` draws them, and its tests check that both agree).

* **One target** (section 2.4): the pursuer whose cell holds the target is active.
* **Method I** (section 2.6): each target is paired with the pursuer whose cell holds it;
  a pursuer paired with several targets chases the one it reaches first; the other targets
  are not pursued for now.
* **Method II** (section 2.6, steps a-e): as Method I, then the targets left without a
  pursuer are re-paired in the ZVD of the pursuers not yet assigned, round after round,
  until every target has its own pursuer (or no pursuer is left when m > n).

Active pursuers steer with the chosen law - Zermelo (eqs. 8-9, 20) or ROLS (eqs. 13-14) -
and every other pursuer holds u = 0 and drifts (eq. 11). Captured targets leave the set
and the pursuers keep hunting (section 2.6).

Pruning: the TTI of a pair is bracketed by [|Y| / (u + w_bar), |Y| / (u - w_bar)]; a pair
whose lower bound exceeds the smallest upper bound for that target cannot be the nearest,
so its eq. (7) is never solved. The result is identical; ``prune=False`` solves all pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..flow.flow_field import FlowField
from ..planners import Planner
from ..sim.closed_loop import PursuitResult, simulate
from ..sim.decision import Assignment, Decision, Role
from ..sim.fleet import FleetSnapshot
from ..sim.scenario import EVADER, PURSUER, Scenario
from .relay_pursuit import time_to_intercept_matrix
from .rols import rols_control
from .zermelo import solve_intercept_pairs
from .zermelo_voronoi import ZermeloVoronoiDiagram

METHODS = ("I", "II")
LAWS = ("zermelo", "rols")


@dataclass(frozen=True)
class AssignmentSettings:
    """Planner settings; built once at the edge (scenario file, ROS parameters)."""

    method: str = "II"                # "I" | "II" (section 2.6)
    law: str = "zermelo"              # "zermelo" (eqs. 8-9) | "rols" (eqs. 13-14)
    diagram: bool = True              # attach the (lazily built) ZVD to each decision
    prune: bool = True                # skip pairs that provably are not the nearest

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"unknown method {self.method!r} (known: {', '.join(METHODS)})")
        if self.law not in LAWS:
            raise ValueError(f"unknown law {self.law!r} (known: {', '.join(LAWS)})")


@dataclass(frozen=True)
class TargetAssignment:
    """Who chases whom at one instant; indices into the pursuer / target arrays."""

    chased_by: NDArray[np.intp]       # (m,) active pursuer of each target, -1 if none
    paired_with: NDArray[np.intp]     # (m,) pursuer whose full-set ZV cell holds target j
    chases: NDArray[np.intp]          # (n,) target chased by each pursuer, -1 if idle
    rounds: int                       # ZVD partitions used (1 for Method I)
    time: NDArray[np.float64]         # (n, m) TTI [s]; nan where never solved (pruned)
    control: NDArray[np.float64]      # (n, m, d) Zermelo control (eq. 20); nan where pruned
    solved_pairs: int


class _InterceptTable:
    """TTI of pairs solved on demand (eq. 7), with the bracket of the module docstring."""

    def __init__(self, P: NDArray[np.float64], u: NDArray[np.float64],
                 E: NDArray[np.float64], flow: FlowField, t: float, *, prune: bool) -> None:
        n, m, d = len(P), len(E), P.shape[1]
        self.P, self.u, self.E, self.flow, self.t = P, u, E, flow, t
        self.T = np.full((n, m), np.nan)
        self.U = np.full((n, m, d), np.nan)
        self.uniform = flow.is_uniform
        if not self.uniform or not prune:
            self.T, self.U = time_to_intercept_matrix(P, u, E, flow, t)
            self.lo = self.hi = self.T
            return
        self.w_bar = flow.speed_bound()
        if n and not np.all(u > self.w_bar):
            raise ValueError(
                f"pursuer max speed {float(u.min()):.6g} must exceed the flow bound "
                f"w_bar = {self.w_bar:.6g} (eq. 5)")
        r = np.linalg.norm(E[None, :, :] - P[:, None, :], axis=-1)
        self.lo = r / (u[:, None] + self.w_bar)
        self.hi = r / (u[:, None] - self.w_bar)

    def solve(self, mask: NDArray[np.bool_]) -> None:
        todo = mask & np.isnan(self.T)
        if not todo.any():
            return
        i, j = np.nonzero(todo)
        T, U, *_ = solve_intercept_pairs(self.E[j] - self.P[i], self.u[i], self.flow, self.t,
                                         self.w_bar)
        self.T[i, j] = T
        self.U[i, j] = U

    def nearest(self, cols: NDArray[np.intp], available: NDArray[np.bool_]
                ) -> NDArray[np.intp]:
        """For each target column, the available pursuer with the smallest TTI."""
        if len(cols) == 0:
            return np.zeros(0, dtype=np.intp)
        hi = np.where(available[:, None], self.hi[:, cols], np.inf)
        cand = available[:, None] & (self.lo[:, cols] <= hi.min(axis=0))
        mask = np.zeros_like(self.T, dtype=bool)
        mask[:, cols] = cand
        self.solve(mask)
        T = np.where(cand, self.T[:, cols], np.inf)
        return np.argmin(T, axis=0).astype(np.intp)


def assign_targets(
    pursuers: NDArray[np.float64], max_speeds: NDArray[np.float64],
    targets: NDArray[np.float64], flow: FlowField, t: float,
    *, method: str = "II", prune: bool = True,
) -> TargetAssignment:
    """Method I or II of section 2.6 at time ``t`` (one target: section 2.4).

    pursuers: (n, d), max_speeds: (n,), targets: (m, d) free targets' current positions.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r} (known: {', '.join(METHODS)})")
    P = np.asarray(pursuers, dtype=float)
    E = np.asarray(targets, dtype=float)
    u = np.asarray(max_speeds, dtype=float)
    n, m = len(P), len(E)
    tab = _InterceptTable(P, u, E, flow, t, prune=prune)
    chased_by = np.full(m, -1, dtype=np.intp)
    chases = np.full(n, -1, dtype=np.intp)
    available = np.ones(n, dtype=bool)
    free = np.arange(m, dtype=np.intp)
    paired_with = np.full(m, -1, dtype=np.intp)
    rounds = 0
    while len(free) and available.any():
        rounds += 1
        pair = tab.nearest(free, available)               # steps a-b / d: cell membership
        if rounds == 1:
            paired_with[free] = pair
        for i in np.unique(pair):                          # step c
            cols = free[pair == i]
            j = int(cols[np.argmin(tab.T[i, cols])])
            chases[i], chased_by[j] = j, i
            available[i] = False
        free = free[chased_by[free] < 0]
        if method == "I":
            break
    return TargetAssignment(chased_by, paired_with, chases, rounds, tab.T, tab.U,
                            int(np.count_nonzero(~np.isnan(tab.T))))


class SequentialPlanner(Planner):
    """Mode ``zvd``: :func:`sequential_assignment` with fixed settings (stateless)."""

    def __init__(self, settings: AssignmentSettings = AssignmentSettings()) -> None:
        self.settings = settings

    def plan(self, snapshot: FleetSnapshot, flow: FlowField, *,
             upstream: Decision | None = None) -> Decision:
        return sequential_assignment(snapshot, flow, self.settings)


def make_planner(method: str = "II", law: str = "zermelo", *, diagram: bool = True,
                 prune: bool = True) -> SequentialPlanner:
    """The Method I/II planner with these settings (for ``simulate`` and the node)."""
    return SequentialPlanner(AssignmentSettings(method, law, diagram, prune))


def sequential_assignment(snapshot: FleetSnapshot, flow: FlowField,
                          settings: AssignmentSettings = AssignmentSettings()) -> Decision:
    """One planner decision for a fleet state (module docstring)."""
    p_idx = snapshot.index(PURSUER)
    e_idx = np.array([i for i in snapshot.index(EVADER) if not snapshot.captured[i]],
                     dtype=np.intp)
    P, E = snapshot.positions[p_idx], snapshot.positions[e_idx]
    u_bar = snapshot.max_speeds[p_idx]
    d = snapshot.positions.shape[1]
    res = assign_targets(P, u_bar, E, flow, snapshot.time, method=settings.method,
                         prune=settings.prune)
    assignments = []
    controls: dict[str, NDArray[np.float64]] = {}
    for row, vi in enumerate(p_idx):
        pid = snapshot.ids[vi]
        col = int(res.chases[row])
        if col < 0:
            assignments.append(Assignment.idle(pid, d))
            controls[pid] = np.zeros(d)
            continue
        assignments.append(Assignment(pid, snapshot.ids[e_idx[col]], Role.ACTIVE,
                                      float(res.time[row, col]), tuple(E[col].tolist())))
        if settings.law == "rols":
            w = flow.velocity(P[row][None, :], snapshot.time)[0]
            controls[pid] = rols_control(E[col] - P[row], w, u_bar[row])
        else:
            controls[pid] = res.control[row, col].copy()
    zvd = None
    if settings.diagram and len(p_idx):
        zvd = ZermeloVoronoiDiagram(P, float(u_bar.max()), flow, snapshot.time,
                                    ids=tuple(snapshot.ids[i] for i in p_idx))
    return Decision(snapshot.time, tuple(assignments), controls,
                    tuple(snapshot.ids[i] for i in e_idx), diagram=zvd)


# -- offline runs --------------------------------------------------------------------------

@dataclass(frozen=True)
class TargetOutcome:
    """How one target fared in a sequential pursuit run (section 2.6): captured, when, by
    whom (the time ``T_c`` of section 2.3 for that target)."""

    target_id: str
    captured: bool
    capture_time: float               # [s]; inf if not captured
    pursuer_id: str                   # capturing pursuer; "" if not captured


@dataclass(frozen=True)
class SequentialPursuitReport:
    """One closed-loop run of Method I or II with the Zermelo or ROLS law (section 2.6).

    ``success`` and ``capture_time`` are those of ``result``, the full simulation;
    ``targets``: one outcome per target; ``switches``: each change of a target's active
    pursuer (the switching times ``tau_j`` of eqs. 10-11).
    """

    method: str
    law: str
    success: bool
    capture_time: float               # last capture [s]; inf if a target escaped
    targets: tuple[TargetOutcome, ...]
    switches: tuple[tuple[float, str, str], ...]   # (time, target, new active pursuer)
    result: PursuitResult


def run_sequential_pursuit(scenario: Scenario, *, method: str = "II",
                           law: str = "zermelo", diagram: bool = False,
                           ) -> SequentialPursuitReport:
    """Run the closed loop (:func:`simulate`) with Method I/II and report per target."""
    result = simulate(scenario, planner=make_planner(method, law, diagram=diagram))
    return sequential_report(scenario, result, method, law)


def sequential_report(scenario: Scenario, result: PursuitResult, method: str, law: str
                      ) -> SequentialPursuitReport:
    """The per-target report of a closed-loop ``result`` of ``scenario``."""
    by_target = {c.evader_id: c for c in result.captures}
    outcomes = tuple(
        TargetOutcome(v.id, v.id in by_target,
                      by_target[v.id].time if v.id in by_target else float("inf"),
                      by_target[v.id].pursuer_id if v.id in by_target else "")
        for v in scenario.evaders)
    return SequentialPursuitReport(method, law, result.success, result.capture_time, outcomes,
                                   result.assignment_changes, result)

