"""All players' fronts advanced together until capture, escape or cancel (section 4.4.1).

The pursuers' fronts follow eq. (94) with their own speeds; the evader's follows eq. (94) or,
when it is faster than some pursuer, the modified eq. (97) whose speed inside the pursuers'
sets is ``min_i u_bar_i``. After every step the capture test (:mod:`.usable_set`) runs on the
current fronts, so a run stops at capture (Theorem 4.1) and keeps only the snapshots needed
for path recovery. Fronts start at ``t_init = t0 + initial_radius_cells * h / max speed``
(later if the evader's disk would hold no node) from the exact small-time solution, so
reported times need no correction.

When Prop. 4.1 holds the capture time is estimated below the grid scale: every player's
initial set is at least ``PLAYER_MIN_RADIUS_CELLS`` in radius and is the small-time ellipse
of :func:`small_time_front` (third order in ``t_init - t0``); the capture test is the
sub-cell margin of :func:`~.usable_set.usable_margin_subcell`; T is its secant root and
X_f its minimiser interpolated to T. Otherwise (eq. 97) the fronts start from drifted
disks of radius ``u_bar (t_init - t0)`` (:mod:`pe_ros.core.level_set.initial_front`),
started when the slowest player's disk is ``initial_radius_cells`` across if the disks are
still apart then (a slow pursuer's smaller disk in a faster flow was dissipated away:
docs/slower_pursuers.md), and the test is the lattice margin of
:func:`~.usable_set.usable_margin`.
"""

from __future__ import annotations

import time as _time
import warnings
from dataclasses import dataclass

import numba as nb
import numpy as np
from numpy.typing import NDArray

from ..flow.flow_field import FlowField
from ..level_set.front_propagator import FrontPropagator
from ..level_set.grid import Grid
from ..level_set.initial_front import drift
from ..level_set.obstacles import apply_obstacles
from ..level_set.settings import LevelSetSettings
from .arrival import arrival_steps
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
from .usable_set import (
    POLISH_WINDOW_CELLS,
    MarginScratch,
    polish_from_point,
    usable_margin,
    usable_margin_subcell,
    usable_value_at,
)

EVADER_MIN_RADIUS_CELLS = 0.75   # > sqrt(2) / 2: a disk this large holds a node in 2D;
#                                  scaled by sqrt(d / 2) in d dimensions (0.92 > sqrt(3) / 2)
#: under Prop. 4.1 every player's initial set is at least this many cells in radius: a front
#: of a cell or so is resolved so poorly that its first steps leave an O(h) error behind
#: (0.2-0.3 h at 0.75-1.1 cells, measured against the extremal fronts), while the
#: small-time ellipse stays within O(u |J|^2 tau^3) (docs/reachability.md). Not an integer
#: nor a half-integer: a start on a node would put nodes exactly on the front, whose sign
#: then hangs on rounding (the narrow band's extent with it)
PLAYER_MIN_RADIUS_CELLS = 2.25


@dataclass
class GameRun:
    """What :func:`run_fronts` found; :func:`~.solve.solve_capture_game` finishes from it.

    ``status``: captured | escaped | cancelled. ``T`` [s]: first time the usable set is empty
    (Theorem 4.1), the root of the margin linear between the two steps around it; ``X_f``
    (shape ``(d,)``): where the usable set was last seen (Prop. 4.1: the margin's minimiser
    interpolated to T), the capture point of eq. (87); both ``None`` unless captured.
    ``t_init`` [s]: time of the initial sets; ``t_end`` [s]: time reached;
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


def small_time_ellipse(flow: FlowField, x0: NDArray[np.float64], u_bar: float, t0: float,
                       t1: float) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """The reachable set after ``tau = t1 - t0`` to third order in ``tau``: the ellipse
    ``c + M B(rho)`` as ``(c, M, rho)`` (shapes ``(d,)``, ``(d, d)``, scalar [m]).

    Linearising ``dX/dt = u + w`` about the drift ``c(t)`` of the start (RK4,
    :func:`~pe_ros.core.level_set.initial_front.drift`) gives ``e(tau) = int Phi(tau, s)
    u(s) ds`` for ``e = X - c``; with ``Phi = I + (tau - s) J`` (``J`` the flow's
    Jacobian at the drift's midpoint) the support function of that set is
    ``u_bar tau |lambda| + u_bar tau^2 / 2 lambda^T J lambda / |lambda|``, the ellipse's
    with ``M = I + tau J / 2`` and ``rho = u_bar tau``, up to ``O(u_bar |J|^2 tau^3)``
    (and ``O(|grad J| u_bar^2 tau^3)`` from the flow's curvature). The drifted disk
    (``M = I``) is wrong at ``O(u_bar |J| tau^2)``: its size misses the divergence and its
    shape the strain.
    """
    tau = t1 - t0
    c = drift(flow, x0, t0, t1)
    mid = drift(flow, x0, t0, t0 + 0.5 * tau)
    J = np.asarray(flow.jacobian(mid[None, :], t0 + 0.5 * tau), float)[0]
    return c, np.eye(len(x0)) + 0.5 * tau * J, u_bar * tau


def ellipse_level(points: NDArray[np.float64], c: NDArray[np.float64],
                  M: NDArray[np.float64], rho: float) -> NDArray[np.float64]:
    """A level function of the ellipse ``c + M B(rho)`` at ``points`` (shape ``(..., d)``):
    ``F / |grad F|`` with ``F = |M^-1 (X - c)| - rho``, zero on the ellipse with unit
    gradient there (a signed distance to first order near it)."""
    Minv = np.linalg.inv(M)
    pts = np.asarray(points, float)
    if pts.shape[-1] == 3 and pts.size > 3 * ELLIPSE_ROWS:
        # a 3D grid: the same expression on blocks of rows (row by row the same
        # arithmetic), so its temporaries stay in the cache and off the peak memory
        rows = pts.reshape(-1, 3)
        out = np.empty(len(rows))
        for a in range(0, len(rows), ELLIPSE_ROWS):
            out[a:a + ELLIPSE_ROWS] = _ellipse_rows(rows[a:a + ELLIPSE_ROWS], c, Minv, rho)
        return out.reshape(pts.shape[:-1])
    return _ellipse_rows(pts, c, Minv, rho)


#: rows per block of :func:`ellipse_level` on a 3D grid
ELLIPSE_ROWS = 16384


def _ellipse_rows(pts: NDArray[np.float64], c: NDArray[np.float64],
                  Minv: NDArray[np.floating], rho: float) -> NDArray[np.float64]:
    """:func:`ellipse_level` at ``pts`` (shape ``(..., d)``) with ``Minv = M^-1``."""
    y = (pts - c) @ Minv.T
    ny = np.linalg.norm(y, axis=-1)
    e1 = np.eye(len(c))[0]             # any unit direction at the centre (a cone tip)
    yhat = np.where(ny[..., None] > 0, y / np.maximum(ny, 1e-300)[..., None], e1)
    return (ny - rho) / np.linalg.norm(yhat @ Minv, axis=-1)      # |M^-T yhat|


def small_time_front(prop: FrontPropagator, flow: FlowField, x0: NDArray[np.float64],
                     u_bar: float, t0: float, t1: float, *,
                     far: float | None = None) -> NDArray[np.float64]:
    """:func:`small_time_ellipse` as a level set on the propagator's grid, without the
    obstacles (``max(phi, -d_O)``).

    ``far`` [m] (> 0): the field is needed only where it is below ``far``. It is then
    computed on the box of nodes within :func:`far_box_radius` of the ellipse's centre
    (outside it the level is at least ``far``) and set to ``far`` elsewhere: equal bit for
    bit to the whole-grid field wherever that is below ``far``, and at least ``far``
    everywhere (a narrow band clamped at ``far`` or less sees the same field)."""
    c, M, rho = small_time_ellipse(flow, x0, u_bar, t0, t1)
    grid = prop.grid
    if far is None:
        phi = ellipse_level(grid.points, c, M, rho)
    else:
        R = far_box_radius(M, rho, far) + grid.min_spacing
        lower, spacing = np.array(grid.lower, float), np.asarray(grid.spacing, float)
        shape = np.array(grid.shape)
        lo_i = np.clip(np.floor((c - R - lower) / spacing), 0, shape).astype(int)
        hi_i = np.clip(np.ceil((c + R - lower) / spacing) + 1, 0, shape).astype(int)
        box = tuple(slice(int(a), int(b)) for a, b in zip(lo_i, hi_i))
        phi = np.full(grid.shape, float(far))
        phi[box] = ellipse_level(grid.points[box], c, M, rho)
    return np.ascontiguousarray(apply_obstacles(phi, prop.obstacle))


def far_box_radius(M: NDArray[np.float64], rho: float, far: float) -> float:
    """A distance [m] from the centre beyond which the level of :func:`ellipse_level` of
    ``c + M B(rho)`` is at least ``far``: with ``y = M^-1 (X - c)`` the level is
    ``(|y| - rho) / |M^-T y_hat| >= (|y| - rho) s_min`` (``s_min``, ``s_max``: the
    singular values of ``M``) and ``|y| >= |X - c| / s_max``, so
    ``|X - c| >= s_max (rho + far / s_min)`` suffices; widened by 1e-9 against rounding."""
    sv = np.linalg.svd(np.asarray(M, float), compute_uv=False)
    return float(sv.max() * (rho + far / sv.min()) * (1.0 + 1e-9))


def _disks_apart(problem: CaptureGameProblem, t0: float, t1: float, gap: float) -> bool:
    """Whether at ``t1`` every pursuer's drifted disk is more than ``gap`` + the capture
    radius away from the evader's (the free reachable sets of eq. 86 before they meet)."""
    ev = problem.evader
    tau = t1 - t0
    c_e = drift(problem.flow, np.array(ev.position, float), t0, t1)
    for p in problem.pursuers:
        c_p = drift(problem.flow, np.array(p.position, float), t0, t1)
        if np.linalg.norm(c_p - c_e) - (p.max_speed + ev.max_speed) * tau <= \
                problem.capture_radius + gap:
            return False
    return True


def check_resolution(pursuers: NDArray[np.float64], evader: NDArray[np.float64],
                     capture_radius: float, spacing: NDArray[np.float64]) -> None:
    """``ValueError`` if a cell (``spacing`` per axis) is wider than twice the capture
    radius, or if the nearest of ``pursuers`` (shape ``(n, d)``) starts within 3 cells of
    ``evader`` without capturing it. Needs no grid: callers check before any work starts."""
    spacing = np.asarray(spacing, dtype=float)
    h = float(spacing.min())
    r = capture_radius
    if 0.0 < r < 0.5 * float(spacing.max()):
        raise ValueError(
            f"grid too coarse for the capture radius: spacing {spacing.max():.4g} m > "
            f"2 x capture_radius ({r:.4g} m); refine the grid or use capture_radius=0 "
            "(point capture)")
    dists = np.linalg.norm(np.atleast_2d(pursuers) - evader, axis=-1)
    if np.all(dists > r) and np.min(dists) < 3 * h:
        raise ValueError(f"grid too coarse: the closest pursuer is {np.min(dists):.3g} m "
                         f"from the evader, less than 3 cells ({3 * h:.3g} m)")


def validate(problem: CaptureGameProblem, grid: Grid, prop: FrontPropagator) -> None:
    """Refuse a grid that cannot resolve the game; warn where the flow outruns a player.

    ``ValueError`` if a cell is wider than twice the capture radius, or if the nearest
    pursuer starts within 3 cells of the evader without capturing it. A
    :class:`FlowFasterThanVehicleWarning` names the players slower than ``|w(X, t0)|`` at
    every node: their sets drift away from their starts (eq. 94 still holds).
    """
    check_resolution(np.array([p.position for p in problem.pursuers]),
                     np.array(problem.evader.position), problem.capture_radius, grid.spacing)
    players = (*problem.pursuers, problem.evader)
    w = prop.flow_on_grid(problem.t0)
    nodes = int(w.size // w.shape[-1])
    speeds = np.array([p.max_speed for p in players], dtype=float)
    counts = np.zeros(len(players), np.int64)
    wmax = float(_flow_speed_stats(np.ascontiguousarray(w, dtype=float).reshape(nodes, -1),
                                   speeds, counts))
    slow = [p.id for p in players if p.max_speed <= wmax]
    if slow:
        frac = {p.id: float(counts[k] / nodes)
                for k, p in enumerate(players) if p.id in slow}
        everywhere = [k for k, f in frac.items() if f >= 0.999]
        if everywhere:
            warnings.warn(f"the flow is faster than {', '.join(everywhere)} everywhere in "
                          "the domain: their reachable sets drift away from their starts",
                          FlowFasterThanVehicleWarning, stacklevel=3)


@nb.njit(cache=True, nogil=True)
def _flow_speed_stats(w, speeds, counts):  # pragma: no cover - compiled
    """``max_X |w(X)|`` over the rows of ``w`` ``(nodes, d)``, and into ``counts[k]`` the
    number of nodes with ``|w| >= speeds[k]``, in one pass without the grid-sized
    temporaries. ``|w|`` is ``np.linalg.norm(w, axis=-1)`` bit for bit: the squares summed
    left to right (numpy's order for a reduction of fewer than 8 terms), then the correctly
    rounded sqrt; the max propagates a NaN as ``np.max`` does."""
    wmax = 0.0
    for i in range(w.shape[0]):
        s = w[i, 0] * w[i, 0]
        for c in range(1, w.shape[1]):
            s += w[i, c] * w[i, c]
        v = np.sqrt(s)
        if i == 0 or v > wmax or v != v:   # a NaN stays: nothing compares above it
            wmax = v
        for k in range(speeds.size):
            if v >= speeds[k]:
                counts[k] += 1
    return wmax


def _nearest_node(grid: Grid, x: NDArray[np.float64]) -> int:
    """Flat C-order index of the grid node nearest to ``x``."""
    ijk = np.rint((np.asarray(x, float) - np.asarray(grid.lower, float))
                  / np.asarray(grid.spacing, float)).astype(np.int64)
    ijk = np.clip(ijk, 0, np.array(grid.shape) - 1)
    return int(np.ravel_multi_index(tuple(ijk), grid.shape))


def _uncaught_at(node: int, phi_e: NDArray[np.float64], phi_ps: list[NDArray[np.float64]],
                 r: float, h: float) -> bool:
    """Whether node ``node`` (flat index; ``< 0``: none) proves that the capture test of
    this step returns a margin ``< 0`` without running it.

    Both tests return at most the lattice minimum of ``psi = max(phi_E, r - min_i
    phi_P^i)`` (:func:`~.usable_set.usable_margin`; the sub-cell one refines only a value
    above ``-POLISH_WINDOW_CELLS h`` and returns the unpolished value otherwise), and that
    minimum is at most ``psi`` at any node. So ``psi(node) <= -POLISH_WINDOW_CELLS h``
    means the test would return a value ``<= psi(node) < 0``: no capture at this step, and
    the test's value is not needed (at a capture the previous step's test is run again).
    ``psi`` here is the same expression, node by node, as the tests' own."""
    if node < 0:
        return False
    cover = min(float(p.reshape(-1)[node]) for p in phi_ps)
    return max(float(phi_e.reshape(-1)[node]), r - cover) <= -POLISH_WINDOW_CELLS * h


def _witness_psi(grid: Grid, x_w: NDArray[np.float64], phi_e: NDArray[np.float64],
                 phi_ps: list[NDArray[np.float64]], r: float
                 ) -> tuple[float, NDArray[np.float64]]:
    """The witness of the sub-cell games' test in 3D (:func:`advance_fronts`) and its
    point: ``psi = max(phi_E, r - min_i phi_P^i)`` on the fields' Catmull-Rom interpolants
    (:func:`~.usable_set.usable_value_at`, the function the sub-cell test
    :func:`~.usable_set.usable_margin_subcell` minimises) at the last witness ``x_w`` or,
    if that is not below 0, at the end of a polish from it
    (:func:`~.usable_set.polish_from_point`).

    The test of a step is the least of the whole test and the witness. A witness ``< 0``
    is a point of the interpolated usable set, which is then not empty (eq. 86): no
    capture at this step, and the whole-grid test is not run. Otherwise the test runs and
    the witness replaces its value only if it lies lower, i.e. only where the test's local
    searches (from the lattice's five best nodes) missed a point the witness proves is
    there; everywhere else the values, the capture step and its secant (T, X_f) are the
    whole test's, bit for bit."""
    v = usable_value_at(grid, phi_e, phi_ps, r, x_w)
    if v < 0.0:
        return v, x_w
    # x_w has left the set: the deepest point moves as the pocket closes, so polish from
    # x_w first (one local search, not five from the whole grid's lattice)
    return polish_from_point(grid, phi_e, phi_ps, r, x_w)


def _far_level(problem: CaptureGameProblem, settings: LevelSetSettings,
               prop: FrontPropagator, t_init: float) -> float | None:
    """The level above which :func:`run_fronts`' start fields need not be known, on the 3D
    narrow band (``None`` elsewhere: the whole grid, as before).

    The band's first step clamps every field to ``+-beta`` (``beta = ceil(band_cells) h``),
    so the steps need a start field only below ``beta``. The capture test at ``t_init``
    (and the secant from it) reads the raw fields: ``psi = max(phi_E, r - min_i
    phi_P^i)``, then cubic interpolants of the fields on patches around its minima. With
    ``depth = s_max(M_E) rho_E >= -min phi_E`` (the evader's start ellipse) and every
    field exact below ``far = r + depth + 8 h``, a pursuer's term ``r - phi_P`` is below
    ``phi_E - 8 h`` wherever ``phi_P`` was filled, so ``psi`` is the same wherever it is
    below ``far`` (its minima among them); a cubic stencil (3 cells per axis, under
    ``5.2 h`` across, on fields of slope about 1) touching a filled node keeps the
    pursuer's interpolant above ``r - phi_E`` too. Checked bit for bit against the
    whole-grid fields (tests/core/capture_game/test_propagation_start_box.py)."""
    if prop.backend != "numba-3d-band":
        return None
    ev = problem.evader
    _, M, rho = small_time_ellipse(problem.flow, np.array(ev.position, float), ev.max_speed,
                                   problem.t0, t_init)
    h = prop.grid.min_spacing
    beta = float(np.ceil(settings.band_cells)) * h
    depth = float(np.linalg.svd(M, compute_uv=False).max()) * rho
    return max(beta, problem.capture_radius + depth + 8.0 * h)


def run_fronts(problem: CaptureGameProblem, settings: LevelSetSettings, *, t_stop: float,
         store_history: bool, progress: Progress | None, cancel: Cancel | None,
         progress_span: tuple[float, float] = (0.0, 1.0),
         clock: dict[str, float] | None = None, subcell: bool | None = None) -> GameRun:
    """Advance all fronts until capture, escape or cancel. ``clock`` accumulates the wall
    time of the front steps, the capture test and the arrival-time bookkeeping.

    ``subcell``: the capture time below the grid scale (small-time ellipses of at least
    ``PLAYER_MIN_RADIUS_CELLS``, sub-cell margin, interpolated X_f); ``None`` (default)
    uses it exactly when Prop. 4.1 holds. ``False`` is the lattice estimate with disks of
    earlier versions, kept for the eq. (97) games and for the before/after comparison of
    ``benchmarks/capture_time_accuracy.py``."""
    clock = {} if clock is None else clock      # its keys are set by advance_fronts
    grid = Grid.from_box(problem.domain, settings.grid_shape)
    od = problem.domain.obstacle_distance(grid.points)
    prop = FrontPropagator(grid, problem.flow, settings, od)
    validate(problem, grid, prop)
    pursuers, ev = problem.pursuers, problem.evader
    agents = (*pursuers, ev)
    t0 = problem.t0
    u_max = max(a.max_speed for a in agents)
    # the evader's disk must hold a node (radius > h sqrt(d) / 2): a smaller one can fall
    # between the nodes, and the capture test would then see an empty usable set
    ev_cells = EVADER_MIN_RADIUS_CELLS * float(np.sqrt(grid.dimension / 2.0))
    # Prop. 4.1 games get the sub-cell capture test, the small-time ellipses and initial
    # sets of PLAYER_MIN_RADIUS_CELLS; eq. (97) games keep the lattice test and the disks
    # (their slowed evader front is not a small-time ellipse once it meets a pursuer's set,
    # and whether a sub-cell sliver of R_E* is a capture is that case's own question)
    subcell = problem.prop_4_1 if subcell is None else bool(subcell)
    cells = max(settings.initial_radius_cells / u_max, ev_cells / ev.max_speed)
    if subcell and problem.prop_4_1:
        cells = max(cells, PLAYER_MIN_RADIUS_CELLS / min(a.max_speed for a in agents))
    elif not problem.prop_4_1:
        # eq. (97): every front starts at least initial_radius_cells across, the slowest
        # included: a pursuer's disk of (u / u_max) cells drifted by a flow faster than
        # itself is filled by the scheme's dissipation within a few steps and the game is
        # then played without it (Fig. 25's P3 was lost so; docs/slower_pursuers.md). The
        # drifted disks are the reachable sets only while no pursuer's disk meets the
        # evader's (eq. 97 slows the evader inside them), so the later start is taken only
        # when they are still a cell apart then
        late = max(cells, settings.initial_radius_cells / min(a.max_speed for a in agents))
        if late > cells and _disks_apart(problem, t0, t0 + late * grid.min_spacing,
                                         grid.min_spacing):
            cells = late
    t_init = t0 + cells * grid.min_spacing
    if t_init >= t_stop:
        t_init = t0 + 0.5 * (t_stop - t0)
    phis = {}
    far = _far_level(problem, settings, prop, t_init) if subcell else None
    for agent in agents:
        if subcell:
            phis[agent.id] = small_time_front(prop, problem.flow, np.array(agent.position),
                                              agent.max_speed, t0, t_init, far=far)
        else:
            c = drift(problem.flow, np.array(agent.position), t0, t_init)
            phis[agent.id] = prop.initial(c, agent.max_speed * (t_init - t0))
    arrival = {a.id: np.where(phis[a.id] <= 0, t_init, np.inf) for a in agents}
    history = FieldHistory(grid) if store_history else None
    return advance_fronts(problem, settings, prop, phis, arrival, history, t_init=t_init,
                          t=t_init, next_snap=t_init, t_stop=t_stop, subcell=subcell,
                          progress=progress, cancel=cancel, progress_span=progress_span,
                          clock=clock)


def advance_fronts(problem: CaptureGameProblem, settings: LevelSetSettings,
                   prop: FrontPropagator, phis: dict[str, NDArray[np.float64]],
                   arrival: dict[str, NDArray[np.float64]], history: FieldHistory | None, *,
                   t_init: float, t: float, next_snap: float, t_stop: float, subcell: bool,
                   progress: Progress | None, cancel: Cancel | None,
                   progress_span: tuple[float, float], clock: dict[str, float]) -> GameRun:
    """The loop of :func:`run_fronts` from the fields ``phis`` (id -> ``phi``) at time ``t``
    on: ``arrival`` (updated in place) and ``history`` so far, the next snapshot due at
    ``next_snap``; ``prop.steps`` counts the steps so far (the re-initialisation cadence
    follows it). :func:`run_fronts` starts it at ``t = t_init``; chapter 5's team sweep
    (:func:`~.team_game.solve_team_game`) resumes a team's game from the fields of its
    fronts grown beside the others'."""
    grid = prop.grid
    r = problem.capture_radius
    pursuers, ev = problem.pursuers, problem.evader
    pids = [p.id for p in pursuers]
    u_min = min(p.max_speed for p in pursuers)
    speeds = {p.id: prop.speed_field(p.max_speed) for p in pursuers}
    v_field = prop.speed_field(ev.max_speed)
    modified = not problem.prop_4_1
    v_inside = prop.speed_field(min(u_min, ev.max_speed))
    lo, hi = progress_span
    t0 = problem.t0
    tick = _time.perf_counter
    for key in ("steps_secs", "capture_test_secs", "arrival_secs"):
        clock.setdefault(key, 0.0)

    def margin(ph: dict[str, NDArray[np.float64]], window: float | None = None
               ) -> tuple[float, NDArray[np.float64]]:
        if not subcell:
            return usable_margin(grid, ph[ev.id], [ph[i] for i in pids], r)
        m, x, _ = usable_margin_subcell(grid, ph[ev.id], [ph[i] for i in pids], r,
                                        window=window, scratch=scratch)
        return m, x

    # 3D: the capture test's buffers kept across the steps (the same values)
    scratch = MarginScratch() if grid.dimension == 3 else None

    start_d = np.linalg.norm(np.array([p.position for p in pursuers]) - np.array(ev.position),
                             axis=-1)
    if np.min(start_d) <= r:
        return GameRun(CAPTURED, t0, np.array(ev.position, float), t_init, t0, 0, phis,
                    history, arrival, grid, prop)
    m_prev, x_prev = margin(phis)
    if m_prev >= 0.0:
        return GameRun(CAPTURED, t, x_prev, t_init, t, prop.steps, phis, history, arrival,
                       grid, prop)
    # 3D: a node of the usable set (the last minimiser's) is a certificate that the next
    # test cannot capture - see _uncaught_at - so the whole-grid test is skipped while it
    # holds; so is the last minimiser itself while it stays in the interpolated usable
    # set (sub-cell games: _witness_psi). The 2D games test every step as before
    witness = _nearest_node(grid, x_prev) if grid.dimension == 3 else -1
    x_w = x_prev
    have_prev = True                     # m_prev, x_prev are the last step's test
    w_prev, xw_prev = np.inf, x_prev     # the last step's psi at its witness point (inf: none)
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
        arrival_steps(prop, arrival, prev, phis, order, t, dt)   # in the stage threads
        c2 = tick()
        fields_p = [phis[i] for i in pids]
        w_val = np.inf
        if _uncaught_at(witness, phis[ev.id], fields_p, r, grid.min_spacing):
            tested = False
        else:
            if subcell and witness >= 0:
                w_val, x_w = _witness_psi(grid, x_w, phis[ev.id], fields_p, r)
            tested = not w_val < 0.0     # < 0: x_w is in the usable set
        xw_used = x_w                    # this step's witness point (the test may move x_w)
        if tested:
            m, x = margin(phis)
            if w_val < m:                # the witness point lies lower than the search's
                m, x = w_val, x_w
            witness = _nearest_node(grid, x) if witness >= 0 else -1
            x_w = x
        c3 = tick()
        clock["steps_secs"] += c1 - c0
        clock["arrival_secs"] += c2 - c1
        clock["capture_test_secs"] += c3 - c2
        if tested and m >= 0.0:
            if not have_prev and not subcell:   # the last step's test was skipped: the
                m_prev, x_prev = margin(prev)      # same call (sub-cell: polished below)
            X_f = x_prev
            if subcell:
                # the sub-cell margin is minus the inradius of the usable set before T and
                # the overlap depth after: linear in t - T near capture (a pocket closing
                # at its fronts' speeds), so T is the secant root between the two steps and
                # X_f the point of least margin interpolated alike; the previous margin is
                # polished whatever its size (docs/reachability.md, "Capture time below
                # the grid scale")
                m_prev, x_prev = margin(prev, window=np.inf)
                if w_prev < m_prev:      # as at every step: the lower of it and the witness
                    m_prev, x_prev = w_prev, xw_prev
            a = -m_prev / (m - m_prev) if m > m_prev else 1.0
            T = t + a * dt
            if subcell:
                X_f = (1 - a) * x_prev + a * x
            fields_T = {k: (1 - a) * prev[k] + a * phis[k] for k in order}
            if history is not None:
                history.append(T, fields_T)
            return GameRun(CAPTURED, T, X_f, t_init, t_new, prop.steps, fields_T, history,
                        arrival, grid, prop)
        if tested:
            m_prev, x_prev = m, x
        have_prev = tested
        w_prev, xw_prev = w_val, xw_used
        t = t_new
        if progress is not None and (t - t0) / (t_stop - t0) - last_report >= 0.05:
            last_report = (t - t0) / (t_stop - t0)
            progress(lo + (hi - lo) * last_report, f"fronts at t={t:.3f} s")
    if history is not None:
        history.append(t, phis)
    return GameRun(ESCAPED, None, None, t_init, t, prop.steps, phis, history, arrival, grid, prop)
