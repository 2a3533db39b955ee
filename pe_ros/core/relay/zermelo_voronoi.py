"""The Zermelo-Voronoi diagram (ZVD), Definition 2.1 and Prop. 2.1 of chapter 2.

For pursuers of equal max speed u_bar in a uniform flow w = w(t), the ZV cell Z_i is the
image of the ordinary Voronoi cell V_i under (eqs. 2-3)

    f_{P_i}(X) = X + int_{t_k}^{t_k + |X - P_i| / u_bar} w(tau) dtau .

Normalisation: the dissertation writes the upper limit as |X - P_i|, i.e. time measured
with u_bar = 1 and the diagram built at t_k = 0. In still air the wavefront of P_i at time
T is the circle of radius u_bar T, so a point X of V_i is reached at T = |X - P_i| / u_bar;
the flow then carries the whole wavefront by int_{t_k}^{t_k + T} w. We use this general form
(start time t_k and speed u_bar explicit); it reduces to eq. (3) for u_bar = 1, t_k = 0.
It needs equal speeds (otherwise the pre-image is a weighted, not an ordinary, Voronoi
diagram) and u_bar > w_bar, which makes every f_{P_i} injective: |f(X) - f(X')| >=
(1 - w_bar / u_bar) |X - X'|.

Cells are polygons: each ordinary cell (clipped to a box that contains the pre-image of
the domain) has its edges sampled every ``edge_step`` metres, the samples are mapped by
f_{P_i} (edges of Z_i are curves), and the image is clipped to the domain.

:func:`arrival_time_labels` labels grid nodes by the pursuer of least time-to-intercept;
it needs no homeomorphism and so also covers unequal speeds and flows w(X, t) (with a
graph search there). The planner itself locates targets by least TTI (Definition 2.1 ii),
which is the cell membership without polygons.
"""

from __future__ import annotations

import heapq
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import Delaunay, QhullError

from ..domain import Box
from ..flow.flow_field import FlowField
from .zermelo import flow_integral_table, time_to_intercept_batch


def check_generators(points: ArrayLike) -> NDArray[np.float64]:
    """(n, 2) float array of distinct generators; ``ValueError`` otherwise."""
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 2 or len(P) == 0:
        raise ValueError(f"generators must have shape (n, 2) with n >= 1, got {P.shape}")
    if not np.all(np.isfinite(P)):
        raise ValueError("generators must be finite")
    uniq = np.unique(P, axis=0)
    if len(uniq) != len(P):
        raise ValueError(f"{len(P) - len(uniq)} coincident generator(s): every pursuer needs "
                         "its own position (the diagram is undefined otherwise)")
    return P


def voronoi_neighbours(points: ArrayLike) -> list[NDArray[np.intp]]:
    """Delaunay neighbours of every generator (whose bisectors bound its Voronoi cell).

    Degenerate sets (n < 4 or all collinear) get every other generator, which is still
    exact for the half-plane construction of :func:`voronoi_cell`, only slower.
    """
    P = check_generators(points)
    n = len(P)
    try:
        if n < 4:
            raise QhullError("too few points")
        tri = Delaunay(P)
    except QhullError:
        return [np.delete(np.arange(n), i) for i in range(n)]
    indptr, indices = tri.vertex_neighbor_vertices
    return [indices[indptr[i]:indptr[i + 1]] for i in range(n)]


def _clip(poly: NDArray[np.float64], normal: NDArray[np.float64], offset: float
          ) -> NDArray[np.float64]:
    """Sutherland-Hodgman: keep the part of ``poly`` where normal . X <= offset."""
    if len(poly) == 0:
        return poly
    s = poly @ normal - offset
    nxt = np.roll(poly, -1, axis=0)
    s_n = np.roll(s, -1)
    out = []
    for k in range(len(poly)):
        if s[k] <= 0:
            out.append(poly[k])
        if (s[k] < 0 < s_n[k]) or (s_n[k] < 0 < s[k]):
            a = s[k] / (s[k] - s_n[k])
            out.append(poly[k] + a * (nxt[k] - poly[k]))
    return np.array(out).reshape(-1, 2)


def box_polygon(box: Box) -> NDArray[np.float64]:
    """The box's first two axes as a CCW polygon, shape ``(4, 2)`` [m]."""
    (x0, y0), (x1, y1) = box.lower[:2], box.upper[:2]
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def clip_to_box(poly: NDArray[np.float64], box: Box) -> NDArray[np.float64]:
    """Clip any simple polygon to an axis-aligned box (a convex window)."""
    for normal, off in (((-1, 0), -box.lower[0]), ((1, 0), box.upper[0]),
                        ((0, -1), -box.lower[1]), ((0, 1), box.upper[1])):
        poly = _clip(poly, np.array(normal, dtype=float), float(off))
    return poly


def voronoi_cell(i: int, points: NDArray[np.float64], neighbours: ArrayLike, box: Box
                 ) -> NDArray[np.float64]:
    """Ordinary Voronoi cell V_i clipped to ``box``, as a CCW polygon (k, 2)."""
    poly = box_polygon(box)
    Pi = points[i]
    for j in np.asarray(neighbours, dtype=np.intp):
        normal = points[j] - Pi
        poly = _clip(poly, normal, float(normal @ (0.5 * (points[j] + Pi))))
    return poly


def densify(poly: NDArray[np.float64], step: float) -> NDArray[np.float64]:
    """Polygon with extra vertices so that no edge is longer than ``step``."""
    if len(poly) < 2:
        return poly
    nxt = np.roll(poly, -1, axis=0)
    lengths = np.linalg.norm(nxt - poly, axis=1)
    parts = [poly[k] + np.linspace(0, 1, max(1, int(np.ceil(lengths[k] / step))),
                                   endpoint=False)[:, None] * (nxt[k] - poly[k])
             for k in range(len(poly))]
    return np.concatenate(parts)


def points_in_polygon(points: ArrayLike, poly: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Even-odd (crossing number) test of (p, 2) points against a polygon (k, 2)."""
    X = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(poly) < 3:
        return np.zeros(len(X), dtype=bool)
    a, b = poly, np.roll(poly, -1, axis=0)
    x, y = X[:, :1], X[:, 1:]
    straddle = (a[:, 1] > y) != (b[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return (np.count_nonzero(straddle & (x < xc), axis=1) % 2) == 1


def polygon_area(poly: NDArray[np.float64]) -> float:
    """Signed (shoelace) area of a polygon ``(k, 2)`` [m^2]: positive when it runs CCW."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


class ZermeloVoronoiDiagram:
    """The ZVD of generators (pursuer positions) at time ``t`` (Prop. 2.1, module docstring).

    Cheap to construct; :attr:`cells` (ZV polygons clipped to ``domain``) and
    :attr:`voronoi_cells` (ordinary cells, the pre-images) are computed on first access.
    ``domain`` defaults to the generators' bounding box padded by a quarter of its size
    (at least 2 m). ``neighbours`` may come from an updated Delaunay triangulation
    (:class:`pe_ros.core.relay.kinetic_delaunay.KineticDelaunay`, Algorithm 1).
    """

    def __init__(self, generators: ArrayLike, max_speed: float, flow: FlowField, t: float,
                 *, domain: Box | None = None, ids: tuple[str, ...] = (),
                 edge_step: float = 0.05,
                 neighbours: list[NDArray[np.intp]] | None = None) -> None:
        self.generators = check_generators(generators)
        if not flow.is_uniform:
            raise ValueError(f"the ZVD homeomorphism (Prop. 2.1) needs w = w(t); {flow.name} "
                             "depends on X - use arrival_time_labels")
        self.w_bar = float(flow.speed_bound())
        if not max_speed > self.w_bar:
            raise ValueError(f"max speed {max_speed} must exceed the flow bound {self.w_bar} "
                             "(eq. 5) for the ZVD to be a partition")
        self.max_speed = float(max_speed)
        self.flow = flow
        self.t = float(t)
        self.ids = ids or tuple(f"p{k + 1}" for k in range(len(self.generators)))
        if domain is None:
            lo, hi = self.generators.min(0), self.generators.max(0)
            pad = max(2.0, 0.25 * float((hi - lo).max()))
            domain = Box(tuple(lo - pad), tuple(hi + pad))
        self.domain = domain
        self.edge_step = float(edge_step)
        self._neighbours = neighbours

    @cached_property
    def neighbours(self) -> list[NDArray[np.intp]]:
        return self._neighbours or voronoi_neighbours(self.generators)

    @cached_property
    def _preimage_box(self) -> Box:
        pts = np.vstack([self.generators, box_polygon(self.domain)])
        lo, hi = pts.min(0), pts.max(0)
        t_max = float(np.linalg.norm(hi - lo)) / (self.max_speed - self.w_bar)
        pad = self.w_bar * t_max + 1.0
        return Box(tuple(lo - pad), tuple(hi + pad))

    @cached_property
    def _table(self):  # type: ignore[no-untyped-def]
        b = self._preimage_box
        diag = float(np.hypot(b.upper[0] - b.lower[0], b.upper[1] - b.lower[1]))
        return flow_integral_table(self.flow, self.t, diag / self.max_speed + 0.1, step=0.01)

    def transform(self, i: int, X: ArrayLike) -> NDArray[np.float64]:
        """f_{P_i}(X) of eq. (3) in the general form of the module docstring; X (..., 2)."""
        X = np.asarray(X, dtype=float)
        T = np.linalg.norm(X - self.generators[i], axis=-1) / self.max_speed
        return X + self._table.displacement(T)

    @cached_property
    def voronoi_cells(self) -> tuple[NDArray[np.float64], ...]:
        return tuple(voronoi_cell(i, self.generators, self.neighbours[i], self._preimage_box)
                     for i in range(len(self.generators)))

    @cached_property
    def cells(self) -> tuple[NDArray[np.float64], ...]:
        """Z_i = F(V_i) clipped to the domain: (k_i, 2) polygons (possibly empty)."""
        return tuple(
            clip_to_box(self.transform(i, densify(V, self.edge_step)), self.domain)
            for i, V in enumerate(self.voronoi_cells))

    def locate(self, points: ArrayLike) -> NDArray[np.intp]:
        """Index of the cell holding each point (p, 2); -1 outside the domain.

        Uses the polygons (so it is as exact as ``edge_step``); :func:`nearest_generator`
        gives the exact answer from eq. (7).
        """
        X = np.asarray(points, dtype=float).reshape(-1, 2)
        out = np.full(len(X), -1, dtype=np.intp)
        inside = self.domain.contains(X)
        for i, cell in enumerate(self.cells):
            hit = inside & (out < 0) & points_in_polygon(X, cell)
            out[hit] = i
        return out

    def nearest_generator(self, points: ArrayLike) -> NDArray[np.intp]:
        """Exact cell membership by Definition 2.1 ii (least TTI, eq. 7), any point."""
        T = time_to_intercept_batch(self.generators, np.asarray(points, dtype=float)
                                    .reshape(-1, 2), self.max_speed, self.flow, self.t).time
        return np.argmin(T, axis=0).astype(np.intp)


def arrival_time_labels(
    generators: ArrayLike, max_speeds: ArrayLike, flow: FlowField, t: float,
    xs: ArrayLike, ys: ArrayLike, *, domain: Box | None = None,
) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Label the grid nodes (ys x xs) by the generator that reaches them first.

    Returns ``(labels, times)`` of shape (len(ys), len(xs)). For uniform flows the times
    are eq. (7) solved exactly for every node. For flows w(X, t) they come from a
    time-dependent multi-source Dijkstra on the grid with a 16-neighbour stencil, where a
    move along unit direction e has ground speed <w, e> + sqrt(u^2 - |w|^2 + <w, e>^2)
    (w at the segment midpoint and the time of departure). An approximation that
    over-estimates times: the stencil directions are 18.4-26.6 degrees apart, so a path
    made of stencil moves is up to F - 1 = 2.7 % slower in still air, 3.6 % at
    ``|w| / u = 0.3`` and 4.3 % at 0.5 (the offset speed disk is less round); a generator
    off the grid nodes adds up to ``(1 + F) d / (u - w_bar)``, ``d`` its distance to the
    nearest corner of its cell (the seeds). Tested against the exact reachable sets of an
    affine flow (tests/core/relay/test_zermelo_voronoi.py).
    """
    P = np.asarray(generators, dtype=float)
    u = np.broadcast_to(np.asarray(max_speeds, dtype=float), (len(P),))
    gx, gy = np.meshgrid(np.asarray(xs, dtype=float), np.asarray(ys, dtype=float))
    nodes = np.stack([gx.ravel(), gy.ravel()], axis=1)
    if flow.is_uniform:
        T = time_to_intercept_batch(P, nodes, u, flow, t).time
        return (np.argmin(T, axis=0).reshape(gx.shape).astype(np.intp),
                T.min(axis=0).reshape(gx.shape))
    return _dijkstra_labels(P, u, flow, t, np.asarray(xs, dtype=float),
                            np.asarray(ys, dtype=float))


_STENCIL = [(1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1),
            (2, 1), (1, 2), (-1, 2), (-2, 1), (-2, -1), (-1, -2), (1, -2), (2, -1)]


def _dijkstra_labels(P, u, flow, t, xs, ys):  # type: ignore[no-untyped-def]
    nx, ny = len(xs), len(ys)
    times = np.full((ny, nx), np.inf)
    labels = np.full((ny, nx), -1, dtype=np.intp)
    heap: list[tuple[float, int, int, int]] = []
    # seed: each generator reaches the 4 nodes of its grid cell by a straight run
    for g, p in enumerate(P):
        ix = int(np.clip(np.searchsorted(xs, p[0]) - 1, 0, nx - 2))
        iy = int(np.clip(np.searchsorted(ys, p[1]) - 1, 0, ny - 2))
        for jx in (ix, ix + 1):
            for jy in (iy, iy + 1):
                T = _segment_time(flow, p, np.array([xs[jx], ys[jy]]), u[g], t)
                heapq.heappush(heap, (t + T, g, jy, jx))
    done = np.zeros((ny, nx), dtype=bool)
    while heap:
        tk, g, iy, ix = heapq.heappop(heap)
        if done[iy, ix]:
            continue
        done[iy, ix] = True
        times[iy, ix], labels[iy, ix] = tk - t, g
        a = np.array([xs[ix], ys[iy]])
        for dx, dy in _STENCIL:
            jx, jy = ix + dx, iy + dy
            if 0 <= jx < nx and 0 <= jy < ny and not done[jy, jx]:
                T = _segment_time(flow, a, np.array([xs[jx], ys[jy]]), u[g], tk)
                heapq.heappush(heap, (tk + T, g, jy, jx))
    return labels, times


def _segment_time(flow: FlowField, a: NDArray[np.float64], b: NDArray[np.float64],
                  u: float, t: float) -> float:
    d = b - a
    L = float(np.hypot(*d))
    if L == 0.0:
        return 0.0
    e = d / L
    w = flow.velocity((0.5 * (a + b))[None, :], t)[0]
    we = float(w @ e)
    disc = u * u - float(w @ w) + we * we
    speed = we + np.sqrt(max(disc, 0.0))
    return L / speed if speed > 0 else float("inf")
