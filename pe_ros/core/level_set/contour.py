"""Zero level set of a 2D field as line segments (marching squares).

Used to show the reachable fronts {phi = 0} of chapter 4 (eq. 93): the segments of every
grid cell that the zero level crosses, with linear interpolation along the cell edges.
Saddle cells (all four corners alternating) are split by the sign of the cell mean.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def zero_contour(x: NDArray[np.float64], y: NDArray[np.float64], phi: NDArray[np.float64]
                 ) -> NDArray[np.float64]:
    """Segments (k, 2, 2) of phi = 0; ``phi`` has shape (len(x), len(y)) (``ij`` indexing)."""
    f = np.asarray(phi, dtype=float)
    a, b = f[:-1, :-1], f[1:, :-1]          # corners (i, j), (i+1, j)
    c, d = f[1:, 1:], f[:-1, 1:]            # (i+1, j+1), (i, j+1)
    X0, Y0 = np.meshgrid(x[:-1], y[:-1], indexing="ij")
    X1, Y1 = np.meshgrid(x[1:], y[1:], indexing="ij")

    def cross(f0, f1, p0, p1):  # type: ignore[no-untyped-def]
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.clip(f0 / (f0 - f1), 0.0, 1.0)
        return p0 + s * (p1 - p0)

    # crossing points on the four edges: bottom (a-b), right (b-c), top (d-c), left (a-d)
    edges = [
        (a, b, np.stack([cross(a, b, X0, X1), Y0], -1)),
        (b, c, np.stack([X1, cross(b, c, Y0, Y1)], -1)),
        (d, c, np.stack([cross(d, c, X0, X1), Y1], -1)),
        (a, d, np.stack([X0, cross(a, d, Y0, Y1)], -1)),
    ]
    hits = np.stack([(f0 < 0) != (f1 < 0) for f0, f1, _ in edges], -1)    # (nx-1, ny-1, 4)
    pts = np.stack([p for _, _, p in edges], -2)                           # (.., 4, 2)
    n_hits = hits.sum(-1)
    segs = []
    two = n_hits == 2
    if np.any(two):
        h, p = hits[two], pts[two]
        order = np.argsort(~h, axis=1, kind="stable")[:, :2]
        segs.append(np.take_along_axis(p, order[..., None], axis=1))
    four = n_hits == 4
    if np.any(four):
        p = pts[four]
        mean_neg = ((a + b + c + d)[four] / 4.0) < 0
        inside_a = (a[four] < 0) == mean_neg
        # join edges around the corner whose sign differs from the centre
        s1 = np.where(inside_a[:, None, None], p[:, [0, 1]], p[:, [0, 3]])
        s2 = np.where(inside_a[:, None, None], p[:, [2, 3]], p[:, [1, 2]])
        segs += [s1, s2]
    if not segs:
        return np.zeros((0, 2, 2))
    out = np.concatenate(segs, axis=0)
    # a node exactly on the level gives zero-length pieces in the cells around it
    h = min(float(np.min(np.diff(x))), float(np.min(np.diff(y))))
    return out[np.linalg.norm(out[:, 1] - out[:, 0], axis=1) > 1e-9 * h]
