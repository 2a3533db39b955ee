"""The propagator that advances several reachability fronts together (eq. 94).

:class:`FrontPropagator` advances a stack of level-set functions ``phi[k]`` (one per agent)
under eq. (94) with a common CFL-limited time step, so a game can test capture after every
step (section 4.4.1) without storing the history. Each front has its own speed
``u_bar`` - a number, or a grid-shaped field for the modified evader equation (96)-(97).
The flow is evaluated once per RK stage time for all fronts.

The 2D fast path runs fused numba kernels (:func:`.hamiltonian.rhs_2d`), the 3D one the
fused stage of :mod:`.kernels_3d` (eqs. 114-117, chapter 5); with ``use_numba=False`` the
dimension-generic numpy path is used, which is also the reference the tests compare the
kernels against. A finite ``band_cells`` runs the narrow band (:mod:`.narrow_band`,
:mod:`.narrow_band_3d`, section 5.4.1) instead of the dense stages of :func:`.tvd_rk_step`.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numpy.typing import NDArray

from ..flow.flow_field import FlowField
from .boundary import BC_CODE, pad, pad_2d
from .grid import Grid
from .hamiltonian import HAMILTONIAN_CODE, numerical_hamiltonian, rhs_2d
from .initial_front import disk_sdf
from .kernels_3d import UNCLAMPED, rate_3d, stage_3d
from .narrow_band import Band, band_rate, band_stage, copy_band, copy_clamp
from .narrow_band_3d import Band3D, clip_copy, sign_changes_off_band
from .obstacles import apply_obstacles
from .reinitialization import reinit_2d, reinitialize
from .reinitialization_3d import reinit_3d
from .settings import CFL_RATES, LevelSetFallbackWarning, LevelSetSettings
from .time_integration import Rhs, cfl_time_step, stage_times, tvd_rk_step
from .upwind import SCHEME_CODE, one_sided

#: a thread of the 3D stages gets at least this many nodes (below, starting it costs more)
MIN_NODES_PER_THREAD = 20_000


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
        self._numba3 = settings.use_numba and grid.dimension == 3
        self._narrow = self._numba and np.isfinite(settings.band_cells)
        self._narrow3 = self._numba3 and np.isfinite(settings.band_cells)
        #: ``"numba-2d-band"`` | ``"numba-2d"`` | ``"numba-3d-band"`` | ``"numba-3d"`` |
        #: ``"numpy"``: the kernels in use
        self.backend = ("numba-2d-band" if self._narrow else
                        "numba-2d" if self._numba else
                        "numba-3d-band" if self._narrow3 else
                        "numba-3d" if self._numba3 else "numpy")
        if np.isfinite(settings.band_cells) and not (self._narrow or self._narrow3):
            why = (f"a {grid.dimension}D grid" if grid.dimension not in (2, 3)
                   else "use_numba=False")
            warnings.warn(f"level set: the narrow band exists for the 2D and 3D numba kernels "
                          f"only; with {why} the fronts are advanced dense on the numpy path "
                          f"(band_cells={settings.band_cells:g} ignored; pass "
                          "band_cells=float('inf') to silence)", LevelSetFallbackWarning,
                          stacklevel=2)
        self._bands: list[Band] = []
        self._bands3: list[Band3D] = []
        self._dense3: list[NDArray[np.float64]] = []     # RK stage scratch, numba-3d
        self._no_nodes = np.empty(0, np.int64)               # "every node" for the 3D kernels
        self._pool: ThreadPoolExecutor | None = None         # settings.threads > 1 only
        self._all_active = np.ones(grid.shape, bool)
        self._w_cache: tuple[float, NDArray[np.float64]] | None = None
        self._w_pool: list[list] = []   # band-only flow (unsteady): [t, w, evaluated]
        self._buf = np.empty(tuple(n + 6 for n in grid.shape)) if self._numba else None
        self._h = tuple(float(v) for v in grid.spacing)
        self._codes = (SCHEME_CODE[settings.scheme], HAMILTONIAN_CODE[settings.hamiltonian],
                       BC_CODE[settings.boundary])
        self._rate_code = CFL_RATES.index(settings.cfl_rate)
        if self._rate_code and not self._numba3:
            raise ValueError(f"settings: cfl_rate {settings.cfl_rate!r} exists for the "
                             "compiled 3D kernels only (a 3D grid with use_numba=True)")
        self.steps = 0
        self.flow_evaluations = 0
        #: per front of the last :meth:`step`: a box ``(slice, ...)`` outside which no node
        #: changed sign, or ``None`` (anywhere); see :meth:`sign_change_box`
        self._sign_boxes: list[tuple[slice, ...] | None] = []
        #: per front of the last 3D band step: the flat indices of the only nodes that can
        #: have changed sign, or ``None``; see :meth:`sign_change_nodes`
        self._sign_nodes: list[NDArray[np.int64] | None] = []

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
        d = self.grid.dimension
        entry = next((e for e in pool if e[0] == t), None)
        if entry is None:
            entry = (pool.pop(0) if len(pool) >= 4 else
                     [t, np.zeros((*self.grid.shape, d)), np.zeros(self.grid.shape, bool)])
            entry[0] = t
            entry[2][...] = False
        else:
            pool.remove(entry)
        pool.append(entry)               # least recently used first
        _, buf, have = entry
        have = have.reshape(-1)
        need = nodes[~have[nodes]]
        if need.size:
            pts = self.grid.points.reshape(-1, d)[need]
            w = np.asarray(self.flow.velocity(pts, t), dtype=float)
            if self.mask is not None:
                w = np.where(self.mask.reshape(-1)[need, None], 0.0, w)
            buf.reshape(-1, d)[need] = w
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
        """(-H(X, grad phi) on the nodes, max CFL rate) for one front (in 3D the numpy
        reference: the compiled 3D path fuses the right-hand side into its stages)."""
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
        if self._numba3:
            return self._step_3d(phis, speeds, t, t_end)
        s = self.settings
        w0 = self.flow_on_grid(t)
        act = [self.active(p) for p in phis]
        first = [self.rhs(p, u, w0, a) for p, u, a in zip(phis, speeds, act)]
        dt = cfl_time_step(max(r for _, r in first), s.cfl, remaining=t_end - t)
        # w once per stage time for all fronts (the flow cache holds one time only)
        w_at = {t: w0}
        for tt in stage_times(t, dt, s.rk_order)[1:]:
            w_at[tt] = self.flow_on_grid(tt)
        def front_rhs(u: NDArray[np.float64], a: NDArray[np.bool_]) -> Rhs:
            return lambda q, tt: self.rhs(q, u, w_at[tt], a)[0]

        new = [tvd_rk_step(front_rhs(u, a), p, t, dt, s.rk_order, first_rhs=k)
               for p, u, a, (k, _) in zip(phis, speeds, act, first)]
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
        flow_at: Callable[[float], NDArray[np.float64]]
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
        dt = cfl_time_step(max_rate, s.cfl, remaining=t_end - t)
        times = stage_times(t, dt, s.rk_order)[1:]
        ws = [(w[..., 0], w[..., 1]) for w in [w0] + [flow_at(tt) for tt in times]]
        stage = self._band_stage
        out = []
        for u, b in zip(speeds, bands):
            assert b.last is not None   # every band in use was rebuilt from its phi above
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

    def _step_3d(self, phis: list[NDArray[np.float64]], speeds: list[NDArray[np.float64]],
                 t: float, t_end: float) -> tuple[list[NDArray[np.float64]], float]:
        """:meth:`step` on the compiled 3D path (:mod:`.kernels_3d`): the stages of
        :func:`.tvd_rk_step` fused per node, on every node or, with a finite
        ``band_cells``, on each front's band (:mod:`.narrow_band_3d`), whose CFL step is
        taken over the bands only.

        With ``threads > 1`` the step runs in phases, each shared by the threads: (1) per
        front (dealt by its band's size, :meth:`for_each_front`) the clip of a
        resynchronised field, the band's rebuild, its CFL rate and the output array; (2)
        each RK stage of every front at once, the fronts' nodes laid end to end and cut
        into equal shares (one wait per stage, not one per front); (3) per front the
        band's copy into the scratch, the re-initialisation and its sign check. Every
        node's value is computed by the same code whatever the split, so the result is
        the one-thread result bit for bit."""
        s = self.settings
        shape = self.grid.shape
        h = self.grid.kernel_args[2]
        scheme, ham, bc = self._codes
        phis = [np.ascontiguousarray(p, dtype=float) for p in phis]
        speeds = [np.ascontiguousarray(u, dtype=float) for u in speeds]
        count = len(phis)
        bands: list[Band3D] | None = None
        flow_at: Callable[[float], NDArray[np.float64]] = self.flow_on_grid
        rates = [0.0] * count
        # the flow at t is known before the bands unless it is evaluated on them only
        w_now = (self.flow_on_grid(t) if not self._narrow3 or self.flow.is_steady
                 or not s.flow_on_band else None)
        outs: list[NDArray[np.float64]] = [phis[0]] * count
        if self._narrow3:
            k = int(np.ceil(s.band_cells))
            beta = k * self.grid.min_spacing
            while len(self._bands3) < count:
                self._bands3.append(Band3D(shape, k))
            bands = self._bands3[:count]

            def prepare(f: int) -> None:
                p, b = phis[f], bands[f]
                # a re-initialised last array: changed off the band, but no sign there
                resumed = b.resumed and p is b.last
                b.resumed = False
                if p is not b.last or resumed:   # scratch is stale
                    p = clip_copy(p, beta, b.scratch)   # np.clip(p, -beta, beta), scratch
                    phis[f] = p
                    if resumed:   # the band is found from the last band (exact)
                        b.last, b.resumed = p, True
                b.rebuild(p)
                b.last = p
                if w_now is not None:
                    rates[f] = (rate_3d(speeds[f], w_now, h, b.idx, self._rate_code)
                                if b.n else 0.0)
                outs[f] = b.output(p)      # = p off the band (recycled, or a copy)
            # a rebuild costs about its last band's size (a first search: the grid's)
            self.for_each_front(prepare, count,
                                [b.n if b.n else b.flags.size for b in bands])
            if w_now is None:            # unsteady, flow on the bands only
                union = np.zeros(int(np.prod(shape)), bool)
                for b in bands:
                    union[b.idx] = True
                nodes = np.flatnonzero(union)

                def flow_at(tt: float) -> NDArray[np.float64]:
                    return self._flow_on_nodes(nodes, tt)
                w_band = flow_at(t)

                def rate(f: int) -> None:
                    b = bands[f]
                    rates[f] = (rate_3d(speeds[f], w_band, h, b.idx, self._rate_code)
                                if b.n else 0.0)
                self.for_each_front(rate, count, [b.n for b in bands])
            runs = [(b.idx, b.n) for b in bands]
        else:
            beta = UNCLAMPED
            runs = [(self._no_nodes, int(np.prod(shape)))] * count
            assert w_now is not None

            def rate_dense(f: int) -> None:
                rates[f] = rate_3d(speeds[f], w_now, h, self._no_nodes, self._rate_code)
            self.for_each_front(rate_dense, count)
            outs = [np.empty(shape) for _ in range(count)]
        dt = cfl_time_step(max(rates), s.cfl, remaining=t_end - t)
        ws = [flow_at(t)] + [flow_at(tt) for tt in stage_times(t, dt, s.rk_order)[1:]]
        # per front: the arrays of its stages (cur, base, a, dst), as tvd_rk_step's
        if bands is None:
            while len(self._dense3) < 2 * count:
                self._dense3.append(np.empty(shape))
            tmp = [(self._dense3[2 * f], self._dense3[2 * f + 1]) for f in range(count)]
        else:
            tmp = [(b.scratch, outs[f]) for f, b in enumerate(bands)]
        plan: list[list[tuple[NDArray[np.float64], NDArray[np.float64], float,
                              NDArray[np.float64]]]] = []
        for f, p in enumerate(phis):
            s1, s2 = tmp[f]
            new = outs[f]
            if s.rk_order == 1:
                plan.append([(p, p, 0.0, new)])
            elif s.rk_order == 2:
                plan.append([(p, p, 0.0, s1), (s1, p, 0.5, new)])
            elif bands is None:
                plan.append([(p, p, 0.0, s1), (s1, p, 0.75, s2), (s2, p, 1.0 / 3.0, new)])
            else:     # the band's third stage goes to the scratch, which becomes the output
                plan.append([(p, p, 0.0, s1), (s1, p, 0.75, new), (new, p, 1.0 / 3.0, s1)])
        for q in range(s.rk_order):
            self._stage_all([(*plan[f][q], speeds[f], runs[f]) for f in range(count)],
                            dt, ws[q], beta)
        out: list[NDArray[np.float64]] = []
        for f in range(count):
            if bands is not None and s.rk_order == 3:   # the scratch holds the output
                b = bands[f]
                outs[f], b.scratch = b.scratch, outs[f]
            out.append(outs[f])
        self.steps += 1
        do_reinit = s.reinit_every > 0 and self.steps % s.reinit_every == 0
        # a band front changes sign only inside its band's box; the box is widened to whole
        # (y, z) planes so that ``arrival[box]`` is contiguous (capture_game.arrival
        # reshapes it and must write through to the array)
        self._sign_boxes = ([None] * len(out) if bands is None or do_reinit else
                            [(slice(int(b.box[0]), int(b.box[1])), slice(None), slice(None))
                             for b in bands])
        self._sign_nodes = [None] * len(out)
        if bands is None and self.obstacle is None and not do_reinit:
            return out, dt

        def finish(f: int) -> None:
            if bands is not None:
                b = bands[f]
                if s.rk_order > 1:              # the scratch equals the output again
                    b.copy_to(out[f], b.scratch)
                b.last = out[f]
                b.returned(out[f])
            if self.obstacle is None and not do_reinit:
                return
            p = apply_obstacles(out[f], self.obstacle)
            out[f] = self.reinitialize(p) if do_reinit else p
            if bands is None:
                return
            b = bands[f]
            # changed off the band too: the next step resynchronises (clip, scratch);
            # its band is still found from this one if no node off it changed sign
            # (b.scratch holds the step's output off the band), else by a search
            if (self.obstacle is None and out[f] is b.last
                    and sign_changes_off_band(b.scratch.reshape(-1), out[f].reshape(-1),
                                              b.idx) == 0):
                b.resumed = True
            else:
                b.last = None
        self.for_each_front(finish, len(out), None if bands is None else [b.n for b in bands])
        if bands is not None:
            # the step wrote the band's nodes only; a re-initialisation may write others,
            # but a front it left resumable (finish) changed no sign off the band
            self._sign_nodes = [b.idx if not do_reinit or b.resumed else None
                                for b in bands]
        return out, dt

    def _stage_all(self, jobs: list[tuple[NDArray[np.float64], NDArray[np.float64], float,
                                          NDArray[np.float64], NDArray[np.float64],
                                          tuple[NDArray[np.int64], int]]],
                   dt: float, w: NDArray[np.float64], beta: float) -> None:
        """One TVD-RK stage of every front, ``jobs[f] = (cur, base, a, dst, speed, (idx,
        n))`` (:func:`.kernels_3d.stage_3d` on its ``n`` nodes): the fronts' nodes laid end
        to end and cut into ``threads`` equal shares, run at once (the kernel releases the
        GIL; each node reads ``cur`` and writes its own ``dst``, so the split does not
        change a value)."""
        h = self.grid.kernel_args[2]
        scheme, ham, bc = self._codes
        total = sum(run[1] for *_, run in jobs)
        parts = min(self.settings.threads, max(1, total // MIN_NODES_PER_THREAD))
        cuts = [total * q // parts for q in range(parts + 1)]

        def share(q: int) -> None:
            lo, hi, off = cuts[q], cuts[q + 1], 0
            for cur, base, a, dst, u, (idx, n) in jobs:
                m0, m1 = max(lo - off, 0), min(hi - off, n)
                if m1 > m0:
                    stage_3d(cur, base, a, dt, u, w, h, scheme, ham, bc, beta, idx, m0, m1,
                             dst)
                off += n
        if parts == 1:
            share(0)
            return
        pool = self._threads()
        assert pool is not None
        futures = [pool.submit(share, q) for q in range(1, parts)]
        share(0)
        for job in futures:
            job.result()

    def for_each_front(self, job: Callable[[int], None], count: int,
                       weights: list[int] | None = None) -> None:
        """``job(f)`` for every front ``f < count``, the fronts dealt to the main thread
        and the pool's (each front's work is independent and its kernels release the GIL),
        so the result is that of the loop in order. ``job`` must touch only front ``f``'s
        data. ``weights``: each front's cost (e.g. its band's size): the fronts go, the
        costliest first, to the thread with the least so far; without, round-robin (or
        by the bands' sizes of the last step, if the propagator has bands)."""
        pool = self._threads()
        parts = min(self.settings.threads, count)
        if pool is None or parts < 2:
            for f in range(count):
                job(f)
            return
        if weights is None and len(self._bands3) >= count:
            weights = [b.n for b in self._bands3[:count]]
        shares: list[list[int]] = [[] for _ in range(parts)]
        if weights is None:
            for f in range(count):
                shares[f % parts].append(f)
        else:
            load = [0] * parts
            for f in sorted(range(count), key=lambda g: -weights[g]):
                q = load.index(min(load))
                shares[q].append(f)
                load[q] += weights[f]

        def part(q: int) -> None:
            for f in shares[q]:
                job(f)
        jobs = [pool.submit(part, q) for q in range(1, parts)]
        part(0)
        for j in jobs:
            j.result()

    def _threads(self) -> ThreadPoolExecutor | None:
        """The pool of the 3D kernels' extra threads (``settings.threads - 1``), or
        ``None`` with one thread."""
        if self.settings.threads <= 1:
            return None
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=self.settings.threads - 1)
        return self._pool

    def sign_change_box(self, k: int) -> tuple[slice, ...] | None:
        """Nodes of front ``k`` that can have become ``phi <= 0`` in the last :meth:`step`
        lie in this box of index slices (``None``: anywhere). Lets a caller that tracks
        first-arrival times scan only the band's bounding box."""
        return self._sign_boxes[k] if k < len(self._sign_boxes) else None

    def sign_change_nodes(self, k: int) -> NDArray[np.int64] | None:
        """The flat (C-order) indices of the only nodes of front ``k`` that can have
        changed sign in the last :meth:`step` - its band's, on the 3D band path - or
        ``None`` (use :meth:`sign_change_box`). A step writes only the band; a
        re-initialisation writes more, and then the indices are given only if it changed
        no sign off the band (:func:`.narrow_band_3d.sign_changes_off_band`)."""
        return self._sign_nodes[k] if k < len(self._sign_nodes) else None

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
        if self._numba3:
            return reinit_3d(np.ascontiguousarray(phi, dtype=float), self.grid.kernel_args[2],
                             it, self.band)
        return reinitialize(phi, h, it, self.band)

    def initial(self, center: NDArray[np.float64], radius: float) -> NDArray[np.float64]:
        phi = apply_obstacles(disk_sdf(self.grid, center, radius), self.obstacle)
        return np.ascontiguousarray(phi)

    def speed_field(self, u_bar: float) -> NDArray[np.float64]:
        u = np.full(self.grid.shape, float(u_bar))
        if self.mask is not None:
            u[self.mask] = 0.0
        return u
