"""Re-initialisation to a signed distance function (Definition 4.4, eq. 93).

Advection by a non-uniform flow stretches phi, so |grad phi| drifts from 1; the capture
test with a capture radius (``phi_P - r``) and the narrow band both need distances. We solve
``phi_tau + sign(phi_0) (|grad phi| - 1) = 0`` for a few pseudo-time steps with a Godunov
flux, and the sub-cell fix of Russo & Smereka (2000) on the nodes next to the front so the
zero level set does not move. :func:`reinitialize` is the dimension-generic numpy version,
:func:`reinit_2d` the numba kernel used by the solver.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

from .boundary import pad, pad_2d


def reinitialize(phi: NDArray[np.float64], spacing: NDArray[np.float64],
                 iterations: int = 5, band: float = np.inf) -> NDArray[np.float64]:
    """Numpy reference, any dimension. Nodes with ``|phi| >= band`` are left alone."""
    phi0 = phi.copy()
    s = np.sign(phi0)
    d = phi.ndim
    h = float(np.min(spacing))
    dtau = 0.45 / sum(1.0 / spacing[i] for i in range(d))
    # Russo-Smereka: distance of interface-adjacent nodes from phi_0 alone.
    p0 = pad(phi0, "state_constraint", 1)
    near = np.zeros(phi.shape, bool)
    grad2 = np.zeros(phi.shape)
    core = tuple(slice(1, -1) for _ in range(d))
    for ax in range(d):
        sl_m = list(core)
        sl_p = list(core)
        sl_m[ax] = slice(0, -2)
        sl_p[ax] = slice(2, None)
        fm, fp = p0[tuple(sl_m)], p0[tuple(sl_p)]
        near |= (phi0 * fm < 0) | (phi0 * fp < 0)
        delta = np.maximum.reduce([np.abs(fp - fm) / 2, np.abs(fp - phi0), np.abs(phi0 - fm),
                                   np.full(phi.shape, 1e-12)])
        grad2 += (delta / spacing[ax]) ** 2
    dist = phi0 / np.sqrt(grad2)
    active = np.abs(phi0) < band
    for _ in range(iterations):
        pp = pad(phi, "state_constraint", 1)
        g2 = np.zeros(phi.shape)
        for ax in range(d):
            sl_m = list(core)
            sl_p = list(core)
            sl_m[ax] = slice(0, -2)
            sl_p[ax] = slice(2, None)
            a = (phi - pp[tuple(sl_m)]) / spacing[ax]
            b = (pp[tuple(sl_p)] - phi) / spacing[ax]
            pos = np.maximum(np.maximum(a, 0) ** 2, np.minimum(b, 0) ** 2)
            neg = np.maximum(np.minimum(a, 0) ** 2, np.maximum(b, 0) ** 2)
            g2 += np.where(s > 0, pos, neg)
        upd = phi - dtau * s * (np.sqrt(g2) - 1.0)
        upd = np.where(near, phi - dtau / h * (s * np.abs(phi) - dist), upd)
        phi = np.where(active, upd, phi)
    return phi


@nb.njit(cache=True)
def reinit_2d(phi, hx, hy, iterations, band):  # pragma: no cover - compiled
    """In-place numba version of :func:`reinitialize` for 2D arrays.

    Only the bounding box of the nodes with ``|phi| < band`` is visited (the others are
    left alone, as in the reference), so a narrow band costs only its own box."""
    nx, ny = phi.shape
    phi0 = phi.copy()
    h = min(hx, hy)
    dtau = 0.45 / (1.0 / hx + 1.0 / hy)
    i0, i1, j0, j1 = nx, 0, ny, 0
    for i in range(nx):
        for j in range(ny):
            if abs(phi0[i, j]) < band:
                i0, i1 = min(i0, i), max(i1, i + 1)
                j0, j1 = min(j0, j), max(j1, j + 1)
    if i1 <= i0:
        return phi
    near = np.zeros((nx, ny), np.bool_)
    dist = np.zeros((nx, ny))
    buf = np.empty((nx + 6, ny + 6))
    pad_2d(phi0, 0, buf)
    for i in range(i0, i1):
        for j in range(j0, j1):
            f = phi0[i, j]
            if abs(f) >= band:
                continue
            fxm, fxp = buf[i + 2, j + 3], buf[i + 4, j + 3]
            fym, fyp = buf[i + 3, j + 2], buf[i + 3, j + 4]
            if f * fxm < 0 or f * fxp < 0 or f * fym < 0 or f * fyp < 0:
                near[i, j] = True
                dx = max(abs(fxp - fxm) / 2, abs(fxp - f), abs(f - fxm), 1e-12) / hx
                dy = max(abs(fyp - fym) / 2, abs(fyp - f), abs(f - fym), 1e-12) / hy
                dist[i, j] = f / np.sqrt(dx * dx + dy * dy)
    new = phi.copy()
    for _ in range(iterations):
        pad_2d(phi, 0, buf)
        for i in range(i0, i1):
            for j in range(j0, j1):
                f0 = phi0[i, j]
                if abs(f0) >= band:
                    continue
                f = phi[i, j]
                s = 1.0 if f0 > 0 else (-1.0 if f0 < 0 else 0.0)
                if near[i, j]:
                    new[i, j] = f - dtau / h * (s * abs(f) - dist[i, j])
                    continue
                a = (f - buf[i + 2, j + 3]) / hx
                b = (buf[i + 4, j + 3] - f) / hx
                c = (f - buf[i + 3, j + 2]) / hy
                d = (buf[i + 3, j + 4] - f) / hy
                if s > 0:
                    g2 = max(max(a, 0.0) ** 2, min(b, 0.0) ** 2) + \
                        max(max(c, 0.0) ** 2, min(d, 0.0) ** 2)
                else:
                    g2 = max(min(a, 0.0) ** 2, max(b, 0.0) ** 2) + \
                        max(min(c, 0.0) ** 2, max(d, 0.0) ** 2)
                new[i, j] = f - dtau * s * (np.sqrt(g2) - 1.0)
        phi[i0:i1, j0:j1] = new[i0:i1, j0:j1]
    return phi
