"""Roles of the pursuers at capture (section 4.4.2): redundant, active, guard.

Redundant pursuers are removed one at a time (Definition 4.5, Fig. 23): pursuer ``j`` is
redundant if the game without it is still captured by ``T`` (within ``time_tolerance``).
When Prop. 4.1 applies to the game and to the reduced game, that is decided on the fronts
at ``T`` (the evader's set still covered without ``j``, eq. 88); otherwise the reduced game
is solved again. Of the pursuers left, those whose front passes through ``X_f`` at ``T``
are active, the others guards (at least one is active).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..level_set.grid import Grid
from ..level_set.settings import LevelSetSettings
from ..sim.decision import Role
from .problem import CAPTURED, Cancel, CaptureGameProblem
from .propagation import run_fronts
from .usable_set import usable_margin_subcell


@dataclass(frozen=True)
class Classification:
    """``roles``: pursuer id -> Role; ``subgames``: capture time of each reduced pursuer
    set tried (``None`` = escape), the full set included."""

    roles: dict[str, Role]
    subgames: dict[tuple[str, ...], float | None]


def classify(problem: CaptureGameProblem, settings: LevelSetSettings, grid: Grid,
             fields_T: dict[str, NDArray[np.float64]], T: float, front: dict[str, float], *,
             t_stop: float, redundancy: bool = True, time_tolerance: float | None = None,
             cancel: Cancel | None = None) -> Classification:
    """Roles at capture time ``T``.

    ``fields_T``: every player's field at ``T`` (signed distances near the fronts);
    ``front``: each player's front value at X_f (``phi(X_f) - r`` for pursuers).
    ``redundancy``: run the Definition 4.5 test (else every pursuer is active or guard).
    ``time_tolerance``: two capture times closer than this are equal (default: 1 % of T
    plus a quarter of the evader's cell-crossing time).
    """
    r = problem.capture_radius
    h = grid.min_spacing
    pids = [p.id for p in problem.pursuers]
    roles: dict[str, Role] = {}
    subgames: dict[tuple[str, ...], float | None] = {tuple(pids): T}
    remaining = list(pids)
    if redundancy:
        tol = time_tolerance if time_tolerance is not None else (
            0.01 * (T - problem.t0) + 0.25 * h / problem.evader.max_speed)
        changed = True
        while changed and len(remaining) > 1:
            changed = False
            # try the pursuers whose fronts are farthest from X_f first
            for j in sorted(remaining, key=lambda k: -front[k]):
                rest = [k for k in remaining if k != j]
                sub = problem.with_pursuers(rest)
                if problem.prop_4_1 and sub.prop_4_1:
                    # Prop. 4.1: j is redundant iff R_E(T) is covered without it
                    m, _, _ = usable_margin_subcell(grid, fields_T[problem.evader.id],
                                                    [fields_T[k] for k in rest], r)
                    redundant = m >= -0.5 * h
                    subgames[tuple(rest)] = T if redundant else None
                else:
                    sr = run_fronts(sub, settings, t_stop=min(T + tol, t_stop),
                                    store_history=False, progress=None, cancel=cancel)
                    subgames[tuple(rest)] = sr.T
                    redundant = sr.status == CAPTURED and sr.T is not None and sr.T <= T + tol
                if redundant:
                    roles[j] = Role.REDUNDANT
                    remaining = rest
                    changed = True
                    break
    active_tol = 0.75 * h
    for i in remaining:
        roles[i] = Role.ACTIVE if front[i] <= active_tol else Role.GUARD
    if not any(v == Role.ACTIVE for v in roles.values()):
        best = min(remaining, key=lambda k: front[k])
        roles[best] = Role.ACTIVE
    return Classification(roles, subgames)
