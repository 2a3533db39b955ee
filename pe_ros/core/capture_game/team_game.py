"""Chapter 5's n-pursuer / m-evader game: assignment, then one team game per evader.

Section 5.2's decomposition: the pursuers are partitioned once at ``t0``
(:mod:`.team_assignment`: Prop. 5.1, or the min-max rule), then each evader plays the
multi-pursuer / one-evader game against its team (Problem 5.2), solved by
:func:`~.solve.solve_capture_game` exactly as in chapter 4 and in any dimension:
Theorem 5.1, with the instantaneous test of eqs. (112)-(113) when ``v_bar <= min u_bar``
and the modified evader front of eqs. (116)-(117) otherwise; the capture point ``X_f``
(eq. 111), active pursuers and guards (section 5.4.2) and the backtracked paths
(eqs. 118-121). The teams do not interact (each pursuer captures at most one evader), so
every ``T_j`` is its own game's and ``T_o = max_j T_j``.
"""

from __future__ import annotations

import time as _time
import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..level_set.settings import LevelSetSettings
from ..sim.decision import Role
from .problem import CANCELLED, CAPTURED, ESCAPED, Cancel, CaptureGameResult, Progress
from .solve import solve_capture_game
from .team_assignment import RULES, TeamAssignment, TeamGameProblem, assign_teams

__all__ = ["RULES", "CaptureAtFrontStartWarning", "TeamGameProblem", "TeamGameResult",
           "solve_team_game"]


class CaptureAtFrontStartWarning(UserWarning):
    """A team's game was decided before its fronts started: ``T`` is only ``<= t_init``.

    The fronts start when the slowest player's small-time set is a few cells wide
    (:data:`~.propagation.PLAYER_MIN_RADIUS_CELLS`); with a slow evader on a coarse grid
    that can be after the capture (the hurricane's E2 at 25^3: ``t_init = 0.80 s`` against
    ``T = 0.74 s``). Refine the grid."""


@dataclass(frozen=True)
class TeamGameResult:
    """Outcome of :func:`solve_team_game`.

    ``status``: ``"captured"`` (every evader), ``"escaped"`` (some evader had no pursuer
    or its usable set was not empty at the horizon), ``"cancelled"``. ``assignment``: the
    teams and the first-entry matrix. ``games``: evader id -> its team's
    :class:`~.problem.CaptureGameResult` (``None``: no pursuer). ``capture_times`` and
    ``capture_points``: ``T_j`` [s] and ``X_f`` (shape ``(d,)``) per evader (``None``:
    not captured). ``overall_capture_time``: ``T_o = max_j T_j`` [s], ``None`` unless every
    evader is captured. ``roles``: pursuer id -> role in its team (``idle``: in no team).
    ``timings`` [s]: ``assignment_secs``, ``games_secs``, ``total_secs``.
    """

    success: bool
    status: str
    message: str
    assignment: TeamAssignment
    games: dict[str, CaptureGameResult | None]
    capture_times: dict[str, float | None]
    capture_points: dict[str, NDArray[np.float64] | None]
    overall_capture_time: float | None
    roles: dict[str, Role]
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def teams(self) -> dict[str, tuple[str, ...]]:
        return self.assignment.teams

    @property
    def captured(self) -> bool:
        return self.status == CAPTURED


def solve_team_game(problem: TeamGameProblem, settings: LevelSetSettings | None = None, *,
                    rule: str = "prop_5_1", classify: bool = True, paths: bool = True,
                    progress: Progress | None = None,
                    cancel: Cancel | None = None) -> TeamGameResult:
    """Assign the pursuers by ``rule`` (``"prop_5_1"`` | ``"min_max"``, see
    :mod:`.team_assignment`) and solve every team's game (module docstring); ``classify``
    and ``paths`` as in :func:`~.solve.solve_capture_game`."""
    settings = settings or LevelSetSettings()
    tic = _time.perf_counter()
    m = len(problem.evaders)

    def sub_progress(lo: float, hi: float) -> Progress | None:
        if progress is None:
            return None
        cb = progress
        return lambda f, msg: cb(lo + (hi - lo) * f, msg)

    assignment = assign_teams(problem, settings, rule=rule,
                              progress=sub_progress(0.0, 0.3), cancel=cancel)
    t_assign = _time.perf_counter() - tic
    games: dict[str, CaptureGameResult | None] = {}
    roles: dict[str, Role] = {p: Role.IDLE for p in assignment.idle}
    cancelled = cancel is not None and cancel()
    for j, ev in enumerate(problem.evaders):
        team = assignment.teams[ev.id]
        if not team or cancelled:
            games[ev.id] = None
            roles.update({p: Role.IDLE for p in team})
            continue
        res = solve_capture_game(problem.subgame(ev.id, team), settings, classify=classify,
                                 paths=paths, cancel=cancel,
                                 progress=sub_progress(0.3 + 0.7 * j / m,
                                                       0.3 + 0.7 * (j + 1) / m))
        games[ev.id] = res
        cancelled = res.status == CANCELLED
        roles.update(res.roles if res.captured else {p: Role.ACTIVE for p in team})
    times = {e: (g.capture_time if g is not None and g.captured else None)
             for e, g in games.items()}
    points = {e: (g.capture_point if g is not None and g.captured else None)
              for e, g in games.items()}
    if cancelled:
        status = CANCELLED
    elif all(t is not None for t in times.values()):
        status = CAPTURED
    else:
        status = ESCAPED
    overall = max(t for t in times.values() if t is not None) if status == CAPTURED else None
    parts = []
    for e, g in games.items():
        names = ", ".join(assignment.teams[e]) or "nobody"
        parts.append(f"{e} <- {names}: " + ("no pursuer" if g is None else
                                            f"T={g.capture_time:.3f} s" if g.captured
                                            else g.status))
    msg = "; ".join(parts)
    if overall is not None:
        msg += f"; T_o={overall:.3f} s"
    early = [e for e, g in games.items() if g is not None and g.captured and
             g.capture_time is not None and g.capture_time <= g.t_init]
    if early:
        note = (f"{', '.join(early)} captured when the fronts start (t_init): T is only "
                "bounded by it on this grid; refine it")
        msg += "; " + note
        warnings.warn(note, CaptureAtFrontStartWarning, stacklevel=2)
    total = _time.perf_counter() - tic
    return TeamGameResult(status != CANCELLED, status, msg, assignment, games, times, points,
                          overall, roles, {"assignment_secs": t_assign,
                                           "games_secs": total - t_assign,
                                           "total_secs": total})
