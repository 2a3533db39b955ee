"""The usable set of eq. (88) on Zermelo-extremal fronts: a converged capture time, no PDE.

A second method for the games where Proposition 4.1 holds (``v_bar <= min_i u_bar_i``), in
a flow without obstacles or walls in play, independent of the level-set solver:

1. **Fronts.** Every player's reachability front at time ``t`` is the closed polygon of
   the endpoints of its time-optimal extremals (Pontryagin: ``n = lambda / |lambda|``,
   ``d lambda / dt = -(dw/dX)^T lambda``, RK4 with steps of at most ``max_dt``), one per
   initial heading. Headings are inserted until consecutive endpoints are closer than
   ``ds_near`` within ``near_radius`` of the capture point and ``ds_far`` elsewhere, so
   the polygon is within ``ds^2 kappa / 8`` of the front (1e-7 m near X_f at the
   defaults). Past a caustic the endpoint curve folds (swallowtails); its loops have
   winding number 2 and lie inside the set, so "inside" is a non-zero winding number and
   the distance from an outside point to the curve is its distance to the set.
2. **Margin.** ``m(t) = min_X max(sd_E(X), max_i (r - sd_P^i(X)))`` with the polygons'
   exact signed distances: minus the inradius of the usable set (eq. 88) while it is
   non-empty, the overlap depth after. It is the level-set capture test
   (:func:`~.usable_set.usable_margin`) computed with exact geometry instead of grid
   fields, and it is continuous through capture, where it vanishes.
3. **Capture time.** ``T`` is the root of ``m`` (Brent's method, ``xtol``), bracketed by a
   scan; :func:`extremal_capture` also returns two certificates for the polygons: a point
   of the usable set at ``T - certify_dt`` and a Lipschitz branch-and-bound proof that the
   usable set is empty at ``T + certify_dt`` (every signed distance is 1-Lipschitz, so
   ``g(c) - rho`` bounds ``g`` on a cell of centre ``c`` and half-diagonal ``rho``).

What it cannot see: walls and obstacles (extremals do not stop at them; the result says
if a front leaves the box), sets with holes, and games where Prop. 4.1 fails (eq. 97).
:mod:`.zermelo_extremals` is the older coverage-raster version of the same idea (first
covered time on a ``dt_scan`` lattice, a raster of the evader's set): its T is biased by up
to the scan step and by pockets thinner than its raster.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq, minimize

from ..domain import Box
from ..flow.flow_field import FlowField


@dataclass(frozen=True)
class ExtremalCapture:
    """What :func:`extremal_capture` found.

    ``capture_time`` [s]: root of the margin (``None``: the usable set was not empty by
    ``t_max``). ``capture_point`` (shape ``(2,)``): where the usable set vanished (eq. 87).
    ``before_point``: a point of the usable set at ``capture_time - certify_dt`` (its
    margin ``before_margin < 0``); ``after_lower_bound`` > 0 proves the set empty at
    ``capture_time + certify_dt`` (branch and bound on the polygons). ``vertices``: polygon
    vertices per player at ``capture_time``; ``inside_box``: every front inside ``box``
    at ``capture_time`` (else walls would matter and the comparison is void).
    """

    capture_time: float | None
    capture_point: NDArray[np.float64] | None
    before_point: NDArray[np.float64] | None
    before_margin: float | None
    after_lower_bound: float | None
    certify_dt: float
    vertices: dict[str, int]
    inside_box: bool | None


@nb.njit(cache=True)
def _signed_distance(px, py, poly):  # pragma: no cover - compiled
    """Signed distance of (px, py) to the closed polygon ``poly`` (m, 2) and the nearest
    point: negative where the winding number is non-zero."""
    m = poly.shape[0]
    best = np.inf
    qx, qy = 0.0, 0.0
    wn = 0
    for j in range(m):
        ax, ay = poly[j, 0], poly[j, 1]
        k = j + 1 if j + 1 < m else 0
        bx, by = poly[k, 0], poly[k, 1]
        ex, ey = bx - ax, by - ay
        l2 = ex * ex + ey * ey
        s = 0.0
        if l2 > 0.0:
            s = ((px - ax) * ex + (py - ay) * ey) / l2
            s = min(1.0, max(0.0, s))
        cx, cy = ax + s * ex, ay + s * ey
        d2 = (px - cx) ** 2 + (py - cy) ** 2
        if d2 < best:
            best, qx, qy = d2, cx, cy
        cross = ex * (py - ay) - (px - ax) * ey
        if ay <= py:
            if by > py and cross > 0.0:
                wn += 1
        elif by <= py and cross < 0.0:
            wn -= 1
    d = np.sqrt(best)
    return (-d if wn != 0 else d), qx, qy


@nb.njit(cache=True)
def _margin_field(points, polys, offsets, r, out):  # pragma: no cover - compiled
    """``out[k] = max(sd_E, max_i (r - sd_P^i))`` at ``points`` (polygon 0 is the
    evader's; ``polys[offsets[i]:offsets[i + 1]]`` is polygon i)."""
    n_poly = offsets.size - 1
    for k in range(points.shape[0]):
        px, py = points[k, 0], points[k, 1]
        g, _, _ = _signed_distance(px, py, polys[offsets[0]:offsets[1]])
        for i in range(1, n_poly):
            d, _, _ = _signed_distance(px, py, polys[offsets[i]:offsets[i + 1]])
            g = max(g, r - d)
        out[k] = g


class _Fan:
    """One player's extremals: headings (sorted), and their state at a checkpoint time."""

    def __init__(self, flow: FlowField, start: ArrayLike, u_bar: float, t0: float,
                 n0: int, max_dt: float) -> None:
        self.flow, self.u_bar, self.t0, self.max_dt = flow, float(u_bar), float(t0), max_dt
        self.start = np.asarray(start, float)
        self.theta = np.linspace(0.0, 2 * np.pi, n0, endpoint=False)
        self.t_c = self.t0
        self.x_c, self.l_c = self._initial(self.theta)

    def _initial(self, theta: NDArray[np.float64]
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        x = np.repeat(self.start[None, :], len(theta), axis=0)
        return x, np.stack([np.cos(theta), np.sin(theta)], axis=-1)

    def _rhs(self, x: NDArray[np.float64], lam: NDArray[np.float64], t: float
             ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        n = lam / np.linalg.norm(lam, axis=-1, keepdims=True)
        J = self.flow.jacobian(x, t)
        dlam = -(J[:, 0, :] * lam[:, :1] + J[:, 1, :] * lam[:, 1:])     # -(dw/dX)^T lambda
        return self.u_bar * n + self.flow.velocity(x, t), dlam

    def _integrate(self, x: NDArray[np.float64], lam: NDArray[np.float64], t: float,
                   t_end: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        steps = max(1, int(np.ceil((t_end - t) / self.max_dt - 1e-9)))
        h = (t_end - t) / steps
        for _ in range(steps):
            k1x, k1l = self._rhs(x, lam, t)
            k2x, k2l = self._rhs(x + 0.5 * h * k1x, lam + 0.5 * h * k1l, t + 0.5 * h)
            k3x, k3l = self._rhs(x + 0.5 * h * k2x, lam + 0.5 * h * k2l, t + 0.5 * h)
            k4x, k4l = self._rhs(x + h * k3x, lam + h * k3l, t + h)
            x = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
            lam = lam + h / 6 * (k1l + 2 * k2l + 2 * k3l + k4l)
            lam = lam / np.linalg.norm(lam, axis=-1, keepdims=True)
            t += h
        return x, lam

    def checkpoint(self, t: float) -> None:
        """Store the state at ``t`` (integrated from the old checkpoint or the start)."""
        if t > self.t_c:
            self.x_c, self.l_c = self._integrate(self.x_c, self.l_c, self.t_c, t)
        elif t < self.t_c:
            x, lam = self._initial(self.theta)
            self.x_c, self.l_c = self._integrate(x, lam, self.t0, t) if t > self.t0 else (x, lam)
        self.t_c = t

    def positions(self, t: float) -> NDArray[np.float64]:
        """Endpoints at ``t``, in heading order (shape ``(n, 2)``): from the checkpoint if
        ``t`` is past it, else from the start."""
        if t == self.t_c:
            return self.x_c.copy()
        if t > self.t_c:
            return self._integrate(self.x_c, self.l_c, self.t_c, t)[0]
        x, lam = self._initial(self.theta)
        return self._integrate(x, lam, self.t0, t)[0] if t > self.t0 else x

    def refine(self, t: float, near: NDArray[np.float64] | None, near_radius: float,
               ds_near: float, ds_far: float, max_headings: int) -> NDArray[np.float64]:
        """Insert mid-headings until consecutive endpoints at ``t`` are close enough;
        returns the endpoints at ``t`` (only the new extremals are integrated)."""
        x = self.positions(t)
        while len(self.theta) < max_headings:
            nxt = np.roll(x, -1, axis=0)
            gap = np.linalg.norm(nxt - x, axis=-1)
            tol = np.full(len(x), ds_far)
            if near is not None:
                close = np.linalg.norm(0.5 * (nxt + x) - near, axis=-1) < near_radius + gap
                tol[close] = ds_near
            dth = np.diff(np.append(self.theta, self.theta[0] + 2 * np.pi))
            bad = (gap > tol) & (dth > 1e-12)
            if not np.any(bad):
                break
            # split each long gap into as many pieces as the linear estimate needs
            k = np.minimum(64, np.ceil(gap[bad] / tol[bad])).astype(int)
            new = np.mod(np.concatenate([
                th + dt * np.arange(1, kk) / kk
                for th, dt, kk in zip(self.theta[bad], dth[bad], k)]), 2 * np.pi)
            x_new, l_new = self._initial(new)
            if self.t_c > self.t0:
                x_new, l_new = self._integrate(x_new, l_new, self.t0, self.t_c)
            p_new = x_new if t == self.t_c else self._integrate(x_new, l_new, self.t_c, t)[0]
            order = np.argsort(np.concatenate([self.theta, new]))
            self.theta = np.concatenate([self.theta, new])[order]
            self.x_c = np.concatenate([self.x_c, x_new])[order]
            self.l_c = np.concatenate([self.l_c, l_new])[order]
            x = np.concatenate([x, p_new])[order]
        return x


def _stack(polys: list[NDArray[np.float64]]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    offsets = np.cumsum([0] + [len(p) for p in polys]).astype(np.int64)
    return np.ascontiguousarray(np.concatenate(polys)), offsets


def margin_values(polys: list[NDArray[np.float64]], r: float, points: ArrayLike
                  ) -> NDArray[np.float64]:
    """``max(sd_E, max_i (r - sd_P^i))`` at ``points`` (n, 2); ``polys[0]`` is the
    evader's front polygon, the others the pursuers'."""
    P, off = _stack(polys)
    pts = np.ascontiguousarray(np.atleast_2d(np.asarray(points, float)))
    out = np.empty(len(pts))
    _margin_field(pts, P, off, float(r), out)
    return out


def local_margin(polys: list[NDArray[np.float64]], r: float, x0: ArrayLike,
                 span: float) -> tuple[float, NDArray[np.float64]]:
    """Least margin near ``x0``: a 41 x 41 lattice over ``x0 +- span``, then the minimax
    polished as ``min z s.t. f_j(X) <= z`` (SLSQP, exact distance gradients)."""
    x0 = np.asarray(x0, float)
    lat = np.linspace(-span, span, 41)
    pts = np.stack(np.meshgrid(lat, lat, indexing="ij"), -1).reshape(-1, 2) + x0
    v = margin_values(polys, r, pts)
    k = int(np.argmin(v))
    best_v, best_x = float(v[k]), pts[k].copy()
    P, off = _stack(polys)

    def parts(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        f = np.empty(len(polys))
        g = np.empty((len(polys), 2))
        for i in range(len(polys)):
            d, qx, qy = _signed_distance(float(x[0]), float(x[1]), P[off[i]:off[i + 1]])
            dx = np.array([x[0] - qx, x[1] - qy])
            nrm = float(np.hypot(*dx))
            grad = dx / nrm if nrm > 0 else np.zeros(2)
            grad = grad if d >= 0 else -grad
            f[i], g[i] = (d, grad) if i == 0 else (r - d, -grad)
        return f, g

    cons = {"type": "ineq",
            "fun": lambda z: z[2] - parts(z[:2])[0],
            "jac": lambda z: np.hstack([-parts(z[:2])[1], np.ones((len(polys), 1))])}
    sol = minimize(lambda z: z[2], np.array([*best_x, best_v]),
                   jac=lambda z: np.array([0.0, 0.0, 1.0]), constraints=[cons],
                   method="SLSQP", options={"ftol": 1e-13, "maxiter": 200})
    xs = np.asarray(sol.x[:2], float)
    vs = float(margin_values(polys, r, xs)[0])
    if vs < best_v:
        best_v, best_x = vs, xs
    return best_v, best_x


def certify_empty(polys: list[NDArray[np.float64]], r: float, *, cell: float = 0.05,
                  rho_min: float = 1e-6, max_cells: int = 400_000
                  ) -> tuple[float, float, NDArray[np.float64]]:
    """Branch and bound of ``g = max(sd_E, max_i (r - sd_P^i))`` over the evader polygon's
    bounding box, until its sign is decided.

    Returns ``(lower, upper, argmin)`` with ``lower <= min g <= upper``: ``lower > 0``
    proves the usable set empty (every signed distance is 1-Lipschitz, so is their max,
    and ``g(c) - rho`` bounds ``g`` on a cell of centre ``c`` and half-diagonal ``rho``);
    ``upper < 0`` exhibits a point of it. Cells that cannot hold the minimum are dropped,
    the others split in four, until one of the two holds, the cells are smaller than
    ``rho_min`` or more than ``max_cells`` are left (then undecided: ``lower <= 0 <= upper``).
    """
    lo, hi = polys[0].min(axis=0) - cell, polys[0].max(axis=0) + cell
    n = np.maximum(1, np.ceil((hi - lo) / cell).astype(int))
    ax = [lo[i] + (np.arange(n[i]) + 0.5) * cell for i in range(2)]
    c = np.stack(np.meshgrid(*ax, indexing="ij"), -1).reshape(-1, 2)
    half = 0.5 * cell
    upper, arg = np.inf, c[0]
    quad = np.array([[-1, -1], [-1, 1], [1, -1], [1, 1]], float)
    while True:
        v = margin_values(polys, r, c)
        k = int(np.argmin(v))
        if v[k] < upper:
            upper, arg = float(v[k]), c[k].copy()
        rho = half * np.sqrt(2.0)
        keep = v - rho < upper
        lower = float(np.min(v[keep] - rho)) if np.any(keep) else upper
        if lower > 0.0 or upper < 0.0 or rho <= rho_min or 4 * np.count_nonzero(keep) > max_cells:
            return min(lower, upper), upper, arg
        half *= 0.5
        c = (c[keep][:, None, :] + half * quad[None]).reshape(-1, 2)


@dataclass
class _Search:
    """Where the margin was last least, and how far around it to look."""

    x: NDArray[np.float64]
    span: float = 0.5


def extremal_capture(flow: FlowField, pursuers: list[tuple[ArrayLike, float]],
                     evader: tuple[ArrayLike, float], *, guess: float,
                     guess_point: ArrayLike, t0: float = 0.0, capture_radius: float = 0.0,
                     box: Box | None = None, bracket: float = 0.05, xtol: float = 1e-7,
                     certify_dt: float = 5e-3, n_headings: int = 720,
                     max_dt: float = 0.0025, ds_near: float = 1e-3, ds_far: float = 0.05,
                     near_radius: float = 0.5, max_headings: int = 40_000
                     ) -> ExtremalCapture:
    """Capture time of a Prop. 4.1 game on extremal fronts (root of the exact margin).

    ``pursuers``: ``[(start, u_bar), ...]``; ``evader``: ``(start, v_bar)``. ``guess`` [s]
    and ``guess_point`` (e.g. any solver's T and X_f) only place the search: the bracket
    ``guess +- bracket`` is widened until the margin changes sign, and the polygons are
    refined near the point where the margin is least. The root's accuracy is set by
    ``xtol``, ``max_dt`` (RK4, fourth order), ``ds_near`` and the heading count: going from
    240 headings, 5 ms, 2 mm to these defaults moved T by 8e-9 to 1.1e-7 s and X_f by at
    most 2 mm on the section 4.5 games measured ({P1}, Fig. 26, flow 107;
    ``benchmarks/capture_time_accuracy.py --converge``).
    ``box``: the domain; the result says whether every front lies inside it at T (walls,
    which extremals ignore, would otherwise shape the sets).
    """
    fans = [_Fan(flow, evader[0], evader[1], t0, n_headings, max_dt)] + [
        _Fan(flow, p, u, t0, n_headings, max_dt) for p, u in pursuers]
    at = _Search(np.asarray(guess_point, float))

    def polys_at(t: float) -> list[NDArray[np.float64]]:
        return [f.refine(t, at.x, near_radius, ds_near, ds_far, max_headings) for f in fans]

    def margin(t: float) -> float:
        v, x = local_margin(polys_at(t), capture_radius, at.x, at.span)
        at.x = x
        at.span = max(0.02, min(0.5, 4 * abs(v)))
        return v

    lo, hi = max(t0 + 1e-6, guess - bracket), guess + bracket
    for f in fans:
        f.checkpoint(lo)
    m_lo = margin(lo)
    while m_lo >= 0.0 and lo > t0 + 1e-6:
        lo = max(t0 + 1e-6, lo - bracket)
        for f in fans:
            f.checkpoint(lo)
        m_lo = margin(lo)
    m_hi = margin(hi)
    while m_hi < 0.0 and hi < guess + 20 * bracket:
        hi += bracket
        m_hi = margin(hi)
    if m_hi < 0.0 or m_lo >= 0.0:
        return ExtremalCapture(None, None, None, None, None, certify_dt, {}, None)
    T = float(brentq(margin, lo, hi, xtol=xtol))
    margin(T)
    x_T = at.x.copy()
    polys_T = polys_at(T)
    inside = None if box is None else bool(all(np.all(box.contains(p)) for p in polys_T))
    before_m, before_x = local_margin(polys_at(T - certify_dt), capture_radius, x_T, 0.05)
    lower, _, _ = certify_empty(polys_at(T + certify_dt), capture_radius)
    names = ["E"] + [f"P{k + 1}" for k in range(len(pursuers))]
    return ExtremalCapture(T, x_T, before_x, before_m, lower, certify_dt,
                           {k: len(p) for k, p in zip(names, polys_T)}, inside)
