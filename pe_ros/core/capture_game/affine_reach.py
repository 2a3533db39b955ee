"""Exact reachable sets in an affine flow: the independent reference of chapter 5's fronts.

A player ``dX/dt = A X + b + u``, ``|u| <= u_bar``, ``X(t0) = X0`` (eq. 108/109 in the
affine flow ``w = A X + b`` of eq. 98) reaches at time ``t`` the convex set

    R(t) = c(t) + u_bar K(tau),   K(tau) = { int_0^tau e^{A s} v(s) ds : |v| <= 1 },

``tau = t - t0``, with ``dc/dt = A c + b``, ``c(t0) = X0``. Its support function is

    h(l, t) = l . c(t) + u_bar S(l, tau),   S(l, tau) = int_0^tau |e^{A^T s} l| ds

(the issue's formula; the 2D form served chapter 3, :mod:`pe_ros.core.linear_game`). From
it, exactly up to quadrature and the maximisation over directions:

* the signed distance of a point to the front (eq. 93): ``max_{|l|=1} l . x - h(l, t)``
  (for a convex set this is the distance outside and minus the depth inside);
* the first-entry time of a point, Prop. 5.1's ``t_k^i = inf{t : X_E0^k in R_P^i(t)}``:
  the first root of that signed distance in ``t``;
* the one-pursuer capture time when ``v_bar <= u_bar`` (eq. 113 with one pursuer): both
  players drift in the same flow, so ``R_E(t) <= R_P(t)`` iff ``h_E <= h_P`` for every
  ``l``, i.e. iff the point ``c_E(t) - c_P(t) = e^{A tau} (X_E0 - X_P0)`` lies in
  ``(u_bar - v_bar) K(tau)``: again a first entry.

``S`` is composite Gauss-Legendre in ``s`` (the integrand is analytic; 12 nodes per panel of
``|A| s <= 0.25``: error far below 1e-12 relative). The maximum over the unit sphere (circle
in 2D) is taken on a Fibonacci lattice of 2000 directions, then refined six times on a
7 x 7 lattice over the cap around the best direction, each a third of the previous one's
spacing; the maximised function is smooth near its maximiser, so the value's error is
second order in the last spacing (~1.6e-4 rad: ~1e-8 of the distances involved, measured
against the ball and the isotropic flow's closed forms). No level set, no grid: nothing is
shared with :mod:`pe_ros.core.level_set` but the flow's ``A`` and ``b``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm
from scipy.optimize import brentq

from ..flow.flow_field import FlowField

_GL_X, _GL_W = np.polynomial.legendre.leggauss(12)
#: panels of at most this much ``|A| s`` (12-point Gauss-Legendre each)
_PANEL_GROWTH = 0.25
#: directions of the global lattice; refinement lattices per stage (per axis); stages
DIRECTIONS, CAP_POINTS, CAP_STAGES = 2000, 7, 6
#: directions of the scan's cheap screen (a lower bound: positive there means outside)
COARSE_DIRECTIONS = 300


@dataclass(frozen=True)
class AffineReachableSet:
    """``R(t)`` of one player in the affine flow ``w = A X + b`` (module docstring).

    ``A``: ``(d, d)`` [1/s]; ``b``: ``(d,)`` [m/s]; ``x0``: start ``(d,)`` [m];
    ``u_bar``: speed bound [m/s]; ``t0``: start time [s]. ``d`` is 2 or 3.
    """

    A: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    x0: tuple[float, ...]
    u_bar: float
    t0: float = 0.0

    def __post_init__(self) -> None:
        A = np.asarray(self.A, float)
        d = A.shape[0]
        if A.shape not in ((2, 2), (3, 3)) or np.shape(self.b) != (d,) or \
                np.shape(self.x0) != (d,):
            raise ValueError("affine reach: A must be 2x2 or 3x3, b and x0 of matching size")
        if not self.u_bar >= 0:
            raise ValueError("affine reach: u_bar must be >= 0")
        object.__setattr__(self, "A", tuple(map(tuple, A.tolist())))
        object.__setattr__(self, "b", tuple(float(v) for v in self.b))
        object.__setattr__(self, "x0", tuple(float(v) for v in self.x0))

    @classmethod
    def in_flow(cls, flow: FlowField, x0: ArrayLike, u_bar: float, t0: float = 0.0
                ) -> AffineReachableSet:
        """The set of a player starting at ``x0`` in an affine, steady ``flow``
        (:class:`~pe_ros.core.flow.flow_models.AffineFlow` or a uniform flow):
        ``A`` = its Jacobian, ``b = w(0) ``."""
        if not (flow.is_affine and flow.is_steady):
            raise ValueError(f"affine reach: {flow.name} flow is not affine and steady")
        d = flow.dimension
        origin = np.zeros((1, d))
        A = np.asarray(flow.jacobian(origin, t0), float)[0]
        b = np.asarray(flow.velocity(origin, t0), float)[0]
        return cls(tuple(map(tuple, A)), tuple(b), tuple(np.asarray(x0, float)), float(u_bar),
                   float(t0))

    @property
    def dimension(self) -> int:
        return len(self.x0)

    @cached_property
    def _A(self) -> NDArray[np.float64]:
        return np.asarray(self.A, float)

    def center(self, t: float) -> NDArray[np.float64]:
        """``c(t)``: the start carried by the flow (``u = 0``), shape ``(d,)`` [m]; exact
        (the augmented exponential ``exp([[A, b], [0, 0]] tau)``)."""
        d = self.dimension
        M = np.zeros((d + 1, d + 1))
        M[:d, :d], M[:d, d] = self._A, self.b
        E = expm(M * (t - self.t0))
        return np.asarray(E[:d, :d] @ np.asarray(self.x0) + E[:d, d], float)

    def spread(self, t: float) -> Spread:
        """``u_bar S(., tau)`` at one time, as a callable on directions."""
        return Spread(self._A, self.u_bar, t - self.t0)

    def support(self, directions: ArrayLike, t: float) -> NDArray[np.float64]:
        """``h(l, t)`` for directions of shape ``(..., d)`` (any length; ``h`` is positively
        homogeneous) [m]."""
        ell = np.asarray(directions, float)
        return ell @ self.center(t) + self.spread(t)(ell)

    def signed_distance(self, points: ArrayLike, t: float) -> NDArray[np.float64]:
        """Signed distance [m] of ``points`` (shape ``(..., d)``) to ``R(t)`` (negative
        inside): ``max_{|l|=1} l . x - h(l, t)``."""
        p = np.asarray(points, float)
        return max_over_directions(p - self.center(t), self.spread(t))

    def first_entry_time(self, point: ArrayLike, t_end: float, *, scan: int = 400) -> float:
        """Prop. 5.1's first-entry time of ``point`` into ``R(t)`` [s], ``inf`` if it has not
        entered by ``t_end``.

        The signed distance is scanned at ``scan`` equal steps on ``[t0, t_end]`` and the
        first sign change is solved by Brent's method. An entry and exit both between two
        scan times (a set that brushes past the point faster than a scan step, possible
        when the flow outruns the player) is missed."""
        x = np.asarray(point, float)

        def coarse(t: float) -> float:
            return float(max_over_directions(x - self.center(t), self.spread(t),
                                             directions=COARSE_DIRECTIONS, stages=0))

        return _first_root(lambda t: float(self.signed_distance(x, t)), self.t0, t_end, scan,
                           lower=coarse)


def capture_time(pursuer: AffineReachableSet, evader: AffineReachableSet, t_end: float, *,
                 scan: int = 400) -> float:
    """One pursuer against one evader in the same affine flow with ``v_bar <= u_bar``:
    ``inf{t : R_E(t) <= R_P(t)}`` (eq. 113 with one pursuer; by Lemma 5.1 the evader then
    stays captured) [s], ``inf`` after ``t_end``. Containment of the convex sets is
    ``max_l h_E(l, t) - h_P(l, t) <= 0``, the signed distance of ``c_E - c_P`` to
    ``(u_bar - v_bar) K(tau)`` (module docstring)."""
    if pursuer.A != evader.A or pursuer.b != evader.b or pursuer.t0 != evader.t0:
        raise ValueError("capture_time: both players must be in the same flow from one t0")
    if evader.u_bar > pursuer.u_bar:
        raise ValueError("capture_time: needs v_bar <= u_bar (eq. 113)")
    k = pursuer.u_bar - evader.u_bar

    def margin(t: float, **kw: int) -> float:
        dc = evader.center(t) - pursuer.center(t)
        return float(max_over_directions(dc, Spread(pursuer._A, k, t - pursuer.t0), **kw))

    return _first_root(margin, pursuer.t0, t_end, scan,
                       lower=lambda t: margin(t, directions=COARSE_DIRECTIONS, stages=0))


def containment_margin(inner: AffineReachableSet, outer: AffineReachableSet, t: float, *,
                       gap_speed: float | None = None) -> float:
    """``max_{|l|=1} h_inner(l, t) - h_outer(l, t)`` [m]: ``<= 0`` iff ``inner(t)`` lies in
    ``outer(t)`` (both in the same flow). ``gap_speed``: ``u_outer - u_inner`` (computed if
    omitted)."""
    k = outer.u_bar - inner.u_bar if gap_speed is None else gap_speed
    if k < 0:
        raise ValueError("containment_margin: the inner set's player must not be faster")
    dc = inner.center(t) - outer.center(t)
    return float(max_over_directions(dc, Spread(outer._A, k, t - outer.t0)))


class Spread:
    """``l -> k S(l, tau)`` (module docstring) and its gradient in ``l``, for one ``tau``."""

    def __init__(self, A: NDArray[np.float64], k: float, tau: float) -> None:
        self.k, self.tau = float(k), float(tau)
        norm = float(np.linalg.norm(A, 2))
        panels = max(1, math.ceil(norm * abs(tau) / _PANEL_GROWTH))
        edges = np.linspace(0.0, tau, panels + 1)
        half = 0.5 * np.diff(edges)
        mid = 0.5 * (edges[1:] + edges[:-1])
        s = (mid[:, None] + half[:, None] * _GL_X).ravel()
        self.weights = (half[:, None] * _GL_W).ravel()
        self.E = expm(A.T[None] * s[:, None, None])      # e^{A^T s} at every node

    def __call__(self, ell: NDArray[np.float64]) -> NDArray[np.float64]:
        """``k S(l, tau)`` for ``ell`` of shape ``(..., d)``."""
        if self.tau == 0.0 or self.k == 0.0:
            return np.zeros(ell.shape[:-1])
        v = np.einsum("nij,...j->...ni", self.E, ell)
        return self.k * np.linalg.norm(v, axis=-1) @ self.weights


def fibonacci_directions(n: int, d: int) -> NDArray[np.float64]:
    """``n`` nearly uniform unit vectors in ``d = 2`` (a regular polygon) or ``3`` (the
    Fibonacci lattice), shape ``(n, d)``."""
    if d == 2:
        a = 2 * np.pi * np.arange(n) / n
        return np.stack([np.cos(a), np.sin(a)], -1)
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    r = np.sqrt(1 - z * z)
    phi = np.pi * (3 - np.sqrt(5)) * k
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], -1)


def max_over_directions(z: NDArray[np.float64], spread: Spread, *,
                        directions: int = DIRECTIONS, stages: int = CAP_STAGES
                        ) -> NDArray[np.float64]:
    """``max_{|l|=1} l . z - spread(l)`` for points ``z`` of shape ``(..., d)`` (the signed
    distance of ``z`` to the convex set of support ``spread``): a global lattice of
    ``directions``, then ``stages`` finer lattices on the cap around each point's best
    direction. Never above the true maximum (every value is attained by some ``l``)."""
    z = np.asarray(z, float)
    d = z.shape[-1]
    flat = z.reshape(-1, d)
    L = fibonacci_directions(directions, d)
    base = spread(L)
    out = np.empty(flat.shape[0])
    chunk = 256
    step = math.sqrt(4 * math.pi / directions) if d == 3 else 2 * math.pi / directions
    g = np.linspace(-1.0, 1.0, CAP_POINTS)
    for a in range(0, flat.shape[0], chunk):
        zc = flat[a:a + chunk]
        val = zc @ L.T - base[None, :]
        best = L[np.argmax(val, axis=1)]                        # (c, d)
        bval = np.max(val, axis=1)
        width = 1.5 * step
        rows = np.arange(len(zc))
        for _ in range(stages):
            cand = _cap(best, width, g)                         # (c, q, d)
            v = np.einsum("cqd,cd->cq", cand, zc) - spread(cand)
            j = np.argmax(v, axis=1)
            better = v[rows, j] > bval
            best = np.where(better[:, None], cand[rows, j], best)
            bval = np.maximum(bval, v[rows, j])
            width *= 2.0 / (CAP_POINTS - 1)
        out[a:a + chunk] = bval
    return out.reshape(z.shape[:-1])


def _cap(center: NDArray[np.float64], width: float, g: NDArray[np.float64]
         ) -> NDArray[np.float64]:
    """Unit directions on a lattice of half-width ``width`` [rad] in the tangent plane of
    each unit ``center`` (shape ``(c, d)``) -> ``(c, q, d)``."""
    c, d = center.shape
    if d == 2:
        t = np.stack([-center[:, 1], center[:, 0]], -1)
        cand = center[:, None, :] + width * g[None, :, None] * t[:, None, :]
    else:
        helper = np.where(np.abs(center[:, :1]) < 0.9, np.array([[1.0, 0, 0]]),
                          np.array([[0, 1.0, 0]]))
        e1 = np.cross(center, helper)
        e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
        e2 = np.cross(center, e1)
        ga, gb = (x.ravel() for x in np.meshgrid(g, g, indexing="ij"))
        cand = (center[:, None, :] + width * (ga[None, :, None] * e1[:, None, :]
                                              + gb[None, :, None] * e2[:, None, :]))
    return cand / np.linalg.norm(cand, axis=-1, keepdims=True)


def _first_root(f, t0: float, t_end: float, scan: int,  # type: ignore[no-untyped-def]
                lower=None) -> float:  # type: ignore[no-untyped-def]
    """The first ``t`` in ``[t0, t_end]`` with ``f(t) <= 0`` (``inf``: none at the scan
    times): scan, then Brent's method on the first bracket. ``lower``: a cheap lower bound
    of ``f``; where it is positive ``f`` is not evaluated."""
    if f(t0) <= 0.0:
        return float(t0)
    ts = np.linspace(t0, t_end, scan + 1)
    prev_t = ts[0]
    for t in ts[1:]:
        if lower is not None and lower(t) > 0.0:
            prev_t = t
            continue
        ft = f(t)
        if ft <= 0.0:
            if ft == 0.0:
                return float(t)
            return float(brentq(f, prev_t, t, xtol=1e-12, rtol=1e-12))
        prev_t = t
    return math.inf
