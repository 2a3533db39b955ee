"""Wind sampled on a rectilinear grid, 2D or 3D, steady or in time (section 5.5).

The second example of section 5.5 (Figs. 36-37) plays the game of chapter 5 in MATLAB's
gridded ``wind`` data; :class:`GriddedFlow` is such a field. :class:`WindSamples` holds the
samples ``w_n`` at the nodes of a rectilinear grid (every axis strictly increasing; the
spacing may change along an axis) and at times ``t_0 < ... < t_m`` (or one steady
snapshot). Files are read at the edge (:mod:`pe_ros.wind_files`: CF NetCDF and ``.npz``).

**Interpolation.** Multilinear in space (bilinear in 2D, trilinear in 3D) and linear in
time: the tensor product of 1D linear interpolation over ``(x, y[, z][, t])``. It is exact
for fields that are linear in each variable separately (``a + b x + c y z + e x y z t``),
continuous everywhere, and for a smooth field, per component, inside a space-time cell

    |w(X, t) - I w(X, t)| <= sum_k h_k^2 / 8 max |d2w/dx_k2| + dt^2 / 8 max |d2w/dt2|

(1D linear interpolation has error ``h^2/8 |f''|`` and max-norm 1, so the errors of the
successive 1D interpolations add): second order, ``O(h^2 |w''|)``, with ``h_k`` and ``dt``
the cell's spacings.

**Bound (eq. 5).** Inside a space-time cell, ``I w`` is a convex combination of the cell's
corner samples (weights are products of ``f`` and ``1 - f``, ``0 <= f <= 1``, summing to 1),
so by the triangle inequality ``|I w| <= max |w_n|`` over those corners. The largest sample
speed over the nodes of the cells that meet a domain therefore bounds the interpolant there
at every time: :meth:`GriddedFlow.speed_bound` is exact for the interpolant, not sampled.

**Jacobian.** The exact derivative of the interpolant inside each cell (``dw/dx_k`` is
multilinear in the other variables and constant in ``x_k``). It jumps across cell faces;
there the cell above the face is used (below it at the grid's upper end): the same cell
whose interpolant :meth:`GriddedFlow.velocity` evaluates.

**Outside the grid** nothing is extrapolated. A point more than ``1e-9`` of an axis' extent
beyond its ends raises :class:`OutsideGridError` (points within that rounding tolerance are
taken on the edge). Times outside ``[t_0, t_m]`` follow ``time_outside``: ``"error"`` (the
default) raises, ``"hold"`` keeps the first / last snapshot, ``"periodic"`` repeats the
record with period ``t_m - t_0`` (its last snapshot must repeat the first).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from ..domain import Box
from .flow_field import FlowField

#: what a query at a time outside the sampled record gets (see the module docstring)
TIME_OUTSIDE = ("error", "hold", "periodic")
AXIS_NAMES = ("x", "y", "z")
COMPONENT_NAMES = ("u", "v", "w")
EDGE_TOLERANCE = 1e-9       # of an axis' extent: rounding, not extrapolation
PERIODIC_TOLERANCE = 1e-6   # of max |w|: last snapshot vs first for a periodic record


class OutsideGridError(ValueError):
    """A position, time or domain outside the sampled grid (never extrapolated)."""


def _node_axis(values: ArrayLike, name: str, min_nodes: int) -> NDArray[np.float64]:
    if np.ndim(values) != 1:
        raise ValueError(f"axis {name} must be one-dimensional, got shape {np.shape(values)}")
    ax = np.array(values, dtype=float)
    if ax.size < min_nodes:
        raise ValueError(f"axis {name} needs at least {min_nodes} node(s), got {ax.size}")
    if not np.all(np.isfinite(ax)):
        raise ValueError(f"axis {name} has non-finite coordinates")
    steps = np.diff(ax)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise ValueError(f"axis {name} is not strictly increasing "
                         f"({name}[{k}] = {ax[k]:g}, {name}[{k + 1}] = {ax[k + 1]:g})")
    ax.setflags(write=False)
    return ax


@dataclass(frozen=True, eq=False)
class WindSamples:
    """Wind samples on a rectilinear grid, SI units (positions [m], times [s], w [m/s]).

    ``axes``: 2 or 3 strictly increasing node coordinate arrays (x, y[, z]), each with at
    least 2 nodes. ``values``: ``(n_x, n_y[, n_z], d)`` for a steady field, or
    ``(n_t, n_x, n_y[, n_z], d)`` with ``times`` ``(n_t,)`` strictly increasing (one time
    is a steady field too); the last axis holds the components (u, v[, w]), ``d`` = number
    of axes. Arrays are copied to read-only float64; invalid samples raise ``ValueError``
    naming the axis or the component and the first bad node.
    """

    axes: tuple[NDArray[np.float64], ...]
    values: NDArray[np.float64]
    times: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        d = len(self.axes)
        if d not in (2, 3):
            raise ValueError(f"a wind grid has 2 or 3 space axes, got {d}")
        axes = tuple(_node_axis(a, n, 2) for a, n in zip(self.axes, AXIS_NAMES))
        times = None if self.times is None else _node_axis(self.times, "time", 1)
        shape = ((times.size,) if times is not None else ()) + tuple(a.size for a in axes)
        values = np.array(self.values, dtype=float)
        if values.shape != shape + (d,):
            raise ValueError(f"the samples have shape {values.shape}, expected "
                             f"{shape + (d,)} ({'time, ' if times is not None else ''}"
                             f"{', '.join(AXIS_NAMES[:d])}, component)")
        bad = ~np.isfinite(values)
        for c in range(d):
            if bad[..., c].any():
                first = np.argwhere(bad[..., c])[0]
                coords = ([f"time={times[first[0]]:g}"] if times is not None else []) + [
                    f"{n}={a[i]:g}" for n, a, i in zip(AXIS_NAMES, axes, first[-d:])]
                raise ValueError(f"{COMPONENT_NAMES[c]} has {int(bad[..., c].sum())} NaN or "
                                 f"infinite sample(s), the first at {', '.join(coords)}")
        values.setflags(write=False)
        object.__setattr__(self, "axes", axes)
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)

    @property
    def dimension(self) -> int:
        """Number of space axes (2 or 3)."""
        return len(self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        """Nodes per space axis."""
        return tuple(a.size for a in self.axes)

    @property
    def is_steady(self) -> bool:
        """True without a time axis or with a single time."""
        return self.times is None or self.times.size == 1

    def snapshots(self) -> NDArray[np.float64]:
        """The samples as ``(n_t, n_x, n_y[, n_z], d)`` (``n_t = 1`` when steady)."""
        return self.values if self.times is not None else self.values[None]


class GriddedFlow(FlowField):
    """w(X, t): multilinear in space and linear in time between :class:`WindSamples`.

    Scheme, error, bound, Jacobian and the behaviour outside the grid: module docstring.
    ``time_outside`` is one of :data:`TIME_OUTSIDE`. ``velocity`` and ``jacobian`` accept
    a time per point (``time_vectorized``).
    """

    is_uniform = False
    is_affine = False
    time_vectorized = True

    def __init__(self, samples: WindSamples, *, time_outside: str = "error",
                 name: str = "gridded") -> None:
        if time_outside not in TIME_OUTSIDE:
            raise ValueError(f"time_outside must be one of {', '.join(TIME_OUTSIDE)}, "
                             f"got {time_outside!r}")
        self.samples = samples
        self.dimension = samples.dimension
        self.name = name
        self.time_outside = time_outside
        self.is_steady = samples.is_steady
        snaps = samples.snapshots()
        self._speeds = np.linalg.norm(snaps, axis=-1)      # (n_t, *shape)
        if time_outside == "periodic" and not self.is_steady:
            jump = float(np.max(np.abs(snaps[-1] - snaps[0])))
            if jump > PERIODIC_TOLERANCE * max(float(self._speeds.max()), 1.0):
                raise ValueError(f"a periodic record must end with its first snapshot; the "
                                 f"last differs from the first by up to {jump:g} m/s")
        d = self.dimension
        # node-major (n_t, N, d) for the corner sums, component-major (n_t, d, *shape) for
        # scipy's compiled multilinear interpolation (map_coordinates, order 1)
        self._flat = np.ascontiguousarray(snaps.reshape(snaps.shape[0], -1, d))
        self._by_component = np.ascontiguousarray(np.moveaxis(snaps, -1, 1))
        strides = np.cumprod((samples.shape[1:] + (1,))[::-1])[::-1]
        self._strides = tuple(int(s) for s in strides)
        self._corners = [(bits, sum(b * s for b, s in zip(bits, self._strides)))
                         for bits in itertools.product((0, 1), repeat=d)]
        self._uniform = [bool(np.ptp(np.diff(ax)) <= 1e-12 * (ax[-1] - ax[0]))
                         for ax in samples.axes]
        self._inv_step = [float((ax.size - 1) / (ax[-1] - ax[0])) for ax in samples.axes]
        self._cache: tuple[float, NDArray[np.float64]] | None = None

    @property
    def time_range(self) -> tuple[float, float] | None:
        """``(t_0, t_m)`` of the record [s]; None for a steady field."""
        t = self.samples.times
        return None if self.is_steady or t is None else (float(t[0]), float(t[-1]))

    # -- locating points and times ---------------------------------------------------------

    def _check_inside(self, q: NDArray[np.float64]) -> None:
        """OutsideGridError for the first point off the grid (beyond the rounding margin)."""
        for a, ax in enumerate(self.samples.axes):
            c = q[:, a]
            tol = EDGE_TOLERANCE * (ax[-1] - ax[0])
            outside = ~((c >= ax[0] - tol) & (c <= ax[-1] + tol))   # NaN included
            if outside.any():
                k = int(np.flatnonzero(outside)[0])
                raise OutsideGridError(
                    f"{self.name}: point {q[k].tolist()} is outside the grid "
                    f"({self._extent()}); a gridded field is not extrapolated")

    def _cells(self, q: NDArray[np.float64]) -> tuple[
            list[NDArray[np.intp]], list[NDArray[np.float64]], list[NDArray[np.float64]]]:
        """Per axis: each point's cell ``i`` (nodes i, i + 1), its fraction ``f`` in the
        cell and the cell's 1/spacing, each ``(m,)``; OutsideGridError off the grid."""
        self._check_inside(q)
        cells, fracs, inv_hs = [], [], []
        for a, ax in enumerate(self.samples.axes):
            c = q[:, a]
            if self._uniform[a]:
                # the cell by arithmetic, then moved where rounding put it one cell off:
                # the same cell as searchsorted (the one above a face), several times faster
                i = np.clip(((c - ax[0]) * self._inv_step[a]).astype(np.intp), 0, ax.size - 2)
                i += (c >= ax[i + 1]) & (i < ax.size - 2)
                i -= (c < ax[i]) & (i > 0)
            else:
                i = np.clip(np.searchsorted(ax, c, side="right") - 1, 0, ax.size - 2)
            inv_h = 1.0 / (ax[i + 1] - ax[i])
            cells.append(i)
            fracs.append(np.clip((c - ax[i]) * inv_h, 0.0, 1.0))
            inv_hs.append(inv_h)
        return cells, fracs, inv_hs

    def _index_coordinates(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Fractional node index ``i + f`` of every point along every axis, ``(d, m)``."""
        self._check_inside(q)
        out = np.empty((self.dimension, q.shape[0]))
        for a, ax in enumerate(self.samples.axes):
            c = q[:, a]
            if self._uniform[a]:
                np.clip((c - ax[0]) * self._inv_step[a], 0.0, ax.size - 1.0, out=out[a])
            else:
                i = np.clip(np.searchsorted(ax, c, side="right") - 1, 0, ax.size - 2)
                out[a] = i + np.clip((c - ax[i]) / (ax[i + 1] - ax[i]), 0.0, 1.0)
        return out

    def _extent(self) -> str:
        return ", ".join(f"{n} in [{a[0]:g}, {a[-1]:g}]"
                         for n, a in zip(AXIS_NAMES, self.samples.axes))

    def _record_time(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Times mapped into ``[t_0, t_m]`` by ``time_outside`` (or OutsideGridError)."""
        times = self.samples.times
        assert times is not None
        t0, t1 = float(times[0]), float(times[-1])
        if not np.all(np.isfinite(t)):
            raise OutsideGridError(f"{self.name}: time must be finite")
        if self.time_outside == "periodic":
            return t0 + np.mod(t - t0, t1 - t0)
        if self.time_outside == "error":
            tol = EDGE_TOLERANCE * (t1 - t0)
            bad = (t < t0 - tol) | (t > t1 + tol)
            if np.any(bad):
                tb = float(np.ravel(t)[np.flatnonzero(np.ravel(bad))[0]])
                raise OutsideGridError(
                    f"{self.name}: time {tb:g} s is outside the sampled times "
                    f"[{t0:g}, {t1:g}] s (time_outside 'hold' or 'periodic' extends them)")
        return np.clip(t, t0, t1)

    def _time_weights(self, t: NDArray[np.float64]
                      ) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        """Interval ``k`` (snapshots k, k + 1) and fraction ``g`` of each time."""
        times = self.samples.times
        assert times is not None
        s = self._record_time(t)
        k = np.clip(np.searchsorted(times, s, side="right") - 1, 0, times.size - 2)
        g = np.clip((s - times[k]) / (times[k + 1] - times[k]), 0.0, 1.0)
        return k, g

    def _at_time(self, t: float) -> NDArray[np.float64]:
        """The field at one time on every node, ``(d, *shape)`` (cached for the last t)."""
        if self.is_steady:
            return self._by_component[0]
        cached = self._cache
        if cached is not None and cached[0] == t:
            return cached[1]
        k, g = self._time_weights(np.array(t, dtype=float))
        kk, gg = int(k), float(g)
        snap = (1.0 - gg) * self._by_component[kk] + gg * self._by_component[kk + 1]
        self._cache = (t, snap)
        return snap

    def _corner_values(self, cells: list[NDArray[np.intp]], t: NDArray[np.float64],
                       lead: tuple[int, ...]) -> Callable[[int], NDArray[np.float64]]:
        """``offset -> w (m, d)`` at the corner ``offset`` of each point's cell, for one
        time or a time per point."""
        idx = sum(i * s for i, s in zip(cells, self._strides))
        if self.is_steady or t.ndim == 0:
            snap = self._at_time(float(t) if t.ndim == 0 else 0.0).reshape(self.dimension, -1)
            return lambda off: snap[:, idx + off].T
        k, g = self._time_weights(np.broadcast_to(t, lead).reshape(-1))
        g1 = g[:, None]
        return lambda off: ((1.0 - g1) * self._flat[k, idx + off]
                            + g1 * self._flat[k + 1, idx + off])

    # -- the FlowField contract ------------------------------------------------------------

    def _points(self, x: ArrayLike) -> NDArray[np.float64]:
        p = np.asarray(x, dtype=float)
        if p.shape[-1:] != (self.dimension,):
            raise ValueError(f"positions must have shape (..., {self.dimension}), got {p.shape}")
        return p

    def velocity(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        """Interpolated w [m/s], shape of ``x``; ``t`` a float or one time per point."""
        p = self._points(x)
        lead, d = p.shape[:-1], self.dimension
        q = p.reshape(-1, d)
        tt = np.asarray(t, dtype=float)
        if self.is_steady or tt.ndim == 0:
            # one time: scipy's order-1 spline is this multilinear interpolant, compiled
            snap = self._at_time(float(tt) if tt.ndim == 0 else 0.0)
            coords = self._index_coordinates(q)
            out = np.stack([ndimage.map_coordinates(snap[c], coords, order=1, mode="nearest",
                                                    prefilter=False) for c in range(d)], axis=-1)
            return out.reshape(lead + (d,))
        cells, fracs, _ = self._cells(q)
        at = self._corner_values(cells, tt, lead)
        weights = [(1.0 - f, f) for f in fracs]
        out = np.zeros((q.shape[0], d))
        for bits, off in self._corners:
            wgt = weights[0][bits[0]] * weights[1][bits[1]]
            for a in range(2, d):
                wgt = wgt * weights[a][bits[a]]
            out += wgt[:, None] * at(off)
        return out.reshape(lead + (d,))

    def jacobian(self, x: ArrayLike, t: float, *, h: float = 0.0) -> NDArray[np.float64]:
        """dw/dX of the interpolant, ``(..., d, d)``, ``J[..., i, j] = dw_i/dx_j`` (exact
        per cell; ``h`` is ignored)."""
        p = self._points(x)
        lead, d = p.shape[:-1], self.dimension
        cells, fracs, inv_hs = self._cells(p.reshape(-1, d))
        at = self._corner_values(cells, np.asarray(t, dtype=float), lead)
        weights = [(1.0 - f, f) for f in fracs]
        slopes = [(-g, g) for g in inv_hs]          # d(1 - f)/dx_j, df/dx_j
        out = np.zeros((p.size // d, d, d))
        for bits, off in self._corners:
            vals = at(off)
            for j in range(d):
                g = slopes[j][bits[j]]
                for a in range(d):
                    if a != j:
                        g = g * weights[a][bits[a]]
                out[:, :, j] += g[:, None] * vals
        return out.reshape(lead + (d, d))

    def speed_bound(self, domain: Box | None = None) -> float:
        """max |w_n| over the nodes of the cells meeting ``domain`` (all nodes if None) and
        every time: a bound of the interpolant (module docstring), not a sample of it."""
        if domain is None:
            return float(self._speeds.max())
        self.check_covers(domain)
        cells = [slice(None)]
        for a, ax in enumerate(self.samples.axes):
            i0 = int(np.clip(np.searchsorted(ax, domain.lower[a], side="right") - 1,
                             0, ax.size - 1))
            i1 = int(np.clip(np.searchsorted(ax, domain.upper[a], side="left"), 0, ax.size - 1))
            cells.append(slice(i0, i1 + 1))
        return float(self._speeds[tuple(cells)].max())

    # -- coverage ----------------------------------------------------------------------------

    def check_covers(self, domain: Box) -> None:
        """Raise :class:`OutsideGridError` naming each axis the grid does not span."""
        if domain.dimension != self.dimension:
            raise OutsideGridError(f"the grid is {self.dimension}D, the domain "
                                   f"{domain.dimension}D")
        gaps = []
        for n, ax, lo, hi in zip(AXIS_NAMES, self.samples.axes, domain.lower, domain.upper):
            tol = EDGE_TOLERANCE * (ax[-1] - ax[0])
            if lo < ax[0] - tol or hi > ax[-1] + tol:
                gaps.append(f"{n} {ax[0]:g}..{ax[-1]:g} m does not cover the domain's "
                            f"{n} {lo:g}..{hi:g} m")
        if gaps:
            raise OutsideGridError("the grid's " + "; ".join(gaps))

    def check_time_covers(self, t_end: float) -> None:
        """Raise :class:`OutsideGridError` if a run over ``[0, t_end]`` s would query a
        time outside the record (only with ``time_outside="error"``)."""
        span = self.time_range
        if span is None or self.time_outside != "error":
            return
        t0, t1 = span
        tol = EDGE_TOLERANCE * (t1 - t0)
        if t0 > tol or t1 < t_end - tol:
            raise OutsideGridError(
                f"the sampled times {t0:g}..{t1:g} s do not cover the run's 0..{t_end:g} s "
                f"(time_outside 'hold' or 'periodic' extends them)")


def gridded_flow(samples: WindSamples, params: dict, *, name: str = "gridded") -> GriddedFlow:
    """A :class:`GriddedFlow` from samples and scenario options (``time_outside``);
    ``ValueError`` for an unknown option."""
    unknown = set(params) - {"file", "time_outside"}
    if unknown:
        raise ValueError(f"gridded flow: unknown parameter {sorted(unknown)[0]!r} "
                         f"(known: file, time_outside)")
    return GriddedFlow(samples, time_outside=params.get("time_outside", "error"), name=name)


__all__: Sequence[str] = ("COMPONENT_NAMES", "GriddedFlow", "OutsideGridError", "TIME_OUTSIDE",
                          "WindSamples", "gridded_flow")
