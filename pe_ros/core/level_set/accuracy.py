"""Front errors against the exact solution of eq. (94) for a constant flow.

With ``w`` constant the reachable set at ``t`` is the disk (ball) of radius
``u_bar (t - t0)`` around ``X0 + w (t - t0)``; these helpers measure how far a computed
zero level lies from that circle. They are used by the tests and the benchmarks.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .grid import Grid


def circle_front_error(grid: Grid, phi: NDArray[np.float64], center: NDArray[np.float64],
                       radius: float, *, rays: int = 72, window_cells: float = 4.0) -> float:
    """Largest ``|r(theta) - radius|`` [m] of the zero level of ``phi`` (2D).

    Along ``rays`` rays from ``center``, ``r(theta)`` is the first sign change from inside
    to outside within ``window_cells`` cells of ``radius``, found by bilinear interpolation
    of ``phi`` on a fine sampling of the ray (so the measurement itself is second order in
    the grid spacing)."""
    if grid.dimension != 2:
        raise ValueError("circle_front_error is 2D")
    th = np.linspace(0, 2 * np.pi, rays, endpoint=False)
    w = window_cells * grid.min_spacing
    s = np.linspace(radius - w, radius + w, 400)
    d = np.stack([np.cos(th), np.sin(th)], -1)
    v = grid.interpolate(phi, np.asarray(center, float) + s[None, :, None] * d[:, None, :])
    errs = []
    for row in v:
        up = np.nonzero(np.diff(np.sign(row)) > 0)[0]
        if len(up) == 0:
            return float("inf")
        i = up[0]
        errs.append(s[i] - row[i] * (s[i + 1] - s[i]) / (row[i + 1] - row[i]) - radius)
    return float(np.max(np.abs(errs)))
