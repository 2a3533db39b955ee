"""Relay (sequential) pursuit, section 2.3: one active pursuer per target at any time.

For every target still free, the active pursuer is the one with the smallest Zermelo
time-to-intercept (eq. 7) of the target's *current* position (the stroboscopic view of
section 2.3); it steers with the Zermelo law (eqs. 8-9, 20), every other pursuer holds
u = 0 and drifts with the flow (eq. 11). A pursuer that is the best for several targets
chases the one it reaches first (Method I, section 2.6, step b).

Where the flow depends on space, eq. (7) is evaluated in the uniform flow w(t) = w(X_P, t)
felt at the pursuer's current position (:class:`FrozenPointFlow`); the space-dependent
assignment is the level-set planner's job (chapter 4).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..flow.flow_field import FlowField
from ..flow.flow_models import FrozenPointFlow
from ..planners import Planner
from ..sim.decision import Assignment, Decision, Role
from ..sim.fleet import FleetSnapshot
from ..sim.scenario import EVADER, PURSUER
from .pair_pruning import best_intercepts
from .zermelo import time_to_intercept, time_to_intercept_batch


def time_to_intercept_matrix(
    pursuers: NDArray[np.float64], max_speeds: NDArray[np.float64],
    targets: NDArray[np.float64], flow: FlowField, t: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """TTI (n, m) and Zermelo controls (n, m, d) for every pursuer-target pair (eq. 7).

    Uniform flows with every pursuer faster than the flow bound use the vectorised
    :func:`time_to_intercept_batch`; otherwise each pair is solved by the scalar
    :func:`time_to_intercept` in the flow frozen at the pursuer's position.
    """
    n, m = len(pursuers), len(targets)
    d = pursuers.shape[1] if n else targets.shape[1]
    if flow.is_uniform and n and m and np.all(np.asarray(max_speeds) > flow.speed_bound()):
        batch = time_to_intercept_batch(pursuers, targets, max_speeds, flow, t)
        return batch.time, batch.control
    T = np.full((n, m), np.inf)
    U = np.zeros((n, m, d))
    for i in range(n):
        local = flow if flow.is_uniform else FrozenPointFlow(flow, pursuers[i])
        for j in range(m):
            res = time_to_intercept(pursuers[i], targets[j], float(max_speeds[i]), local, t)
            T[i, j] = res.time
            U[i, j] = res.control
    return T, U


def _pruning_bound(P: NDArray[np.float64], u: NDArray[np.float64], E: NDArray[np.float64],
                   flow: FlowField) -> float | None:
    """The flow bound w_bar where :func:`time_to_intercept_matrix` would take the batch path
    on finite positions (pruning applies), else None."""
    if not (flow.is_uniform and np.all(np.isfinite(P)) and np.all(np.isfinite(E))):
        return None
    w_bar = float(flow.speed_bound())
    return w_bar if np.all(u > w_bar) else None


def relay_assignment(snapshot: FleetSnapshot, flow: FlowField, *, prune: bool = True,
                     idle: dict[tuple[str, int], Assignment] | None = None) -> Decision:
    """The relay decision for one fleet state (see module docstring).

    ``prune`` (default): where eq. (7) is solved in batch, only the pairs that can be a
    target's fastest are solved (:func:`~.pair_pruning.best_intercepts`, the same decision
    bit for bit); False solves the full matrix (:func:`time_to_intercept_matrix`).
    ``idle``: a cache of the (immutable) idle assignments by (pursuer id, dimension) that
    the caller keeps between states (at 1000 pursuers building them was ~3 ms a state).
    """
    p_idx = snapshot.index(PURSUER)
    e_idx = snapshot.index(EVADER)
    e_idx = e_idx[~np.asarray(snapshot.captured, dtype=bool)[e_idx]]
    P = snapshot.positions[p_idx]
    E = snapshot.positions[e_idx]
    u = snapshot.max_speeds[p_idx]
    chosen: dict[int, int] = {}           # pursuer row -> target column
    if len(p_idx) and len(e_idx):
        w_bar = _pruning_bound(P, u, E, flow) if prune else None
        if w_bar is not None:
            found = best_intercepts(P, u, E, flow, snapshot.time, speed_bound=w_bar)
            best, times, U = found.pursuer, found.time, found.control
        else:
            T, Um = time_to_intercept_matrix(P, u, E, flow, snapshot.time)
            best = np.argmin(T, axis=0)   # best pursuer row for each target column
            times, U = T[best, np.arange(len(e_idx))], Um[best, np.arange(len(e_idx))]
        for i in np.unique(best):
            cols = np.flatnonzero(best == i)
            chosen[int(i)] = int(cols[np.argmin(times[cols])])
    d = snapshot.positions.shape[1]
    ids = snapshot.ids
    idle = {} if idle is None else idle
    assignments = []
    controls: dict[str, NDArray[np.float64]] = {}
    zeros = np.zeros((len(p_idx), d))     # u = 0 (eq. 11), one row per idle pursuer
    for row, vi in enumerate(p_idx.tolist()):
        pid = ids[vi]
        col = chosen.get(row)
        if col is not None:
            assignments.append(Assignment(
                pid, ids[e_idx[col]], Role.ACTIVE, float(times[col]), tuple(E[col].tolist())))
            controls[pid] = U[col].copy()
        else:
            a = idle.get((pid, d))
            if a is None:
                a = idle[(pid, d)] = Assignment.idle(pid, d)
            assignments.append(a)
            controls[pid] = zeros[row]
    return Decision(snapshot.time, tuple(assignments), controls,
                    tuple(ids[i] for i in e_idx.tolist()))


class RelayPlanner(Planner):
    """Mode ``relay``: :func:`relay_assignment` at every fleet state (stateless but for a
    cache of the immutable idle assignments)."""

    def __init__(self) -> None:
        self._idle: dict[tuple[str, int], Assignment] = {}

    def plan(self, snapshot: FleetSnapshot, flow: FlowField, *,
             upstream: Decision | None = None) -> Decision:
        return relay_assignment(snapshot, flow, idle=self._idle)
