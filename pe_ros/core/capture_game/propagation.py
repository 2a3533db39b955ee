"""All players' fronts advanced together until capture, escape or cancel (section 4.4.1).

The pursuers' fronts follow eq. (94) with their own speeds; the evader's follows eq. (94) or,
when it is faster than some pursuer, the modified eq. (97) whose speed inside the pursuers'
sets is ``min_i u_bar_i``. After every step the capture test (:mod:`.usable_set`) runs on the
current fronts, so a run stops at capture (Theorem 4.1) and keeps only the snapshots needed
for path recovery. Fronts start at ``t_init = t0 + initial_radius_cells * h / max speed``
(later if the evader's disk would hold no node) from drifted disks of radius
``u_bar (t_init - t0)`` (:mod:`pe_ros.core.level_set.initial_front`), so reported times need
no correction.
"""

from __future__ import annotations

import time as _time
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..level_set.front_propagator import FrontPropagator
from ..level_set.grid import Grid
from ..level_set.initial_front import drift
from ..level_set.settings import LevelSetSettings
from .arrival import arrival_step
from .optimal_paths import FieldHistory
from .problem import (
    CANCELLED,
    CAPTURED,
    ESCAPED,
    Cancel,
    CaptureGameProblem,
    FlowFasterThanVehicleWarning,
    Progress,
)
from .usable_set import usable_margin

EVADER_MIN_RADIUS_CELLS = 0.75   # > sqrt(2) / 2: a disk this large holds a node in 2D;
#                                  scaled by sqrt(d / 2) in d dimensions (0.92 > sqrt(3) / 2)


@dataclass
class GameRun:
    """What :func:`run_fronts` found; :func:`~.solve.solve_capture_game` finishes from it.

    ``status``: captured | escaped | cancelled. ``T`` [s]: first time the usable set is empty
    (Theorem 4.1), linear between the two steps around it; ``X_f`` (shape ``(d,)``): where
    the usable set was last seen, the capture point of eq. (87); both ``None`` unless
    captured. ``t_init`` [s]: time of the initial disks; ``t_end`` [s]: time reached;
    ``steps``: front steps. ``fields_T``: id -> ``phi`` on the grid (``grid.shape``) at
    ``T``, or at ``t_end`` when not captured. ``arrival``: id -> first time each node was
    inside the front (``inf``: never). ``history``: snapshots for the backtracking of eqs.
    (99)-(103), or ``None``. ``grid`` and ``prop``: the grid and propagator used.
    """

    status: str
    T: float | None
    X_f: NDArray[np.float64] | None
    t_init: float
    t_end: float
    steps: int
    fields_T: dict[str, NDArray[np.float64]]
    history: FieldHistory | None
    arrival: dict[str, NDArray[np.float64]]
    grid: Grid
    prop: FrontPropagator


def validate(problem: CaptureGameProblem, grid: Grid, prop: FrontPropagator) -> None:
    """Refuse a grid that cannot resolve the game; warn where the flow outruns a player.

    ``ValueError`` if a cell is wider than twice the capture radius, or if the nearest
    pursuer starts within 3 cells of the evader without capturing it. A
    :class:`FlowFasterThanVehicleWarning` names the players slower than ``|w(X, t0)|`` at
    every node: their sets drift away from their starts (eq. 94 still holds).
    """
    h = grid.min_spacing
    r = problem.capture_radius
    if 0.0 < r < 0.5 * float(grid.spacing.max()):
        raise ValueError(
            f"grid too coarse for the capture radius: spacing {grid.spacing.max():.4g} m > "
            f"2 x capture_radius ({r:.4g} m); refine the grid or use capture_radius=0 "
            "(point capture)")
    positions = np.array([p.position for p in (*problem.pursuers, problem.evader)])
    dists = np.linalg.norm(positions[:-1] - positions[-1], axis=-1)
    if np.all(dists > r) and np.min(dists) < 3 * h:
        raise ValueError(f"grid too coarse: the closest pursuer is {np.min(dists):.3g} m "
                         f"from the evader, less than 3 cells ({3 * h:.3g} m)")
    w_norm = np.linalg.norm(prop.flow_on_grid(problem.t0), axis=-1)
    wmax = float(np.max(w_norm))
    slow = [p.id for p in (*problem.pursuers, problem.evader) if p.max_speed <= wmax]
    if slow:
        frac = {p.id: float(np.mean(w_norm >= p.max_speed))
                for p in (*problem.pursuers, problem.evader) if p.id in slow}
        everywhere = [k for k, f in frac.items() if f >= 0.999]
        if everywhere:
            warnings.warn(f"the flow is faster than {', '.join(everywhere)} everywhere in "
                          "the domain: their reachable sets drift away from their starts",
                          FlowFasterThanVehicleWarning, stacklevel=3)


def run_fronts(problem: CaptureGameProblem, settings: LevelSetSettings, *, t_stop: float,
         store_history: bool, progress: Progress | None, cancel: Cancel | None,
         progress_span: tuple[float, float] = (0.0, 1.0),
         clock: dict[str, float] | None = None) -> GameRun:
    """Advance all fronts until capture, escape or cancel. ``clock`` accumulates the wall
    time of the front steps, the capture test and the arrival-time bookkeeping."""
    clock = {} if clock is None else clock
    for key in ("steps_secs", "capture_test_secs", "arrival_secs"):
        clock.setdefault(key, 0.0)
    tick = _time.perf_counter
    grid = Grid.from_box(problem.domain, settings.grid_shape)
    od = problem.domain.obstacle_distance(grid.points)
    prop = FrontPropagator(grid, problem.flow, settings, od)
    validate(problem, grid, prop)
    r = problem.capture_radius
    pursuers, ev = problem.pursuers, problem.evader
    agents = (*pursuers, ev)
    t0 = problem.t0
    u_max = max(a.max_speed for a in agents)
    # the evader's disk must hold a node (radius > h sqrt(d) / 2): a smaller one can fall
    # between the nodes, and the capture test would then see an empty usable set
    ev_cells = EVADER_MIN_RADIUS_CELLS * float(np.sqrt(grid.dimension / 2.0))
    t_init = t0 + max(settings.initial_radius_cells / u_max,
                      ev_cells / ev.max_speed) * grid.min_spacing
    if t_init >= t_stop:
        t_init = t0 + 0.5 * (t_stop - t0)
    phis = {}
    for agent in agents:
        c = drift(problem.flow, np.array(agent.position), t0, t_init)
        phis[agent.id] = prop.initial(c, agent.max_speed * (t_init - t0))
    pids = [p.id for p in pursuers]
    u_min = min(p.max_speed for p in pursuers)
    speeds = {p.id: prop.speed_field(p.max_speed) for p in pursuers}
    v_field = prop.speed_field(ev.max_speed)
    modified = not problem.prop_4_1
    v_inside = prop.speed_field(min(u_min, ev.max_speed))
    arrival = {a.id: np.where(phis[a.id] <= 0, t_init, np.inf) for a in agents}
    history = FieldHistory(grid) if store_history else None
    next_snap = t_init
    lo, hi = progress_span

    def margin(ph: dict[str, NDArray[np.float64]]) -> tuple[float, NDArray[np.float64]]:
        return usable_margin(grid, ph[ev.id], [ph[i] for i in pids], r)

    start_d = np.linalg.norm(np.array([p.position for p in pursuers]) - np.array(ev.position),
                             axis=-1)
    if np.min(start_d) <= r:
        return GameRun(CAPTURED, t0, np.array(ev.position, float), t_init, t0, 0, phis,
                    history, arrival, grid, prop)
    m_prev, x_prev = margin(phis)
    t = t_init
    if m_prev >= 0.0:
        return GameRun(CAPTURED, t_init, x_prev, t_init, t_init, 0, phis, history, arrival, grid,
                    prop)
    prev = phis
    last_report = -1.0
    while t < t_stop - 1e-12:
        if cancel is not None and cancel():
            return GameRun(CANCELLED, None, None, t_init, t, prop.steps, phis, history, arrival,
                        grid, prop)
        if history is not None and t >= next_snap - 1e-12:
            history.append(t, phis)
            next_snap = t + (settings.history_interval or np.inf)
        if modified:
            inside = phis[pids[0]] < 0.0
            for i in pids[1:]:
                inside |= phis[i] < 0.0
            v_speed = np.where(inside, v_inside, v_field)    # eq. (97)
        else:
            v_speed = v_field
        order = [*pids, ev.id]
        c0 = tick()
        new, dt = prop.step([phis[k] for k in order], [*[speeds[i] for i in pids], v_speed],
                            t, t_stop)
        c1 = tick()
        prev, phis = phis, dict(zip(order, new))
        t_new = t + dt
        for idx, k in enumerate(order):
            arrival_step(arrival[k], prev[k], phis[k], t, dt, prop.sign_change_box(idx))
        c2 = tick()
        m, x = margin(phis)
        c3 = tick()
        clock["steps_secs"] += c1 - c0
        clock["arrival_secs"] += c2 - c1
        clock["capture_test_secs"] += c3 - c2
        if m >= 0.0:
            a = -m_prev / (m - m_prev) if m > m_prev else 1.0
            T = t + a * dt
            fields_T = {k: (1 - a) * prev[k] + a * phis[k] for k in order}
            if history is not None:
                history.append(T, fields_T)
            return GameRun(CAPTURED, T, x_prev, t_init, t_new, prop.steps, fields_T, history,
                        arrival, grid, prop)
        m_prev, x_prev, t = m, x, t_new
        if progress is not None and (t - t0) / (t_stop - t0) - last_report >= 0.05:
            last_report = (t - t0) / (t_stop - t0)
            progress(lo + (hi - lo) * last_report, f"fronts at t={t:.3f} s")
    if history is not None:
        history.append(t, phis)
    return GameRun(ESCAPED, None, None, t_init, t, prop.steps, phis, history, arrival, grid, prop)
