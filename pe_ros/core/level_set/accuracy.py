"""Front errors against the exact solution of eq. (94) for a constant flow.

With ``w`` constant the reachable set at ``t`` is the disk (ball) of radius
``u_bar (t - t0)`` around ``X0 + w (t - t0)``; :func:`front_error` measures how far a
computed zero level lies from that circle (sphere). Used by the tests and the benchmarks.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .grid import Grid


def ray_directions(dimension: int, rays: int) -> NDArray[np.float64]:
    """``rays`` unit vectors: evenly spaced angles in 2D, a Fibonacci sphere in 3D."""
    if dimension == 2:
        th = np.linspace(0, 2 * np.pi, rays, endpoint=False)
        return np.stack([np.cos(th), np.sin(th)], -1)
    if dimension == 3:
        k = np.arange(rays) + 0.5
        pol, az = np.arccos(1.0 - 2.0 * k / rays), np.pi * (1.0 + 5.0 ** 0.5) * k
        return np.stack([np.cos(az) * np.sin(pol), np.sin(az) * np.sin(pol), np.cos(pol)], -1)
    raise ValueError(f"front_error: dimension {dimension} not 2 or 3")


def front_error(grid: Grid, phi: NDArray[np.float64], center: NDArray[np.float64],
                radius: float, *, rays: int | None = None, window_cells: float = 4.0,
                samples: int = 400) -> float:
    """Largest ``|r(direction) - radius|`` [m] of the zero level of ``phi``.

    Along ``rays`` rays from ``center`` (default 72 in 2D, 200 in 3D), ``r`` is the first
    sign change from inside to outside within ``window_cells`` cells of ``radius``, found
    by multilinear interpolation of ``phi`` at ``samples`` points of the ray (so the
    measurement itself is second order in the grid spacing); ``inf`` if a ray has none."""
    d = ray_directions(grid.dimension, rays or (72 if grid.dimension == 2 else 200))
    w = window_cells * grid.min_spacing
    s = np.linspace(radius - w, radius + w, samples)
    v = grid.interpolate(phi, np.asarray(center, float) + s[None, :, None] * d[:, None, :])
    errs = []
    for row in v:
        up = np.nonzero(np.diff(np.sign(row)) > 0)[0]
        if len(up) == 0:
            return float("inf")
        i = up[0]
        errs.append(s[i] - row[i] * (s[i + 1] - s[i]) / (row[i + 1] - row[i]) - radius)
    return float(np.max(np.abs(errs)))
