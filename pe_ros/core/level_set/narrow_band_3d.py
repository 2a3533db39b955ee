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
rebuild costs that box, not the grid. After a band step the interface nodes are found from
the last band's nodes (:func:`build_band_3d_next`: a node off the band was not written, so
every interface pair has a node in it), not by a scan of a box.
"""

from __future__ import annotations

import sys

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
    ``flags``: grid-shaped uint8 scratch; only the search box and the new box are written,
    and a pass reads only what an earlier pass of this call wrote (bit 3: interface node,
    bit 0: one within ``kc`` along z, bit 1: ... then along y, bit 2: ... then along x =
    in the band; :func:`_dilate_interface`).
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
                    flags[i, j, k] = 8
                    fi0, fi1 = min(fi0, i), max(fi1, i)
                    fj0, fj1 = min(fj0, j), max(fj1, j)
                    fk0, fk1 = min(fk0, k), max(fk1, k)
                else:
                    flags[i, j, k] = 0
    if fi1 < 0:
        for q in range(6):
            box[q] = 0
        return np.empty(0, np.int64)
    return _dilate_interface(kc, box, flags, fi0, fi1, fj0, fj1, fk0, fk1)


@nb.njit(cache=True, nogil=True)
def _dilate_interface(kc, box, flags, fi0, fi1, fj0, fj1, fk0, fk1):  # pragma: no cover
    """The band of :func:`build_band_3d` from its interface nodes: bit 3 of ``flags`` set
    exactly at them inside their bounding box ``[fi0, fi1] x [fj0, fj1] x [fk0, fk1]``
    (inclusive; the rest of ``flags`` may be stale). The y and x passes are sliding counts
    of their window's sources along their axis (``cnt > 0``: a source within ``kc``) over
    whole z lines at once (no branch per node: they compile to SIMD)."""
    nx, ny, nz = flags.shape
    r0, r1 = max(fi0 - kc, 0), min(fi1 + kc + 1, nx)
    c0, c1 = max(fj0 - kc, 0), min(fj1 + kc + 1, ny)
    d0, d1 = max(fk0 - kc, 0), min(fk1 + kc + 1, nz)
    # pass z: lines (i, j) of the interface box, over the band box's z range; the sources
    # are the interface nodes (bit 3, written above inside the interface box)
    # (a line holds few of them: each marks its window, after the line is cleared)
    for i in range(fi0, fi1 + 1):
        for j in range(fj0, fj1 + 1):
            for k in range(d0, fk0):
                flags[i, j, k] = 0
            for k in range(fk0, fk1 + 1):
                flags[i, j, k] &= 8
            for k in range(fk1 + 1, d1):
                flags[i, j, k] = 0
            for k in range(fk0, fk1 + 1):
                if flags[i, j, k] & 8:
                    for kk in range(max(k - kc, d0), min(k + kc + 1, d1)):
                        flags[i, j, kk] |= 1
    # pass y: for i of the interface box, over the band box's (y, z); sources j in it only
    nd = d1 - d0
    cy = np.empty(nd, np.int32)
    for i in range(fi0, fi1 + 1):
        cy[:] = 0
        for j in range(max(c0 - kc, fj0), min(c0 + kc, fj1 + 1)):
            for k in range(nd):
                cy[k] += flags[i, j, d0 + k] & 1
        for j in range(c0, c1):
            ja, jb = j + kc, j - kc - 1
            if fj0 <= ja <= fj1:
                for k in range(nd):
                    cy[k] += flags[i, ja, d0 + k] & 1
            if fj0 <= jb <= fj1:
                for k in range(nd):
                    cy[k] -= flags[i, jb, d0 + k] & 1
            if fj0 <= j <= fj1:
                for k in range(nd):
                    flags[i, j, d0 + k] = (flags[i, j, d0 + k] & 0xFD) | (
                        2 if cy[k] > 0 else 0)
            else:
                for k in range(nd):
                    flags[i, j, d0 + k] = 2 if cy[k] > 0 else 0
    # pass x: over the band box; sources i in the interface box only
    nc = c1 - c0
    cx = np.zeros((nc, nd), np.int32)
    for i in range(max(r0 - kc, fi0), min(r0 + kc, fi1 + 1)):
        for j in range(nc):
            for k in range(nd):
                cx[j, k] += (flags[i, c0 + j, d0 + k] >> 1) & 1
    n = 0
    for i in range(r0, r1):
        ia, ib = i + kc, i - kc - 1
        if fi0 <= ia <= fi1:
            for j in range(nc):
                for k in range(nd):
                    cx[j, k] += (flags[ia, c0 + j, d0 + k] >> 1) & 1
        if fi0 <= ib <= fi1:
            for j in range(nc):
                for k in range(nd):
                    cx[j, k] -= (flags[ib, c0 + j, d0 + k] >> 1) & 1
        keep = 0xFB if fi0 <= i <= fi1 else 0
        for j in range(nc):
            for k in range(nd):
                b = 4 if cx[j, k] > 0 else 0
                flags[i, c0 + j, d0 + k] = (flags[i, c0 + j, d0 + k] & keep) | b
                n += b >> 2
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


@nb.njit(inline="always")
def ijk_after(q, q_prev, i, j, k, nyz, nz):  # pragma: no cover - compiled
    """(i, j, k) of the flat C-order index ``q``, given those of ``q_prev`` (the index
    before it in an ascending walk): the next node of the same z line without the two
    64-bit divisions, which cost most of a walk over a band's nodes."""
    if q == q_prev + 1 and k + 1 < nz:
        return i, j, k + 1
    i = q // nyz
    r = q - i * nyz
    j = r // nz
    return i, j, r - j * nz


@nb.njit(inline="always")
def _mark_pair(ff, bb, q, qq, i, j, k, ii, jj, kk):  # pragma: no cover - compiled
    """Flag the interface pair ``q``, ``qq`` (flat; (i, j, k), (ii, jj, kk)) and return
    the bounding box ``bb`` grown to hold both."""
    ff[q] = 8
    ff[qq] = 8
    return (min(bb[0], i, ii), max(bb[1], i, ii), min(bb[2], j, jj), max(bb[3], j, jj),
            min(bb[4], k, kk), max(bb[5], k, kk))


@nb.njit(cache=True, nogil=True)
def build_band_3d_next(phi, kc, prev, box, flags):  # pragma: no cover - compiled
    """:func:`build_band_3d` of ``phi`` when ``phi`` differs from the field whose band
    was ``prev`` (flat indices, ascending; ``box`` its bounding box, as that call left it)
    only on the nodes ``prev`` - a band step's output. Exactly the same band and box, but
    the interface nodes are found from ``prev`` instead of by a scan of a box: an
    interface pair (two 6-neighbours of opposite sign) either has a node that changed sign
    (in ``prev``, the only nodes written) or had opposite signs before (both interface
    nodes before, in ``prev``), so every pair has a node in ``prev`` - whatever the step
    moved the front by. ``flags`` as for :func:`build_band_3d` (and left as it leaves it).
    """
    nx, ny, nz = phi.shape
    if prev.shape[0] == 0:
        for q in range(6):
            box[q] = 0
        return np.empty(0, np.int64)
    nyz = ny * nz
    # the candidates (prev and its 6-neighbours) lie in prev's box grown by one node
    i0, i1 = max(box[0] - 1, 0), min(box[1] + 1, nx)
    j0, j1 = max(box[2] - 1, 0), min(box[3] + 1, ny)
    k0, k1 = max(box[4] - 1, 0), min(box[5] + 1, nz)
    for i in range(i0, i1):
        for j in range(j0, j1):
            for k in range(k0, k1):
                flags[i, j, k] = 0
    pf = phi.reshape(-1)
    ff = flags.reshape(-1)
    bb = (nx, -1, ny, -1, nz, -1)      # the interface nodes' bounding box (inclusive)
    i = j = k = 0
    q_prev = -2
    for m in range(prev.shape[0]):
        q = prev[m]
        i, j, k = ijk_after(q, q_prev, i, j, k, nyz, nz)
        q_prev = q
        f = pf[q] > 0.0
        # the six neighbours, unrolled (flat offsets); a pair of opposite signs marks both
        if i > 0 and (pf[q - nyz] > 0.0) != f:
            bb = _mark_pair(ff, bb, q, q - nyz, i, j, k, i - 1, j, k)
        if i < nx - 1 and (pf[q + nyz] > 0.0) != f:
            bb = _mark_pair(ff, bb, q, q + nyz, i, j, k, i + 1, j, k)
        if j > 0 and (pf[q - nz] > 0.0) != f:
            bb = _mark_pair(ff, bb, q, q - nz, i, j, k, i, j - 1, k)
        if j < ny - 1 and (pf[q + nz] > 0.0) != f:
            bb = _mark_pair(ff, bb, q, q + nz, i, j, k, i, j + 1, k)
        if k > 0 and (pf[q - 1] > 0.0) != f:
            bb = _mark_pair(ff, bb, q, q - 1, i, j, k, i, j, k - 1)
        if k < nz - 1 and (pf[q + 1] > 0.0) != f:
            bb = _mark_pair(ff, bb, q, q + 1, i, j, k, i, j, k + 1)
    fi0, fi1, fj0, fj1, fk0, fk1 = bb
    if fi1 < 0:
        for q in range(6):
            box[q] = 0
        return np.empty(0, np.int64)
    return _dilate_interface(kc, box, flags, fi0, fi1, fj0, fj1, fk0, fk1)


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
        #: ``last`` was re-initialised (written off the band too) without a sign change
        #: off the band: the next rebuild still starts from the band, but nothing
        #: returned before can be recycled (set by the propagator, used once)
        self.resumed = False
        # arrays returned by the last steps (oldest first) and the band each step wrote
        self._returned: list[NDArray[np.float64]] = []
        self._written: list[NDArray[np.int64]] = []
        #: outputs that were recycled arrays (not copies), for the tests and benchmarks
        self.recycled = 0

    def rebuild(self, phi: NDArray[np.float64]) -> int:
        """Find the band of ``phi`` again: from the last band's nodes
        (:func:`build_band_3d_next`, exact) when ``phi`` is the continuation of the last
        returned field (``last``: it differs from the field of the last rebuild only on
        the band the step wrote, or - :attr:`resumed` - its signs do); otherwise the
        whole grid is searched - the first time, after a re-initialisation that changed a
        sign off the band, or when another front has taken this band (as when a
        propagator's list of fronts shrinks), whose box need not hold this front."""
        b = self.box
        resumed, self.resumed = self.resumed, False
        if phi is not self.last or resumed:   # written off the band: nothing to recycle
            self._returned.clear()
            self._written.clear()
        if phi is not self.last or (resumed and not self.n):
            b[:] = 0
        elif self.n:   # the last step wrote only self.idx (or changed no sign off it):
            # its interface is found from it
            self.idx = build_band_3d_next(phi, self.k, self.idx, b, self.flags)
            self.n = len(self.idx)
            return self.n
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
def sign_changes_off_band(old, new, idx):  # pragma: no cover - compiled
    """How many nodes off the band ``idx`` (flat indices) have ``new > 0`` where
    ``old <= 0`` or the reverse (flat arrays of one shape): zero means the signs off the
    band are ``old``'s, so :func:`build_band_3d_next` from ``idx`` stays exact."""
    total = 0
    for q in range(old.shape[0]):
        if (old[q] > 0.0) != (new[q] > 0.0):
            total += 1
    for m in range(idx.shape[0]):
        q = idx[m]
        if (old[q] > 0.0) != (new[q] > 0.0):
            total -= 1
    return total


def clip_copy(phi: NDArray[np.float64], beta: float,
              scratch: NDArray[np.float64]) -> NDArray[np.float64]:
    """``np.clip(phi, -beta, beta)`` as a new array, also written into ``scratch`` (one
    pass, the GIL released)."""
    out = np.empty_like(phi)
    _clip_copy(phi.reshape(-1), beta, out.reshape(-1), scratch.reshape(-1))
    return out


@nb.njit(cache=True, nogil=True)
def _clip_copy(src, beta, out, scratch):  # pragma: no cover - compiled
    """``out = scratch = min(max(src, -beta), beta)`` on flat arrays (``np.clip``)."""
    for q in range(src.shape[0]):
        v = min(max(src[q], -beta), beta)
        out[q] = v
        scratch[q] = v


@nb.njit(cache=True, nogil=True)
def _copy_nodes(src, dst, idx):  # pragma: no cover - compiled
    """``dst[idx] = src[idx]`` on flat arrays (no temporary, GIL released)."""
    for m in range(idx.shape[0]):
        q = idx[m]
        dst[q] = src[q]
