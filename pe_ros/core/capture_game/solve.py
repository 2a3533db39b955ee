"""Front door of the chapter 4 game: :func:`solve_capture_game` (Theorem 4.1).

The stages, each in its own module: the fronts of all players until the usable set is empty
(:mod:`.propagation`, :mod:`.usable_set`), signed distances restored at ``T`` (eq. 93), the
roles (:mod:`.classification`, section 4.4.2), and the optimal paths by backtracking
(:mod:`.optimal_paths`, eqs. 99-103). Times are absolute simulation seconds.
"""

from __future__ import annotations

import time as _time
import warnings
from typing import TypedDict

import numpy as np
from numpy.typing import NDArray

from ..level_set.front_propagator import FrontPropagator
from ..level_set.grid import Grid
from ..level_set.settings import LevelSetSettings
from ..sim.decision import Role
from .classification import classify as classify_roles
from .optimal_paths import AgentPath, FieldHistory, backtrack
from .problem import (
    CANCELLED,
    CAPTURED,
    ESCAPED,
    Cancel,
    CaptureGameProblem,
    CaptureGameResult,
    CaptureOnDomainBoundaryWarning,
    Progress,
)
from .propagation import GameRun, run_fronts
from .usable_set import usable_margin_subcell

#: an eq. (97) capture is "undecided at this grid" when the usable set of the fields at T,
#: minimised below the grid scale, still holds a pocket this many evader cell-crossing
#: times (``h / v_bar``) after T: a pocket the lattice test cannot see and that does not
#: close at the fronts' speeds, so whether it is empty is below the grid's resolution
UNDECIDED_CELL_TIMES = 1.0


class _RunFields(TypedDict):
    """The fields of :class:`CaptureGameResult` that every outcome takes from the run."""

    t_init: float
    t_end: float
    steps: int
    grid: Grid
    fields: dict[str, NDArray[np.float64]]
    arrival_times: dict[str, NDArray[np.float64]]
    history: FieldHistory | None


def solve_capture_game(problem: CaptureGameProblem, settings: LevelSetSettings | None = None,
                       *, classify: bool = True, paths: bool = True,
                       time_tolerance: float | None = None,
                       progress: Progress | None = None,
                       cancel: Cancel | None = None) -> CaptureGameResult:
    """Solve the game of chapter 4 (Theorem 4.1) by level sets.

    ``classify``: redundant / active / guard roles (section 4.4.2; removing redundant
    pursuers one at a time, Definition 4.5). ``paths``: optimal paths (eqs. 99-103).
    ``time_tolerance``: two capture times closer than this are equal in Definition 4.5
    (default: 1 % of T plus a quarter of the evader's cell-crossing time).
    ``progress(fraction, message)`` is called as the solve advances; ``cancel()``
    returning True stops it (status ``"cancelled"``).
    """
    settings = settings or LevelSetSettings()
    tic = _time.perf_counter()
    t_stop = problem.t0 + problem.horizon
    clock: dict[str, float] = {}
    run = run_fronts(problem, settings, t_stop=t_stop, store_history=paths and
               settings.history_interval is not None, progress=progress, cancel=cancel,
               progress_span=(0.0, 0.6 if classify else 0.9), clock=clock)
    timings = {"fronts_secs": _time.perf_counter() - tic, **clock}
    return finish_capture_game(problem, settings, run, timings, tic, classify=classify,
                               paths=paths, time_tolerance=time_tolerance,
                               progress=progress, cancel=cancel)


def finish_capture_game(problem: CaptureGameProblem, settings: LevelSetSettings,
                        run: GameRun, timings: dict[str, float], tic: float, *,
                        classify: bool = True, paths: bool = True,
                        time_tolerance: float | None = None,
                        progress: Progress | None = None,
                        cancel: Cancel | None = None) -> CaptureGameResult:
    """:func:`solve_capture_game` from its fronts' ``run`` on: the fields at ``T``
    re-initialised (eq. 93), the roles, the paths. ``timings`` (so far) gets the stages'
    times; ``tic``: ``perf_counter()`` at the solve's start (for ``total_secs``). Chapter
    5's team sweep (:func:`~.team_game.solve_team_game`) finishes its games here."""
    t_stop = problem.t0 + problem.horizon
    grid = run.grid
    base = _RunFields(t_init=run.t_init, t_end=run.t_end, steps=run.steps, grid=grid,
                      fields=run.fields_T, arrival_times=run.arrival, history=run.history)
    if run.status == CANCELLED:
        return CaptureGameResult(False, CANCELLED, "cancelled", None, None, timings=timings,
                                 **base)
    if run.status == ESCAPED:
        msg = (f"escape: the evader's usable reachable set is not empty at "
               f"t={run.t_end:.3f} s (horizon)")
        return CaptureGameResult(True, ESCAPED, msg, None, None, timings=timings, **base)
    # neither cancelled nor escaped: run_fronts returns a capture time and point
    assert run.T is not None and run.X_f is not None
    T, X_f = float(run.T), run.X_f
    r = problem.capture_radius
    subcell_margin: float | None = None
    undecided = False
    if not problem.prop_4_1:
        tic0 = _time.perf_counter()
        subcell_margin, m_late = pocket_after_capture(problem, settings, run, T)
        undecided = m_late is not None and m_late < 0.0
        timings["pocket_check_secs"] = _time.perf_counter() - tic0
    h = grid.min_spacing
    pids = [p.id for p in problem.pursuers]
    # the HJ solution is flat inside a set (not a distance); the magnitude-based tests
    # below (redundancy margin, fronts through X_f) need signed distances (eq. 93)
    tic1 = _time.perf_counter()
    keys = list(run.fields_T)
    done: dict[str, NDArray[np.float64]] = {}

    def reinit_at_T(f: int) -> None:   # each field its own copy: in the propagator's threads
        done[keys[f]] = run.prop.reinitialize(run.fields_T[keys[f]].copy(), 30)
    run.prop.for_each_front(reinit_at_T, len(keys))
    run.fields_T = {k: done[k] for k in keys}
    timings["reinit_secs"] = _time.perf_counter() - tic1
    front = {i: float(grid.interpolate(run.fields_T[i], X_f)) - r for i in pids}
    front[problem.evader.id] = float(grid.interpolate(run.fields_T[problem.evader.id], X_f))
    tic2 = _time.perf_counter()
    c = classify_roles(problem, settings, grid, run.fields_T, T, front, t_stop=t_stop,
                       redundancy=classify, time_tolerance=time_tolerance, cancel=cancel)
    roles, subgames = c.roles, c.subgames
    if classify:
        timings["classification_secs"] = _time.perf_counter() - tic2
    active_tol = 0.75 * h
    path_dict: dict[str, AgentPath] = {}
    unique = abs(front[problem.evader.id]) <= active_tol
    if paths and run.history is not None and len(run.history.times) >= 2:
        tic3 = _time.perf_counter()
        hist = run.history
        for p in problem.pursuers:
            if roles.get(p.id) == Role.REDUNDANT:
                continue
            target = X_f if roles.get(p.id) == Role.ACTIVE else _nearest_front_point(
                grid, run.fields_T[p.id], X_f, r)
            path_dict[p.id] = backtrack(hist, problem.flow, p.id, p.max_speed, target, T,
                                        run.t_init, np.array(p.position), problem.t0)
        if unique:
            ev = problem.evader
            path_dict[ev.id] = backtrack(hist, problem.flow, ev.id, ev.max_speed, X_f, T,
                                         run.t_init, np.array(ev.position), problem.t0)
        timings["paths_secs"] = _time.perf_counter() - tic3
    timings["total_secs"] = _time.perf_counter() - tic
    act = sorted(k for k, v in roles.items() if v == Role.ACTIVE)
    msg = (f"capture at T={T:.3f} s at X_f={np.round(X_f, 3).tolist()}; active: "
           f"{', '.join(act)}")
    if not unique:
        msg += "; evader's optimal control not unique (eq. 103): X_f inside its set"
    # the pocket check is reported in its own fields, not in ``msg``: the message is part
    # of the pinned solver outputs (tests/regression) and of the planner's notes
    lo, hi = np.asarray(grid.lower, float), np.asarray(grid.upper, float)
    if float(np.min(np.minimum(X_f - lo, hi - X_f))) <= h:
        # the sets were stopped by the domain's walls there: a capture the open water
        # need not have (e.g. both players swept against the edge by a strong flow)
        note = ("X_f is on the domain boundary: the game is cut by the walls there; "
                "enlarge the domain unless the edge is a real wall")
        msg += "; " + note
        warnings.warn(note, CaptureOnDomainBoundaryWarning, stacklevel=2)
    if progress is not None:
        progress(1.0, msg)
    return CaptureGameResult(True, CAPTURED, msg, T, X_f, roles, path_dict, unique, subgames,
                             timings=timings, front_values_at_capture=front,
                             subcell_margin=subcell_margin, undecided_at_grid=undecided,
                             **base)


def pocket_after_capture(problem: CaptureGameProblem, settings: LevelSetSettings,
                          run: GameRun, T: float) -> tuple[float, float | None]:
    """Sub-cell margin of the eq. (97) fields at ``T`` and, if a pocket remains, after
    ``UNDECIDED_CELL_TIMES * h / v_bar`` more.

    Returns ``(m_T, m_late)`` [m]: ``m_T`` is :func:`~.usable_set.usable_margin_subcell`
    of ``run.fields_T`` (polished from the five best nodes; negative: a usable pocket the
    lattice test of :func:`~.propagation.run_fronts` counted as captured, about minus its
    inradius). ``m_late`` is ``None`` if ``m_T >= 0`` or the pocket closes within the
    window; otherwise the margin at its end, found by continuing the fronts with eqs.
    (94) and (97) from ``run.fields_T`` on copies (the run's fields are not changed).
    A pocket lost before ``T`` (e.g. a neck thinner than a cell that the evader's front
    never passed) is not seen: the forbidden-region method on a finer grid checks that.
    """
    grid = run.grid
    # a propagator of its own: the run's keeps its band and step counter untouched
    prop = FrontPropagator(grid, problem.flow, settings, run.prop.obstacle)
    r = problem.capture_radius
    pids = [p.id for p in problem.pursuers]
    ev = problem.evader
    phis = {k: np.array(v, copy=True) for k, v in run.fields_T.items()}

    def margin() -> float:
        m, _, _ = usable_margin_subcell(grid, phis[ev.id], [phis[i] for i in pids], r,
                                        window=np.inf)
        return float(m)

    m_T = margin()
    if m_T >= 0.0:
        return m_T, None
    speeds = [prop.speed_field(p.max_speed) for p in problem.pursuers]
    v_field = prop.speed_field(ev.max_speed)
    v_inside = prop.speed_field(min(min(p.max_speed for p in problem.pursuers),
                                    ev.max_speed))
    t, t_late = T, T + UNDECIDED_CELL_TIMES * grid.min_spacing / ev.max_speed
    order = [*pids, ev.id]
    m = m_T
    while t < t_late - 1e-12:
        inside = np.logical_or.reduce([phis[i] < 0.0 for i in pids])
        new, dt = prop.step([phis[k] for k in order],
                            [*speeds, np.where(inside, v_inside, v_field)], t, t_late)
        phis, t = dict(zip(order, new)), t + dt
        m = margin()
        if m >= 0.0:
            return m_T, None
    return m_T, m


def _nearest_front_point(grid: Grid, phi: NDArray[np.float64], x: NDArray[np.float64],
                         r: float) -> NDArray[np.float64]:
    """Project ``x`` onto ``{phi = r}`` along grad phi (a few Newton steps)."""
    y = np.asarray(x, float).copy()
    g = grid.gradient(phi)
    for _ in range(5):
        v = float(grid.interpolate(phi, y)) - r
        gy = grid.interpolate(g, y)
        n2 = float(gy @ gy)
        if n2 < 1e-12:
            break
        y = y - v * gy / n2
    return y


def optimal_control(result: CaptureGameResult, agent_id: str) -> NDArray[np.float64] | None:
    """The control to apply now (``u*(t0)``, eq. 100/102) for receding-horizon use.

    Active pursuers and guards head along their backtracked time-optimal paths; redundant
    pursuers stand by (zero); ``None`` if no path is known (escape, or the evader's
    non-unique case of eq. 103).
    """
    if result.roles.get(agent_id) == Role.REDUNDANT and result.grid is not None:
        return np.zeros(result.grid.dimension)
    path = result.paths.get(agent_id)
    return None if path is None else path.initial_control
