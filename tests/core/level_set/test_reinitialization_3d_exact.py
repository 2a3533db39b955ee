"""The compiled 3D re-initialisation (Definition 4.4, eq. 93) is bit for bit the box-wide
loop it replaced (issue 13, goal b: the node lists instead of the whole box per step).

A regression pin, not an independent check (test_level_set_3d.py compares the kernel with
the numpy reference and with the sphere's distance): :func:`reinit_3d_reference` below is
a frozen copy of ``reinitialization_3d.reinit_3d`` as it was before the change, and the
kernel must return the same float64 bits on fields like the band's (spheres clamped at
``+-beta``, perturbed), fields touching walls, a field with no node below the band,
random fields (every kind of node: next to the front, either sign, exact zeros) on small
non-cubic grids with anisotropic spacing, the whole grid (``band = inf``) and 0, 1, 3 and
30 pseudo-steps.

Every call passes C-contiguous float64 arrays, a Python int and a float, so the kernel
keeps its one compiled signature (test_level_set_3d.py counts them).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import pytest

from pe_ros.core.level_set.kernels_3d import ghost_3d
from pe_ros.core.level_set.reinitialization_3d import reinit_3d


# --- the regression reference: reinit_3d before the node lists (frozen, do not edit) ----
@nb.njit(inline="always")
def _ref_sq2(p, q):  # pragma: no cover - compiled
    return max(p * p, q * q)


@nb.njit(inline="always")
def _ref_slope(fm, f, fp):  # pragma: no cover - compiled
    return max(max(abs(fp - fm) / 2, abs(fp - f)), max(abs(f - fm), 1e-12))


@nb.njit(cache=True, nogil=True)
def _ref_fill_box(phi, i0, j0, k0, buf):  # pragma: no cover - compiled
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
def reinit_3d_reference(phi, h, iterations, band):  # pragma: no cover - compiled
    """The regression reference: ``reinit_3d`` as of commit 81281e8 (box-wide loops)."""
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
    buf = np.zeros((i1 - i0 + 2, j1 - j0 + 2, k1 - k0 + 2))
    _ref_fill_box(phi, i0, j0, k0, buf)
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
                    dx = _ref_slope(fxm, f, fxp) / hx
                    dy = _ref_slope(fym, f, fyp) / hy
                    dz = _ref_slope(fzm, f, fzp) / hz
                    dist[a - 1, b - 1, c - 1] = f / np.sqrt(dx * dx + dy * dy + dz * dz)
    new = np.empty((na, nb_, nc))
    for a in range(na):
        for b in range(nb_):
            for c in range(nc):
                new[a, b, c] = phi0[a + 1, b + 1, c + 1]
    for it in range(iterations):
        if it > 0:
            _ref_fill_box(phi, i0, j0, k0, buf)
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
                        g2 = (_ref_sq2(max(dxm, 0.0), min(dxp, 0.0))
                              + _ref_sq2(max(dym, 0.0), min(dyp, 0.0))
                              + _ref_sq2(max(dzm, 0.0), min(dzp, 0.0)))
                    else:
                        g2 = (_ref_sq2(min(dxm, 0.0), max(dxp, 0.0))
                              + _ref_sq2(min(dym, 0.0), max(dyp, 0.0))
                              + _ref_sq2(min(dzm, 0.0), max(dzp, 0.0)))
                    new[a - 1, b - 1, c - 1] = f - dtau * s * (np.sqrt(g2) - 1.0)
        for a in range(na):
            for b in range(nb_):
                for c in range(nc):
                    phi[i0 + a, j0 + b, k0 + c] = new[a, b, c]
    return phi
# --- end of the regression reference ------------------------------------------------------


def _same_bits(phi: np.ndarray, h: np.ndarray, iterations: int, band: float) -> np.ndarray:
    """Both kernels on copies of ``phi``; asserts the same float64 bits; the new result."""
    phi = np.ascontiguousarray(phi, dtype=np.float64)
    h = np.ascontiguousarray(h, dtype=np.float64)
    new = reinit_3d(phi.copy(), h, int(iterations), float(band))
    ref = reinit_3d_reference(phi.copy(), h, int(iterations), float(band))
    assert new.shape == ref.shape
    diff = new.view(np.int64) != ref.view(np.int64)
    assert not diff.any(), (f"{int(diff.sum())} nodes differ, max "
                            f"{np.nanmax(np.abs(new - ref)):.3g}")
    return new


def _band_field(shape: tuple[int, int, int], h: np.ndarray, center: np.ndarray,
                radius: float, band_cells: float, rng: np.random.Generator,
                noise: float = 0.05) -> tuple[np.ndarray, float]:
    """A sphere's distance scaled so |grad phi| != 1, perturbed a little, clamped to
    +-beta = ceil(band_cells) h as narrow_band_3d leaves the nodes off the band; and the
    reinit's band = band_cells h."""
    axes = [np.arange(n) * hh for n, hh in zip(shape, h)]
    x = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    d = np.linalg.norm(x - center, axis=-1) - radius
    phi = d * (1.0 + 0.3 * np.sin(x[..., 0] / (7 * h[0])) * np.cos(x[..., 1] / (5 * h[1])))
    phi = phi + noise * float(h.min()) * rng.standard_normal(shape)
    beta = math.ceil(band_cells) * float(h.min())
    return np.clip(phi, -beta, beta), band_cells * float(h.min())


@pytest.mark.parametrize("iterations", [1, 3, 30])
@pytest.mark.parametrize("center_cells, radius_cells", [
    ((31.5, 30.2, 33.7), 10.0),     # inside the grid
    ((28.0, 35.0, 30.0), 20.0),     # a large one, still inside
    ((3.0, 30.0, 30.0), 14.0),      # through the wall i = 0
    ((60.0, 2.0, 61.0), 16.0),      # through three walls near a corner
    ((31.0, 31.0, 31.0), 40.0),     # cut by all six walls
])
def test_band_fields_at_64_cubed(iterations, center_cells, radius_cells) -> None:
    """The band's fields at 64^3 (band_cells = 5, clamped at +-5h): same bits."""
    rng = np.random.default_rng(abs(hash((iterations, radius_cells))) % 2**32)
    h = np.full(3, 2.0317460317460316)
    phi, band = _band_field((64, 64, 64), h, np.array(center_cells) * h,
                            radius_cells * h[0], 5.0, rng)
    out = _same_bits(phi, h, iterations, band)
    assert not np.array_equal(out, phi)                      # it did something
    far = np.abs(phi) >= band
    np.testing.assert_array_equal(out[far], phi[far])        # and left the rest alone


@pytest.mark.parametrize("iterations", [0, 1, 3])
@pytest.mark.parametrize("shape, h", [
    ((13, 17, 9), (0.1, 0.07, 0.13)),
    ((9, 6, 21), (0.3, 0.3, 0.11)),
    ((5, 5, 5), (1.0, 1.0, 1.0)),
    ((2, 7, 3), (0.5, 0.2, 0.9)),
])
@pytest.mark.parametrize("band", [0.05, 0.3, math.inf])
def test_random_fields_on_small_anisotropic_grids(iterations, shape, h, band) -> None:
    """Random values (fronts everywhere, both signs, exact zeros and -0.0) on non-cubic
    grids with anisotropic spacing, boxes at the walls, whole grid: same bits."""
    rng = np.random.default_rng(sum(shape) * 7 + iterations)
    phi = rng.uniform(-0.5, 0.5, shape)
    flat = phi.reshape(-1)
    flat[rng.integers(0, flat.size, 3)] = 0.0
    flat[rng.integers(0, flat.size, 2)] = -0.0
    _same_bits(phi, np.array(h), iterations, band)


@pytest.mark.parametrize("iterations", [1, 3])
def test_anisotropic_band_field_touching_walls(iterations) -> None:
    """A perturbed sphere on a 40 x 23 x 31 grid with three spacings, through walls."""
    rng = np.random.default_rng(5)
    h = np.array([0.9, 1.3, 1.1])
    for center in ((2.0, 10.0, 15.0), (35.0, 20.0, 1.0), (20.0, 11.0, 15.0)):
        phi, band = _band_field((40, 23, 31), h, np.array(center) * h, 9.0, 5.0, rng)
        _same_bits(phi, h, iterations, band)


def test_thin_boxes_and_single_nodes() -> None:
    """Boxes one node thick along an axis, at a wall and inside, and one-node boxes."""
    h = np.array([0.5, 0.4, 0.3])
    for idx in ((0, 3, 4), (6, 0, 2), (3, 5, 0), (6, 7, 8), (3, 3, 3), (0, 0, 0)):
        phi = np.full((7, 8, 9), 2.0)
        phi[idx] = -0.1
        _same_bits(phi, h, 3, 1.0)
    phi = np.full((7, 8, 9), 2.0)
    phi[0, :, :] = np.linspace(-0.5, 0.5, 72).reshape(8, 9)   # the wall layer i = 0
    _same_bits(phi, h, 3, 1.0)
    phi = np.full((7, 8, 9), -2.0)
    phi[3, 2:6, 8] = [0.3, -0.2, 0.1, 0.4]                     # a row on the wall k = 8
    _same_bits(phi, h, 3, 1.0)


def test_no_node_below_the_band_leaves_the_field_alone() -> None:
    """Every |phi| >= band (the band's clamp exactly at +-band, and NaN): unchanged."""
    h = np.full(3, 0.5)
    phi = np.where(np.indices((10, 11, 12)).sum(axis=0) % 2 == 0, 2.5, -2.5)
    out = _same_bits(phi, h, 3, 2.5)
    np.testing.assert_array_equal(out, phi)
    phi = np.full((10, 11, 12), np.nan)
    out = _same_bits(phi, h, 3, 2.5)
    assert np.isnan(out).all()
