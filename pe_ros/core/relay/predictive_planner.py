"""Mode ``predictive``: the relay and Methods I/II with predicted intercepts (issue 18).

Eq. (7) times every pursuer to a target's *current* position (section 2.3); the active
pursuer is then often the one the target runs away from. Here, for every free target whose
velocity is estimated (:mod:`.target_velocity`), pursuer i's time is the predictive
time-to-intercept T_ij of :mod:`.predictive_intercept` (eq. 7 with the target moving at
its estimated velocity from its smoothed current position) and the intercept point is
the predicted one, Y_j + v_j T_ij.

* **Assignment.** On the matrix T_ij: ``method="I"`` is the relay rule of section 2.3
  (each target to the pursuer with the smallest time; a pursuer best for several targets
  chases the one it reaches first) = Method I of section 2.6; ``method="II"`` adds the
  rounds of Method II (steps c-d) for targets left without a pursuer. The Zermelo-Voronoi
  cells are thereby taken at the predicted intercept times: target j is in the cell of
  pursuer i iff T_ij is the smallest, which is the ZVD (Definition 2.1) of the flow
  w - v_j seen from the target.
* **Steering.** The active pursuer follows the Zermelo law towards the predicted intercept
  point (eqs. 8-9, 20 with that point held fixed): u = (Y + v T - X_P - int w) / T.
  It is re-planned at every fleet state, like the relay.
* **Fallback to eq. (7).** A target whose estimate is unavailable (fewer than
  ``min_samples`` observations in the window) or failed the turn test is timed by eq. (7)
  at its observed current position, exactly as the relay does, and a note says so. When
  every free target falls back, the decision *is* the eq. (7) decision of the same
  method: :func:`~.relay_pursuit.relay_assignment` (I) or
  :func:`~.multi_target_assignment.sequential_assignment` (II, Zermelo law, no diagram),
  with the notes added.

Observations are the snapshot's evader positions (not its velocities: a tracker measures
positions, and the estimator then works the same live, offline and under position noise).
The planner keeps one :class:`~.target_velocity.TargetTrack` per target (contract item 3:
a new instance starts afresh).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from ..flow.flow_field import FlowField
from ..planners import Planner
from ..sim.closed_loop import simulate
from ..sim.decision import Assignment, Decision, Role
from ..sim.fleet import FleetSnapshot
from ..sim.scenario import EVADER, PURSUER, Scenario
from .multi_target_assignment import (
    AssignmentSettings,
    SequentialPursuitReport,
    sequential_assignment,
    sequential_report,
)
from .predictive_intercept import HORIZON, predictive_intercept_matrix
from .relay_pursuit import relay_assignment, time_to_intercept_matrix
from .target_velocity import TargetTrack, VelocityEstimate, VelocityEstimatorSettings

METHODS = ("I", "II")


@dataclass(frozen=True)
class PredictiveSettings:
    """Settings of :class:`PredictivePlanner` (module docstring)."""

    method: str = "I"                 # "I": relay rule / Method I; "II": Method II (2.6)
    estimator: VelocityEstimatorSettings = field(default_factory=VelocityEstimatorSettings)
    horizon: float = HORIZON          # [s] search for (P) when a target may outrun a pursuer

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"unknown method {self.method!r} (known: {', '.join(METHODS)})")
        if not self.horizon > 0:
            raise ValueError(f"horizon must be > 0 s, got {self.horizon}")


def assign_by_times(T: NDArray[np.float64], method: str = "I") -> NDArray[np.intp]:
    """Method I or II (section 2.6) on a time matrix T (n, m): the target column chased by
    each pursuer row, -1 if idle. Ties go to the lowest index, as in the relay."""
    n, m = T.shape
    chases = np.full(n, -1, dtype=np.intp)
    chased_by = np.full(m, -1, dtype=np.intp)
    available = np.ones(n, dtype=bool)
    free = np.arange(m, dtype=np.intp)
    while len(free) and available.any():
        pair = np.argmin(np.where(available[:, None], T[:, free], np.inf), axis=0)
        for i in np.unique(pair):
            cols = free[pair == i]
            j = int(cols[np.argmin(T[i, cols])])
            chases[i], chased_by[j] = j, i
            available[i] = False
        free = free[chased_by[free] < 0]
        if method == "I":
            break
    return chases


def eq7_decision(snapshot: FleetSnapshot, flow: FlowField, method: str) -> Decision:
    """The eq. (7) decision the predictive planner falls back to (module docstring)."""
    if method == "I":
        return relay_assignment(snapshot, flow)
    return sequential_assignment(snapshot, flow, AssignmentSettings("II", "zermelo",
                                                                    diagram=False))


class PredictivePlanner(Planner):
    """Mode ``predictive`` (module docstring); keeps one track per target."""

    def __init__(self, settings: PredictiveSettings = PredictiveSettings()) -> None:
        self.settings = settings
        self.tracks: dict[str, TargetTrack] = {}
        self.estimates: dict[str, VelocityEstimate] = {}

    def _estimate(self, snapshot: FleetSnapshot, e_idx: NDArray[np.intp]
                  ) -> list[VelocityEstimate]:
        out = []
        for vi in e_idx:
            tid = snapshot.ids[vi]
            track = self.tracks.setdefault(tid, TargetTrack(self.settings.estimator))
            track.observe(snapshot.time, snapshot.positions[vi])
            est = track.estimate(max_speed=float(snapshot.max_speeds[vi]))
            self.estimates[tid] = est
            out.append(est)
        return out

    def plan(self, snapshot: FleetSnapshot, flow: FlowField, *,
             upstream: Decision | None = None) -> Decision:
        p_idx = snapshot.index(PURSUER)
        e_idx = np.array([i for i in snapshot.index(EVADER) if not snapshot.captured[i]],
                         dtype=np.intp)
        ests = self._estimate(snapshot, e_idx)
        ok = np.array([e.available for e in ests], dtype=bool)
        reasons = {j: ("too few samples" if e.status == "too_few" else "target turns")
                   + f": {e.message}" for j, e in enumerate(ests) if not e.available}
        n, m, d = len(p_idx), len(e_idx), snapshot.positions.shape[1]
        P, u = snapshot.positions[p_idx], snapshot.max_speeds[p_idx]
        E = snapshot.positions[e_idx]
        T = np.empty((n, m))
        U = np.empty((n, m, d))
        X = np.empty((n, m, d))
        pred = np.flatnonzero(ok)
        if n and len(pred):
            T[:, pred], U[:, pred], X[:, pred] = predictive_intercept_matrix(
                P, u, np.array([ests[j].position for j in pred]),
                np.array([ests[j].velocity for j in pred]), flow, snapshot.time,
                horizon=self.settings.horizon)
            for j in pred[~np.isfinite(T[:, pred]).any(axis=0)]:
                ok[j] = False       # no pursuer can meet the prediction: eq. (7) still chases
                reasons[j] = f"no predicted intercept within {self.settings.horizon:g} s"
        notes = tuple(f"predictive: eq. (7) fallback for {snapshot.ids[e_idx[j]]} ({why})"
                      for j, why in sorted(reasons.items()))
        if not ok.any() or not n:
            base = eq7_decision(snapshot, flow, self.settings.method)
            return replace(base, notes=base.notes + notes)
        fall = np.flatnonzero(~ok)
        if len(fall):
            T[:, fall], U[:, fall] = time_to_intercept_matrix(P, u, E[fall], flow,
                                                              snapshot.time)
            X[:, fall] = E[fall][None, :, :]
        chases = assign_by_times(T, self.settings.method)
        assignments = []
        controls: dict[str, NDArray[np.float64]] = {}
        for row, vi in enumerate(p_idx):
            pid = snapshot.ids[vi]
            col = int(chases[row])
            if col < 0:
                assignments.append(Assignment.idle(pid, d))
                controls[pid] = np.zeros(d)
                continue
            assignments.append(Assignment(pid, snapshot.ids[e_idx[col]], Role.ACTIVE,
                                          float(T[row, col]), tuple(X[row, col].tolist())))
            controls[pid] = U[row, col].copy()
        return Decision(snapshot.time, tuple(assignments), controls,
                        tuple(snapshot.ids[i] for i in e_idx), notes=notes)


def run_predictive_pursuit(scenario: Scenario, *, method: str = "I",
                           settings: PredictiveSettings | None = None,
                           ) -> SequentialPursuitReport:
    """The closed loop (:func:`~pe_ros.core.sim.closed_loop.simulate`) in mode
    ``predictive`` with ``method`` (or full ``settings``), reported per target like
    :func:`~.multi_target_assignment.run_sequential_pursuit` (law ``zermelo``)."""
    settings = settings or PredictiveSettings(method=method)
    result = simulate(scenario, planner=PredictivePlanner(settings))
    return sequential_report(scenario, result, settings.method, "zermelo")
