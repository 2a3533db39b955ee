"""The 3D narrow band (section 5.4.1): the nodes within ``k`` cells of the zero level.

The band of :mod:`.narrow_band` in 3D, with the same rules (read that module's docstring
for why): the band is geometric - the nodes within Chebyshev distance ``k`` (cells) of an
interface node (a node whose sign differs from one of its 6 neighbours) - and is found
again before every step; values are clamped to ``[-beta, beta]`` (``beta = k h``) so that
nodes off the band are flat; the CFL step is taken over the band only
(:func:`.kernels_3d.rate_3d`), and the fused TVD-RK stages visit the band's flat indices
(:func:`.kernels_3d.stage_3d`).

The Chebyshev dilation by ``k`` is separable: a node is in the band iff along x within
``k`` there is a node that, along y within ``k``, has a node that, along z within ``k``,
is an interface node. :func:`build_band_3d` runs the three 1D passes inside the bounding
box of the interface nodes grown by ``k``, with one byte of flags per node as scratch, so a
rebuild costs that box, not the grid.
"""

from __future__ import annotations

import sys
from concurrent.futures import ThreadPoolExecutor

import numba as nb
import numpy as np
from numpy.typing import NDArray

_BIG = 1 << 30


@nb.njit(cache=True, nogil=True)
def _interface(phi, i, j, k, nx, ny, nz):  # pragma: no cover - compiled
    """Whether the sign of ``phi > 0`` at (i, j, k) differs from a 6-neighbour's."""
    f = phi[i, j, k] > 0.0
    return ((i > 0 and (phi[i - 1, j, k] > 0.0) != f) or
            (i < nx - 1 and (phi[i + 1, j, k] > 0.0) != f) or
            (j > 0 and (phi[i, j - 1, k] > 0.0) != f) or
            (j < ny - 1 and (phi[i, j + 1, k] > 0.0) != f) or
            (k > 0 and (phi[i, j, k - 1] > 0.0) != f) or
            (k < nz - 1 and (phi[i, j, k + 1] > 0.0) != f))


@nb.njit(cache=True, nogil=True)
def build_band_3d(phi, kc, box, flags):  # pragma: no cover - compiled
    """Flat C-order indices (ascending) of the nodes within Chebyshev distance ``kc`` of
    an interface node of ``phi``.

    ``box = [i0, i1, j0, j1, k0, k1]`` (half-open) bounds the search for interface nodes
    and is replaced by the bounding box of the band found (zeros if there is none).
    ``flags``: grid-shaped uint8 scratch; only the new box is written, and a pass reads
    only what an earlier pass of this call wrote (bit 3: interface node, bit 0: one within
    ``kc`` along z, bit 1: ... then along y, bit 2: ... then along x = in the band).
    """
    nx, ny, nz = phi.shape
    i0, i1 = max(box[0], 0), min(box[1], nx)
    j0, j1 = max(box[2], 0), min(box[3], ny)
    k0, k1 = max(box[4], 0), min(box[5], nz)
    fi0, fi1, fj0, fj1, fk0, fk1 = nx, -1, ny, -1, nz, -1
    for i in range(i0, i1):
        for j in range(j0, j1):
            for k in range(k0, k1):
                if _interface(phi, i, j, k, nx, ny, nz):
                    fi0, fi1 = min(fi0, i), max(fi1, i)
                    fj0, fj1 = min(fj0, j), max(fj1, j)
                    fk0, fk1 = min(fk0, k), max(fk1, k)
    if fi1 < 0:
        for q in range(6):
            box[q] = 0
        return np.empty(0, np.int64)
    r0, r1 = max(fi0 - kc, 0), min(fi1 + kc + 1, nx)
    c0, c1 = max(fj0 - kc, 0), min(fj1 + kc + 1, ny)
    d0, d1 = max(fk0 - kc, 0), min(fk1 + kc + 1, nz)
    # pass z: lines (i, j) of the interface box, over the band box's z range
    for i in range(fi0, fi1 + 1):
        for j in range(fj0, fj1 + 1):
            last = -_BIG
            for k in range(d0, d1):
                iface = fk0 <= k <= fk1 and _interface(phi, i, j, k, nx, ny, nz)
                if iface:
                    last = k
                flags[i, j, k] = (8 if iface else 0) | (1 if k - last <= kc else 0)
            last = _BIG
            for k in range(d1 - 1, d0 - 1, -1):
                if flags[i, j, k] & 8:
                    last = k
                if last - k <= kc:
                    flags[i, j, k] |= 1
    # pass y: for i of the interface box, over the band box's (y, z); sources j in it only
    last_y = np.empty(d1 - d0, np.int64)
    for i in range(fi0, fi1 + 1):
        last_y[:] = -_BIG
        for j in range(c0, c1):
            src = fj0 <= j <= fj1
            for k in range(d0, d1):
                f = flags[i, j, k] if src else 0
                if f & 1:
                    last_y[k - d0] = j
                f &= 0xFD
                if j - last_y[k - d0] <= kc:
                    f |= 2
                flags[i, j, k] = f
        last_y[:] = _BIG
        for j in range(c1 - 1, c0 - 1, -1):
            src = fj0 <= j <= fj1
            for k in range(d0, d1):
                if src and flags[i, j, k] & 1:
                    last_y[k - d0] = j
                if last_y[k - d0] - j <= kc:
                    flags[i, j, k] |= 2
    # pass x: over the band box; sources i in the interface box only
    last_x = np.empty((c1 - c0, d1 - d0), np.int64)
    last_x[:] = -_BIG
    for i in range(r0, r1):
        src = fi0 <= i <= fi1
        for j in range(c0, c1):
            for k in range(d0, d1):
                f = flags[i, j, k] if src else 0
                if f & 2:
                    last_x[j - c0, k - d0] = i
                f &= 0xFB
                if i - last_x[j - c0, k - d0] <= kc:
                    f |= 4
                flags[i, j, k] = f
    last_x[:] = _BIG
    n = 0
    for i in range(r1 - 1, r0 - 1, -1):
        src = fi0 <= i <= fi1
        for j in range(c0, c1):
            for k in range(d0, d1):
                if src and flags[i, j, k] & 2:
                    last_x[j - c0, k - d0] = i
                if last_x[j - c0, k - d0] - i <= kc:
                    flags[i, j, k] |= 4
                if flags[i, j, k] & 4:
                    n += 1
    idx = np.empty(n, np.int64)
    m = 0
    for i in range(r0, r1):
        for j in range(c0, c1):
            for k in range(d0, d1):
                if flags[i, j, k] & 4:
                    idx[m] = (i * ny + j) * nz + k
                    m += 1
    box[0], box[1], box[2], box[3], box[4], box[5] = r0, r1, c0, c1, d0, d1
    return idx


class Band3D:
    """The band of one 3D front: flat indices, search box and scratch (reused every step).

    ``scratch`` equals the last returned phi (``last``) off the band, so a stage needs no
    copy of the whole grid (as :class:`.narrow_band.Band`). The output of a step is a
    recycled grid array as well (:meth:`output`): the array returned three steps ago, once
    nobody but the band holds it, brought up to date on the nodes the two steps since
    wrote (their bands), so a step costs its band's nodes, not the grid's.
    """

    #: steps between a returned array and its reuse as an output: the caller may still
    #: hold the previous step's arrays (a game keeps ``prev`` for the capture test)
    RECYCLE_AFTER = 3

    def __init__(self, shape: tuple[int, ...], k: int) -> None:
        self.k = k
        self.shape = tuple(int(n) for n in shape)
        self.flags = np.zeros(self.shape, np.uint8)
        self.box = np.array([0, shape[0], 0, shape[1], 0, shape[2]], np.int64)
        self.idx: NDArray[np.int64] = np.empty(0, np.int64)
        self.n = 0
        self.scratch = np.empty(self.shape)
        self.last: NDArray[np.float64] | None = None
        # arrays returned by the last steps (oldest first) and the band each step wrote
        self._returned: list[NDArray[np.float64]] = []
        self._written: list[NDArray[np.int64]] = []
        #: outputs that were recycled arrays (not copies), for the tests and benchmarks
        self.recycled = 0

    def rebuild(self, phi: NDArray[np.float64]) -> int:
        """Find the band of ``phi`` again (a front moves < 1 cell per step: the search
        box is the previous band's grown by 2 cells; the whole grid the first time and
        whenever ``phi`` is not the continuation of the last returned field - another
        front may have taken this band, as when a propagator's list of fronts shrinks,
        and its box need not hold this front)."""
        b = self.box
        if phi is not self.last:      # not a continuation: nothing returned can be reused
            self._returned.clear()
            self._written.clear()
            b[:] = 0
        if b[1] > b[0]:
            b[0::2] -= 2
            b[1::2] += 2
        else:
            b[:] = (0, self.shape[0], 0, self.shape[1], 0, self.shape[2])
        self.idx = build_band_3d(phi, self.k, b, self.flags)
        self.n = len(self.idx)
        return self.n

    def output(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """A grid array equal to ``p`` (this band's ``last``) off the band, for the step's
        stages to write the band into: the array returned :data:`RECYCLE_AFTER` steps ago
        if only this band still refers to it (``sys.getrefcount``: the list, the local
        name and the call's argument), updated from ``p`` on the nodes the steps since
        wrote; otherwise ``p.copy()``."""
        if len(self._returned) == self.RECYCLE_AFTER and p is self.last:
            old = self._returned.pop(0)
            if sys.getrefcount(old) == 2:        # the name ``old`` and the argument
                for idx in self._written:
                    _copy_nodes(p.reshape(-1), old.reshape(-1), idx)
                self.recycled += 1
                return old
        return p.copy()

    def returned(self, new: NDArray[np.float64]) -> None:
        """Record ``new`` as this step's result (written on :attr:`idx`)."""
        self._returned.append(new)
        self._written.append(self.idx)
        del self._returned[:-self.RECYCLE_AFTER]
        del self._written[:-(self.RECYCLE_AFTER - 1)]

    def copy_to(self, src: NDArray[np.float64], dst: NDArray[np.float64]) -> None:
        """``dst <- src`` on the band's nodes."""
        _copy_nodes(src.reshape(-1), dst.reshape(-1), self.idx)


@nb.njit(cache=True, nogil=True)
def _copy_nodes(src, dst, idx):  # pragma: no cover - compiled
    """``dst[idx] = src[idx]`` on flat arrays (no temporary, GIL released)."""
    for m in range(idx.shape[0]):
        q = idx[m]
        dst[q] = src[q]


def rebuild_bands(bands: list[Band3D], phis: list[NDArray[np.float64]],
                  pool: ThreadPoolExecutor | None) -> None:
    """:meth:`Band3D.rebuild` of every front, in ``pool``'s threads if one is given (the
    compiled build releases the GIL; each front has its own band and scratch)."""
    if pool is None or len(bands) < 2:
        for b, p in zip(bands, phis):
            b.rebuild(p)
        return
    jobs = [pool.submit(b.rebuild, p) for b, p in zip(bands[1:], phis[1:])]
    bands[0].rebuild(phis[0])
    for job in jobs:
        job.result()
