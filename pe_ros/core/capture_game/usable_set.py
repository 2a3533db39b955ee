"""The evader's usable reachable set and the capture test (Definition 4.3, Theorem 4.1).

The usable set is ``{phi_E <= 0, min_i phi_P^i >= r}`` (eq. 86; eq. 88 by Prop. 4.1 when
``v_bar <= min_i u_bar_i``, the modified evader fronts of eqs. 96-97 otherwise). Capture
happens when it becomes empty: :func:`usable_margin` is ``min_X max(phi_E, r - min_i
phi_P^i)``, negative while the set is not empty, and where that minimum is attained
(the capture point X_f, eq. 87, at the last instant).
"""

from __future__ import annotations

import functools
import itertools
from concurrent.futures import ThreadPoolExecutor

import numba as nb
import numpy as np
from numpy.typing import NDArray

from ..level_set.grid import Grid, cell_scratch, corner_weights, strides, weighted
from .subcell_minimax import polish_patch, value_at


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
    fe, fps = _flat(phi_e), _stacked(phi_ps)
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
    # writable and C-ordered whatever comes in (one compiled specialisation)
    return np.require(phi, dtype=float, requirements=["C", "W"]).reshape(-1)


def _stacked(phi_ps: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """The pursuers' fields as rows of one writable C array ``(n, size)``: a tuple of n
    arrays would compile the kernels once per number of pursuers (and per array flags)."""
    return np.stack([np.asarray(p, dtype=float).reshape(-1) for p in phi_ps])


@nb.njit(cache=True)
def _usable_field(phi_e, phi_ps, r, out):  # pragma: no cover - compiled
    """``out = max(phi_E, r - min_i phi_P^i)`` on flat arrays (``phi_ps``: rows ``(n, size)``)."""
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


# --- the sub-cell margin -------------------------------------------------------------------

#: lattice values below ``-POLISH_WINDOW_CELLS * h`` are not polished: the lattice value is
#: one of the interpolant's samples, so the usable set is certainly non-empty there, and the
#: lattice misses the minimum by at most ~h/8 per unit slope (plus O(h^2 kappa))
POLISH_WINDOW_CELLS = 1.0
#: half width (cells) of the patch each polish works on; it is moved while the optimum sits
#: within two cells of its edge (the cubic stencil's reach)
PATCH_CELLS = 8


class MarginScratch:
    """Buffers one caller reuses across :func:`usable_margin_subcell` calls on fields of one
    size (the pursuers' fields as rows, the usable field ``psi``): a game's capture test
    after every step then writes into the same pages instead of new multi-MB arrays (at
    64^3, 3 pursuers: 6 MB and 2 MB per test). Not shared between threads."""

    def __init__(self) -> None:
        self.fps: NDArray[np.float64] | None = None
        self.psi: NDArray[np.float64] | None = None

    def stacked(self, phi_ps: list[NDArray[np.float64]]) -> NDArray[np.float64]:
        """:func:`_stacked` into the kept rows (the same values)."""
        size = int(np.asarray(phi_ps[0]).size)
        if self.fps is None or self.fps.shape != (len(phi_ps), size):
            self.fps = np.empty((len(phi_ps), size))
        for k, p in enumerate(phi_ps):
            np.copyto(self.fps[k], np.asarray(p, dtype=float).reshape(-1))
        return self.fps

    def usable(self, size: int) -> NDArray[np.float64]:
        """The kept ``psi`` buffer of ``size`` values (contents undefined)."""
        if self.psi is None or self.psi.size != size:
            self.psi = np.empty(size)
        return self.psi


def usable_margin_subcell(grid: Grid, phi_e: NDArray[np.float64],
                          phi_ps: list[NDArray[np.float64]], r: float, *,
                          window: float | None = None, scratch: MarginScratch | None = None
                          ) -> tuple[float, NDArray[np.float64], bool]:
    """``min_X max(phi_E, r - min_i phi_P^i)`` below the grid scale, where it is attained,
    and whether it was polished.

    First :func:`usable_margin`'s lattice (nodes, then the h/4 sub-lattice of the five best
    nodes). If that value is above ``-window`` (default ``POLISH_WINDOW_CELLS`` cells) the
    minimum is polished from each of the five nodes by
    :func:`~.subcell_minimax.polish_patch` on the Catmull-Rom interpolants of the fields:
    the minimax of C1 functions to ~1e-9 h, i.e. minus the inradius of the interpolated
    usable set (the pocket's half width between two fronts, the distance to the fronts at
    a vertex where three meet). The lattice alone samples that V-shaped minimum and
    over-estimates it by up to ~h/8 per unit slope: a pocket thinner than that counted as
    captured. Returns the polished value (not the lattice's: the two interpolants differ by
    O(h^2 kappa)); dimensions above 3 return the lattice value unpolished. ``scratch``:
    buffers kept by the caller (:class:`MarginScratch`; the same result bit for bit).
    """
    h = grid.min_spacing
    win = POLISH_WINDOW_CELLS * h if window is None else float(window)
    fe = _flat(phi_e)
    if scratch is None:
        fps, psi = _stacked(phi_ps), np.empty(fe.size)
    else:
        fps, psi = scratch.stacked(phi_ps), scratch.usable(fe.size)
    _usable_field(fe, fps, float(r), psi)
    cand = np.argpartition(psi, 4)[:5]
    shape, lower, spacing = grid.kernel_args
    d = grid.dimension
    x = np.empty(d)
    offs = _sub_lattice(tuple(grid.spacing))
    val = _refine_margin(fe, fps, float(r), psi, cand, shape, lower,
                         np.array(grid.upper, float), spacing, grid.axes_array, offs, x)
    if val <= -win or d > 3:
        return float(val), x, False
    fields = [np.asarray(phi_e), *(np.asarray(p) for p in phi_ps)]

    results: list[tuple[float, NDArray[np.float64]] | None] = [None] * len(cand)
    order = itertools.count()            # next() is atomic under the GIL

    def polish() -> None:
        # each thread takes the next unpolished candidate (their costs differ up to ~5x)
        while (k := next(order)) < len(cand):
            results[k] = _polish_candidate(grid, fields, int(cand[k]), float(r), offs, h)

    # the candidates' polishes are independent (the kernels release the GIL): here and in
    # the worker thread at once, then reduced in the original order as before
    if len(cand) >= 2:
        other = _POLISH_POOL.submit(polish)
        polish()
        if not other.cancel():          # not started (the worker busy elsewhere): not needed
            other.result()
    else:
        polish()
    best_v, best_x = np.inf, x
    for res in results:
        assert res is not None
        v, xp = res
        if v < best_v:
            best_v, best_x = v, xp
    return float(best_v), best_x, True


def usable_value_at(grid: Grid, phi_e: NDArray[np.float64],
                    phi_ps: list[NDArray[np.float64]], r: float, x: NDArray[np.float64]
                    ) -> float:
    """``max(phi_E, r - min_i phi_P^i)`` at the point ``x`` on the Catmull-Rom
    interpolants of the fields, the function :func:`usable_margin_subcell` polishes
    (:mod:`.subcell_minimax`; beyond a wall the same linear extrapolation). Negative: ``x``
    is in the interpolated usable set, which is then not empty (eq. 86), so the sub-cell
    test's minimum there is negative too. Reads the 4^d nodes of ``x``'s stencil only."""
    shape, lower, spacing = grid.kernel_args
    s = np.clip((np.asarray(x, float) - lower) / spacing, 0.0, shape - 1.0)
    i0 = np.minimum(np.floor(s).astype(np.int64), shape - 2)
    lo_i = np.maximum(i0 - 1, 0)
    hi_i = np.minimum(i0 + 3, shape)
    box = tuple(slice(int(a), int(b)) for a, b in zip(lo_i, hi_i))
    fields = [phi_e, *phi_ps]
    F = np.empty((len(fields), int(np.prod(hi_i - lo_i))))
    for m, f in enumerate(fields):
        F[m] = np.asarray(f)[box].reshape(-1)
    return float(value_at(F, float(r), np.asarray(x, float), hi_i - lo_i,
                          lower + lo_i * spacing, spacing))


#: the one worker thread of :func:`usable_margin_subcell`'s polishes (used when there are
#: at least two candidates; a job never submits another, so concurrent callers only queue,
#: and a caller whose job has not started polishes every candidate itself)
_POLISH_POOL = ThreadPoolExecutor(1, thread_name_prefix="polish")


def polish_from_point(grid: Grid, phi_e: NDArray[np.float64],
                      phi_ps: list[NDArray[np.float64]], r: float, x: NDArray[np.float64]
                      ) -> tuple[float, NDArray[np.float64]]:
    """The sub-cell test's polish (:func:`~.subcell_minimax.polish_patch`, on the patch
    around the node nearest ``x``, moved as the test moves it) started at the point ``x``
    itself: a local minimum of the interpolated ``psi`` whose value is at most
    :func:`usable_value_at` there (the descent keeps only steps that lower it); the value
    and the point."""
    fields = [np.asarray(phi_e), *(np.asarray(p) for p in phi_ps)]
    shape, lower, spacing = grid.kernel_args
    centre = np.clip(np.rint((np.asarray(x, float) - lower) / spacing), 0, shape - 1)
    c = int(np.ravel_multi_index(tuple(centre.astype(np.int64)), grid.shape))
    return _polish_candidate(grid, fields, c, float(r), np.zeros((1, grid.dimension)),
                             grid.min_spacing, start=np.asarray(x, float))


def _polish_candidate(grid: Grid, fields: list[NDArray[np.float64]], c: int, r: float,
                      offs: NDArray[np.float64], h: float,
                      start: NDArray[np.float64] | None = None
                      ) -> tuple[float, NDArray[np.float64]]:
    """:func:`~.subcell_minimax.polish_patch` from node ``c`` (flat index) on the patch
    around it, moved while the optimum sits near an edge that is not the grid's; the value
    and the point. ``start``: begin at this point (then ``offs`` is ``[0]``), not at the
    node."""
    shape, lower, spacing = grid.kernel_args
    d = grid.dimension
    centre = np.array(np.unravel_index(c, grid.shape))
    node, seeds = (lower + centre * spacing if start is None else start), offs
    for _ in range(4):
        lo_i = np.maximum(centre - PATCH_CELLS, 0)
        hi_i = np.minimum(centre + PATCH_CELLS + 1, shape)
        box = tuple(slice(int(a), int(b)) for a, b in zip(lo_i, hi_i))
        F = np.ascontiguousarray(np.stack([f[box].reshape(-1) for f in fields]),
                                 dtype=float)
        p_lower = lower + lo_i * spacing
        v, xp = polish_patch(F, (hi_i - lo_i).astype(np.int64), p_lower, spacing,
                             r, node, seeds, h)
        # near a patch edge that is not the grid's the cubic stencil is extrapolated:
        # move the patch there and polish on from the point found
        cells = (xp - p_lower) / spacing
        edge = ((cells < 2) & (lo_i > 0)) | ((cells > hi_i - lo_i - 3) & (hi_i < shape))
        if not np.any(edge):
            break
        centre = np.rint((xp - lower) / spacing).astype(np.int64)
        node, seeds = xp, np.zeros((1, d))
    return v, xp
