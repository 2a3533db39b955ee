"""The compiled 3D stage of eqs. (114)-(117): one fused TVD-RK stage and the CFL rate.

The 3D counterparts of :func:`.hamiltonian.rhs_2d` and :func:`.narrow_band.band_stage`,
written once for the dense grid and the narrow band (chapter 5, section 5.4.1): a kernel
visits either every node (``n < 0``, C order) or the ``n`` flat node indices ``idx``
(the band of :mod:`.narrow_band_3d`, ascending). Per node it computes the same scheme as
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

from .upwind import derivs_1d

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


@nb.njit(cache=True, fastmath=True)
def stage_3d(cur, base, a, dt, speed, w, h, scheme, ham, mode, beta, idx, n,
             out):  # pragma: no cover - compiled
    """One fused TVD-RK stage, ``out = a base + (1 - a) (cur + dt L(cur))`` clamped to
    ``[-beta, beta]``, ``L = -H(X, grad phi)`` (eq. 114), at the nodes ``idx[:n]`` (flat
    C-order indices) or at every node if ``n < 0``. Other nodes of ``out`` are not
    touched. ``cur``, ``base``, ``speed``, ``out``: grid-shaped; ``w``: ``grid + (3,)``;
    ``h``: spacing per axis (3,)."""
    nx, ny, nz = cur.shape
    hx, hy, hz = h[0], h[1], h[2]
    nyz = ny * nz
    count = nx * nyz if n < 0 else n
    for m in range(count):
        q = m if n < 0 else idx[m]
        i = q // nyz
        r = q - i * nyz
        j = r // nz
        k = r - j * nz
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


@nb.njit(cache=True)
def rate_3d(speed, w, h, idx, n):  # pragma: no cover - compiled
    """Max of the CFL rate ``sum_i (u_bar + |w_i|) / h_i`` [1/s] over the nodes
    ``idx[:n]``, or over every node if ``n < 0`` (the band's adaptive step, section 5.4.1)."""
    nx, ny, nz = speed.shape
    nyz = ny * nz
    count = nx * nyz if n < 0 else n
    r = 0.0
    for m in range(count):
        q = m if n < 0 else idx[m]
        i = q // nyz
        j = (q - i * nyz) // nz
        k = q - i * nyz - j * nz
        u = speed[i, j, k]
        s = ((u + abs(w[i, j, k, 0])) / h[0] + (u + abs(w[i, j, k, 1])) / h[1]
             + (u + abs(w[i, j, k, 2])) / h[2])
        if s > r:
            r = s
    return r
