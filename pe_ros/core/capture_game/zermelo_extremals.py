"""Reachable fronts from time-optimal Zermelo extremals (an independent check, no PDE).

For ``dX/dt = u_bar n + w(X, t)``, ``|n| <= 1``, Pontryagin's principle gives the
extremals of the reachable set: ``n = lambda / |lambda|`` with the costate
``d lambda / dt = -(dw/dX)^T lambda`` (Zermelo's navigation problem). Shooting a fan of
initial headings ``lambda(t0) = [cos theta, sin theta]`` from a start point and integrating
to time ``t`` gives points on (or, past caustics, inside) the reachability front at ``t``;
for smooth flows and short times the endpoints trace the front itself. This module is used
by the tests to confirm the level-set fronts and capture times.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..flow.flow_field import FlowField


@dataclass(frozen=True)
class ExtremalFan:
    """``positions[k, m]`` (shape ``(n_times, n_headings, 2)``) at ``times[k]``."""

    times: NDArray[np.float64]
    headings: NDArray[np.float64]
    positions: NDArray[np.float64]
    costates: NDArray[np.float64]


def shoot_extremals(flow: FlowField, start: ArrayLike, u_bar: float, t0: float,
                    times: ArrayLike, *, n_headings: int = 720, max_dt: float = 0.005
                    ) -> ExtremalFan:
    """Integrate the state-costate ODE with RK4 for every heading; sample at ``times``."""
    ts = np.sort(np.asarray(times, dtype=float))
    th = np.linspace(0.0, 2 * np.pi, n_headings, endpoint=False)
    x = np.repeat(np.asarray(start, float)[None, :], n_headings, axis=0)
    lam = np.stack([np.cos(th), np.sin(th)], axis=-1)

    def f(x: NDArray[np.float64], lam: NDArray[np.float64], t: float
          ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        n = lam / np.linalg.norm(lam, axis=-1, keepdims=True)
        J = flow.jacobian(x, t)
        return u_bar * n + flow.velocity(x, t), -np.einsum("kji,kj->ki", J, lam)

    out_x, out_l = [], []
    t = t0
    for target in ts:
        while t < target - 1e-12:
            h = min(max_dt, target - t)
            k1x, k1l = f(x, lam, t)
            k2x, k2l = f(x + 0.5 * h * k1x, lam + 0.5 * h * k1l, t + 0.5 * h)
            k3x, k3l = f(x + 0.5 * h * k2x, lam + 0.5 * h * k2l, t + 0.5 * h)
            k4x, k4l = f(x + h * k3x, lam + h * k3l, t + h)
            x = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
            lam = lam + h / 6 * (k1l + 2 * k2l + 2 * k3l + k4l)
            lam = lam / np.linalg.norm(lam, axis=-1, keepdims=True)
            t += h
        out_x.append(x.copy())
        out_l.append(lam.copy())
    return ExtremalFan(ts, th, np.array(out_x), np.array(out_l))


def inside_polygon(points: ArrayLike, polygon: ArrayLike) -> NDArray[np.bool_]:
    """Non-zero winding test of ``points`` (n, 2) against the closed ``polygon`` (m, 2)."""
    p = np.asarray(points, float)
    v = np.asarray(polygon, float)
    a, b = v, np.roll(v, -1, axis=0)
    px, py = p[:, None, 0], p[:, None, 1]
    cross = (b[None, :, 0] - a[None, :, 0]) * (py - a[None, :, 1]) - \
        (px - a[None, :, 0]) * (b[None, :, 1] - a[None, :, 1])
    up = (a[None, :, 1] <= py) & (b[None, :, 1] > py) & (cross > 0)
    down = (a[None, :, 1] > py) & (b[None, :, 1] <= py) & (cross < 0)
    return (up.sum(axis=1) - down.sum(axis=1)) != 0


def extremal_capture_time(flow: FlowField, pursuers: list[tuple[ArrayLike, float]],
                          evader: tuple[ArrayLike, float], *, t0: float = 0.0,
                          t_max: float = 10.0, dt_scan: float = 0.01,
                          n_headings: int = 720, raster: float = 0.02
                          ) -> tuple[float | None, NDArray[np.float64]]:
    """First time the evader's extremal set lies inside the union of the pursuers' ones.

    Condition (89), valid when ``v_bar <= min u_bar`` (Proposition 4.1). The sets are the
    polygons of the extremal endpoints; the evader's set is rasterised with spacing
    ``raster`` [m] so uncovered holes in its interior (the non-unique case, eq. 103) count.
    Under Prop. 4.1 coverage persists once reached, so the first covered time on the
    ``dt_scan`` lattice is found by bisection. Returns (T or None, last uncovered point).
    """
    times = np.arange(t0 + dt_scan, t_max + 1e-9, dt_scan)
    fan_e = shoot_extremals(flow, evader[0], evader[1], t0, times, n_headings=n_headings)
    fans = [shoot_extremals(flow, p, u, t0, times, n_headings=n_headings) for p, u in pursuers]

    def uncovered(k: int) -> NDArray[np.float64]:
        poly = fan_e.positions[k]
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        axes = [np.arange(lo[i], hi[i] + raster, raster) for i in range(2)]
        pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 2)
        pts = np.concatenate([pts[inside_polygon(pts, poly)], poly])
        covered = np.zeros(len(pts), bool)
        for fan in fans:
            covered |= inside_polygon(pts, fan.positions[k])
        return pts[~covered]

    lo_k, hi_k = -1, len(times) - 1
    if len(uncovered(hi_k)):
        return None, uncovered(hi_k).mean(axis=0)
    while hi_k - lo_k > 1:
        mid = (lo_k + hi_k) // 2
        if len(uncovered(mid)):
            lo_k = mid
        else:
            hi_k = mid
    last = uncovered(lo_k).mean(axis=0) if lo_k >= 0 else np.asarray(evader[0], float)
    return float(times[hi_k]), last
