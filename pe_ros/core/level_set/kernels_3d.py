"""The compiled 3D stage of eqs. (114)-(117): one fused TVD-RK stage and the CFL rate.

The 3D counterparts of :func:`.hamiltonian.rhs_2d` and :func:`.narrow_band.band_stage`,
written once for the dense grid and the narrow band (chapter 5, section 5.4.1): a kernel
visits the positions ``m0 <= m < m1`` of the flat node indices ``idx`` (the band of
:mod:`.narrow_band_3d`, ascending) or, with an empty ``idx``, the flat indices
``m0 .. m1 - 1`` themselves (dense, C order). Disjoint ranges can run in threads at once
(the kernels release the GIL); each node's update reads ``cur`` and writes only its own
``out``, so the result does not depend on the split. Per node it computes the same scheme as
the numpy reference (:func:`.upwind.one_sided`, :func:`.hamiltonian.numerical_hamiltonian`):
ENO2 / WENO5 one-sided derivatives along each axis (:func:`.upwind.derivs_1d`), the
closed-form upwind or the local Lax-Friedrichs flux of ``H = u_bar |p| + p . w`` (eq. 114;
eq. 116 when ``speed`` holds eq. 117's v~ per node), and the Shu-Osher stage
``out = a base + (1 - a) (cur + dt L(cur))`` clamped to ``[-beta, beta]``.

Ghost values follow :mod:`.boundary` on the fly (no padded copy): the stencil of a node
reads ghost nodes along one axis at a time, which is all :func:`.boundary.pad` defines
there. One specialisation serves every problem: the grid spacing ``h`` is an array of 3,
the flow ``w`` a C-ordered ``grid + (3,)`` array (zero in obstacles), ``speed`` a
grid-shaped array, the scheme / Hamiltonian / boundary rule integer codes.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .narrow_band_3d import ijk_after
from .upwind import derivs_1d, weno5

#: ``beta`` for an unclamped (dense) stage: finite, since the kernels use fastmath
UNCLAMPED = float(np.finfo(np.float64).max)


@nb.njit(cache=True)
def ghost_3d(p, i, j, k, axis, mode):  # pragma: no cover - compiled
    """phi at node (i, j, k), ghost rule ``mode`` (:data:`.boundary.BC_CODE`) beyond the
    wall along ``axis`` only (the other two indices are inside the grid)."""
    nx, ny, nz = p.shape
    if axis == 0:
        if 0 <= i < nx:
            return p[i, j, k]
        if mode == 2:
            return p[i % nx, j, k]
        if i < 0:
            s = p[0, j, k] - p[1, j, k]
            return p[0, j, k] + (-i) * (abs(s) if mode == 0 else s)
        s = p[nx - 1, j, k] - p[nx - 2, j, k]
        return p[nx - 1, j, k] + (i - nx + 1) * (abs(s) if mode == 0 else s)
    if axis == 1:
        if 0 <= j < ny:
            return p[i, j, k]
        if mode == 2:
            return p[i, j % ny, k]
        if j < 0:
            s = p[i, 0, k] - p[i, 1, k]
            return p[i, 0, k] + (-j) * (abs(s) if mode == 0 else s)
        s = p[i, ny - 1, k] - p[i, ny - 2, k]
        return p[i, ny - 1, k] + (j - ny + 1) * (abs(s) if mode == 0 else s)
    if 0 <= k < nz:
        return p[i, j, k]
    if mode == 2:
        return p[i, j, k % nz]
    if k < 0:
        s = p[i, j, 0] - p[i, j, 1]
        return p[i, j, 0] + (-k) * (abs(s) if mode == 0 else s)
    s = p[i, j, nz - 1] - p[i, j, nz - 2]
    return p[i, j, nz - 1] + (k - nz + 1) * (abs(s) if mode == 0 else s)


@nb.njit(cache=True)
def wall_derivs_3d(p, i, j, k, axis, h, scheme, mode):  # pragma: no cover - compiled
    """(D^-phi, D^+phi) along ``axis`` at a node within 3 nodes of a wall: the stencil's
    values through :func:`ghost_3d` (the interior fast path reads them directly)."""
    a, b, c = (1 if axis == 0 else 0), (1 if axis == 1 else 0), (1 if axis == 2 else 0)
    return derivs_1d(ghost_3d(p, i - 3 * a, j - 3 * b, k - 3 * c, axis, mode),
                     ghost_3d(p, i - 2 * a, j - 2 * b, k - 2 * c, axis, mode),
                     ghost_3d(p, i - a, j - b, k - c, axis, mode), p[i, j, k],
                     ghost_3d(p, i + a, j + b, k + c, axis, mode),
                     ghost_3d(p, i + 2 * a, j + 2 * b, k + 2 * c, axis, mode),
                     ghost_3d(p, i + 3 * a, j + 3 * b, k + 3 * c, axis, mode), h, scheme)


@nb.njit(cache=True, inline="always")
def flux_3d(dxm, dxp, dym, dyp, dzm, dzp, ax, ay, az, u, ham):  # pragma: no cover
    """Numerical Hamiltonian at one node (eq. 114): ``ham == 0`` the closed-form upwind
    (Godunov) flux of ``u |grad phi| + grad phi . w``, otherwise local Lax-Friedrichs with
    dissipation ``u + |w_k|`` per axis (:func:`.hamiltonian.flux_2d` with a third axis)."""
    if ham == 0:
        gx = max(max(dxm, 0.0) ** 2, min(dxp, 0.0) ** 2)
        gy = max(max(dym, 0.0) ** 2, min(dyp, 0.0) ** 2)
        gz = max(max(dzm, 0.0) ** 2, min(dzp, 0.0) ** 2)
        h = u * np.sqrt(gx + gy + gz)
        return (h + (dxm * ax if ax > 0.0 else dxp * ax) + (dym * ay if ay > 0.0 else dyp * ay)
                + (dzm * az if az > 0.0 else dzp * az))
    px = 0.5 * (dxm + dxp)
    py = 0.5 * (dym + dyp)
    pz = 0.5 * (dzm + dzp)
    h = u * np.sqrt(px * px + py * py + pz * pz) + ax * px + ay * py + az * pz
    return h - 0.5 * ((u + abs(ax)) * (dxp - dxm) + (u + abs(ay)) * (dyp - dym)
                      + (u + abs(az)) * (dzp - dzm))


#: fast-math flags of the chunk loop: no FMA contraction and no reassociation, so that its
#: SIMD body and its scalar remainder round alike and a node's value does not depend on
#: where a chunk (or a thread's share of the nodes) starts
EXACT_LANES = {"nnan", "ninf", "nsz", "arcp"}

# WENO5 of :mod:`.upwind`, compiled to be inlined into the chunk loop (numpy's error
# model: a division compiles without Python's zero test, which would keep the loop from
# SIMD; no denominator can be zero, the WENO weights carry eps >= 1e-40)
_weno5 = nb.njit(inline="always", fastmath=EXACT_LANES, error_model="numpy")(weno5.py_func)


#: nodes gathered per chunk (rows of :func:`_chunk_stage`'s ``S``; 128 x 24
#: doubles stay in L1)
CHUNK = 128


@nb.njit(inline="always", fastmath=EXACT_LANES, error_model="numpy")
def _weno5_pass(S, n, r, h, D, d):  # pragma: no cover - compiled
    """``D[d], D[d + 1]`` = WENO5 D^-phi, D^+phi of the ``n`` gathered nodes along the
    axis whose stencil is in rows ``r .. r + 5`` of ``S`` (row 18: the centre)."""
    for t in range(n):
        f0 = S[18, t]
        d1 = (S[r + 1, t] - S[r, t]) / h
        d2 = (S[r + 2, t] - S[r + 1, t]) / h
        d3 = (f0 - S[r + 2, t]) / h
        d4 = (S[r + 3, t] - f0) / h
        d5 = (S[r + 4, t] - S[r + 3, t]) / h
        d6 = (S[r + 5, t] - S[r + 4, t]) / h
        D[d, t] = _weno5(d1, d2, d3, d4, d5)
        D[d + 1, t] = _weno5(d6, d5, d4, d3, d2)


@nb.njit(cache=True, fastmath=EXACT_LANES, nogil=True, error_model="numpy")
def _chunk_stage(S, n, a, dt, h, beta, D, R):  # pragma: no cover - compiled
    """WENO5 with the upwind flux at ``n`` gathered nodes: ``R[t]`` = the stage at node
    ``S[:, t]`` (rows 6 ax .. 6 ax + 5: the stencil along axis ``ax`` without the centre,
    18 phi, 19-21 w, 22 u_bar, 23 base); ``D`` (6, CHUNK) scratch for D^-phi, D^+phi.
    Loops over rows only, one per axis with its row numbers fixed, so they compile to
    SIMD (the presets' scheme; the others take :func:`_wall_stage`)."""
    _weno5_pass(S, n, 0, h[0], D, 0)
    _weno5_pass(S, n, 6, h[1], D, 2)
    _weno5_pass(S, n, 12, h[2], D, 4)
    for t in range(n):
        v = S[18, t] - dt * flux_3d(D[0, t], D[1, t], D[2, t], D[3, t], D[4, t], D[5, t],
                                    S[19, t], S[20, t], S[21, t], S[22, t], 0)
        # a = 0 leaves v as it is (0 * base = +-0), without a branch in the loop
        v = a * S[23, t] + (1.0 - a) * v
        R[t] = min(max(v, -beta), beta)


@nb.njit(inline="always")
def _gather_ghosts(cur, c, q, i, j, k, mode, S, n):  # pragma: no cover - compiled
    """Rows 0-17 of ``S[:, n]`` for a node within 3 nodes of a wall: its stencil along each
    axis directly or, along an axis where it leaves the grid, through the ghost rule
    (:func:`ghost_3d`, the values :func:`wall_derivs_3d` reads), so that
    :func:`_chunk_stage` updates it like an interior node."""
    nx, ny, nz = cur.shape
    nyz = ny * nz
    for s in range(3):
        if 3 <= i < nx - 3:
            S[s, n] = c[q - (3 - s) * nyz]
            S[3 + s, n] = c[q + (s + 1) * nyz]
        else:
            S[s, n] = ghost_3d(cur, i - 3 + s, j, k, 0, mode)
            S[3 + s, n] = ghost_3d(cur, i + 1 + s, j, k, 0, mode)
        if 3 <= j < ny - 3:
            S[6 + s, n] = c[q - (3 - s) * nz]
            S[9 + s, n] = c[q + (s + 1) * nz]
        else:
            S[6 + s, n] = ghost_3d(cur, i, j - 3 + s, k, 1, mode)
            S[9 + s, n] = ghost_3d(cur, i, j + 1 + s, k, 1, mode)
        if 3 <= k < nz - 3:
            S[12 + s, n] = c[q - (3 - s)]
            S[15 + s, n] = c[q + (s + 1)]
        else:
            S[12 + s, n] = ghost_3d(cur, i, j, k - 3 + s, 2, mode)
            S[15 + s, n] = ghost_3d(cur, i, j, k + 1 + s, 2, mode)


@nb.njit(cache=True, fastmath=True, nogil=True)
def _wall_stage(cur, base, a, dt, speed, w, h, scheme, ham, mode, beta, i, j, ka, kb,
                out):  # pragma: no cover - compiled
    """The stage on the nodes ``(i, j, ka .. kb - 1)``, any of them within 3 nodes of a
    wall: each axis's stencil directly or, along an axis where it leaves the grid,
    through the ghost rule (:func:`wall_derivs_3d`)."""
    nx, ny, nz = cur.shape
    hx, hy, hz = h[0], h[1], h[2]
    for k in range(ka, kb):
        f0 = cur[i, j, k]
        if 3 <= i < nx - 3:
            dxm, dxp = derivs_1d(cur[i - 3, j, k], cur[i - 2, j, k], cur[i - 1, j, k], f0,
                                 cur[i + 1, j, k], cur[i + 2, j, k], cur[i + 3, j, k], hx,
                                 scheme)
        else:
            dxm, dxp = wall_derivs_3d(cur, i, j, k, 0, hx, scheme, mode)
        if 3 <= j < ny - 3:
            dym, dyp = derivs_1d(cur[i, j - 3, k], cur[i, j - 2, k], cur[i, j - 1, k], f0,
                                 cur[i, j + 1, k], cur[i, j + 2, k], cur[i, j + 3, k], hy,
                                 scheme)
        else:
            dym, dyp = wall_derivs_3d(cur, i, j, k, 1, hy, scheme, mode)
        if 3 <= k < nz - 3:
            dzm, dzp = derivs_1d(cur[i, j, k - 3], cur[i, j, k - 2], cur[i, j, k - 1], f0,
                                 cur[i, j, k + 1], cur[i, j, k + 2], cur[i, j, k + 3], hz,
                                 scheme)
        else:
            dzm, dzp = wall_derivs_3d(cur, i, j, k, 2, hz, scheme, mode)
        v = f0 - dt * flux_3d(dxm, dxp, dym, dyp, dzm, dzp, w[i, j, k, 0], w[i, j, k, 1],
                              w[i, j, k, 2], speed[i, j, k], ham)
        if a != 0.0:
            v = a * base[i, j, k] + (1.0 - a) * v
        out[i, j, k] = min(max(v, -beta), beta)


@nb.njit(cache=True, nogil=True)
def stage_3d(cur, base, a, dt, speed, w, h, scheme, ham, mode, beta, idx, m0, m1,
             out):  # pragma: no cover - compiled
    """One fused TVD-RK stage, ``out = a base + (1 - a) (cur + dt L(cur))`` clamped to
    ``[-beta, beta]``, ``L = -H(X, grad phi)`` (eq. 114), at the nodes ``idx[m0:m1]``
    (flat C-order indices, ascending) or, if ``idx`` is empty, at the flat indices
    ``m0 .. m1 - 1``. Other nodes of ``out`` are not touched. ``cur``, ``base``,
    ``speed``, ``out``: grid-shaped; ``w``: ``grid + (3,)``; ``h``: spacing per axis (3,).

    With WENO5 and the upwind flux, every node is gathered in chunks of :data:`CHUNK` and
    updated by :func:`_chunk_stage`, a node within 3 nodes of a wall with its stencil
    through the ghost rule (:func:`_gather_ghosts`); the nodes of the other schemes go in
    runs of a z line to :func:`_wall_stage` (the same arithmetic, with the ghost rule where
    a stencil leaves the grid).
    """
    nx, ny, nz = cur.shape
    nyz = ny * nz
    c = cur.reshape(-1)
    b = base.reshape(-1)
    o = out.reshape(-1)
    uf = speed.reshape(-1)
    wf = w.reshape(-1, 3)
    S = np.empty((24, CHUNK))
    D = np.empty((6, CHUNK))
    R = np.empty(CHUNK)
    Q = np.empty(CHUNK, np.int64)
    chunked = scheme == 2 and ham == 0
    dense = idx.shape[0] == 0
    i = j = k = 0
    q_prev = -2
    n = 0
    wi = wj = wk0 = wk1 = 0            # a pending run of wall nodes (i, j, k0 .. k1 - 1)
    for m in range(m0, m1):
        q = m if dense else idx[m]
        i, j, k = ijk_after(q, q_prev, i, j, k, nyz, nz)
        q_prev = q
        if not chunked:
            if wk1 > wk0 and (wi != i or wj != j or wk1 != k):
                _wall_stage(cur, base, a, dt, speed, w, h, scheme, ham, mode, beta, wi, wj,
                            wk0, wk1, out)
                wk1 = wk0
            if wk1 == wk0:
                wi, wj, wk0, wk1 = i, j, k, k
            wk1 += 1
            continue
        if 3 <= i < nx - 3 and 3 <= j < ny - 3 and 3 <= k < nz - 3:
            for s in range(3):
                S[s, n] = c[q - (3 - s) * nyz]
                S[3 + s, n] = c[q + (s + 1) * nyz]
                S[6 + s, n] = c[q - (3 - s) * nz]
                S[9 + s, n] = c[q + (s + 1) * nz]
                S[12 + s, n] = c[q - (3 - s)]
                S[15 + s, n] = c[q + (s + 1)]
        else:
            _gather_ghosts(cur, c, q, i, j, k, mode, S, n)
        for s in range(3):
            S[19 + s, n] = wf[q, s]
        S[18, n] = c[q]
        S[22, n] = uf[q]
        S[23, n] = b[q]
        Q[n] = q
        n += 1
        if n == CHUNK:
            _chunk_stage(S, n, a, dt, h, beta, D, R)
            for t in range(n):
                o[Q[t]] = R[t]
            n = 0
    if n:
        _chunk_stage(S, n, a, dt, h, beta, D, R)
        for t in range(n):
            o[Q[t]] = R[t]
    if wk1 > wk0:
        _wall_stage(cur, base, a, dt, speed, w, h, scheme, ham, mode, beta, wi, wj, wk0, wk1,
                    out)


@nb.njit(cache=True, nogil=True)
def rate_3d(speed, w, h, idx, mode):  # pragma: no cover - compiled
    """Max of the CFL rate [1/s] over the nodes ``idx``, or over every node if ``idx`` is
    empty (the band's adaptive step, section 5.4.1): ``mode`` 0 (``cfl_rate="axes"``)
    ``sum_i (u_bar + |w_i|) / h_i``; 1 (``"directional"``) ``u_bar |1/h|_2 + sum_i |w_i| /
    h_i``, the least bound of ``sum_i |u_bar n_i + w_i| / h_i`` over unit normals ``n``
    (:attr:`.settings.LevelSetSettings.cfl_rate`)."""
    sf = speed.reshape(-1)
    wf = w.reshape(-1, 3)
    dense = idx.shape[0] == 0
    count = sf.shape[0] if dense else idx.shape[0]
    inv = np.sqrt(1.0 / (h[0] * h[0]) + 1.0 / (h[1] * h[1]) + 1.0 / (h[2] * h[2]))
    r = 0.0
    for m in range(count):
        q = m if dense else idx[m]
        u = sf[q]
        if mode == 0:
            s = ((u + abs(wf[q, 0])) / h[0] + (u + abs(wf[q, 1])) / h[1]
                 + (u + abs(wf[q, 2])) / h[2])
        else:
            s = u * inv + abs(wf[q, 0]) / h[0] + abs(wf[q, 1]) / h[1] + abs(wf[q, 2]) / h[2]
        if s > r:
            r = s
    return r
