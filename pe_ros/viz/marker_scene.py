"""What the RViz / Foxglove markers draw, as plain arrays (no ROS, no Rerun).

:class:`MarkerScene` keeps the latest fleet state, a bounded trail per vehicle, the active
assignments, the flow arrows of the last flow grid, the Zermelo-Voronoi cells (chapter 2)
and the fronts of the last reachability plan (chapters 4-6), and hands each of them out as
a :class:`Layer`: a marker namespace, a primitive (``"points"``, ``"line_list"`` or
``"line_strip"``), points in 3D (2D scenarios at z = 0) and one RGBA colour per point.
:mod:`pe_ros.nodes.rviz_markers` turns the layers into a ``visualization_msgs/MarkerArray``.

Memory is bounded: a trail keeps at most ``trail_length`` points (a ring, oldest dropped),
the flow arrows at most ``max_arrows`` (every k-th node along each axis), a plan's fronts
only its last snapshot.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: RGBA per role (pursuers blue, evaders red, captured evaders grey) and per layer
PURSUER_RGBA = (0.12, 0.47, 0.71, 1.0)
EVADER_RGBA = (0.84, 0.15, 0.16, 1.0)
CAPTURED_RGBA = (0.5, 0.5, 0.5, 1.0)
FLOW_RGBA = (0.3, 0.6, 0.3, 0.8)
ASSIGNMENT_RGBA = (1.0, 0.6, 0.0, 1.0)
ZVD_RGBA = (0.4, 0.4, 0.4, 1.0)
FRONT_RGBA = (0.12, 0.47, 0.71, 0.9)
USABLE_RGBA = (0.84, 0.15, 0.16, 0.9)


@dataclass(frozen=True)
class Layer:
    """One marker: namespace ``ns``, ``kind`` (``"points"`` | ``"line_list"`` (pairs of
    points) | ``"line_strip"``), ``points`` (n, 3) [m], ``colors`` (n, 4) RGBA in [0, 1];
    ``key``: the marker id within its namespace (a vehicle's trail: its index)."""

    ns: str
    kind: str
    points: NDArray[np.float64]
    colors: NDArray[np.float64]
    key: int = 0


def _xyz(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """(n, d) with d in (2, 3) -> (n, 3), z = 0 for 2D."""
    p = np.asarray(points, float).reshape(len(points), -1)
    return p if p.shape[1] == 3 else np.hstack([p, np.zeros((len(p), 3 - p.shape[1]))])


def _paint(n: int, rgba: tuple[float, ...]) -> NDArray[np.float64]:
    return np.tile(np.asarray(rgba, float), (n, 1))


class MarkerScene:
    """The scene the markers show (module docstring). ``trail_length``: points per trail
    (>= 2); ``max_arrows``: flow arrows at most; ``arrow_scale``: arrow length per m/s of
    flow [m]."""

    def __init__(self, *, trail_length: int = 200, max_arrows: int = 400,
                 arrow_scale: float = 1.0) -> None:
        if trail_length < 2 or max_arrows < 1 or not np.isfinite(arrow_scale):
            raise ValueError("marker scene: trail_length >= 2, max_arrows >= 1, finite "
                             "arrow_scale")
        self.trail_length = int(trail_length)
        self.max_arrows = int(max_arrows)
        self.arrow_scale = float(arrow_scale)
        self.ids: tuple[str, ...] = ()
        self.positions = np.zeros((0, 3))
        self.colors = np.zeros((0, 4))
        self.trails: dict[str, deque[NDArray[np.float64]]] = {}
        self.active: dict[str, str] = {}          # target id -> pursuer id
        self.flow_segments = np.zeros((0, 3))
        self.zvd_segments = np.zeros((0, 3))
        self.front_segments = np.zeros((0, 3))
        self.usable_segments = np.zeros((0, 3))

    def set_fleet(self, ids: tuple[str, ...], evader: NDArray[np.bool_],
                  positions: NDArray[np.float64], captured: NDArray[np.bool_]) -> None:
        """A fleet state: ids, which are evaders, positions (n, d), which are captured."""
        self.ids = tuple(ids)
        self.positions = _xyz(positions)
        self.colors = np.array([CAPTURED_RGBA if (e and c) else EVADER_RGBA if e
                                else PURSUER_RGBA for e, c in zip(evader, captured)], float
                               ).reshape(len(ids), 4)
        for vid, p in zip(self.ids, self.positions):
            self.trails.setdefault(vid, deque(maxlen=self.trail_length)).append(p)

    def set_assignments(self, active: dict[str, str]) -> None:
        """target id -> active pursuer id (roles other than active draw no line)."""
        self.active = dict(active)

    def set_flow(self, points: NDArray[np.float64], velocities: NDArray[np.float64],
                 shape: tuple[int, ...]) -> None:
        """The flow grid's nodes (n, d) in C order over ``shape`` and w there (n, d):
        arrows at every k-th node per axis, k the smallest keeping <= ``max_arrows``."""
        shape = tuple(int(s) for s in shape)
        k = 1
        while int(np.prod([-(-s // k) for s in shape])) > self.max_arrows:
            k += 1
        sel = np.zeros(shape, bool)
        sel[tuple(slice(None, None, k) for _ in shape)] = True
        p = _xyz(np.asarray(points, float)[sel.reshape(-1)])
        w = _xyz(np.asarray(velocities, float)[sel.reshape(-1)])
        ok = np.isfinite(w).all(axis=1)
        seg = np.stack([p[ok], p[ok] + self.arrow_scale * w[ok]], axis=1)
        self.flow_segments = seg.reshape(-1, 3)

    def set_zvd(self, cells: list[NDArray[np.float64]]) -> None:
        """Zermelo-Voronoi cells (polygons (k, 2)) as closed outlines."""
        segs = [np.stack([c, np.roll(c, -1, axis=0)], axis=1) for c in cells if len(c) >= 2]
        self.zvd_segments = (_xyz(np.concatenate(segs).reshape(-1, 2)) if segs
                             else np.zeros((0, 3)))

    def set_plan(self, fronts: list[NDArray[np.float64]],
                 usable: NDArray[np.float64]) -> None:
        """The last snapshot of a reachability plan: every player's front and the boundary
        of the evader's usable set, each as segments (k, 2, d)."""
        def flat(segs: list[NDArray[np.float64]]) -> NDArray[np.float64]:
            pts = [np.asarray(s, float).reshape(-1, np.asarray(s).shape[-1]) for s in segs
                   if np.asarray(s).size]
            return _xyz(np.concatenate(pts)) if pts else np.zeros((0, 3))
        self.front_segments = flat(fronts)
        self.usable_segments = flat([usable])

    def layers(self) -> list[Layer]:
        """Every marker of the scene (empty ones included, so that a viewer clears them)."""
        index = {v: i for i, v in enumerate(self.ids)}
        lines = [(self.positions[index[p]], self.positions[index[t]])
                 for t, p in sorted(self.active.items()) if p in index and t in index]
        assign = np.array(lines, float).reshape(-1, 3)
        out = [Layer("vehicles", "points", self.positions, self.colors),
               Layer("assignments", "line_list", assign, _paint(len(assign), ASSIGNMENT_RGBA)),
               Layer("flow", "line_list", self.flow_segments,
                     _paint(len(self.flow_segments), FLOW_RGBA)),
               Layer("zvd_cells", "line_list", self.zvd_segments,
                     _paint(len(self.zvd_segments), ZVD_RGBA)),
               Layer("fronts", "line_list", self.front_segments,
                     _paint(len(self.front_segments), FRONT_RGBA)),
               Layer("usable_set", "line_list", self.usable_segments,
                     _paint(len(self.usable_segments), USABLE_RGBA))]
        for i, vid in enumerate(sorted(self.trails)):
            pts = np.array(self.trails[vid], float).reshape(-1, 3)
            k = index.get(vid)
            rgba = tuple(self.colors[k]) if k is not None else CAPTURED_RGBA
            out.append(Layer("trails", "line_strip", pts, _paint(len(pts), rgba), key=i))
        return out
