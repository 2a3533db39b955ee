"""Barriers and capture/escape zones of the linear-flow game (section 3.3.2 and 3.4).

A barrier is the RPE path (eq. 60) leaving a BUP point tangentially (eq. 61). Validity rules
of section 3.4: a path that enters the capture ball at once is discarded; a path that meets
the terminal circle again is cut there. When every valid barrier is cut, the barriers close
bounded regions together with arcs of the circle and separate the plane; the regions that
contain the usable part are the capture zone. Otherwise (cases 1, 3 and 4 of section 3.4)
the capture zone is the part of the plane swept by the optimal trajectories of the game of
degree (eqs. 72-79) emanating from the usable part.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from pe_ros.core.linear_game.linear_flow_game import (
    TWO_PI,
    LinearGameProblem,
    UsablePart,
    boundary_curvature,
    retrogressive_paths,
    usable_part,
)


@dataclass(frozen=True)
class Barrier:
    """One candidate barrier from BUP point ``P_index`` at angle ``s`` [rad].

    ``status`` is ``"discarded"`` (enters the ball ``B``), ``"cut"`` (meets the circle again
    at retrograde time ``tau_end`` and angle ``s_end``) or ``"open"`` (reaches ``tau_max`` or
    leaves the box ``|x|_inf <= extent``). ``x`` (shape ``(n, 2)``) is the valid part.
    """

    index: int
    s: float
    status: str
    curvature: float
    tau: NDArray[np.float64]
    x: NDArray[np.float64]
    tau_end: float
    s_end: float

    @property
    def valid(self) -> bool:
        return self.status != "discarded"


@dataclass(frozen=True)
class BarrierSet:
    """All four barriers and whether they separate the plane (every valid one is cut)."""

    usable: UsablePart
    barriers: tuple[Barrier, ...]
    separates: bool


def _crossing(problem: LinearGameProblem, x0: NDArray[np.float64], h: float) -> float:
    """Refine the re-entry time inside one step by bisection on ``|x| - l`` (eqs. 62-63)."""
    def gap(dt: float) -> float:
        if dt == 0.0:
            return float(np.linalg.norm(x0[0]) - problem.l)
        p = retrogressive_paths_from(problem, x0, dt)
        return float(np.linalg.norm(p) - problem.l)

    return brentq(gap, 0.0, h, xtol=1e-13) if gap(h) < 0.0 < gap(0.0) else h


def retrogressive_paths_from(problem: LinearGameProblem, state: NDArray[np.float64],
                             h: float) -> NDArray[np.float64]:
    """Position after one exponential-integrator step of length ``h`` from ``(x, nu)``."""
    from pe_ros.core.linear_game.linear_flow_game import _gauss_step_tables, _unit

    E, F, G, _ = _gauss_step_tables(problem.A, problem.k, h, 6)
    nq = _unit(np.einsum("qab,b->qa", G, state[1]))
    return E @ state[0] + np.einsum("qab,qb->a", F, nq)


def compute_barriers(problem: LinearGameProblem, *, tau_max: float = 20.0,
                     dtau: float = 0.002, extent: float = 5.0) -> BarrierSet:
    """Integrate and classify the barriers from ``s_1 .. s_4`` (eqs. 60-61, section 3.4)."""
    up = usable_part(problem)
    out: list[Barrier] = []
    if up.kind != "arcs":
        return BarrierSet(up, (), False)
    paths = retrogressive_paths(problem, up.bup, tau_max, dtau=dtau)
    radius = problem.l
    for i, s in enumerate(up.bup):
        curv = boundary_curvature(problem, s)
        x, nu, tau = paths.x[i], paths.nu[i], paths.tau
        r = np.linalg.norm(x, axis=-1)
        if curv < 0.0 or r[1] < radius:
            out.append(Barrier(i + 1, s, "discarded", curv, tau[:1], x[:1], 0.0, s))
            continue
        inside = np.nonzero(r[1:] < radius)[0]
        far = np.nonzero(np.abs(x[1:]).max(axis=-1) > extent)[0]
        j_in = inside[0] + 1 if inside.size else tau.size
        j_far = far[0] + 1 if far.size else tau.size
        if j_in < j_far:
            j = j_in - 1
            dt = _crossing(problem, np.stack([x[j], nu[j]]), tau[1] - tau[0])
            xe = retrogressive_paths_from(problem, np.stack([x[j], nu[j]]), dt)
            xs = np.vstack([x[: j + 1], xe[None]])
            ts = np.append(tau[: j + 1], tau[j] + dt)
            s_end = math.atan2(xe[1], xe[0]) % TWO_PI
            out.append(Barrier(i + 1, s, "cut", curv, ts, xs, float(ts[-1]), s_end))
        else:
            n = min(j_far + 1, tau.size)
            out.append(Barrier(i + 1, s, "open", curv, tau[:n], x[:n], float(tau[n - 1]),
                               math.nan))
    valid = [b for b in out if b.valid]
    return BarrierSet(up, tuple(out), bool(valid) and all(b.status == "cut" for b in valid))


def _points_in_polygon(px: NDArray[np.float64], py: NDArray[np.float64],
                       poly: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Even-odd rule, vectorised over points (no matplotlib in the core)."""
    inside = np.zeros(px.shape, dtype=bool)
    xa, ya = poly[:, 0], poly[:, 1]
    xb, yb = np.roll(xa, -1), np.roll(ya, -1)
    for x1, y1, x2, y2 in zip(xa, ya, xb, yb, strict=True):
        if y1 == y2:
            continue
        hit = ((y1 > py) != (y2 > py)) & (px < (x2 - x1) * (py - y1) / (y2 - y1) + x1)
        inside ^= hit
    return inside


def barrier_regions(bs: BarrierSet, radius: float, *, n_arc: int = 400) -> list[NDArray]:
    """Closed polygons (barrier + circle arc on the usable side) bounded by cut barriers."""
    polys = []
    for b in bs.barriers:
        if b.status != "cut":
            continue
        d = 1.0 if bs.usable.is_usable(b.s + 1e-6) else -1.0
        span = (d * (b.s_end - b.s)) % TWO_PI
        ang = b.s + d * np.linspace(span, 0.0, n_arc)
        arc = radius * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        polys.append(np.vstack([b.x, arc]))
    return polys


@dataclass(frozen=True)
class CharacteristicFan:
    """Optimal trajectories of the game of degree from the usable part (eqs. 72-79).

    ``x`` has shape ``(m, n, 2)`` on the retrograde-time grid ``tau`` [s]. ``in_window``
    marks samples inside the box ``|x|_inf <= extent``; ``valid`` those that also precede
    the first re-entry into ``B``, where ``tau`` is the value (time to capture). Samples past
    a re-entry are still capturable (the forward path meets ``B``, only earlier), so the
    sweep that defines the capture zone uses ``in_window``. ``arc`` labels the usable arc.
    """

    s: NDArray[np.float64]
    tau: NDArray[np.float64]
    x: NDArray[np.float64]
    valid: NDArray[np.bool_]
    in_window: NDArray[np.bool_]
    arc: NDArray[np.int_]


def characteristic_fan(problem: LinearGameProblem, *, tau_max: float = 20.0,
                       dtau: float = 0.01, extent: float = 1.0, n_per_arc: int = 120,
                       spacing: float = 0.02, refine_rounds: int = 4,
                       max_paths: int = 3000) -> CharacteristicFan:
    """Sweep the usable part with RPE paths, refining in ``s`` until neighbours stay within
    ``spacing`` [m] of each other (or the budget ends: a genuine split stays a gap)."""
    up = usable_part(problem)
    if up.kind == "none":
        e = np.empty((0,))
        none = np.empty((0, 0), dtype=bool)
        return CharacteristicFan(e, e, np.empty((0, 0, 2)), none, none, np.empty(0, dtype=int))
    arcs = up.arcs if up.kind == "arcs" else ((0.0, TWO_PI),)
    groups = []
    for a, b in arcs:
        span = (b - a) % TWO_PI or TWO_PI
        eps = 1e-9 if up.kind == "arcs" else 0.0
        groups.append(a + np.linspace(eps, span - eps, n_per_arc, endpoint=up.kind == "arcs"))

    def integrate(s: NDArray[np.float64]):
        p = retrogressive_paths(problem, s, tau_max, dtau=dtau)
        r = np.linalg.norm(p.x, axis=-1)
        entered = r < problem.l * (1 - 1e-9)
        entered[:, 0] = False
        win = np.abs(p.x).max(-1) <= extent
        return p.tau, p.x, (np.cumsum(entered, axis=1) == 0) & win, win

    fans = [integrate(g) for g in groups]
    for _ in range(refine_rounds):
        total = sum(g.size for g in groups)
        grew = False
        for gi, (g, (tau, x, ok, win)) in enumerate(zip(groups, fans, strict=True)):
            both = win[:-1] & win[1:]
            gap = np.where(both, np.linalg.norm(x[1:] - x[:-1], axis=-1), 0.0).max(axis=1)
            need = np.nonzero(gap > spacing)[0]
            if need.size == 0 or total + need.size > max_paths:
                continue
            new_s = 0.5 * (g[need] + g[need + 1])
            _, xn, okn, winn = integrate(new_s)
            order = np.argsort(np.concatenate([g, new_s]))
            groups[gi] = np.concatenate([g, new_s])[order]
            fans[gi] = (tau, np.concatenate([x, xn])[order], np.concatenate([ok, okn])[order],
                        np.concatenate([win, winn])[order])
            total += need.size
            grew = True
        if not grew:
            break
    tau = fans[0][0]
    return CharacteristicFan(np.concatenate(groups) % TWO_PI, tau,
                             np.concatenate([f[1] for f in fans]),
                             np.concatenate([f[2] for f in fans]),
                             np.concatenate([f[3] for f in fans]),
                             np.concatenate([np.full(g.size, i) for i, g in enumerate(groups)]))


def fan_coverage(fan: CharacteristicFan, xs: NDArray[np.float64], ys: NDArray[np.float64], *,
                 max_edge: float, chunk: int = 50_000) -> NDArray[np.bool_]:
    """Grid nodes inside the region swept by the fan: rasterise the triangles between
    neighbouring paths of one arc at consecutive times. Triangles with an edge longer than
    ``max_edge`` [m] are skipped: neighbours that split apart leave a genuine gap."""
    cover = np.zeros((ys.size, xs.size), dtype=bool)
    if fan.s.size < 2:
        return cover
    same = fan.arc[:-1] == fan.arc[1:]
    w = fan.in_window
    ok = w[:-1, :-1] & w[1:, :-1] & w[:-1, 1:] & w[1:, 1:]
    ok &= same[:, None]
    i, j = np.nonzero(ok)
    a, b = fan.x[i, j], fan.x[i + 1, j]
    c, d = fan.x[i + 1, j + 1], fan.x[i, j + 1]
    # only the gap across neighbouring paths signals a split; steps along a path are smooth
    cross = np.maximum(np.linalg.norm(a - b, axis=-1), np.linalg.norm(c - d, axis=-1))
    keep = cross <= max_edge
    a, b, c, d = a[keep], b[keep], c[keep], d[keep]
    tri = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    h, x0, y0 = xs[1] - xs[0], xs[0], ys[0]
    for k0 in range(0, tri.shape[0], chunk):
        T = tri[k0:k0 + chunk]
        lo = np.floor((T.min(axis=1) - (x0, y0)) / h).astype(int)
        span = int(np.ceil((T.max(axis=1) - T.min(axis=1)).max() / h)) + 2
        off = np.arange(span)
        gx = lo[:, 0, None, None] + off[None, :, None]
        gy = lo[:, 1, None, None] + off[None, None, :]
        gx, gy = np.broadcast_arrays(gx, gy)
        px, py = x0 + gx * h, y0 + gy * h
        (ax, ay), (bx, by), (cx, cy) = ((T[:, q, 0, None, None], T[:, q, 1, None, None])
                                        for q in range(3))
        den = (by - cy) * (ax - cx) + (cx - bx) * (ay - cy)
        den = np.where(np.abs(den) < 1e-300, np.inf, den)
        l1 = ((by - cy) * (px - cx) + (cx - bx) * (py - cy)) / den
        l2 = ((cy - ay) * (px - cx) + (ax - cx) * (py - cy)) / den
        tol = -1e-9
        hit = (l1 >= tol) & (l2 >= tol) & (1 - l1 - l2 >= tol)
        hit &= (gx >= 0) & (gx < xs.size) & (gy >= 0) & (gy < ys.size)
        cover[gy[hit], gx[hit]] = True
    return cover


@dataclass(frozen=True)
class CaptureZones:
    """Capture/escape classification of relative positions on a square grid.

    ``capture`` and ``outside`` are boolean ``(ny, nx)`` masks over ``x`` x ``y``; areas [m^2]
    sum the (window-clipped) cells of nodes outside the ball ``B``. ``method`` is ``"barriers"``,
    ``"characteristics"`` or ``"none"`` (no usable part: all escape).
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    capture: NDArray[np.bool_]
    outside: NDArray[np.bool_]
    capture_area: float
    escape_area: float
    method: str
    separates: bool


def relative_grid(half_width: float, resolution: int):
    """Grid nodes ``x``, ``y`` and meshes ``X``, ``Y`` of the window ``[-hw, hw]^2`` [m]."""
    g = np.linspace(-half_width, half_width, resolution)
    X, Y = np.meshgrid(g, g)
    return g, g, X, Y


def capture_zones(problem: LinearGameProblem, *, half_width: float = 0.5,
                  resolution: int = 101, method: str = "auto", tau_max: float = 20.0,
                  dtau: float = 0.01, max_edge_cells: float = 3.0) -> CaptureZones:
    """Decide capture vs escape on a grid of relative positions (section 3.3.2, 3.4).

    ``method="auto"`` uses the barriers when they separate the plane and the sweep of the
    game-of-degree trajectories otherwise; "barriers" or "characteristics" force one.
    """
    xs, ys, X, Y = relative_grid(half_width, resolution)
    outside = np.hypot(X, Y) > problem.l
    h = xs[1] - xs[0]
    bs = compute_barriers(problem, tau_max=tau_max, extent=4.0 * half_width)
    if bs.usable.kind == "none":
        cap = np.zeros_like(outside)
        method = "none"
    else:
        if method == "auto":
            method = "barriers" if bs.separates else "characteristics"
        if method == "barriers":
            if not bs.separates:
                raise ValueError("the barriers do not separate the plane for this problem")
            cap = np.zeros_like(outside)
            for poly in barrier_regions(bs, problem.l):
                cap |= _points_in_polygon(X, Y, poly)
        elif method == "characteristics":
            fan = characteristic_fan(problem, tau_max=tau_max, dtau=dtau,
                                     extent=half_width + 6 * h, spacing=h)
            cap = fan_coverage(fan, xs, ys, max_edge=max_edge_cells * h)
        else:
            raise ValueError(f"unknown method {method!r}")
        cap &= outside
    # trapezoid weights: a node's cell is clipped to the window
    w1 = np.full(xs.size, h)
    w1[[0, -1]] = h / 2
    cell = np.outer(w1, w1)
    return CaptureZones(xs, ys, cap, outside, float(cell[cap].sum()),
                        float(cell[outside & ~cap].sum()), method, bs.separates)
