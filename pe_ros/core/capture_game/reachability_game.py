"""The multi-pursuer / one-evader game in a general flow by forward reachable sets.

Chapter 4, sections 4.3-4.4 of the dissertation:

* usable reachable set of the evader (Definition 4.3, eq. 86), by Proposition 4.1
  (``R_E(t) minus the union of R_P^i(t)``, eq. 88) when ``v_bar <= min_i u_bar_i``, else by
  the modified evader equation (96)-(97) whose speed inside the pursuers' sets is
  ``min_i u_bar_i``;
* capture time ``T`` as the first time the usable set is empty (Theorem 4.1), the capture
  point ``X_f`` (eq. 87) as its last point;
* classification (section 4.4.2): redundant pursuers removed one at a time (Definition 4.5,
  Fig. 23), then active pursuers (front through ``X_f`` at ``T``) and guards;
* optimal paths by backtracking (eqs. 99-103, :mod:`.optimal_paths`).

The capture test runs after every step on the current fronts, so a solve stops at capture
and keeps only the snapshots needed for path recovery. With a capture radius ``r`` a
pursuer's capture set is ``{phi_P <= r}`` (phi_P is a signed distance near its front).

Front door: :func:`solve_capture_game`. Times are absolute simulation seconds; the fronts
start at ``t_init = t0 + initial_radius_cells * h / max speed`` (later if the evader's
disk would hold no node) from the exact small-time solution (disks of radius
``u_bar (t_init - t0)`` carried by the flow), so reported times need no correction.
"""

from __future__ import annotations

import functools
import time as _time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..domain import Box, Domain
from ..flow.flow_field import FlowField
from ..level_set.grid import Grid, cell_scratch, corner_weights, strides, weighted
from ..domain import Obstacle, obstacle_distance
from ..level_set.front_propagator import FrontPropagator
from ..level_set.initial_front import drift
from ..level_set.settings import LevelSetSettings
from .optimal_paths import AgentPath, FieldHistory, backtrack

Progress = Callable[[float, str], None]
Cancel = Callable[[], bool]

ACTIVE, GUARD, REDUNDANT = "active", "guard", "redundant"
EVADER_MIN_RADIUS_CELLS = 0.75   # > sqrt(2) / 2: a disk this large holds a node in 2D;
#                                  scaled by sqrt(d / 2) in d dimensions (0.92 > sqrt(3) / 2)
CAPTURED, ESCAPED, CANCELLED = "captured", "escaped", "cancelled"


class CaptureOnDomainBoundaryWarning(UserWarning):
    """X_f lies on the domain's edge: the walls (state constraints) shape the answer."""


class FlowFasterThanVehicleWarning(UserWarning):
    """The flow outruns a vehicle somewhere: its reachable set drifts (eq. 94 still holds)."""


@dataclass(frozen=True)
class Player:
    id: str
    position: tuple[float, ...]   # [m]
    max_speed: float              # [m/s]


def _player(p: Player | tuple) -> Player:
    if isinstance(p, Player):
        return p
    pid, pos, speed = p
    return Player(str(pid), tuple(float(v) for v in pos), float(speed))


@dataclass(frozen=True)
class CaptureGameProblem:
    """Problem data. ``pursuers``: ``[(id, position, max_speed), ...]``; ``evader`` likewise.

    ``domain``: the box and its static obstacles (:class:`~pe_ros.core.domain.Domain`; a
    plain :class:`~pe_ros.core.domain.Box` is taken with the flow's own obstacles).
    ``capture_radius`` [m] (0: point capture as in the dissertation), ``t0`` start time [s],
    ``horizon`` [s]: the solve reports escape if the usable set is still non-empty at
    ``t0 + horizon``.
    """

    flow: FlowField
    domain: Domain
    pursuers: tuple[Player, ...]
    evader: Player
    capture_radius: float = 0.0
    t0: float = 0.0
    horizon: float = 10.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "pursuers", tuple(_player(p) for p in self.pursuers))
        object.__setattr__(self, "evader", _player(self.evader))
        if not isinstance(self.domain, Domain):
            object.__setattr__(self, "domain", Domain.of(self.domain, self.flow.obstacles))
        if not self.pursuers:
            raise ValueError("capture game: needs at least one pursuer")
        ids = [p.id for p in self.pursuers] + [self.evader.id]
        if len(set(ids)) != len(ids):
            raise ValueError(f"capture game: ids must be unique, got {ids}")
        d = self.domain.dimension
        if self.flow.dimension != d:
            raise ValueError("capture game: flow and domain dimensions differ")
        for p in (*self.pursuers, self.evader):
            if len(p.position) != d:
                raise ValueError(f"capture game: {p.id} position must have {d} entries")
            if not p.max_speed > 0:
                raise ValueError(f"capture game: {p.id} max_speed must be > 0")
            if not bool(self.domain.contains(np.array(p.position))):
                raise ValueError(f"capture game: {p.id} starts outside the domain at "
                                 f"{p.position}")
            dist = obstacle_distance(self.obstacles, np.array(p.position))
            if dist is not None and float(dist) <= 0.0:
                raise ValueError(f"capture game: {p.id} starts inside an obstacle at "
                                 f"{p.position}")
        if self.capture_radius < 0 or not self.horizon > 0:
            raise ValueError("capture game: capture_radius must be >= 0 and horizon > 0")

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        return self.domain.obstacles

    def with_pursuers(self, ids: list[str] | tuple[str, ...]) -> CaptureGameProblem:
        keep = tuple(p for p in self.pursuers if p.id in ids)
        return replace(self, pursuers=keep)

    @property
    def prop_4_1(self) -> bool:
        """v_bar <= min_i u_bar_i: Proposition 4.1 applies (eq. 88)."""
        return self.evader.max_speed <= min(p.max_speed for p in self.pursuers)


@dataclass
class CaptureGameResult:
    """Outcome of :func:`solve_capture_game`.

    ``status``: ``"captured"`` | ``"escaped"`` (usable set non-empty at the horizon;
    ``capture_time`` is then ``None``) | ``"cancelled"``. ``roles``: pursuer id ->
    ``"active"`` | ``"guard"`` | ``"redundant"``. ``paths``: id -> :class:`AgentPath` for
    active pursuers, guards and (if unique) the evader. ``subgames``: capture times of the
    reduced pursuer sets tried by the redundancy test (``None`` = escape). ``timings``
    [s]: ``fronts_secs`` (the main solve, of which ``steps_secs`` front steps,
    ``capture_test_secs`` the usable-set test after every step, ``arrival_secs``
    arrival-time bookkeeping), ``reinit_secs``, ``classification_secs``, ``paths_secs``,
    ``total_secs``.
    """

    success: bool
    status: str
    message: str
    capture_time: float | None
    capture_point: NDArray[np.float64] | None
    roles: dict[str, str] = field(default_factory=dict)
    paths: dict[str, AgentPath] = field(default_factory=dict)
    evader_path_unique: bool | None = None
    subgames: dict[tuple[str, ...], float | None] = field(default_factory=dict)
    t_init: float = 0.0
    t_end: float = 0.0
    steps: int = 0
    timings: dict[str, float] = field(default_factory=dict)
    grid: Grid | None = None
    fields: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    arrival_times: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    history: FieldHistory | None = None
    front_values_at_capture: dict[str, float] = field(default_factory=dict)

    @property
    def captured(self) -> bool:
        return self.status == CAPTURED


# --- usable-set margin (the capture event) -----------------------------------------------
def usable_margin(grid: Grid, phi_e: NDArray[np.float64], phi_ps: list[NDArray[np.float64]],
                  r: float) -> tuple[float, NDArray[np.float64]]:
    """``min_X max(phi_E, r - min_i phi_P^i)`` and where it is attained.

    Negative: the usable set ``{phi_E <= 0, min_i phi_P^i >= r}`` is non-empty (eq. after
    97). The minimum over the nodes is refined by multilinear interpolation of each field
    on a 9^d sub-lattice (spacing h / 4) of the cells around the five best nodes, so the
    value is accurate to O(h^2) for smooth fields even when the usable set is thinner than
    a cell. Compiled (:func:`_usable_field`, :func:`_refine_margin`); the numpy
    formulation it reproduces bit for bit is :func:`usable_margin_reference`.
    """
    fe, fps = _flat(phi_e), tuple(_flat(p) for p in phi_ps)
    psi = np.empty(fe.size)
    _usable_field(fe, fps, float(r), psi)
    cand = np.argpartition(psi, 4)[:5]
    shape, lower, spacing = grid.kernel_args
    x = np.empty(grid.dimension)
    val = _refine_margin(fe, fps, float(r), psi, cand, shape, lower,
                         np.array(grid.upper, float), spacing, grid.axes_array,
                         _sub_lattice(tuple(grid.spacing)), x)
    return float(val), x


def usable_margin_reference(grid: Grid, phi_e: NDArray[np.float64],
                            phi_ps: list[NDArray[np.float64]], r: float
                            ) -> tuple[float, NDArray[np.float64]]:
    """Numpy formulation of :func:`usable_margin` (the reference the tests compare with)."""
    cover = np.minimum.reduce(phi_ps) if len(phi_ps) > 1 else phi_ps[0]
    psi = np.maximum(phi_e, r - cover)
    flat = np.argpartition(psi.ravel(), 4)[:5]
    best_val = float(psi.ravel()[flat].min())
    best_x = grid.points.reshape(-1, grid.dimension)[flat[np.argmin(psi.ravel()[flat])]]
    offs = _sub_lattice(tuple(grid.spacing))
    x = (grid.points.reshape(-1, grid.dimension)[flat][:, None, :] + offs[None]).reshape(
        -1, grid.dimension)
    x = x[grid.contains(x)]
    fe = grid.interpolate(phi_e, x)
    fp = np.min([grid.interpolate(p, x) for p in phi_ps], axis=0)
    v = np.maximum(fe, r - fp)
    j = int(np.argmin(v))
    if v[j] < best_val:
        best_val, best_x = float(v[j]), x[j]
    return best_val, np.asarray(best_x, float)


@functools.lru_cache(maxsize=8)
def _sub_lattice(spacing: tuple[float, ...]) -> NDArray[np.float64]:
    """Offsets of the 9^d sub-lattice of :func:`usable_margin`, shape ``(9^d, d)`` [m]."""
    d = len(spacing)
    sub = np.linspace(-1.0, 1.0, 9)
    offs = np.stack(np.meshgrid(*([sub] * d), indexing="ij"), -1).reshape(-1, d) * np.array(
        spacing)
    offs.flags.writeable = False
    return offs


def _flat(phi: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.ascontiguousarray(phi, dtype=float).reshape(-1)


@nb.njit(cache=True)
def _usable_field(phi_e, phi_ps, r, out):  # pragma: no cover - compiled
    """``out = max(phi_E, r - min_i phi_P^i)`` on flat arrays (``phi_ps``: a tuple)."""
    first = phi_ps[0]
    for i in range(out.size):
        out[i] = first[i]
    for k in range(1, len(phi_ps)):
        p = phi_ps[k]
        for i in range(out.size):
            out[i] = min(out[i], p[i])
    for i in range(out.size):
        out[i] = max(phi_e[i], r - out[i])


@nb.njit(cache=True)
def _refine_margin(phi_e, phi_ps, r, psi, cand, shape, lower, upper, spacing, axes, offs,
                   x_out):  # pragma: no cover - compiled
    """Best candidate node, then the first sub-lattice point (candidates in order, points
    inside the box) of least interpolated ``max(phi_E, r - min_i phi_P^i)`` if it is
    strictly lower; writes the point to ``x_out`` and returns the value."""
    d = len(shape)
    stride = strides(shape)
    i0, f, w, idx = cell_scratch(d)
    best = cand[0]
    for c in cand[1:]:
        if psi[c] < psi[best]:
            best = c
    best_val = psi[best]
    rem = best
    for k in range(d - 1, -1, -1):
        x_out[k] = axes[k, rem % shape[k]]
        rem //= shape[k]
    node = np.empty(d)
    x = np.empty((len(cand) * offs.shape[0], d))
    n = 0
    for c in cand:
        rem = c
        for k in range(d - 1, -1, -1):
            node[k] = axes[k, rem % shape[k]]
            rem //= shape[k]
        for q in range(offs.shape[0]):
            inside = True
            for k in range(d):
                x[n, k] = node[k] + offs[q, k]
                if not (x[n, k] >= lower[k] - 1e-12 and x[n, k] <= upper[k] + 1e-12):
                    inside = False
            if inside:
                n += 1
    v_min = np.inf
    j = -1
    for q in range(n):
        # one cell and weight computation serves every field
        corner_weights(x[q], shape, lower, spacing, stride, i0, f, w, idx)
        cover = weighted(phi_ps[0], w, idx)
        for m in range(1, len(phi_ps)):
            cover = min(cover, weighted(phi_ps[m], w, idx))
        v = max(weighted(phi_e, w, idx), r - cover)
        if j < 0 or v < v_min:
            v_min = v
            j = q
    if j >= 0 and v_min < best_val:
        for k in range(d):
            x_out[k] = x[j, k]
        return v_min
    return best_val


@nb.njit(cache=True)
def _update_arrival(arrival, prev, cur, t, dt):  # pragma: no cover - compiled
    """First time ``cur <= 0``, linear in time between ``prev`` and ``cur`` (2D arrays,
    possibly views of a box of the grid)."""
    for i in range(arrival.shape[0]):
        for j in range(arrival.shape[1]):
            if arrival[i, j] == np.inf and cur[i, j] <= 0.0:
                a = prev[i, j] / max(prev[i, j] - cur[i, j], 1e-300)
                arrival[i, j] = t + dt * min(max(a, 0.0), 1.0)


def _arrival_step(arrival: NDArray[np.float64], prev: NDArray[np.float64],
                  cur: NDArray[np.float64], t: float, dt: float,
                  box: tuple[slice, ...] | None) -> None:
    """Record first-arrival times ``arrival`` (inf: not reached yet) of the step from
    ``(t, prev)`` to ``(t + dt, cur)``. Only nodes with ``cur <= 0`` and no arrival yet
    change, i.e. nodes that were outside before; those lie in ``box``
    (:meth:`.FrontPropagator.sign_change_box`) - elsewhere ``phi <= 0`` already held."""
    if box is not None:
        arrival, prev, cur = arrival[box], prev[box], cur[box]
    if arrival.size == 0:
        return
    n0 = arrival.shape[0]
    _update_arrival(arrival.reshape(n0, -1), prev.reshape(n0, -1), cur.reshape(n0, -1),
                    t, dt)


@dataclass
class _Run:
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


def _validate(problem: CaptureGameProblem, grid: Grid, prop: FrontPropagator) -> None:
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


def _run(problem: CaptureGameProblem, settings: LevelSetSettings, *, t_stop: float,
         store_history: bool, progress: Progress | None, cancel: Cancel | None,
         progress_span: tuple[float, float] = (0.0, 1.0),
         clock: dict[str, float] | None = None) -> _Run:
    """Advance all fronts until capture, escape or cancel. ``clock`` accumulates the wall
    time of the front steps, the capture test and the arrival-time bookkeeping."""
    clock = {} if clock is None else clock
    for key in ("steps_secs", "capture_test_secs", "arrival_secs"):
        clock.setdefault(key, 0.0)
    tick = _time.perf_counter
    grid = Grid.from_box(problem.domain, settings.grid_shape)
    od = obstacle_distance(problem.obstacles, grid.points)
    prop = FrontPropagator(grid, problem.flow, settings, od)
    _validate(problem, grid, prop)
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
    for a in agents:
        c = drift(problem.flow, np.array(a.position), t0, t_init)
        phis[a.id] = prop.initial(c, a.max_speed * (t_init - t0))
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
        return _Run(CAPTURED, t0, np.array(ev.position, float), t_init, t0, 0, phis,
                    history, arrival, grid, prop)
    m_prev, x_prev = margin(phis)
    t = t_init
    if m_prev >= 0.0:
        return _Run(CAPTURED, t_init, x_prev, t_init, t_init, 0, phis, history, arrival, grid,
                    prop)
    prev = phis
    last_report = -1.0
    while t < t_stop - 1e-12:
        if cancel is not None and cancel():
            return _Run(CANCELLED, None, None, t_init, t, prop.steps, phis, history, arrival,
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
            _arrival_step(arrival[k], prev[k], phis[k], t, dt, prop.sign_change_box(idx))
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
            return _Run(CAPTURED, T, x_prev, t_init, t_new, prop.steps, fields_T, history,
                        arrival, grid, prop)
        m_prev, x_prev, t = m, x, t_new
        if progress is not None and (t - t0) / (t_stop - t0) - last_report >= 0.05:
            last_report = (t - t0) / (t_stop - t0)
            progress(lo + (hi - lo) * last_report, f"fronts at t={t:.3f} s")
    if history is not None:
        history.append(t, phis)
    return _Run(ESCAPED, None, None, t_init, t, prop.steps, phis, history, arrival, grid, prop)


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
    run = _run(problem, settings, t_stop=t_stop, store_history=paths and
               settings.history_interval is not None, progress=progress, cancel=cancel,
               progress_span=(0.0, 0.6 if classify else 0.9), clock=clock)
    timings = {"fronts_secs": _time.perf_counter() - tic, **clock}
    grid = run.grid
    base = dict(t_init=run.t_init, t_end=run.t_end, steps=run.steps, grid=grid,
                fields=run.fields_T, arrival_times=run.arrival, history=run.history)
    if run.status == CANCELLED:
        return CaptureGameResult(False, CANCELLED, "cancelled", None, None, timings=timings,
                                 **base)
    if run.status == ESCAPED:
        msg = (f"escape: the evader's usable reachable set is not empty at "
               f"t={run.t_end:.3f} s (horizon)")
        return CaptureGameResult(True, ESCAPED, msg, None, None, timings=timings, **base)
    T, X_f = float(run.T), run.X_f  # type: ignore[arg-type]
    r = problem.capture_radius
    h = grid.min_spacing
    pids = [p.id for p in problem.pursuers]
    # the HJ solution is flat inside a set (not a distance); the magnitude-based tests
    # below (redundancy margin, fronts through X_f) need signed distances (eq. 93)
    tic1 = _time.perf_counter()
    run.fields_T = {k: run.prop.reinitialize(v.copy(), 30) for k, v in run.fields_T.items()}
    timings["reinit_secs"] = _time.perf_counter() - tic1
    front = {i: float(grid.interpolate(run.fields_T[i], X_f)) - r for i in pids}
    front[problem.evader.id] = float(grid.interpolate(run.fields_T[problem.evader.id], X_f))
    roles: dict[str, str] = {}
    subgames: dict[tuple[str, ...], float | None] = {tuple(pids): T}
    remaining = list(pids)
    if classify:
        tic2 = _time.perf_counter()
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
                    m, _ = usable_margin(grid, run.fields_T[problem.evader.id],
                                         [run.fields_T[k] for k in rest], r)
                    redundant = m >= -0.5 * h
                    subgames[tuple(rest)] = T if redundant else None
                else:
                    sr = _run(sub, settings, t_stop=min(T + tol, t_stop), store_history=False,
                              progress=None, cancel=cancel)
                    subgames[tuple(rest)] = sr.T
                    redundant = sr.status == CAPTURED and sr.T is not None and sr.T <= T + tol
                if redundant:
                    roles[j] = REDUNDANT
                    remaining = rest
                    changed = True
                    break
        timings["classification_secs"] = _time.perf_counter() - tic2
    active_tol = 0.75 * h
    for i in remaining:
        roles[i] = ACTIVE if front[i] <= active_tol else GUARD
    if not any(v == ACTIVE for v in roles.values()):
        best = min(remaining, key=lambda k: front[k])
        roles[best] = ACTIVE
    path_dict: dict[str, AgentPath] = {}
    unique = abs(front[problem.evader.id]) <= active_tol
    if paths and run.history is not None and len(run.history.times) >= 2:
        tic3 = _time.perf_counter()
        hist = run.history
        for p in problem.pursuers:
            if roles.get(p.id) == REDUNDANT:
                continue
            target = X_f if roles.get(p.id) == ACTIVE else _nearest_front_point(
                grid, run.fields_T[p.id], X_f, r)
            path_dict[p.id] = backtrack(hist, problem.flow, p.id, p.max_speed, target, T,
                                        run.t_init, np.array(p.position), problem.t0)
        if unique:
            ev = problem.evader
            path_dict[ev.id] = backtrack(hist, problem.flow, ev.id, ev.max_speed, X_f, T,
                                         run.t_init, np.array(ev.position), problem.t0)
        timings["paths_secs"] = _time.perf_counter() - tic3
    timings["total_secs"] = _time.perf_counter() - tic
    act = sorted(k for k, v in roles.items() if v == ACTIVE)
    msg = (f"capture at T={T:.3f} s at X_f={np.round(X_f, 3).tolist()}; active: "
           f"{', '.join(act)}")
    if not unique:
        msg += "; evader's optimal control not unique (eq. 103): X_f inside its set"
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
                             timings=timings, front_values_at_capture=front, **base)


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
    if result.roles.get(agent_id) == REDUNDANT and result.grid is not None:
        return np.zeros(result.grid.dimension)
    path = result.paths.get(agent_id)
    return None if path is None else path.initial_control


def problem_from_arrays(flow: FlowField, domain: Box, pursuers: ArrayLike,
                        pursuer_speeds: ArrayLike, evader: ArrayLike, evader_speed: float,
                        **kw: object) -> CaptureGameProblem:
    """Convenience: pursuers named ``P1..Pn``, evader ``E``."""
    P = np.atleast_2d(np.asarray(pursuers, float))
    s = np.broadcast_to(np.asarray(pursuer_speeds, float), (len(P),))
    return CaptureGameProblem(flow, domain,
                              tuple(Player(f"P{k + 1}", tuple(P[k]), float(s[k]))
                                    for k in range(len(P))),
                              Player("E", tuple(np.asarray(evader, float)), float(evader_speed)),
                              **kw)  # type: ignore[arg-type]
