"""Re-initialisation to a signed distance function in 3D (Definition 4.4, eq. 93).

The compiled 3D version of :func:`.reinitialization.reinitialize` (read its docstring for
the scheme: Godunov pseudo-time steps of ``phi_tau + sign(phi_0) (|grad phi| - 1) = 0``
with the Russo-Smereka sub-cell fix next to the front). As :func:`.reinitialization.
reinit_2d`, only the bounding box of the nodes with ``|phi| < band`` is visited and its
work arrays are that box's size, so a narrow band costs its own box.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .kernels_3d import ghost_3d


@nb.njit(inline="always")
def _sq2(p, q):  # pragma: no cover - compiled
    """``max(p^2, q^2)``, one term of the Godunov |grad phi| (faster to compile than
    ``max(p ** 2, q ** 2)``)."""
    return max(p * p, q * q)


@nb.njit(inline="always")
def _slope(fm, f, fp):  # pragma: no cover - compiled
    """Russo-Smereka's slope bound ``max(|fp - fm| / 2, |fp - f|, |f - fm|, 1e-12)``."""
    return max(max(abs(fp - fm) / 2, abs(fp - f)), max(abs(f - fm), 1e-12))


@nb.njit(cache=True, nogil=True)
def _fill_box(phi, i0, j0, k0, buf):  # pragma: no cover - compiled
    """``buf[a, b, c] = phi[i0 - 1 + a, j0 - 1 + b, k0 - 1 + c]``, the state-constraint
    ghost (:func:`.boundary.pad`, one node) where one index is beyond a wall; nodes beyond
    two walls are never read by the axis-aligned stencils and are left alone."""
    nx, ny, nz = phi.shape
    ba, bb, bc = buf.shape
    for a in range(ba):
        i = i0 - 1 + a
        oi = i < 0 or i >= nx
        for b in range(bb):
            j = j0 - 1 + b
            oj = j < 0 or j >= ny
            for c in range(bc):
                k = k0 - 1 + c
                ok = k < 0 or k >= nz
                if not (oi or oj or ok):
                    buf[a, b, c] = phi[i, j, k]
                elif oi and not (oj or ok):
                    buf[a, b, c] = ghost_3d(phi, i, j, k, 0, 0)
                elif oj and not (oi or ok):
                    buf[a, b, c] = ghost_3d(phi, i, j, k, 1, 0)
                elif ok and not (oi or oj):
                    buf[a, b, c] = ghost_3d(phi, i, j, k, 2, 0)


@nb.njit(cache=True, nogil=True)
def reinit_3d(phi, h, iterations, band):  # pragma: no cover - compiled
    """In place: ``iterations`` pseudo-time steps on the nodes with ``|phi_0| < band``
    (the others are left alone, as in the reference); ``h``: spacing per axis (3,).
    Returns ``phi``."""
    nx, ny, nz = phi.shape
    hx, hy, hz = h[0], h[1], h[2]
    hmin = min(hx, hy, hz)
    dtau = 0.45 / (1.0 / hx + 1.0 / hy + 1.0 / hz)
    i0, i1, j0, j1, k0, k1 = nx, 0, ny, 0, nz, 0
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                if abs(phi[i, j, k]) < band:
                    i0, i1 = min(i0, i), max(i1, i + 1)
                    j0, j1 = min(j0, j), max(j1, j + 1)
                    k0, k1 = min(k0, k), max(k1, k + 1)
    if i1 <= i0:
        return phi
    # the box and one node around it (neighbours, or ghosts beyond a wall): index a of buf
    # is node i0 - 1 + a
    buf = np.zeros((i1 - i0 + 2, j1 - j0 + 2, k1 - k0 + 2))
    _fill_box(phi, i0, j0, k0, buf)
    phi0 = buf.copy()
    na, nb_, nc = i1 - i0, j1 - j0, k1 - k0
    near = np.zeros((na, nb_, nc), np.bool_)
    dist = np.zeros((na, nb_, nc))
    for a in range(1, na + 1):
        for b in range(1, nb_ + 1):
            for c in range(1, nc + 1):
                f = phi0[a, b, c]
                if abs(f) >= band:
                    continue
                fxm, fxp = phi0[a - 1, b, c], phi0[a + 1, b, c]
                fym, fyp = phi0[a, b - 1, c], phi0[a, b + 1, c]
                fzm, fzp = phi0[a, b, c - 1], phi0[a, b, c + 1]
                if (f * fxm < 0 or f * fxp < 0 or f * fym < 0 or f * fyp < 0
                        or f * fzm < 0 or f * fzp < 0):
                    near[a - 1, b - 1, c - 1] = True
                    dx = _slope(fxm, f, fxp) / hx
                    dy = _slope(fym, f, fyp) / hy
                    dz = _slope(fzm, f, fzp) / hz
                    dist[a - 1, b - 1, c - 1] = f / np.sqrt(dx * dx + dy * dy + dz * dz)
    new = np.empty((na, nb_, nc))
    for a in range(na):
        for b in range(nb_):
            for c in range(nc):
                new[a, b, c] = phi0[a + 1, b + 1, c + 1]
    for it in range(iterations):
        if it > 0:
            _fill_box(phi, i0, j0, k0, buf)
        for a in range(1, na + 1):
            for b in range(1, nb_ + 1):
                for c in range(1, nc + 1):
                    f0 = phi0[a, b, c]
                    if abs(f0) >= band:
                        continue
                    f = buf[a, b, c]
                    s = 1.0 if f0 > 0 else (-1.0 if f0 < 0 else 0.0)
                    if near[a - 1, b - 1, c - 1]:
                        new[a - 1, b - 1, c - 1] = f - dtau / hmin * (
                            s * abs(f) - dist[a - 1, b - 1, c - 1])
                        continue
                    dxm = (f - buf[a - 1, b, c]) / hx
                    dxp = (buf[a + 1, b, c] - f) / hx
                    dym = (f - buf[a, b - 1, c]) / hy
                    dyp = (buf[a, b + 1, c] - f) / hy
                    dzm = (f - buf[a, b, c - 1]) / hz
                    dzp = (buf[a, b, c + 1] - f) / hz
                    if s > 0:
                        g2 = (_sq2(max(dxm, 0.0), min(dxp, 0.0))
                              + _sq2(max(dym, 0.0), min(dyp, 0.0))
                              + _sq2(max(dzm, 0.0), min(dzp, 0.0)))
                    else:
                        g2 = (_sq2(min(dxm, 0.0), max(dxp, 0.0))
                              + _sq2(min(dym, 0.0), max(dyp, 0.0))
                              + _sq2(min(dzm, 0.0), max(dzp, 0.0)))
                    new[a - 1, b - 1, c - 1] = f - dtau * s * (np.sqrt(g2) - 1.0)
        for a in range(na):
            for b in range(nb_):
                for c in range(nc):
                    phi[i0 + a, j0 + b, k0 + c] = new[a, b, c]
    return phi
