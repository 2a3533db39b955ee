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

from .upwind import derivs_1d, eno2, weno5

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


# the 1D building blocks of :mod:`.upwind`, compiled to be inlined into the run loop
_weno5 = nb.njit(inline="always", fastmath=True)(weno5.py_func)
_eno2 = nb.njit(inline="always", fastmath=True)(eno2.py_func)


@nb.njit(inline="always", fastmath=True)
def _derivs(fm3, fm2, fm1, f0, fp1, fp2, fp3, h, scheme):  # pragma: no cover - compiled
    """:func:`.upwind.derivs_1d` with its WENO5 / ENO2 blocks inlined."""
    d1 = (fm2 - fm3) / h
    d2 = (fm1 - fm2) / h
    d3 = (f0 - fm1) / h
    d4 = (fp1 - f0) / h
    d5 = (fp2 - fp1) / h
    d6 = (fp3 - fp2) / h
    if scheme == 2:
        return _weno5(d1, d2, d3, d4, d5), _weno5(d6, d5, d4, d3, d2)
    if scheme == 1:
        return _eno2(d2, d3, d4, h), _eno2(d5, d4, d3, h)
    return d3, d4


@nb.njit(cache=True, fastmath=True, nogil=True)
def _run_stage(cur, base, a, dt, speed, w, h, scheme, ham, beta, i, j, ka, kb,
               out):  # pragma: no cover - compiled
    """The stage on the nodes ``(i, j, ka .. kb - 1)``, all at least 3 nodes from every
    wall: the stencils are read through 1D views of the z lines (no index arithmetic,
    no ghost tests per node; about 20 % faster than :func:`_wall_stage`)."""
    hx, hy, hz = h[0], h[1], h[2]
    xm3, xm2, xm1 = cur[i - 3, j, ka:kb], cur[i - 2, j, ka:kb], cur[i - 1, j, ka:kb]
    xp1, xp2, xp3 = cur[i + 1, j, ka:kb], cur[i + 2, j, ka:kb], cur[i + 3, j, ka:kb]
    ym3, ym2, ym1 = cur[i, j - 3, ka:kb], cur[i, j - 2, ka:kb], cur[i, j - 1, ka:kb]
    yp1, yp2, yp3 = cur[i, j + 1, ka:kb], cur[i, j + 2, ka:kb], cur[i, j + 3, ka:kb]
    zm3, zm2, zm1 = cur[i, j, ka - 3:kb - 3], cur[i, j, ka - 2:kb - 2], cur[i, j, ka - 1:kb - 1]
    zp1, zp2, zp3 = cur[i, j, ka + 1:kb + 1], cur[i, j, ka + 2:kb + 2], cur[i, j, ka + 3:kb + 3]
    c0, wl, ul = cur[i, j, ka:kb], w[i, j, ka:kb], speed[i, j, ka:kb]
    bl, ol = base[i, j, ka:kb], out[i, j, ka:kb]
    for t in range(kb - ka):
        f0 = c0[t]
        dxm, dxp = _derivs(xm3[t], xm2[t], xm1[t], f0, xp1[t], xp2[t], xp3[t], hx, scheme)
        dym, dyp = _derivs(ym3[t], ym2[t], ym1[t], f0, yp1[t], yp2[t], yp3[t], hy, scheme)
        dzm, dzp = _derivs(zm3[t], zm2[t], zm1[t], f0, zp1[t], zp2[t], zp3[t], hz, scheme)
        v = f0 - dt * flux_3d(dxm, dxp, dym, dyp, dzm, dzp, wl[t, 0], wl[t, 1], wl[t, 2],
                              ul[t], ham)
        if a != 0.0:
            v = a * bl[t] + (1.0 - a) * v
        ol[t] = min(max(v, -beta), beta)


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

    The nodes are taken in runs of consecutive nodes of a z line; a run's part at least 3
    nodes from every wall goes through :func:`_run_stage`, the rest through
    :func:`_wall_stage` (the same arithmetic; the ghost rule where a stencil leaves the
    grid).
    """
    nx, ny, nz = cur.shape
    nyz = ny * nz
    dense = idx.shape[0] == 0
    m = m0
    while m < m1:
        q = m if dense else idx[m]
        i = q // nyz
        r = q - i * nyz
        j = r // nz
        k = r - j * nz
        if dense:
            e = min(m1, m + nz - k)
        else:
            e = m + 1
            while e < m1 and k + (e - m) < nz and idx[e] == q + (e - m):
                e += 1
        kb = k + (e - m)
        ka_in, kb_in = kb, kb           # the run's interior part (none near x / y walls)
        if 3 <= i < nx - 3 and 3 <= j < ny - 3:
            ka_in = min(max(k, 3), kb)
            kb_in = max(min(kb, nz - 3), ka_in)
        if k < ka_in:
            _wall_stage(cur, base, a, dt, speed, w, h, scheme, ham, mode, beta, i, j, k,
                        ka_in, out)
        if ka_in < kb_in:
            _run_stage(cur, base, a, dt, speed, w, h, scheme, ham, beta, i, j, ka_in, kb_in,
                       out)
        if kb_in < kb:
            _wall_stage(cur, base, a, dt, speed, w, h, scheme, ham, mode, beta, i, j,
                        max(kb_in, k), kb, out)
        m = e


@nb.njit(cache=True, nogil=True)
def rate_3d(speed, w, h, idx):  # pragma: no cover - compiled
    """Max of the CFL rate ``sum_i (u_bar + |w_i|) / h_i`` [1/s] over the nodes ``idx``,
    or over every node if ``idx`` is empty (the band's adaptive step, section 5.4.1)."""
    sf = speed.reshape(-1)
    wf = w.reshape(-1, 3)
    dense = idx.shape[0] == 0
    count = sf.shape[0] if dense else idx.shape[0]
    r = 0.0
    for m in range(count):
        q = m if dense else idx[m]
        u = sf[q]
        s = (u + abs(wf[q, 0])) / h[0] + (u + abs(wf[q, 1])) / h[1] + (u + abs(wf[q, 2])) / h[2]
        if s > r:
            r = s
    return r
