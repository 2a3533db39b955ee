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

In 3D with every evader no faster than every pursuer the fronts are grown once
(``one_sweep``): Prop. 5.1's sweep carries the evaders' fronts too and stops each game at
a checkpoint before any team it could still get can have caught its evader; the games
resume there with their teams (see :func:`solve_team_game`). Then the teams share the
sweep's ``t_init`` (the slowest player's) and its steps (the fastest front's CFL step)
until their checkpoints: their ``T_j`` differ from the separate games' by the time
discretisation only.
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
from .propagation import advance_fronts
from .solve import finish_capture_game, solve_capture_game
from .team_assignment import (
    RULES,
    AssignmentRun,
    TeamAssignment,
    TeamGameProblem,
    assign_teams,
    assignment_from_run,
    run_assignment_fronts,
)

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


def one_sweep_applies(problem: TeamGameProblem, settings: LevelSetSettings,
                      rule: str) -> bool:
    """Whether :func:`solve_team_game` grows the fronts once (``one_sweep``): a 3D game,
    Prop. 5.1, every evader no faster than every pursuer (so every team's game is a
    Prop. 4.1 game with the instantaneous test of eqs. 112-113), no pursuer starting
    within the capture radius of an evader."""
    if len(problem.domain.lower) != 3 or rule != "prop_5_1" or not problem.pursuers:
        return False
    u_min = min(p.max_speed for p in problem.pursuers)
    if any(e.max_speed > u_min for e in problem.evaders):
        return False
    P = np.array([p.position for p in problem.pursuers], float)
    return all(float(np.min(np.linalg.norm(P - np.array(e.position, float), axis=-1)))
               > problem.capture_radius for e in problem.evaders)


def solve_team_game(problem: TeamGameProblem, settings: LevelSetSettings | None = None, *,
                    rule: str = "prop_5_1", classify: bool = True, paths: bool = True,
                    one_sweep: bool | None = None, progress: Progress | None = None,
                    cancel: Cancel | None = None) -> TeamGameResult:
    """Assign the pursuers by ``rule`` (``"prop_5_1"`` | ``"min_max"``, see
    :mod:`.team_assignment`) and solve every team's game (module docstring); ``classify``
    and ``paths`` as in :func:`~.solve.solve_capture_game`.

    ``one_sweep`` (default: where :func:`one_sweep_applies`): grow every front once. The
    assignment's sweep advances the evaders' fronts beside the pursuers', all from one
    ``t_init`` with one step, and stops each game at a checkpoint where none of the teams
    it could still get can have caught the evader
    (:func:`~.team_assignment.run_assignment_fronts`); once Prop. 5.1 has decided the
    teams, each game resumes there with its team's fronts alone and its own steps. The
    results differ from the separate games (``one_sweep=False``: the assignment, then each
    team's game from ``t0`` with its own ``t_init`` and steps) by the scheme's time
    discretisation only.
    """
    settings = settings or LevelSetSettings()
    tic = _time.perf_counter()
    m = len(problem.evaders)

    def sub_progress(lo: float, hi: float) -> Progress | None:
        if progress is None:
            return None
        cb = progress
        return lambda f, msg: cb(lo + (hi - lo) * f, msg)

    sweep: AssignmentRun | None = None
    if one_sweep is None:
        one_sweep = one_sweep_applies(problem, settings, rule)
    elif one_sweep and not one_sweep_applies(problem, settings, rule):
        raise ValueError("one_sweep: needs a 3D Prop. 5.1 game with every evader no faster "
                         "than every pursuer and no pursuer starting on an evader")
    if one_sweep:
        sweep = run_assignment_fronts(problem, settings, table=False, checkpoints=True,
                                      store_history=paths and
                                      settings.history_interval is not None,
                                      progress=sub_progress(0.0, 0.3), cancel=cancel)
        assignment = assignment_from_run(rule, sweep, tic)
    else:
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
        span = sub_progress(0.3 + 0.7 * j / m, 0.3 + 0.7 * (j + 1) / m)
        if sweep is not None:
            res = _resume_game(problem, ev.id, team, settings, sweep, classify=classify,
                               paths=paths, progress=span, cancel=cancel)
        else:
            res = solve_capture_game(problem.subgame(ev.id, team), settings,
                                     classify=classify, paths=paths, cancel=cancel,
                                     progress=span)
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


def _resume_game(problem: TeamGameProblem, evader: str, team: tuple[str, ...],
                 settings: LevelSetSettings, sweep: AssignmentRun, *, classify: bool,
                 paths: bool, progress: Progress | None,
                 cancel: Cancel | None) -> CaptureGameResult:
    """The game of ``evader`` against ``team`` from the sweep's checkpoint on, finished as
    :func:`~.solve.solve_capture_game` finishes it."""
    tic = _time.perf_counter()
    assert sweep.checkpoints is not None and sweep.prop is not None
    cp = sweep.checkpoints[evader]
    assert cp is not None            # a team exists, so its members could join it
    sub = problem.subgame(evader, team)
    keep = (*team, evader)
    history = cp.history
    if history is not None:
        for k in [k for k in history.fields if k not in keep]:
            del history.fields[k]
        if not paths:
            history = None
    prop = sweep.prop
    prop.steps = cp.steps            # the re-initialisation cadence counts from t_init
    clock: dict[str, float] = {}
    run = advance_fronts(sub, settings, prop, {k: cp.phis[k] for k in keep},
                         {k: cp.arrival[k] for k in keep}, history, t_init=sweep.t_init,
                         t=cp.t, next_snap=cp.next_snap, t_stop=problem.t0 + problem.horizon,
                         subcell=True, progress=progress, cancel=cancel,
                         progress_span=(0.0, 0.6 if classify else 0.9), clock=clock)
    timings = {"fronts_secs": _time.perf_counter() - tic, "resumed_at": cp.t, **clock}
    return finish_capture_game(sub, settings, run, timings, tic, classify=classify,
                               paths=paths, progress=progress, cancel=cancel)
