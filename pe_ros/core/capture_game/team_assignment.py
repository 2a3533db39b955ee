"""Chapter 5's first step: which pursuers chase which evader (Problem 5.1, Prop. 5.1).

**Prop. 5.1 (the text's rule, ``"prop_5_1"``).** Pursuer ``i`` joins the team of the
evader whose *start point* first enters its reachable set: ``t_k^i = inf{t :
X_E0^k in R_P^i(X_P0^i, t)}`` equals the minimum time-to-reach ``T*(X_P0^i, X_E0^k)``
(proof 5.3.1), and ``i`` goes to ``argmin_k t_k^i`` (ties to the first evader listed).
Greedy: each pursuer goes to its nearest evader in time, whatever the others do, so an
evader may get no pursuer (the text assumes it does not happen) and a crowded team
may get more than it needs.

**The min-max rule (``"min_max"``, beyond the text).** Minimise the overall capture time
``T_o = max_j T_j`` over every partition of the pursuers (each evader at least one
pursuer), ``T_j`` the capture time of team ``I_j`` against ``E_j``. Why this rule: the
team game's capture time is a set function that the same fronts give for every team at
once - with the evaders' fronts propagated beside the pursuers', the coverage test of
eq. (113), ``R_E^j(t) <= U_{i in S} R_P^i(t)``, is evaluated for every subset ``S`` after
every step (:func:`run_assignment_fronts`); a table ``T(S, j)`` of ``2^n - 1`` by ``m``
entries then decides ``T_o`` of all ``m^n`` assignments exactly, by enumeration
(:func:`min_max_partition`). A matching on pairwise outcomes (the bottleneck assignment of
the multiplayer reach-avoid literature) only minimises an upper bound, ``max_j min_{i in
I_j} T({i}, j)``, and misses what a team gains by cooperating (an evader boxed in by two
pursuers is caught long before either alone would catch it); here the enumeration is
cheap for the team sizes of chapter 5 and the table costs no extra fronts per subset.

What it does not guarantee: (1) optimality of the decomposed game only - the partition is
fixed at ``t0``, each pursuer captures at most one evader (section 5.2), the evaders do
not coordinate; (2) ``T(S, j)`` is the capture time at this grid (the sub-cell margin of
:func:`~.usable_set.usable_margin_subcell`, root between steps), so partitions whose
``T_o`` differ by less than the grid's time error are not told apart; (3) when
``v_j > min_{i in S} u_i`` (Prop. 5.2 fails) the coverage time is only an upper bound on
that team's eq. (116)-(117) capture time (the evader's usable set is empty once its whole
reachable set is covered) and the table marks it inexact; (4) the cost is ``2^n`` coverage
tests per step and ``m^n`` assignments: refused above ``MAX_PURSUERS`` pursuers. Ties in
``T_o`` are broken by the sum of the ``T_j``, then by keeping Prop. 5.1's team as often as
possible.
"""

from __future__ import annotations

import itertools
import math
import time as _time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from ..domain import Domain
from ..flow.flow_field import FlowField
from ..level_set.front_propagator import FrontPropagator
from ..level_set.grid import Grid
from ..level_set.settings import LevelSetSettings
from .arrival import arrival_steps
from .optimal_paths import FieldHistory
from .problem import Cancel, CaptureGameProblem, Player, Progress, _as_domain, _player
from .propagation import (
    EVADER_MIN_RADIUS_CELLS,
    PLAYER_MIN_RADIUS_CELLS,
    _far_level,
    _nearest_node,
    _uncaught_at,
    ellipse_level,
    small_time_ellipse,
    small_time_front,
    validate,
)
from .usable_set import usable_margin_subcell

#: the assignment rules, by name (the one list: solvers and planners import it)
RULES = ("prop_5_1", "min_max")
#: the min-max rule enumerates 2^n teams per evader and m^n assignments
MAX_PURSUERS = 8

INTERPOLATED, SMALL_TIME, NOT_REACHED = "interpolated", "small_time", "not_reached"


@dataclass(frozen=True)
class TeamGameProblem:
    """The n-pursuer / m-evader game of section 5.2 (eqs. 108-109).

    ``pursuers`` and ``evaders``: ``[(id, position, max_speed), ...]`` or
    :class:`~.problem.Player` (ids unique over both); ``domain``, ``capture_radius`` [m],
    ``t0`` [s], ``horizon`` [s] as in :class:`~.problem.CaptureGameProblem`, whose checks
    every evader's game with all pursuers passes.
    """

    flow: FlowField
    domain: Domain
    pursuers: tuple[Player, ...]
    evaders: tuple[Player, ...]
    capture_radius: float = 0.0
    t0: float = 0.0
    horizon: float = 10.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "pursuers", tuple(_player(p) for p in self.pursuers))
        object.__setattr__(self, "evaders", tuple(_player(e) for e in self.evaders))
        if not isinstance(self.domain, Domain):
            object.__setattr__(self, "domain", _as_domain(self.domain, self.flow))
        if not self.evaders:
            raise ValueError("team game: needs at least one evader")
        ids = [p.id for p in (*self.pursuers, *self.evaders)]
        if len(set(ids)) != len(ids):
            raise ValueError(f"team game: ids must be unique, got {ids}")
        for e in self.evaders:       # every check of the one-evader game
            self.subgame(e.id)

    def subgame(self, evader_id: str, pursuer_ids: tuple[str, ...] | None = None
                ) -> CaptureGameProblem:
        """The one-evader game of ``evader_id`` against ``pursuer_ids`` (default: all)."""
        ev = next(e for e in self.evaders if e.id == evader_id)
        team = self.pursuers if pursuer_ids is None else tuple(
            p for p in self.pursuers if p.id in pursuer_ids)
        return CaptureGameProblem(self.flow, self.domain, team, ev, self.capture_radius,
                                  self.t0, self.horizon)


@dataclass(frozen=True)
class EntryTimes:
    """First-entry times of Prop. 5.1: ``times[i, k]`` [s] (shape ``(n, m)``), when the
    start of evader ``evaders[k]`` first entered the set of pursuer ``pursuers[i]``
    (within the capture radius); ``inf``: not by ``t_end``.

    ``how[i][k]``: ``"interpolated"`` - between the steps at ``bracket[i, k, 0]`` and
    ``bracket[i, k, 1]`` [s], where the front's value at the point minus ``r`` was
    ``values[i, k, 0] > 0`` and ``values[i, k, 1] <= 0`` [m], linear in time between them
    (a sub-step time, not the step's end); ``"small_time"`` - already inside the initial
    set, solved on the small-time ellipse (:func:`~.propagation.small_time_ellipse`);
    ``"not_reached"``.
    """

    pursuers: tuple[str, ...]
    evaders: tuple[str, ...]
    times: NDArray[np.float64]
    how: tuple[tuple[str, ...], ...]
    bracket: NDArray[np.float64]
    values: NDArray[np.float64]
    t_end: float


@dataclass(frozen=True)
class TeamTable:
    """Capture times ``times[S, j]`` [s] of team ``S`` (a bit mask over the pursuers:
    bit ``i`` set = ``pursuers[i]`` in the team) against ``evaders[j]``, shape
    ``(2^n, m)``; row 0 (no pursuer) is ``inf``, as is a team that has not covered the
    evader's set by ``t_end``. ``exact[S, j]``: Prop. 5.2 holds for that team
    (``v_j <= min u_i``); otherwise the time is the coverage time, an upper bound."""

    pursuers: tuple[str, ...]
    evaders: tuple[str, ...]
    times: NDArray[np.float64]
    exact: NDArray[np.bool_]
    t_end: float

    def time(self, team: tuple[str, ...] | list[str], evader: str) -> float:
        """``T(team, evader)`` from the table."""
        return float(self.times[team_mask(self.pursuers, team), self.evaders.index(evader)])


@dataclass(frozen=True)
class TeamAssignment:
    """Outcome of :func:`assign_teams`.

    ``rule``: one of :data:`RULES`. ``teams``: evader id -> pursuer ids (every evader
    listed; an empty tuple: no pursuer was assigned, the evader escapes this
    decomposition). ``idle``: pursuers that reached no evader start by the horizon
    (Prop. 5.1). ``entry``: the first-entry matrix. ``table``: the team capture times
    (``None`` unless computed: always for ``"min_max"``). ``predicted``: evader id -> its
    team's ``T_j`` from the table, and ``overall`` = their maximum ``T_o`` (``None``
    without a table). ``greedy_teams``: Prop. 5.1's teams, for comparison.
    ``timings`` [s]: ``fronts_secs``, ``table_secs``, ``total_secs``.
    """

    rule: str
    teams: dict[str, tuple[str, ...]]
    idle: tuple[str, ...]
    entry: EntryTimes
    table: TeamTable | None
    predicted: dict[str, float] | None
    overall: float | None
    greedy_teams: dict[str, tuple[str, ...]]
    message: str
    steps: int = 0
    timings: dict[str, float] = field(default_factory=dict)


def team_mask(pursuers: tuple[str, ...], team: tuple[str, ...] | list[str]) -> int:
    """The bit mask of ``team`` over ``pursuers``."""
    return sum(1 << pursuers.index(p) for p in team)


def greedy_teams(entry: EntryTimes) -> tuple[dict[str, tuple[str, ...]], tuple[str, ...]]:
    """Prop. 5.1: every pursuer to the evader of least first-entry time (ties: the first
    listed). Returns ``(teams, idle)``; ``idle``: pursuers with no finite entry."""
    teams: dict[str, list[str]] = {e: [] for e in entry.evaders}
    idle = []
    for i, pid in enumerate(entry.pursuers):
        row = entry.times[i]
        if not np.any(np.isfinite(row)):
            idle.append(pid)
            continue
        teams[entry.evaders[int(np.argmin(row))]].append(pid)
    return {e: tuple(v) for e, v in teams.items()}, tuple(idle)


def min_max_partition(times: NDArray[np.float64], *, prefer: NDArray[np.int64] | None = None
                      ) -> tuple[NDArray[np.int64], float]:
    """The assignment ``a`` (pursuer ``i`` -> evader ``a[i]``, shape ``(n,)``) of least
    ``T_o = max_j times[mask_j, j]`` over all ``m^n`` assignments, ``times`` a team table
    of shape ``(2^n, m)`` (row 0: empty team, ``inf``). Ties: least ``sum_j``, then most
    pursuers where ``prefer`` (an assignment, e.g. Prop. 5.1's) puts them. Returns
    ``(a, T_o)``."""
    n_masks, m = times.shape
    n = int(round(math.log2(n_masks)))
    if n > MAX_PURSUERS:
        raise ValueError(f"min-max assignment: {n} pursuers > {MAX_PURSUERS} (2^n teams)")
    A = np.array(list(itertools.product(range(m), repeat=n)), dtype=np.int64).reshape(-1, n)
    bits = 1 << np.arange(n)
    masks = np.stack([(A == j) @ bits for j in range(m)], axis=1)        # (m^n, m)
    T = times[masks, np.arange(m)[None, :]]                              # (m^n, m)
    T_o = T.max(axis=1)
    total = np.where(np.isfinite(T), T, 1e300).sum(axis=1)
    agree = np.zeros(len(A)) if prefer is None else -(A == prefer[None, :]).sum(axis=1)
    best = int(np.lexsort((agree, total, T_o))[0])
    return A[best], float(T_o[best])


def assign_teams(problem: TeamGameProblem, settings: LevelSetSettings | None = None, *,
                 rule: str = "prop_5_1", table: bool | None = None,
                 full_matrix: bool = False, progress: Progress | None = None,
                 cancel: Cancel | None = None) -> TeamAssignment:
    """Assign every pursuer to an evader by ``rule`` (:data:`RULES`, module docstring).

    ``table``: also compute the team table (default: only for ``"min_max"``; with
    ``"prop_5_1"`` it gives the predicted ``T_j`` of the greedy teams). ``full_matrix``:
    follow every pursuer's front until every evader start has entered it (else until the
    first has, Prop. 5.1's stopping rule, and later entries stay ``inf``).
    """
    if rule not in RULES:
        raise ValueError(f"unknown assignment rule {rule!r} (known: {', '.join(RULES)})")
    settings = settings or LevelSetSettings()
    tic = _time.perf_counter()
    want_table = rule == "min_max" if table is None else bool(table)
    if rule == "min_max" and not want_table:
        raise ValueError("the min-max rule needs the team table")
    if want_table and len(problem.pursuers) > MAX_PURSUERS:
        raise ValueError(f"the team table needs <= {MAX_PURSUERS} pursuers, got "
                         f"{len(problem.pursuers)} (use rule 'prop_5_1')")
    run = run_assignment_fronts(problem, settings, table=want_table,
                                full_matrix=full_matrix, progress=progress, cancel=cancel)
    return assignment_from_run(rule, run, tic)


def assignment_from_run(rule: str, run: AssignmentRun, tic: float) -> TeamAssignment:
    """The :class:`TeamAssignment` of ``rule`` from the fronts' ``run``; ``tic``:
    ``perf_counter()`` at the start (for ``total_secs``)."""
    entry, tab = run.entry, run.table
    greedy, idle = greedy_teams(entry)
    pids = entry.pursuers
    if rule == "prop_5_1":
        teams = greedy
    else:
        assert tab is not None
        prefer = np.array([entry.evaders.index(next(e for e, t in greedy.items() if p in t))
                           if p not in idle else -1 for p in pids], dtype=np.int64)
        a, _ = min_max_partition(tab.times, prefer=prefer)
        teams = {e: tuple(p for i, p in enumerate(pids) if a[i] == j)
                 for j, e in enumerate(entry.evaders)}
        idle = ()
    predicted = overall = None
    if tab is not None:
        predicted = {e: tab.time(t, e) for e, t in teams.items()}
        overall = max(predicted.values())
    empty = [e for e, t in teams.items() if not t]
    msg = "; ".join(f"{e} <- {', '.join(t) or 'nobody'}" for e, t in teams.items())
    if empty:
        msg += f"; no pursuer for {', '.join(empty)} (Prop. 5.1 left it out)"
    timings = {**run.timings, "total_secs": _time.perf_counter() - tic}
    return TeamAssignment(rule, teams, idle, entry, tab, predicted, overall, greedy, msg,
                          run.steps, timings)


@dataclass
class Checkpoint:
    """Where a team's game resumes after the sweep of :func:`run_assignment_fronts` with
    ``checkpoints``: the last step start ``t`` [s] at which no possible team of the evader
    could have captured it yet; ``phis`` and ``arrival``: id -> field and first-arrival
    times there (the evader and every pursuer that could still join its team); ``history``:
    its snapshots so far (``None``: not stored), the next one due at ``next_snap`` [s];
    ``steps``: front steps taken by then."""

    t: float
    steps: int
    phis: dict[str, NDArray[np.float64]]
    arrival: dict[str, NDArray[np.float64]]
    history: FieldHistory | None
    next_snap: float


@dataclass
class AssignmentRun:
    """What :func:`run_assignment_fronts` found: the entry matrix, the table (or
    ``None``), the front steps taken, the grid and ``timings``; with ``checkpoints``, the
    propagator and evader id -> :class:`Checkpoint` (``None``: no pursuer can join its
    team)."""

    entry: EntryTimes
    table: TeamTable | None
    steps: int
    grid: Grid
    t_init: float
    timings: dict[str, float]
    prop: FrontPropagator | None = None
    checkpoints: dict[str, Checkpoint | None] | None = None


def run_assignment_fronts(problem: TeamGameProblem, settings: LevelSetSettings, *,
                          table: bool, full_matrix: bool = False,
                          checkpoints: bool = False, store_history: bool = False,
                          progress: Progress | None = None,
                          cancel: Cancel | None = None) -> AssignmentRun:
    """Advance the pursuers' fronts (eq. 114) - and the evaders' (eq. 115) if ``table`` -
    from their small-time sets at one ``t_init`` until the assignment is decided or the
    horizon is reached.

    After every step each pursuer's field is sampled (multilinear) at every evader start;
    a sign change of ``phi - r`` between two steps gives the entry time by linear
    interpolation in time. A pursuer's front stops once an evader start has entered it
    (Prop. 5.1's step b) unless ``full_matrix`` (then once every start has, or at the
    horizon) or the table still needs it. With ``table``, every team ``S`` and evader
    ``j`` get the sub-cell coverage margin of eq. (113)
    (:func:`~.usable_set.usable_margin_subcell`; ``>= 0``: covered) and its root between
    the two steps around the sign change, as :func:`~.propagation.run_fronts` finds a
    one-evader capture time; the table stops when the least ``T_o`` over the partitions
    is decided (a team still uncovered at ``t`` is slower than ``t``: once some partition's
    ``T_o <= t`` no later team can lower the minimum) and Prop. 5.1's teams have their
    times (for the comparison); its unresolved teams stay ``inf`` (``table.t_end`` says
    until when they were followed).

    ``checkpoints`` (one sweep for the assignment and the team games, Prop. 5.1 with
    every evader slower than every pursuer; 3D, by :func:`~.team_game.solve_team_game`):
    the evaders' fronts are advanced beside the pursuers' from the same ``t_init`` with
    the same steps, and every evader's front until its :class:`Checkpoint`, the last step
    start at which its game provably has not ended. At every step the node of the last
    minimiser must prove the usable set non-empty against the union of every pursuer that
    could still join the team (undecided, or decided for it) - :func:`~.propagation.
    _uncaught_at`, exact because ``max(phi_E, r - min_i phi_i)`` at a node only grows with
    the team; if it cannot (after a fresh test of that union), the game is checkpointed at
    the step's start and later resumed there with its team alone
    (:func:`~.propagation.advance_fronts`). A pursuer's front runs until it has its entry
    and its team's checkpoint is taken; ``store_history``: the snapshots of each game's
    possible members until its checkpoint.

    On the 3D narrow band the start fields are computed on each player's box only
    (:func:`_sweep_far_level`; issue 13): every result is the whole-grid start's, bit for
    bit.
    """
    tic = _time.perf_counter()
    grid = Grid.from_box(problem.domain, settings.grid_shape)
    od = problem.domain.obstacle_distance(grid.points)
    prop = FrontPropagator(grid, problem.flow, settings, od)
    for e in problem.evaders:
        validate(problem.subgame(e.id), grid, prop)
    r = problem.capture_radius
    P, E = problem.pursuers, problem.evaders
    n, m = len(P), len(E)
    with_ev = table or checkpoints
    agents = (*P, *E) if with_ev else P
    t0, t_stop = problem.t0, problem.t0 + problem.horizon
    h = grid.min_spacing
    speeds = [a.max_speed for a in agents]
    cells = max(settings.initial_radius_cells / max(speeds), PLAYER_MIN_RADIUS_CELLS /
                min(speeds))
    if with_ev:
        ev_cells = EVADER_MIN_RADIUS_CELLS * float(np.sqrt(grid.dimension / 2.0))
        cells = max(cells, ev_cells / min(e.max_speed for e in E))
    t_init = t0 + cells * h
    if t_init >= t_stop:
        t_init = t0 + 0.5 * (t_stop - t0)
    far = _sweep_far_level(problem, settings, prop, t_init)

    def start_field(a: Player, far: float | None) -> NDArray[np.float64]:
        return small_time_front(prop, problem.flow, np.array(a.position, float), a.max_speed,
                                t0, t_init, far=far)

    phis = {k: start_field(a, far) for k, a in enumerate(agents)}
    # the speed fields, one per distinct speed (read only: shared by its fronts)
    by_speed = {u: prop.speed_field(u) for u in dict.fromkeys(a.max_speed for a in agents)}
    speed_fields = {k: by_speed[a.max_speed] for k, a in enumerate(agents)}
    X = np.array([e.position for e in E], float)
    times = np.full((n, m), np.inf)
    how = [[NOT_REACHED] * m for _ in range(n)]
    bracket = np.full((n, m, 2), np.nan)
    values = np.full((n, m, 2), np.nan)
    val = np.array([grid.sample(phis[i], X) for i in range(n)]) - r
    # where a sample may read the fill of a pursuer's boxed start field (unsure), val is
    # only a lower bound (_unsure_samples); the whole-grid value is computed where it
    # decides something - a start inside (below) or an entry in the first step (the sign
    # change's interpolation reads it)
    unsure = _unsure_samples(grid, [phis[i] for i in range(n)], X, far)

    def make_sure(i: int) -> None:
        val[i] = grid.sample(start_field(P[i], None), X) - r
        unsure[i] = False

    for i in sorted({int(i) for i in np.nonzero(unsure & (val <= 0.0))[0]}):
        make_sure(i)
    for i, k in zip(*np.nonzero(val <= 0.0)):
        times[i, k] = _small_time_entry(problem, P[i], X[k], t_init)
        how[i][k] = SMALL_TIME
    n_masks = 1 << n
    T_tab = np.full((n_masks, m), np.inf)
    exact = np.zeros((n_masks, m), bool)
    todo = np.zeros((n_masks, m), bool)
    members = [[i for i in range(n) if s >> i & 1] for s in range(n_masks)]
    if table:
        todo[1:] = True
        for s in range(1, n_masks):
            for j in range(m):
                exact[s, j] = E[j].max_speed <= min(P[i].max_speed for i in members[s])

    def margin(fields: dict[int, NDArray[np.float64]], s: int, j: int,
               window: float | None = None) -> float:
        mm, _, _ = usable_margin_subcell(grid, fields[n + j], [fields[i] for i in members[s]],
                                         r, window=window)
        return float(mm)

    def table_decided(t: float) -> bool:
        """The least T_o can no longer change and Prop. 5.1's teams have their times."""
        if not todo.any():
            return True
        _, best = min_max_partition(T_tab)
        if best > t or not np.isfinite(times).any(axis=1).all():
            return False
        first = np.argmin(times, axis=1)
        masks = [sum(1 << i for i in range(n) if first[i] == j) for j in range(m)]
        return not any(todo[masks[j], j] for j in range(m) if masks[j])

    c0 = _time.perf_counter()
    for s, j in zip(*np.nonzero(todo)):
        if margin(phis, s, j) >= 0.0:
            T_tab[s, j], todo[s, j] = t_init, False
    t_table = _time.perf_counter() - c0
    # --- checkpoints of the team games (one sweep, see the docstring) ---
    cps: dict[int, Checkpoint | None] = {}
    witness = [-1] * m
    hists = {j: FieldHistory(grid) for j in range(m)} if checkpoints and store_history \
        else {}
    next_snap = t_init
    arrival = {k: np.where(phis[k] <= 0, t_init, np.inf) for k in range(n + m)} \
        if checkpoints else {}
    ids = [a.id for a in agents]

    def decisions() -> list[int]:
        """Prop. 5.1's evader of each pursuer so far (-1: undecided)."""
        done = np.isfinite(times).any(axis=1)
        return [int(np.argmin(times[i])) if done[i] else -1 for i in range(n)]

    def secure(j: int, ph: dict[int, NDArray[np.float64]], first: list[int]) -> bool | None:
        """Whether ``E_j``'s usable set is provably non-empty against every team it can
        still get (``None``: no pursuer can join it)."""
        mem = [i for i in range(n) if first[i] in (-1, j)]
        if not mem:
            return None
        fe, fps = ph[n + j], [ph[i] for i in mem]
        if _uncaught_at(witness[j], fe, fps, r, h):
            return True
        mm, x, _ = usable_margin_subcell(grid, fe, fps, r)
        witness[j] = _nearest_node(grid, x)
        return bool(mm < 0.0) and _uncaught_at(witness[j], fe, fps, r, h)

    def take(j: int, t_cp: float, steps_cp: int, ph: dict[int, NDArray[np.float64]],
             first: list[int]) -> Checkpoint:
        keep = [i for i in range(n) if first[i] in (-1, j)] + [n + j]
        return Checkpoint(t_cp, steps_cp, {ids[k]: ph[k] for k in keep},
                          {ids[k]: arrival[k].copy() for k in keep}, hists.pop(j, None),
                          next_snap)

    def checkpoint_games(ph: dict[int, NDArray[np.float64]],
                         start: dict[int, NDArray[np.float64]], t_start: float,
                         steps_start: int) -> None:
        first = decisions()
        for j in range(m):
            if j in cps:
                continue
            ok = secure(j, ph, first)
            if ok is None:
                cps[j] = None
                hists.pop(j, None)
            elif not ok:
                cps[j] = take(j, t_start, steps_start, start, first)
        for j, hist in hists.items():       # pursuers gone to another team
            for i in range(n):
                if first[i] not in (-1, j):
                    hist.fields.pop(ids[i], None)

    if checkpoints:
        checkpoint_games(phis, phis, t_init, 0)
    t = t_init
    steps = 0
    last = -1.0
    while t < t_stop - 1e-12:
        if table and table_decided(t):
            todo[...] = False
        rows_done = np.isfinite(times).all(axis=1) if full_matrix else \
            np.isfinite(times).any(axis=1)
        live = [i for i in range(n) if not rows_done[i] or todo.any()]
        live += [n + j for j in range(m) if todo[:, j].any()]
        if checkpoints:
            first = decisions()
            live = [i for i in range(n) if i in live or (first[i] >= 0 and
                                                         first[i] not in cps)]
            live += [n + j for j in range(m) if j not in cps and n + j not in live]
            if hists and t >= next_snap - 1e-12:
                # an undecided pursuer is in every evader's history: stored once this round
                shared: dict[int, Any] = {}
                for j, hist in hists.items():
                    hist.append(t, {ids[k]: phis[k] for k in
                                    [i for i in range(n) if first[i] in (-1, j)] + [n + j]},
                                shared)
                next_snap = t + (settings.history_interval or np.inf)
        if not live:
            break
        if cancel is not None and cancel():
            break
        new, dt = prop.step([phis[k] for k in live], [speed_fields[k] for k in live], t,
                            t_stop)
        steps += 1
        prev = phis
        phis = dict(phis)
        phis.update(zip(live, new))
        rows = [i for i in live if i < n]
        new_val = val.copy()
        new_val[rows] = np.array([grid.sample(phis[i], X) for i in rows]) - r
        for i, k in zip(*np.nonzero((new_val <= 0.0) & np.isinf(times))):
            if i not in rows or (checkpoints and not (table or full_matrix) and rows_done[i]):
                continue      # the sweep's fronts run on for their team, Prop. 5.1 stopped
            if unsure[i, k]:
                make_sure(i)
            a = val[i, k] / (val[i, k] - new_val[i, k]) if val[i, k] > 0 else 0.0
            times[i, k] = t + min(max(a, 0.0), 1.0) * dt
            how[i][k] = INTERPOLATED
            bracket[i, k] = (t, t + dt)
            values[i, k] = (val[i, k], new_val[i, k])
        val = new_val
        unsure[rows] = False
        if checkpoints:
            checkpoint_games(phis, prev, t, prop.steps - 1)
            arrival_steps(prop, arrival, prev, phis, live, t, dt)
        c0 = _time.perf_counter()
        for s, j in zip(*np.nonzero(todo)):
            mm = margin(phis, s, j)
            if mm >= 0.0:
                mp = margin(prev, s, j, window=np.inf)     # polished, as run_fronts does
                a = -mp / (mm - mp) if mm > mp else 1.0
                T_tab[s, j] = t + min(max(a, 0.0), 1.0) * dt
                todo[s, j] = False
        t_table += _time.perf_counter() - c0
        t += dt
        if progress is not None and (t - t0) / (t_stop - t0) - last >= 0.05:
            last = (t - t0) / (t_stop - t0)
            progress(last, f"assignment fronts at t={t:.3f} s")
    pids = tuple(p.id for p in P)
    eids = tuple(e.id for e in E)
    entry = EntryTimes(pids, eids, times, tuple(tuple(row) for row in how), bracket, values, t)
    tab = TeamTable(pids, eids, T_tab, exact, t) if table else None
    games: dict[str, Checkpoint | None] | None = None
    if checkpoints:                  # the horizon (or a cancel): the games resume there
        first = decisions()
        games = {eids[j]: (cps[j] if j in cps else take(j, t, prop.steps, phis, first))
                 for j in range(m)}
    total = _time.perf_counter() - tic
    return AssignmentRun(entry, tab, steps, grid, t_init,
                         {"fronts_secs": total - t_table, "table_secs": t_table},
                         prop if checkpoints else None, games)


def _sweep_far_level(problem: TeamGameProblem, settings: LevelSetSettings,
                     prop: FrontPropagator, t_init: float) -> float | None:
    """The level above which the sweep's start fields need not be known (3D narrow band;
    ``None`` elsewhere: the whole grid): :func:`~.propagation._far_level` of every evader's
    game, the largest. Each field is then its whole-grid field wherever that is below it
    and at least it elsewhere (:func:`~.propagation.small_time_front`), so the steps (the
    band's first clamps at ``beta``), the arrival times and every capture test at
    ``t_init`` of the sweep, of its checkpoints and of the games resumed from them see the
    whole-grid start (``far`` is above what each of them compares, whichever evader's
    test it is: a larger ``far`` only widens where the fields are exact). The samples at
    the evaders' starts are made exact apart (:func:`_unsure_samples`)."""
    levels = [_far_level(problem.subgame(e.id), settings, prop, t_init)
              for e in problem.evaders]
    return None if any(v is None for v in levels) else max(float(v) for v in levels
                                                            if v is not None)


def _unsure_samples(grid: Grid, fields: list[NDArray[np.float64]], X: NDArray[np.float64],
                    far: float | None) -> NDArray[np.bool_]:
    """``out[i, k]``: the multilinear sample of ``fields[i]`` at ``X[k]`` may read a node
    the box left at ``far`` or more (``False`` everywhere for ``far`` ``None``). Elsewhere
    every node it reads is below ``far``, hence the whole-grid field's, and so is the
    sample, bit for bit; where ``True`` the sample is at most the whole-grid one (the
    fill is at most the field, the weights are non-negative and the sum rounds
    monotonically). The nodes checked are the interpolation cell's and one more layer
    around it (shape ``(4,) * d``, clipped to the grid: a superset of what
    :meth:`~.Grid.sample` reads, whatever the rounding of its cell index)."""
    out = np.zeros((len(fields), len(X)), bool)
    if far is None:
        return out
    shape = np.array(grid.shape)
    s = (X - np.asarray(grid.lower, float)) / np.asarray(grid.spacing, float)
    base = np.floor(np.clip(s, 0.0, shape - 1.0)).astype(np.int64)
    for k in range(len(X)):
        axes = [np.clip(np.arange(b - 1, b + 3), 0, n - 1) for b, n in zip(base[k], shape)]
        nodes = np.ravel_multi_index(tuple(np.meshgrid(*axes, indexing="ij")), grid.shape)
        for i, f in enumerate(fields):
            out[i, k] = bool(np.any(f.reshape(-1)[nodes.reshape(-1)] >= far))
    return out


def _small_time_entry(problem: TeamGameProblem, p: Player, x: NDArray[np.float64],
                      t_init: float) -> float:
    """Entry time of ``x`` into ``p``'s small-time ellipse before ``t_init`` (the start
    inside the initial set): the root of the ellipse's level function minus ``r``."""
    x0 = np.array(p.position, float)
    r, t0 = problem.capture_radius, problem.t0

    def level(t: float) -> float:
        if t <= t0:
            return float(np.linalg.norm(x - x0)) - r
        c, M, rho = small_time_ellipse(problem.flow, x0, p.max_speed, t0, t)
        return float(ellipse_level(x[None, :], c, M, rho)[0]) - r

    if level(t0) <= 0.0:
        return t0
    if level(t_init) > 0.0:      # the lattice saw it inside, the ellipse not: at t_init
        return t_init
    return float(brentq(level, t0, t_init, xtol=1e-12))
