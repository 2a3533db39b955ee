"""Closed forms of chapter 5's games in a uniform flow: balls covering a ball.

In a uniform flow ``w(t)`` every player drifts by the same ``int w``, so in the drifting
frame the game is played without flow (simple motion) and every reachable set is a ball:
``R_P^i(t) = B(X_P0^i, u_i tau)``, ``R_E(t) = B(X_E0, v tau)`` about the starts carried
by the flow. Two quantities of section 5.3 then have closed forms, the cheap exact model
behind the assignment benchmark and tests:

* the first-entry time of Prop. 5.1 of a *fixed* point ``X`` into the drifting ball,
  :func:`first_entry_time`: the least root of ``|X - X_P0 - W(t)| = u t`` (``W = w t``
  for a constant ``w``: a quadratic);
* the capture time of a team (Theorem 5.1 with Prop. 5.2, ``v <= min_i u_i``),
  :func:`capture_time`: ``T = inf{tau : B(X_E0, v tau) <= U_i B(X_P0^i, u_i tau)}``
  (eq. 113), found by bisection on ``tau`` (covered stays covered by Lemma 5.1) with an
  exact test of whether a ball is covered by a union of balls, :func:`covered`.

:func:`covered` is the arrangement argument: a non-empty uncovered region ``D \\ U B_i``
has a boundary made of spherical patches; either it has a vertex (a point on three of the
spheres - the evader's included - in 3D, on two circles in 2D), or an edge that is a full
circle without vertices, or it is bounded by one whole sphere. So the ball is covered
unless one of these candidates - every triple point, one point of every pairwise
intersection circle and one point of every sphere (2D: pairwise intersection points and
one point of every circle) - lies in the closed evader ball and strictly outside every
pursuer ball it is not on. Tangencies (measure zero) are not resolved.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: relative tolerance of the strict "outside every other ball" test
_EPS = 1e-12


def first_entry_time(pursuer: ArrayLike, u_bar: float, point: ArrayLike,
                     w: ArrayLike | None = None) -> float:
    """``inf{t >= 0 : |X - X_P0 - w t| <= u t}`` [s] in a constant flow ``w`` (``None``:
    none); ``inf`` if the point is never inside (``u <= |w|`` and it falls behind)."""
    d = np.asarray(point, float) - np.asarray(pursuer, float)
    wv = np.zeros_like(d) if w is None else np.asarray(w, float)
    # |d - w t|^2 = u^2 t^2: (u^2 - |w|^2) t^2 + 2 (d.w) t - |d|^2 = 0
    a, b, c = u_bar ** 2 - wv @ wv, 2.0 * float(d @ wv), -float(d @ d)
    if c == 0.0:
        return 0.0
    if abs(a) < 1e-15 * (u_bar ** 2 + 1e-300):
        return -c / b if b > 0 else math.inf
    disc = b * b - 4 * a * c
    if disc < 0:
        return math.inf
    roots = sorted(((-b - math.sqrt(disc)) / (2 * a), (-b + math.sqrt(disc)) / (2 * a)))
    # the point is outside at t = 0 (c < 0): the first non-negative root is the entry
    return next((float(r) for r in roots if r >= 0.0), math.inf)


def covered(evader: ArrayLike, radius: float, centers: ArrayLike, radii: ArrayLike) -> bool:
    """Whether the closed ball ``B(evader, radius)`` lies in the union of the open balls
    ``B(centers[i], radii[i])`` (shapes ``(d,)``, ``(n, d)``, ``(n,)``; ``d`` = 2 or 3),
    by the arrangement's candidate points (module docstring)."""
    e = np.asarray(evader, float)
    C = np.atleast_2d(np.asarray(centers, float))
    R = np.asarray(radii, float).reshape(-1)
    if radius <= 0.0:
        return bool(np.any(np.linalg.norm(C - e, axis=1) < R))
    return bool(_covered_scaled(np.vstack([e, C]), np.concatenate([[radius], R]),
                                np.ones(1))[0])


def _covered_scaled(S: NDArray[np.float64], speeds: NDArray[np.float64],
                    scales: NDArray[np.float64]) -> NDArray[np.bool_]:
    """:func:`covered` for balls of radii ``scales[b] * speeds`` about ``S`` (row 0 the
    evader's, the others the pursuers'), for every ``b`` at once -> shape ``(b,)``."""
    k, d = S.shape
    e, C = S[0], S[1:]
    Rs = scales[:, None] * speeds[None, :]                              # (b, k)
    pts = [S[None] + Rs[..., None] * np.eye(d)[0]]       # one point of every sphere
    on = [np.eye(k, dtype=bool)]
    valid = [np.ones(Rs.shape, bool)]
    ia, ib = np.triu_indices(k, 1)
    dv = S[ib] - S[ia]
    L = np.linalg.norm(dv, axis=1)
    n = dv / np.where(L > 0, L, 1.0)[:, None]
    perp = _unit_perp(n)
    r1, r2 = Rs[:, ia], Rs[:, ib]
    ok = (L > 0) & (L < r1 + r2) & (L > np.abs(r1 - r2))
    Ls = np.where(L > 0, L, 1.0)
    a = (Ls * Ls + r1 * r1 - r2 * r2) / (2 * Ls)
    rho = np.sqrt(np.maximum(r1 * r1 - a * a, 0.0))
    base = S[ia][None] + a[..., None] * n[None]
    pair_on = np.zeros((len(ia), k), bool)
    pair_on[np.arange(len(ia)), ia] = pair_on[np.arange(len(ia)), ib] = True
    for sign in ((1.0, -1.0) if d == 2 else (1.0,)):    # 2D: both points; 3D: the circle's
        pts.append(base + sign * rho[..., None] * perp[None])
        on.append(pair_on)
        valid.append(ok)
    if d == 3 and k >= 3:
        tri = np.array(list(itertools.combinations(range(k), 3)))
        c1, c2, c3 = S[tri[:, 0]], S[tri[:, 1]], S[tri[:, 2]]
        q1, q2, q3 = Rs[:, tri[:, 0]], Rs[:, tri[:, 1]], Rs[:, tri[:, 2]]
        # |x - ci|^2 = ri^2; subtracting sphere 1: two planes 2 (ci - c1) . x = k_i, whose
        # line is p0 + s nu with p0 in the planes' span, then |p0 + s nu - c1| = r1
        m1, m2 = 2.0 * (c2 - c1), 2.0 * (c3 - c1)
        k1 = q1 * q1 - q2 * q2 + np.sum(c2 * c2 - c1 * c1, 1)
        k2 = q1 * q1 - q3 * q3 + np.sum(c3 * c3 - c1 * c1, 1)
        nv = np.cross(m1, m2)
        nn = np.sum(nv * nv, 1)
        g11, g12, g22 = np.sum(m1 * m1, 1), np.sum(m1 * m2, 1), np.sum(m2 * m2, 1)
        good = nn > 1e-20 * np.maximum(g11, g22) ** 2     # collinear centres: none
        det = np.where(good, g11 * g22 - g12 * g12, 1.0)
        a1, a2 = (k1 * g22 - k2 * g12) / det, (k2 * g11 - k1 * g12) / det
        p0 = a1[..., None] * m1 + a2[..., None] * m2                   # (b, t, d)
        nu = nv / np.sqrt(np.where(good, nn, 1.0))[:, None]
        q = p0 - c1
        bq = np.sum(q * nu, -1)
        disc = bq * bq - (np.sum(q * q, -1) - q1 * q1)
        sq = np.sqrt(np.maximum(disc, 0.0))
        tri_on = np.zeros((len(tri), k), bool)
        for c in range(3):
            tri_on[np.arange(len(tri)), tri[:, c]] = True
        for sign in (-1.0, 1.0):
            pts.append(p0 + (-bq + sign * sq)[..., None] * nu)
            on.append(tri_on)
            valid.append(good & (disc >= 0))
    X = np.concatenate(pts, axis=1)                                      # (b, q, d)
    ON = np.concatenate(on)                                              # (q, k)
    V = np.concatenate(valid, axis=1)                                    # (b, q)
    tol = _EPS * (np.max(Rs, axis=1) + float(np.max(np.linalg.norm(S - e, axis=1))))
    inside_e = np.linalg.norm(X - e, axis=-1) <= Rs[:, :1] + tol[:, None]
    # strictly outside every pursuer ball the point is not constructed on
    dist = np.linalg.norm(X[:, :, None, :] - C[None, None], axis=-1) - Rs[:, None, 1:]
    free = np.all((dist >= tol[:, None, None]) | ON[None, :, 1:], axis=-1)
    return ~np.any(V & inside_e & free, axis=1)


def capture_time(evader: ArrayLike, v_bar: float, pursuers: ArrayLike, u_bars: ArrayLike,
                 *, rtol: float = 1e-10, upper: float = math.inf) -> float:
    """Capture time [s] of the simple-motion team game (uniform flow, Prop. 5.2:
    ``v_bar <= min u_bars``): the first ``tau`` at which the evader's ball is covered by
    the pursuers' (eq. 113), to ``rtol`` by multisection (32 times per round) between the
    evader standing still (``min_i |d_i| / u_i``, a lower bound) and fleeing along the
    line from the best pursuer alone (``min_i |d_i| / (u_i - v)``, an upper bound;
    ``upper`` a tighter one if known). ``inf`` for an empty team."""
    P = np.atleast_2d(np.asarray(pursuers, float))
    u = np.asarray(u_bars, float).reshape(-1)
    if P.size == 0:
        return math.inf
    e = np.asarray(evader, float)
    if np.any(u < v_bar):
        raise ValueError("ball_cover.capture_time: needs v_bar <= every u (Prop. 5.2)")
    dist = np.linalg.norm(P - e, axis=1)
    if np.any(dist == 0.0):
        return 0.0
    with np.errstate(divide="ignore"):
        hi = min(float(np.min(np.where(u > v_bar, dist / (u - v_bar), np.inf))), upper)
    if not math.isfinite(hi):
        raise ValueError("ball_cover.capture_time: equal speeds never cover the ball")
    lo = float(np.min(dist / u))
    S, speeds = np.vstack([e, P]), np.concatenate([[v_bar], u])
    while hi - lo > rtol * hi:
        s = np.linspace(lo, hi, 34)[1:-1]
        cov = _covered_scaled(S, speeds, s)
        j = int(np.argmax(cov)) if cov.any() else len(s)
        lo, hi = (s[j - 1] if j > 0 else lo), (s[j] if j < len(s) else hi)
    return hi


def team_table(evaders: ArrayLike, v_bars: ArrayLike, pursuers: ArrayLike, u_bars: ArrayLike
               ) -> NDArray[np.float64]:
    """The team table of :mod:`.team_assignment` in closed form: ``T[S, j]`` [s], the
    :func:`capture_time` of team ``S`` (bit ``i`` = pursuer ``i``) against evader ``j``,
    shape ``(2^n, m)``; row 0 is ``inf``. A team's time is at most any sub-team's (more
    pursuers only shrink the usable set), which bounds every bisection from above."""
    E = np.atleast_2d(np.asarray(evaders, float))
    v = np.asarray(v_bars, float).reshape(-1)
    P = np.atleast_2d(np.asarray(pursuers, float))
    u = np.asarray(u_bars, float).reshape(-1)
    n, m = len(P), len(E)
    out = np.full((1 << n, m), np.inf)
    for s in range(1, 1 << n):
        idx = [i for i in range(n) if s >> i & 1]
        for j in range(m):
            sub = min((out[s & ~(1 << i), j] for i in idx), default=math.inf)
            out[s, j] = capture_time(E[j], v[j], P[idx], u[idx], upper=sub)
    return out


def _unit_perp(n: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit vectors orthogonal to the unit rows ``n`` (shape ``(p, d)``) -> ``(p, d)``."""
    if n.shape[1] == 2:
        return np.stack([-n[:, 1], n[:, 0]], -1)
    helper = np.where(np.abs(n[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    e1 = np.cross(n, helper)
    return e1 / np.linalg.norm(e1, axis=1, keepdims=True)
