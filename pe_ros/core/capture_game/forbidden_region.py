"""The evader's usable set by the forbidden-region rule: a second method for eqs. (86), (96)-(97).

Definition 4.3 (eq. 86) read as a recursion in time: the evader's usable set at ``t + dt``
is what it can reach in ``dt`` from its usable set at ``t``, minus the pursuers' reachable
sets at ``t + dt`` (the "forbidden" regions of section 4.3, refs. 84, 88)::

    U(t + dt) = Reach_dt(U(t)) \\ U_i R_P^i(t + dt),      U(t0) = {X_E0}.

No speed is modified anywhere (the level-set path of :mod:`.propagation` instead runs the
evader's front at ``min_i u_bar_i`` inside the pursuers' sets, eq. 97); the rule holds
whichever player is faster, so with Prop. 4.1 it reduces to eq. (88).

Discretisation (2D, independent of :mod:`pe_ros.core.level_set`): every player's set is
the zero sublevel set of a function on a uniform grid, advanced by a semi-Lagrangian
dynamic-programming (Bellman) step

    phi(X, t + dt) = min_k phi(Y_k(X), t),

where ``Y_k`` is the departure point of ``dX/dt = w(X, t) + u_k`` traced back from ``X`` over
``dt`` (classical RK4, w interpolated from its node samples) for the controls ``u_k``: the
zero control and ``n_headings`` headings at full speed, rotated by a fraction of the
spacing every step so that ``heading_cycle`` steps use ``n_headings * heading_cycle``
directions. ``phi`` is read at ``Y_k`` by Catmull-Rom cubic interpolation limited to the
values of the cell's four nodes (no new extrema: a cell whose nodes are all outside a set
cannot become inside). Departure points outside the box are not admissible (the walls are
state constraints, as in the level-set solver). For the evader the forbidden rule is
applied after every step, ``phi_E <- max(phi_E, r - min_i phi_P^i)`` at the nodes, and a
departure whose path midpoint lies in a pursuer's set (time-interpolated) is refused, so a
path cannot jump over a thin forbidden region within one step.

Each player's front starts from its exact small-time set - the polygon of Zermelo
extremals (:func:`.zermelo_extremals.shoot_extremals`) as a signed distance - once that
set is ``start_cells`` cells across in radius; before that its polygon is used at every
step. Values are clamped to ``+-band_cells h`` and only nodes within reach of the band
are updated. The capture test is ``m(t) = min_X max(phi_E, r - min_i phi_P^i)`` on the
nodes and on a sub-lattice around the best nodes (the margin of Theorem 4.1: negative while
the usable set is non-empty), and T is interpolated linearly in the step where it turns
non-negative.

Accuracy: the scheme is monotone up to the limited cubic; the tests in
``tests/core/capture_game/test_forbidden_region.py`` measure it against closed forms
(fronts in uniform flow, capture of a faster evader by slower pursuers in still water and
in uniform flow, the Apollonius construction) and the refinement study is
``benchmarks/forbidden_region_refinement.py``. Slow (numba, but far more nodes and
controls per step than the level-set solver): a reference, not a planner.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numba as nb
import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import maximum_filter

from .problem import CAPTURED, ESCAPED, CaptureGameProblem
from .zermelo_extremals import inside_polygon, shoot_extremals

INTERPOLATIONS = ("cubic", "linear")
KINK = 0.5   # second difference / h above which the stencil is a kink (see _cubic)


@dataclass(frozen=True)
class ForbiddenRegionSettings:
    """Numerical settings of :func:`solve_forbidden_region`.

    * ``grid_shape``: nodes per axis (int: the same on both axes).
    * ``dt`` [s]: the time step (fixed, so that grid and step can be refined apart).
    * ``n_headings``: full-speed controls per step (the zero control is added);
      ``heading_cycle``: consecutive steps rotate them by ``1 / heading_cycle`` of their
      spacing (``n_headings * heading_cycle`` directions over a cycle).
    * ``start_cells``: a player's front starts from its extremal polygon when the
      polygon's radius ``u_bar (t - t0)`` reaches this many cells.
    * ``band_cells``: values are clamped to ``+-band_cells h``; only nodes within reach
      of ``|phi| < band_cells h`` are updated.
    * ``interpolation``: ``"cubic"`` (limited Catmull-Rom) or ``"linear"``.
    * ``extremal_headings``: headings of the extremal fans for the initial polygons.
    * ``forbid``: ``"slower"`` (default) applies the forbidden rule during the steps for
      the pursuers slower than the evader only - a path into the set of a pursuer at
      least as fast never leaves it (Lemma 4.1), so the difference with every pursuer's
      set in the capture test removes it - or ``"all"`` for every pursuer (the plain
      rule; it cuts the evader's field along every pursuer's front at the nodes, which
      shortens usable slivers thinner than a cell).
    * ``path_check``: refuse a departure whose path midpoint is in a pursuer's set (False:
      only the step's end points are tested; for the ablation in the benchmark).
    """

    grid_shape: int | tuple[int, int] = 401
    dt: float = 0.02
    n_headings: int = 32
    heading_cycle: int = 4
    start_cells: float = 4.0
    band_cells: float = 6.0
    interpolation: str = "cubic"
    extremal_headings: int = 720
    path_check: bool = True
    forbid: str = "slower"

    def __post_init__(self) -> None:
        if not self.dt > 0:
            raise ValueError("forbidden region: dt must be > 0")
        if self.n_headings < 8 or self.heading_cycle < 1:
            raise ValueError("forbidden region: n_headings >= 8 and heading_cycle >= 1")
        if not self.start_cells >= 1.0 or not self.band_cells >= 3.0:
            raise ValueError("forbidden region: start_cells >= 1 and band_cells >= 3")
        if self.forbid not in ("slower", "all"):
            raise ValueError("forbidden region: forbid must be 'slower' or 'all'")
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"forbidden region: interpolation not in {INTERPOLATIONS}")


@dataclass
class ForbiddenRegionResult:
    """Outcome of :func:`solve_forbidden_region`.

    ``status``: ``"captured"`` | ``"escaped"`` (usable set non-empty at the horizon).
    ``capture_time`` [s] and ``capture_point`` (shape ``(2,)``, where the usable set was
    last seen, eq. 87) are ``None`` on escape. ``times`` [s], ``margins`` [m] and
    ``margin_points`` (shape ``(n, 2)``): the capture margin ``min_X max(phi_E, r - min_i
    phi_P^i)`` after every step and where it was attained (negative: usable set
    non-empty; ``-margin`` is about the radius of the largest disk in the usable set).
    ``spacing`` [m]: the grid's largest cell side. ``fields``: id -> ``phi`` at the end
    (the evader's after the forbidden rule), clamped to ``+-band_cells h``.
    """

    status: str
    capture_time: float | None
    capture_point: NDArray[np.float64] | None
    times: NDArray[np.float64]
    margins: NDArray[np.float64]
    margin_points: NDArray[np.float64]
    spacing: float
    steps: int
    message: str
    fields: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def captured(self) -> bool:
        return self.status == CAPTURED


# --- compiled kernels ------------------------------------------------------------------

@nb.njit(cache=True, inline="always")
def _cell(x, lo, h, n):  # pragma: no cover - compiled
    s = (x - lo) / h
    i = int(np.floor(s))
    if i < 0:
        i = 0
    elif i > n - 2:
        i = n - 2
    return i, s - i


@nb.njit(cache=True)
def _linear(f, x, y, x0, y0, hx, hy):  # pragma: no cover - compiled
    nx, ny = f.shape
    i, a = _cell(x, x0, hx, nx)
    j, b = _cell(y, y0, hy, ny)
    return ((1 - a) * (1 - b) * f[i, j] + a * (1 - b) * f[i + 1, j]
            + (1 - a) * b * f[i, j + 1] + a * b * f[i + 1, j + 1])


@nb.njit(cache=True, inline="always")
def _cr(t):  # pragma: no cover - compiled
    t2 = t * t
    t3 = t2 * t
    return (0.5 * (-t3 + 2 * t2 - t), 0.5 * (3 * t3 - 5 * t2 + 2),
            0.5 * (-3 * t3 + 4 * t2 + t), 0.5 * (t3 - t2))


@nb.njit(cache=True)
def _smooth_cells(f, tol, out):  # pragma: no cover - compiled
    """``out[i, j]``: every second difference of cell ``(i, j)``'s 4x4 stencil is at most
    ``tol`` (False at the edges, where the stencil leaves the grid). Once per step and
    field, so that :func:`_cubic` looks the test up instead of redoing it per departure."""
    nx, ny = f.shape
    for i in range(nx):
        for j in range(ny):
            ok = 1 <= i <= nx - 3 and 1 <= j <= ny - 3
            if ok:
                for p in range(4):
                    for q in range(1, 3):
                        if (abs(f[i - 1 + p, j - 2 + q] - 2 * f[i - 1 + p, j - 1 + q]
                                + f[i - 1 + p, j + q]) > tol
                                or abs(f[i - 2 + q, j - 1 + p] - 2 * f[i - 1 + q, j - 1 + p]
                                       + f[i + q, j - 1 + p]) > tol):
                            ok = False
                            break
                    if not ok:
                        break
            out[i, j] = ok


def smooth_cells(f: NDArray[np.float64], h: float) -> NDArray[np.bool_]:
    """The cells where :func:`_cubic` uses the cubic (second differences <= ``KINK h``)."""
    out = np.empty(f.shape, np.bool_)
    _smooth_cells(f, KINK * h, out)
    return out


@nb.njit(cache=True)
def _cubic(f, smooth, x, y, x0, y0, hx, hy):  # pragma: no cover - compiled
    """Catmull-Rom bicubic where the 4x4 stencil is smooth, bilinear where it is not.

    "Smooth": every second difference of the stencil is below ``KINK * h`` (a distance
    function of a front with curvature k has second differences ~ k h^2; a kink with a
    slope jump s has ~ s h). At kinks - the forbidden-rule cuts, the floor inside a set,
    fronts meeting - a cubic undershoots, and the Bellman minimum over the controls picks
    the most undershooting departure: the set would grow spuriously. Bilinear weights are
    positive (a monotone step); the cubic is also limited to the cell's node range.
    ``smooth``: :func:`smooth_cells` of ``f``.
    """
    nx, ny = f.shape
    i, a = _cell(x, x0, hx, nx)
    j, b = _cell(y, y0, hy, ny)
    c00, c10, c01, c11 = f[i, j], f[i + 1, j], f[i, j + 1], f[i + 1, j + 1]
    lin = (1 - a) * (1 - b) * c00 + a * (1 - b) * c10 + (1 - a) * b * c01 + a * b * c11
    if not smooth[i, j]:
        return lin
    lo = min(min(c00, c10), min(c01, c11))
    hi = max(max(c00, c10), max(c01, c11))
    wa = _cr(a)
    wb = _cr(b)
    v = 0.0
    for p in range(4):
        row = 0.0
        for q in range(4):
            row += wb[q] * f[i - 1 + p, j - 1 + q]
        v += wa[p] * row
    return min(max(v, lo), hi)


@nb.njit(cache=True)
def _interp(f, smooth, x, y, x0, y0, hx, hy, cubic):  # pragma: no cover - compiled
    if cubic:
        return _cubic(f, smooth, x, y, x0, y0, hx, hy)
    return _linear(f, x, y, x0, y0, hx, hy)


@nb.njit(cache=True)
def _bellman(phi, smooth, nodes, x0, y0, hx, hy, x1, y1, w1x, w1y, wmx, wmy, w0x, w0y, dt, ctrl,
             obst0, obst1, use_obst, beta, cubic, out):  # pragma: no cover - compiled
    """``out[X] = clamp(min_k phi(Y_k(X)), +-beta)`` at the flat indices ``nodes``.

    ``Y_k``: backward RK4 over ``dt`` of ``dX/dt = w + ctrl[k]`` from X (w at the step's end,
    middle and start: ``w1``, ``wm``, ``w0``, bilinear between nodes). Departures outside
    ``[x0, x1] x [y0, y1]`` are refused. With ``use_obst``, a departure whose path
    midpoint has ``(obst0 + obst1) / 2 >= 0`` there is refused too (phi := max(phi, that)).
    """
    nx, ny = phi.shape
    tol = 1e-9 * max(hx, hy)
    for m in range(nodes.size):
        node = nodes[m]
        i = node // ny
        j = node - i * ny
        X = x0 + i * hx
        Y = y0 + j * hy
        best = beta
        for k in range(ctrl.shape[0]):
            ux = ctrl[k, 0]
            uy = ctrl[k, 1]
            k1x = w1x[i, j] + ux
            k1y = w1y[i, j] + uy
            px = X - 0.5 * dt * k1x
            py = Y - 0.5 * dt * k1y
            k2x = _linear(wmx, px, py, x0, y0, hx, hy) + ux
            k2y = _linear(wmy, px, py, x0, y0, hx, hy) + uy
            mx = X - 0.5 * dt * k2x
            my = Y - 0.5 * dt * k2y
            k3x = _linear(wmx, mx, my, x0, y0, hx, hy) + ux
            k3y = _linear(wmy, mx, my, x0, y0, hx, hy) + uy
            px = X - dt * k3x
            py = Y - dt * k3y
            k4x = _linear(w0x, px, py, x0, y0, hx, hy) + ux
            k4y = _linear(w0y, px, py, x0, y0, hx, hy) + uy
            dx = X - dt / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x)
            dy = Y - dt / 6.0 * (k1y + 2 * k2y + 2 * k3y + k4y)
            if dx < x0 - tol or dx > x1 + tol or dy < y0 - tol or dy > y1 + tol:
                continue
            v = _interp(phi, smooth, dx, dy, x0, y0, hx, hy, cubic)
            if use_obst and v < best:
                o = 0.5 * (_linear(obst0, mx, my, x0, y0, hx, hy)
                           + _linear(obst1, mx, my, x0, y0, hx, hy))
                if o > v:
                    v = o
            if v < best:
                best = v
        if best < -beta:
            best = -beta
        out[i, j] = best


@nb.njit(cache=True)
def _interp_points(f, smooth, pts, x0, y0, hx, hy, cubic, out):  # pragma: no cover
    for q in range(pts.shape[0]):
        out[q] = _interp(f, smooth, pts[q, 0], pts[q, 1], x0, y0, hx, hy, cubic)


# --- the solver ------------------------------------------------------------------------

class _Grid:
    """Uniform 2D node lattice of the box (``linspace`` on each axis)."""

    def __init__(self, lower: NDArray[np.float64], upper: NDArray[np.float64],
                 shape: tuple[int, int]) -> None:
        self.lower, self.upper, self.shape = lower, upper, shape
        self.h = (upper - lower) / (np.array(shape) - 1.0)
        self.axes = [np.linspace(lower[k], upper[k], shape[k]) for k in range(2)]
        self.points = np.stack(np.meshgrid(*self.axes, indexing="ij"), axis=-1)

    def sample(self, f: NDArray[np.float64], pts: NDArray[np.float64], cubic: bool
               ) -> NDArray[np.float64]:
        p = np.ascontiguousarray(np.asarray(pts, float).reshape(-1, 2))
        out = np.empty(len(p))
        sm = smooth_cells(f, float(self.h.min())) if cubic else np.zeros((1, 1), np.bool_)
        _interp_points(f, sm, p, self.lower[0], self.lower[1], self.h[0], self.h[1], cubic, out)
        return out


def polygon_signed_distance(points: NDArray[np.float64], polygon: NDArray[np.float64]
                            ) -> NDArray[np.float64]:
    """Signed distance of ``points`` (n, 2) to the closed ``polygon`` (m, 2): negative
    inside (non-zero winding, :func:`.zermelo_extremals.inside_polygon`)."""
    p = np.asarray(points, float)
    a = np.asarray(polygon, float)
    b = np.roll(a, -1, axis=0)
    ab = b - a
    den = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    d = np.full(len(p), np.inf)
    for s in range(0, len(p), 4096):
        q = p[s:s + 4096, None, :]
        tpar = np.clip(np.einsum("nmk,mk->nm", q - a[None], ab) / den[None], 0.0, 1.0)
        near = a[None] + tpar[..., None] * ab[None]
        d[s:s + 4096] = np.sqrt(np.min(np.sum((q - near) ** 2, axis=-1), axis=1))
    return np.where(inside_polygon(p, a), -d, d)


def _polygon_field(grid: _Grid, polygon: NDArray[np.float64], beta: float
                   ) -> NDArray[np.float64]:
    """``+-beta``-clamped signed distance to ``polygon`` on the nodes (computed only in
    the polygon's box grown by ``beta``; ``+beta`` elsewhere)."""
    phi = np.full(grid.shape, beta)
    lo = polygon.min(axis=0) - beta - 2 * grid.h
    hi = polygon.max(axis=0) + beta + 2 * grid.h
    sl = []
    for k in range(2):
        ax = grid.axes[k]
        sl.append(slice(int(np.searchsorted(ax, lo[k])), int(np.searchsorted(ax, hi[k]))))
    pts = grid.points[sl[0], sl[1]].reshape(-1, 2)
    if len(pts):
        vals = polygon_signed_distance(pts, polygon)
        phi[sl[0], sl[1]] = np.clip(vals, -beta, beta).reshape(
            phi[sl[0], sl[1]].shape)
    return phi


@dataclass
class _Player:
    id: str
    position: tuple[float, ...]
    speed: float
    t_start: float                 # first step end at which the Bellman step takes over
    fan_times: NDArray[np.float64]
    fan: NDArray[np.float64]       # (n_times, n_headings, 2) extremal endpoints


class _Solver:
    def __init__(self, problem: CaptureGameProblem, s: ForbiddenRegionSettings) -> None:
        if problem.domain.dimension != 2:
            raise ValueError("forbidden region: 2D problems only")
        if problem.obstacles:
            raise ValueError("forbidden region: domains with obstacles are not supported")
        self.problem, self.s = problem, s
        shape = (s.grid_shape, s.grid_shape) if isinstance(s.grid_shape, int) else tuple(
            s.grid_shape)
        self.grid = _Grid(np.asarray(problem.domain.lower, float),
                          np.asarray(problem.domain.upper, float), shape)  # type: ignore
        g = self.grid
        self.hmin = float(g.h.min())
        self.beta = s.band_cells * self.hmin
        self.cubic = s.interpolation == "cubic"
        self.flow = problem.flow
        self._w: dict[float, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        w0 = self.w(problem.t0)
        self.wmax = float(np.max(np.hypot(*w0)))
        self.steps = 0
        t0 = problem.t0
        # the time lattice: every player's start lies on it (first step end >= its start)
        self.t_begin = t0 + s.start_cells * self.hmin / max(
            p.max_speed for p in (*problem.pursuers, problem.evader))
        self.players: dict[str, _Player] = {}
        for p in (*problem.pursuers, problem.evader):
            t_own = t0 + s.start_cells * self.hmin / p.max_speed
            k = int(np.ceil((t_own - self.t_begin) / s.dt - 1e-9))
            t_start = self.t_begin + max(k, 0) * s.dt
            times = self.t_begin + s.dt * np.arange(max(k, 0) + 1)
            fan = shoot_extremals(self.flow, p.position, p.max_speed, t0, times,
                                  n_headings=s.extremal_headings, max_dt=min(0.005, s.dt))
            self.players[p.id] = _Player(p.id, p.position, p.max_speed, float(t_start),
                                         fan.times, fan.positions)
        self.pids = [p.id for p in problem.pursuers]
        self.eid = problem.evader.id
        v = problem.evader.max_speed
        #: the pursuers whose sets are forbidden regions during the evader's steps: those
        #: slower than the evader ("slower"), or every pursuer ("all"); a path into the set
        #: of a pursuer at least as fast never leaves it (Lemma 4.1), so the final
        #: difference with every pursuer's set at t (the margin) removes those paths
        self.forbidding = [p.id for p in problem.pursuers
                           if s.forbid == "all" or p.max_speed < v]

    def w(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        key = 0.0 if self.flow.is_steady else float(t)
        if key not in self._w:
            if len(self._w) >= 4:           # unsteady: a step needs three times at most
                self._w.pop(next(iter(self._w)))
            v = np.asarray(self.flow.velocity(self.grid.points, t), float)
            self._w[key] = (np.ascontiguousarray(v[..., 0]), np.ascontiguousarray(v[..., 1]))
        return self._w[key]

    def controls(self, speed: float, step: int) -> NDArray[np.float64]:
        s = self.s
        off = (step % s.heading_cycle) / s.heading_cycle * 2 * np.pi / s.n_headings
        th = off + 2 * np.pi * np.arange(s.n_headings) / s.n_headings
        c = np.zeros((s.n_headings + 1, 2))
        c[1:, 0], c[1:, 1] = speed * np.cos(th), speed * np.sin(th)
        return c

    def active(self, phi: NDArray[np.float64], speed: float, dt: float) -> NDArray[np.int64]:
        """Flat indices of the nodes within reach of ``|phi| < beta`` (the others keep
        their clamped value: every departure point of theirs has the same sign)."""
        reach = int(np.ceil((speed + self.wmax) * dt / self.hmin)) + 3
        near = np.abs(phi) < self.beta
        ii, jj = np.nonzero(near)
        if ii.size == 0:
            return np.zeros(0, np.int64)
        nx, ny = phi.shape
        i0, i1 = max(ii.min() - reach, 0), min(ii.max() + reach + 1, nx)
        j0, j1 = max(jj.min() - reach, 0), min(jj.max() + reach + 1, ny)
        box = maximum_filter(near[i0:i1, j0:j1].astype(np.uint8), size=2 * reach + 1)
        bi, bj = np.nonzero(box)
        return ((bi + i0) * ny + (bj + j0)).astype(np.int64)

    def field_at_start(self, pl: _Player, t: float) -> NDArray[np.float64]:
        """The player's exact small-time set at ``t``: its extremal polygon."""
        k = int(np.argmin(np.abs(pl.fan_times - t)))
        if abs(pl.fan_times[k] - t) < 1e-9:
            poly = pl.fan[k]
        else:                               # a refinement sub-step between lattice times
            poly = shoot_extremals(self.flow, pl.position, pl.speed, self.problem.t0, [t],
                                   n_headings=self.s.extremal_headings,
                                   max_dt=min(0.005, self.s.dt)).positions[0]
        return _polygon_field(self.grid, poly, self.beta)

    def step_field(self, phi: NDArray[np.float64], speed: float, t: float, dt: float,
                   obst: tuple[NDArray[np.float64], NDArray[np.float64]] | None
                   ) -> NDArray[np.float64]:
        g = self.grid
        w1, wm, w0 = self.w(t + dt), self.w(t + 0.5 * dt), self.w(t)
        out = phi.copy()
        nodes = self.active(phi, speed, dt)
        o0, o1 = obst if obst is not None else (phi, phi)
        sm = smooth_cells(phi, self.hmin) if self.cubic else np.zeros((1, 1), np.bool_)
        _bellman(phi, sm, nodes, g.lower[0], g.lower[1], g.h[0], g.h[1], g.upper[0], g.upper[1],
                 w1[0], w1[1], wm[0], wm[1], w0[0], w0[1], dt,
                 self.controls(speed, self.steps), o0, o1,
                 obst is not None and self.s.path_check, self.beta,
                 self.cubic, out)
        return out

    def obstacle(self, phis: dict[str, NDArray[np.float64]],
                 ids: list[str] | None = None) -> NDArray[np.float64]:
        """``r - min_i phi_P^i`` over the pursuers ``ids`` (default: all)."""
        cover = np.minimum.reduce([phis[i] for i in (self.pids if ids is None else ids)])
        return self.problem.capture_radius - cover

    def margin(self, phi_e: NDArray[np.float64], phis: dict[str, NDArray[np.float64]]
               ) -> tuple[float, NDArray[np.float64]]:
        """``min_X max(phi_E, r - min_i phi_P^i)``: nodes, then a 9x9 sub-lattice
        (spacing h / 4) around the five best nodes."""
        g = self.grid
        r = self.problem.capture_radius
        psi = np.maximum(phi_e, self.obstacle(phis)).reshape(-1)
        cand = np.argpartition(psi, 4)[:5]
        best = int(cand[np.argmin(psi[cand])])
        val, x = float(psi[best]), g.points.reshape(-1, 2)[best].copy()
        sub = np.linspace(-1.0, 1.0, 9)
        offs = np.stack(np.meshgrid(sub, sub, indexing="ij"), -1).reshape(-1, 2) * g.h
        pts = (g.points.reshape(-1, 2)[cand][:, None, :] + offs[None]).reshape(-1, 2)
        pts = pts[np.all((pts >= g.lower) & (pts <= g.upper), axis=1)]
        fe = g.sample(phi_e, pts, self.cubic)
        fp = np.min([g.sample(phis[i], pts, self.cubic) for i in self.pids], axis=0)
        v = np.maximum(fe, r - fp)
        j = int(np.argmin(v))
        if v[j] < val:
            val, x = float(v[j]), pts[j]
        return val, x

    def advance(self, phis: dict[str, NDArray[np.float64]], t: float, dt: float
                ) -> tuple[dict[str, NDArray[np.float64]], float | None, NDArray[np.float64]]:
        """One step of every player from ``t`` to ``t + dt``; returns the new fields (the
        evader's after the forbidden rule) and the margin (``None`` before the evader
        starts) with its point."""
        t1 = t + dt
        new: dict[str, NDArray[np.float64]] = {}
        for pid in self.pids:
            pl = self.players[pid]
            if t1 < pl.t_start - 1e-9:
                new[pid] = self.field_at_start(pl, t1)
            elif pid not in phis or t < pl.t_start - 1e-9:
                new[pid] = self.field_at_start(pl, t1)
            else:
                new[pid] = self.step_field(phis[pid], pl.speed, t, dt, None)
        ev = self.players[self.eid]
        if t1 < ev.t_start - 1e-9:
            self.steps += 1
            return new, None, np.zeros(2)
        forbid = self.forbidding
        if self.eid not in phis or t < ev.t_start - 1e-9:
            phi_e = self.field_at_start(ev, t1)
        elif forbid:
            phi_e = self.step_field(phis[self.eid], ev.speed, t, dt,
                                    (self.obstacle(phis, forbid), self.obstacle(new, forbid)))
        else:
            phi_e = self.step_field(phis[self.eid], ev.speed, t, dt, None)
        m, x = self.margin(phi_e, new)
        if forbid:
            phi_e = np.maximum(phi_e, self.obstacle(new, forbid))
        new[self.eid] = np.clip(phi_e, -self.beta, self.beta)
        self.steps += 1
        return new, m, x


def solve_forbidden_region(problem: CaptureGameProblem,
                           settings: ForbiddenRegionSettings | None = None, *,
                           t_stop: float | None = None) -> ForbiddenRegionResult:
    """Capture time of the chapter 4 game by the forbidden-region rule (eq. 86).

    Any speeds (no Prop. 4.1 needed). ``t_stop`` [s] defaults to ``t0 + horizon``; the
    result is ``"escaped"`` if the usable set is still non-empty then. 2D, no obstacles.
    """
    s = settings or ForbiddenRegionSettings()
    tic = _time.perf_counter()
    sol = _Solver(problem, s)
    t_end = problem.t0 + problem.horizon if t_stop is None else float(t_stop)
    start = np.array(problem.evader.position, float)
    d0 = np.linalg.norm(np.array([p.position for p in problem.pursuers]) - start, axis=-1)
    if np.min(d0) <= problem.capture_radius:
        return ForbiddenRegionResult(CAPTURED, problem.t0, start, np.array([problem.t0]),
                                     np.array([0.0]), start[None], float(sol.grid.h.max()),
                                     0, "captured at the start")
    t = sol.t_begin - s.dt          # the first step ends at t_begin
    phis: dict[str, NDArray[np.float64]] = {}
    times, margins, points = [], [], []
    m_prev: float | None = None
    x_prev = start
    while t < t_end - 1e-9:
        dt = min(s.dt, t_end - t)
        phis_new, m, x = sol.advance(phis, t, dt)
        if m is not None:
            times.append(t + dt)
            margins.append(m)
            points.append(x)
        if m is not None and m >= 0.0:
            if m_prev is None:      # empty at the evader's start: captured at once
                T, X = t + dt, x
            else:                   # linear in the step (the margin's closing rate)
                T, X = t + dt * (-m_prev) / (m - m_prev), x_prev
            msg = f"capture at T={T:.3f} s at X_f={np.round(X, 3).tolist()}"
            return ForbiddenRegionResult(
                CAPTURED, float(T), np.asarray(X, float), np.array(times), np.array(margins),
                np.array(points), float(sol.grid.h.max()), sol.steps, msg, phis_new,
                {"total_secs": _time.perf_counter() - tic})
        phis, t = phis_new, t + dt
        if m is not None:
            m_prev, x_prev = m, x
    msg = f"escape: the usable set is not empty at t={t:.3f} s"
    return ForbiddenRegionResult(ESCAPED, None, None, np.array(times), np.array(margins),
                                 np.array(points), float(sol.grid.h.max()), sol.steps, msg,
                                 phis, {"total_secs": _time.perf_counter() - tic})
