"""Settings and the propagator that advances several reachability fronts together.

:class:`FrontPropagator` advances a stack of level-set functions ``phi[k]`` (one per agent)
under eq. (94) with a common CFL-limited time step, so a game can test capture after every
step (section 4.4.1) without storing the history. Each front has its own speed
``u_bar`` - a number, or a grid-shaped field for the modified evader equation (96)-(97).

The 2D fast path runs fused numba kernels (:func:`.hamiltonian.rhs_2d`); with
``use_numba=False`` (or in 3D) the dimension-generic numpy path is used, which is also the
reference the tests compare the kernels against.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..flow.flow_field import FlowField
from .boundary import BC_CODE, BOUNDARY_CONDITIONS, pad, pad_2d
from .grid import Grid
from .hamiltonian import HAMILTONIAN_CODE, HAMILTONIANS, numerical_hamiltonian, rhs_2d
from .narrow_band import Band, band_rate, band_stage, copy_band, copy_clamp
from .obstacles import apply_obstacles
from .reinitialization import reinit_2d, reinitialize
from .time_integration import ORDERS
from .upwind import SCHEME_CODE, SCHEMES, one_sided


@dataclass(frozen=True)
class LevelSetSettings:
    """Numerical settings of the level-set solver. Use a preset and ``replace`` fields.

    * ``grid_shape``: nodes per axis (int: the same on every axis).
    * ``scheme``: ``"weno5"`` | ``"eno2"`` | ``"first"`` spatial derivatives.
    * ``hamiltonian``: ``"upwind"`` (closed-form monotone flux) | ``"lax_friedrichs"``.
    * ``rk_order``: TVD Runge-Kutta order 1, 2 or 3; ``cfl``: Courant number.
    * ``boundary``: ghost-cell rule (:mod:`.boundary`), default state-constrained walls.
    * ``band_cells``: narrow-band half width in cells; ``inf`` (default) is dense. A
      finite band (2D numba path) updates only the nodes within that many cells of the
      zero level, clamps phi to ``+-band_cells h`` and takes the CFL step on the band
      (:mod:`.narrow_band`); the front agrees with the dense solver within a fraction
      of a cell (tests, benchmark). The numpy path (3D, or ``use_numba=False``) has no
      band: it runs dense and :class:`FrontPropagator` says so with a
      :class:`LevelSetFallbackWarning`.
    * ``reinit_every`` / ``reinit_iterations``: re-initialisation cadence (0: never).
    * ``initial_radius_cells``: the fastest agent's initial disk radius in cells; fixes the
      start time ``t_init`` of the exact small-time solution (see the game module).
    * ``history_interval``: seconds between stored snapshots for path backtracking
      (eqs. 99-102); ``None`` stores none (no paths, lowest memory).
    * ``flow_on_band``: with a band and a time-varying flow, evaluate w only at the band's
      nodes (the only ones the band kernels read) instead of the whole grid at every RK
      stage; False evaluates on the whole grid (the reference; same result, tests).
    * ``use_numba``: 2D numba kernels (True) or the numpy reference path. The kernels
      exist for 2D only; other dimensions always use the (dimension-generic) numpy path,
      which computes the same scheme (:attr:`FrontPropagator.backend` names the path).
    """

    grid_shape: int | tuple[int, ...] = 151
    scheme: str = "weno5"
    hamiltonian: str = "upwind"
    rk_order: int = 3
    cfl: float = 0.5
    boundary: str = "state_constraint"
    band_cells: float = float("inf")
    reinit_every: int = 10
    reinit_iterations: int = 3
    initial_radius_cells: float = 1.5
    history_interval: float | None = 0.05
    flow_on_band: bool = True
    use_numba: bool = True

    def __post_init__(self) -> None:
        if self.scheme not in SCHEMES:
            raise ValueError(f"settings: scheme {self.scheme!r} not in {SCHEMES}")
        if self.hamiltonian not in HAMILTONIANS:
            raise ValueError(f"settings: hamiltonian {self.hamiltonian!r} not in {HAMILTONIANS}")
        if self.rk_order not in ORDERS:
            raise ValueError(f"settings: rk_order must be one of {ORDERS}")
        if self.boundary not in BOUNDARY_CONDITIONS:
            raise ValueError(f"settings: boundary {self.boundary!r} not in {BOUNDARY_CONDITIONS}")
        if not 0 < self.cfl <= 1.0:
            raise ValueError("settings: cfl must be in (0, 1]")
        if not self.band_cells >= 5:
            raise ValueError("settings: band_cells must be >= 5 (WENO5 stencil + cutoff)")
        if self.initial_radius_cells <= 0:
            raise ValueError("settings: initial_radius_cells must be > 0")

    @classmethod
    def fast(cls, **kw: object) -> LevelSetSettings:
        """101 nodes per axis, ENO2 + TVD-RK2 on a 6-cell narrow band: receding-horizon
        replanning (the band agrees with the dense solver within 0.3 cell, benchmark)."""
        return replace(cls(grid_shape=101, scheme="eno2", rk_order=2, cfl=0.6,
                           band_cells=6.0, history_interval=0.1),
                       **kw)  # type: ignore[arg-type]

    @classmethod
    def default(cls, **kw: object) -> LevelSetSettings:
        return replace(cls(), **kw)  # type: ignore[arg-type]

    @classmethod
    def accurate(cls, **kw: object) -> LevelSetSettings:
        """201 nodes per axis, WENO5 + TVD-RK3."""
        return replace(cls(grid_shape=201, cfl=0.5, history_interval=0.025),
                       **kw)  # type: ignore[arg-type]


class LevelSetFallbackWarning(UserWarning):
    """A requested option is not available on this grid: the solve runs without it."""


def disk_sdf(grid: Grid, center: NDArray[np.float64], radius: float) -> NDArray[np.float64]:
    """Signed distance of the disk ``|X - center| <= radius`` on the grid nodes."""
    return np.linalg.norm(grid.points - np.asarray(center, dtype=float), axis=-1) - radius


class FrontPropagator:
    """Advance ``phi`` stacks under eq. (94) on ``grid`` in ``flow``.

    ``obstacle_distance``: signed distance to the obstacles on the nodes (or ``None``).
    """

    def __init__(self, grid: Grid, flow: FlowField, settings: LevelSetSettings,
                 obstacle_distance: NDArray[np.float64] | None = None) -> None:
        if flow.dimension != grid.dimension:
            raise ValueError("flow and grid dimensions differ")
        self.grid = grid
        self.flow = flow
        self.settings = settings
        self.obstacle = obstacle_distance
        self.mask = None if obstacle_distance is None else obstacle_distance <= 0.0
        self.band = settings.band_cells * grid.min_spacing
        self._numba = settings.use_numba and grid.dimension == 2
        self._narrow = self._numba and np.isfinite(settings.band_cells)
        #: ``"numba-2d-band"`` | ``"numba-2d"`` | ``"numpy"``: the kernels in use
        self.backend = ("numba-2d-band" if self._narrow else
                        "numba-2d" if self._numba else "numpy")
        if np.isfinite(settings.band_cells) and not self._narrow:
            why = (f"a {grid.dimension}D grid" if grid.dimension != 2 else "use_numba=False")
            warnings.warn(f"level set: the narrow band exists for the 2D numba kernels only; "
                          f"with {why} the fronts are advanced dense on the numpy path "
                          f"(band_cells={settings.band_cells:g} ignored; pass "
                          "band_cells=float('inf') to silence)", LevelSetFallbackWarning,
                          stacklevel=2)
        self._bands: list[Band] = []
        self._all_active = np.ones(grid.shape, bool)
        self._w_cache: tuple[float, NDArray[np.float64]] | None = None
        self._w_pool: list[list] = []   # band-only flow (unsteady): [t, w, evaluated]
        self._buf = np.empty(tuple(n + 6 for n in grid.shape)) if self._numba else None
        self._h = tuple(float(v) for v in grid.spacing)
        self._codes = (SCHEME_CODE[settings.scheme], HAMILTONIAN_CODE[settings.hamiltonian],
                       BC_CODE[settings.boundary])
        self.steps = 0
        self.flow_evaluations = 0
        #: per front of the last :meth:`step`: a box ``(slice, ...)`` outside which no node
        #: changed sign, or ``None`` (anywhere); see :meth:`sign_change_box`
        self._sign_boxes: list[tuple[slice, ...] | None] = []

    # --- flow on the grid -------------------------------------------------------------
    def flow_on_grid(self, t: float) -> NDArray[np.float64]:
        """w at the nodes, shape ``grid + (d,)``; evaluated once for a steady flow."""
        if self._w_cache is not None and (self.flow.is_steady or self._w_cache[0] == t):
            return self._w_cache[1]
        w = np.asarray(self.flow.velocity(self.grid.points, t), dtype=float)
        if self.mask is not None:
            w = np.where(self.mask[..., None], 0.0, w)
        self.flow_evaluations += 1
        self._w_cache = (t, np.ascontiguousarray(w))
        return self._w_cache[1]

    def _flow_on_nodes(self, nodes: NDArray[np.int64], t: float) -> NDArray[np.float64]:
        """w at time ``t`` at the flat node indices ``nodes`` (zero in obstacles), in a
        grid-shaped buffer kept per time: a later call for the same ``t`` (the next step's
        first stage is this step's last) evaluates only the nodes not yet in it. Nodes
        outside ``nodes`` hold stale values; the band kernels never read them."""
        pool = self._w_pool
        entry = next((e for e in pool if e[0] == t), None)
        if entry is None:
            entry = (pool.pop(0) if len(pool) >= 4 else
                     [t, np.zeros((*self.grid.shape, 2)), np.zeros(self.grid.shape, bool)])
            entry[0] = t
            entry[2][...] = False
        else:
            pool.remove(entry)
        pool.append(entry)               # least recently used first
        _, buf, have = entry
        have = have.reshape(-1)
        need = nodes[~have[nodes]]
        if need.size:
            pts = self.grid.points.reshape(-1, 2)[need]
            w = np.asarray(self.flow.velocity(pts, t), dtype=float)
            if self.mask is not None:
                w = np.where(self.mask.reshape(-1)[need, None], 0.0, w)
            buf.reshape(-1, 2)[need] = w
            have[need] = True
            self.flow_evaluations += 1
        return buf

    # --- right-hand side -------------------------------------------------------------
    def active(self, phi: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Nodes updated by the dense path: all (the band has its own path, :meth:`step`)."""
        return self._all_active

    def rhs(self, phi: NDArray[np.float64], speed: NDArray[np.float64],
            w: NDArray[np.float64], active: NDArray[np.bool_]
            ) -> tuple[NDArray[np.float64], float]:
        """(-H(X, grad phi) on the nodes, max CFL rate) for one front."""
        s = self.settings
        h = self.grid.spacing
        if self._numba:
            pad_2d(phi, BC_CODE[s.boundary], self._buf)
            out = np.empty_like(phi)
            rate = rhs_2d(self._buf, speed, w[..., 0], w[..., 1], h[0], h[1],
                          SCHEME_CODE[s.scheme], HAMILTONIAN_CODE[s.hamiltonian],
                          active, out)
            return out, float(rate)
        padded = pad(phi, s.boundary)
        dm, dp = [], []
        for ax in range(phi.ndim):
            a, b = one_sided(padded, ax, float(h[ax]), s.scheme)
            dm.append(a)
            dp.append(b)
        ham = numerical_hamiltonian(dm, dp, speed, w, s.hamiltonian)
        rate_field = sum((speed + np.abs(w[..., i])) / h[i] for i in range(phi.ndim))
        if active is self._all_active:     # the dense path: no masking needed
            return -ham, float(np.max(rate_field))
        rate = float(np.max(np.where(active, rate_field, 0.0)))
        return np.where(active, -ham, 0.0), rate

    # --- one step of every front -----------------------------------------------------
    def step(self, phis: list[NDArray[np.float64]], speeds: list[NDArray[np.float64]],
             t: float, t_end: float) -> tuple[list[NDArray[np.float64]], float]:
        """Advance every front by one common TVD-RK step; returns (new phis, dt)."""
        if self._narrow:
            return self._step_band(phis, speeds, t, t_end)
        s = self.settings
        w0 = self.flow_on_grid(t)
        act = [self.active(p) for p in phis]
        first = [self.rhs(p, u, w0, a) for p, u, a in zip(phis, speeds, act)]
        max_rate = max(r for _, r in first)
        dt = s.cfl / max_rate if max_rate > 0 else t_end - t
        dt = float(min(dt, t_end - t))
        k1 = [k for k, _ in first]
        p1 = [p + dt * k for p, k in zip(phis, k1)]
        if s.rk_order == 1:
            new = p1
        elif s.rk_order == 2:
            w1 = self.flow_on_grid(t + dt)
            new = [0.5 * (p + q + dt * self.rhs(q, u, w1, a)[0])
                   for p, q, u, a in zip(phis, p1, speeds, act)]
        else:
            w1 = self.flow_on_grid(t + dt)
            p2 = [0.75 * p + 0.25 * (q + dt * self.rhs(q, u, w1, a)[0])
                  for p, q, u, a in zip(phis, p1, speeds, act)]
            wh = self.flow_on_grid(t + 0.5 * dt)
            new = [p / 3.0 + 2.0 / 3.0 * (q + dt * self.rhs(q, u, wh, a)[0])
                   for p, q, u, a in zip(phis, p2, speeds, act)]
        self.steps += 1
        self._sign_boxes = [None] * len(new)
        out = []
        do_reinit = s.reinit_every > 0 and self.steps % s.reinit_every == 0
        for p in new:
            p = apply_obstacles(p, self.obstacle)
            if do_reinit:
                p = self.reinitialize(p)
            out.append(p)
        return out, dt

    def _step_band(self, phis: list[NDArray[np.float64]], speeds: list[NDArray[np.float64]],
                   t: float, t_end: float) -> tuple[list[NDArray[np.float64]], float]:
        """:meth:`step` on the narrow band (:mod:`.narrow_band`); the same stages."""
        s = self.settings
        hx, hy = self._h
        k = int(np.ceil(s.band_cells))
        beta = k * self.grid.min_spacing
        while len(self._bands) < len(phis):
            self._bands.append(Band(self.grid.shape, k))
        bands = self._bands[:len(phis)]
        for p, b in zip(phis, bands):
            if p is not b.last:   # not the array returned last step: scratch is stale
                q = np.empty(p.shape)
                copy_clamp(p, beta, q)
                b.scratch[...] = q
                p = q
            b.rebuild(p)
            b.last = p
        if self.flow.is_steady or not s.flow_on_band:
            flow_at = self.flow_on_grid
        else:                     # unsteady: w only where the band kernels read it
            union = np.zeros(self.grid.shape, bool)
            for b in bands:
                union[b.ii[:b.n], b.jj[:b.n]] = True
            nodes = np.flatnonzero(union)

            def flow_at(tt: float) -> NDArray[np.float64]:
                return self._flow_on_nodes(nodes, tt)
        w0 = flow_at(t)
        max_rate = 0.0
        for u, b in zip(speeds, bands):
            max_rate = max(max_rate, band_rate(u, w0[..., 0], w0[..., 1], hx, hy,
                                               b.ii, b.jj, b.n))
        dt = s.cfl / max_rate if max_rate > 0 else t_end - t
        dt = float(min(dt, t_end - t))
        times = {1: (), 2: (t + dt,), 3: (t + dt, t + 0.5 * dt)}[s.rk_order]
        ws = [(w[..., 0], w[..., 1]) for w in [w0] + [flow_at(tt) for tt in times]]
        stage = self._band_stage
        out = []
        for u, b in zip(speeds, bands):
            p = b.last
            new = p.copy()
            if s.rk_order == 1:
                stage(b, u, p, p, 0.0, ws[0], dt, beta, new)
            elif s.rk_order == 2:
                stage(b, u, p, p, 0.0, ws[0], dt, beta, b.scratch)
                stage(b, u, b.scratch, p, 0.5, ws[1], dt, beta, new)
                copy_band(new, b.ii, b.jj, b.n, b.scratch)
            else:
                stage(b, u, p, p, 0.0, ws[0], dt, beta, b.scratch)
                stage(b, u, b.scratch, p, 0.75, ws[1], dt, beta, new)
                stage(b, u, new, p, 1.0 / 3.0, ws[2], dt, beta, b.scratch)
                new, b.scratch = b.scratch, new
                copy_band(new, b.ii, b.jj, b.n, b.scratch)
            b.last = new
            out.append(new)
        self.steps += 1
        do_reinit = s.reinit_every > 0 and self.steps % s.reinit_every == 0
        # off the band a step only clamps (sign kept) and the obstacle projection only
        # raises phi; re-initialisation may touch any node
        self._sign_boxes = [None if do_reinit else
                            (slice(int(b.box[0]), int(b.box[1])),
                             slice(int(b.box[2]), int(b.box[3]))) for b in bands]
        if self.obstacle is not None or do_reinit:
            for idx, b in enumerate(bands):
                p = apply_obstacles(out[idx], self.obstacle)
                out[idx] = self.reinitialize(p) if do_reinit else p
                b.last = None   # changed off the band too: resynchronise next step
        return out, dt

    def sign_change_box(self, k: int) -> tuple[slice, ...] | None:
        """Nodes of front ``k`` that can have become ``phi <= 0`` in the last :meth:`step`
        lie in this box of index slices (``None``: anywhere). Lets a caller that tracks
        first-arrival times scan only the band's bounding box."""
        return self._sign_boxes[k] if k < len(self._sign_boxes) else None

    def _band_stage(self, b: Band, u: NDArray[np.float64], cur: NDArray[np.float64],
                    base: NDArray[np.float64], a: float,
                    w: tuple[NDArray[np.float64], NDArray[np.float64]], dt: float,
                    beta: float, dst: NDArray[np.float64]) -> None:
        hx, hy = self._h
        scheme, ham, bc = self._codes
        band_stage(cur, base, a, dt, u, w[0], w[1], hx, hy, scheme, ham, bc, beta, b.ii, b.jj,
                   b.n, dst)

    def reinitialize(self, phi: NDArray[np.float64], iterations: int | None = None
                     ) -> NDArray[np.float64]:
        h = self.grid.spacing
        it = self.settings.reinit_iterations if iterations is None else iterations
        if self._numba:
            return reinit_2d(np.ascontiguousarray(phi), h[0], h[1], it, self.band)
        return reinitialize(phi, h, it, self.band)

    def initial(self, center: NDArray[np.float64], radius: float) -> NDArray[np.float64]:
        phi = apply_obstacles(disk_sdf(self.grid, center, radius), self.obstacle)
        return np.ascontiguousarray(phi)

    def speed_field(self, u_bar: float) -> NDArray[np.float64]:
        u = np.full(self.grid.shape, float(u_bar))
        if self.mask is not None:
            u[self.mask] = 0.0
        return u


def propagate(flow: FlowField, grid: Grid, start: NDArray[np.float64], u_bar: float,
              t_end: float, settings: LevelSetSettings, *, t_init: float | None = None,
              obstacle_distance: NDArray[np.float64] | None = None
              ) -> tuple[NDArray[np.float64], int]:
    """Reachable set of one vehicle at ``t_end`` (phi on the nodes, steps taken).

    Starts from the exact small-time solution: a disk of radius ``u_bar t_init`` around the
    start point moved by the flow (RK4 over ``[0, t_init]``).
    """
    prop = FrontPropagator(grid, flow, settings, obstacle_distance)
    if t_init is None:
        t_init = settings.initial_radius_cells * grid.min_spacing / u_bar
    c = drift(flow, np.asarray(start, float), 0.0, t_init)
    phi = prop.initial(c, u_bar * t_init)
    u = prop.speed_field(u_bar)
    t = t_init
    while t < t_end - 1e-12:
        (phi,), dt = prop.step([phi], [u], t, t_end)
        t += dt
    return phi, prop.steps


def drift(flow: FlowField, x0: NDArray[np.float64], t0: float, t1: float,
          substeps: int = 8) -> NDArray[np.float64]:
    """Position of a passive particle carried by the flow from ``t0`` to ``t1`` (RK4)."""
    x = np.asarray(x0, dtype=float).copy()
    h = (t1 - t0) / substeps
    t = t0
    for _ in range(substeps):
        k1 = flow.velocity(x, t)
        k2 = flow.velocity(x + 0.5 * h * k1, t + 0.5 * h)
        k3 = flow.velocity(x + 0.5 * h * k2, t + 0.5 * h)
        k4 = flow.velocity(x + h * k3, t + h)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
    return x
