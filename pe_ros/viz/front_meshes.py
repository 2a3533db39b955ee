"""3D fronts as triangle meshes of their zero level sets (chapter 5, Figs. 34-37).

The 3D counterpart of :func:`pe_ros.core.capture_game.front_snapshots.front_snapshots`:
for ``count`` times evenly spread over a solve (from ``t_init`` to the capture time, or
the end of the solve on escape) every player's front ``{phi = 0}`` (eq. 114's reachable
set, the modified evader set of eqs. 116-117 when Prop. 5.2 does not apply) and the
boundary of the evader's usable reachable set (the zero level of ``psi = max(phi_E, r -
min_i phi_P^i)``), as triangles by marching cubes (scikit-image's
``measure.marching_cubes``: linear interpolation on the cell edges, a drawing, not a
measurement). Fields between the stored snapshots are linear in time, as in the 2D
snapshots and the path backtracking.

Triangles travel in the plan message's segment fields (``ReachabilityPlan``, no message
change): triangle ``(a, b, c)`` is the three segments ``a-b, b-c, c-a`` in that order, so a
reader that draws segments sees the wireframe and :func:`triangles_from_segments` gets the
triangles back. This module needs scikit-image, not rerun: the planner node calls it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..core.capture_game.front_snapshots import FrontSnapshot, _evader_id, _field_at, usable_field
from ..core.capture_game.problem import CaptureGameResult

_NO_SEGMENTS = np.zeros((0, 2, 3))


def zero_level_mesh(axes: tuple[NDArray[np.float64], ...], phi: NDArray[np.float64]
                    ) -> NDArray[np.float64]:
    """Triangles ``(k, 3, 3)`` [m] of ``{phi = 0}`` on the rectilinear, uniformly spaced
    grid ``axes`` (three 1D node arrays); ``(0, 3, 3)`` when ``phi`` does not change sign."""
    from skimage.measure import marching_cubes

    phi = np.asarray(phi, float)
    if not (phi.min() < 0.0 < phi.max()):
        return np.zeros((0, 3, 3))
    spacing = tuple(float(a[1] - a[0]) for a in axes)
    verts, faces, _, _ = marching_cubes(phi, level=0.0, spacing=spacing)
    verts = verts + np.array([float(a[0]) for a in axes])
    return verts[faces]


def segments_from_triangles(tris: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(k, 3, 3)`` triangles -> ``(3k, 2, 3)`` segments ``a-b, b-c, c-a`` (module text)."""
    tris = np.asarray(tris, float).reshape(-1, 3, 3)
    return np.stack([tris, np.roll(tris, -1, axis=1)], axis=2).reshape(-1, 2, 3)


def triangles_from_segments(segs: NDArray[np.float64]) -> NDArray[np.float64]:
    """The inverse of :func:`segments_from_triangles`; raises ValueError for segments that
    are not closed triangles in that order."""
    segs = np.asarray(segs, float)
    if segs.size == 0:
        return np.zeros((0, 3, 3))
    if segs.shape[1:] != (2, 3) or len(segs) % 3:
        raise ValueError(f"front mesh: need (3k, 2, 3) segments, got {segs.shape}")
    tri = segs.reshape(-1, 3, 2, 3)
    if not np.array_equal(tri[:, :, 1], np.roll(tri[:, :, 0], -1, axis=1)):
        raise ValueError("front mesh: segments are not closed triangles a-b, b-c, c-a")
    return tri[:, :, 0].copy()


def front_meshes(result: CaptureGameResult, count: int = 5, capture_radius: float = 0.0, *,
                 evader_id: str | None = None) -> tuple[FrontSnapshot, ...]:
    """Fronts and usable-set boundary of a 3D solve at ``count`` times (module text), as
    :class:`FrontSnapshot` whose segments are triangles (:func:`segments_from_triangles`),
    shape ``(3k, 2, 3)``. Arguments as in ``front_snapshots``; a 2D or grid-less result
    gives ``()``."""
    if count < 1:
        raise ValueError(f"front meshes: count must be >= 1, got {count}")
    grid = result.grid
    if grid is None or grid.dimension != 3 or not result.fields:
        return ()
    ev = _evader_id(result, evader_id)
    pids = [k for k in result.fields if k != ev]
    axes = tuple(grid.axes)
    t_cap = result.capture_time
    t_last = float(t_cap) if t_cap is not None else float(result.t_end)

    def snapshot(t: float, phis: dict[str, NDArray[np.float64]], empty: bool) -> FrontSnapshot:
        fronts = {k: segments_from_triangles(zero_level_mesh(axes, phis[k]))
                  for k in (*pids, ev)}
        usable = _NO_SEGMENTS.copy() if empty or not pids else segments_from_triangles(
            zero_level_mesh(axes, usable_field(phis[ev], [phis[k] for k in pids],
                                               capture_radius)))
        return FrontSnapshot(t, fronts, usable)

    last = snapshot(t_last, result.fields, t_cap is not None)
    hist = result.history
    if hist is None or not hist.times or count == 1 or t_last <= result.t_init:
        return (last,)
    out = [snapshot(float(t), {k: _field_at(hist, k, float(t)) for k in (*pids, ev)}, False)
           for t in np.linspace(result.t_init, t_last, count)[:-1]]
    return (*out, last)
