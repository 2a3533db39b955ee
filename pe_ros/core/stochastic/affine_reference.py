"""Exact expected capture time of Prop. 6.1 in an affine drift with constant diffusion.

The independent reference of :mod:`.stochastic_game` (no grid, no level set). In the drift
``F(X) = A X + b`` (eq. 138: ``A (X - X_s)``) a player of speed ``u_bar`` starting at
``X0`` at ``t0`` has the convex mean reachable set (Def. 6.1) of support function

    h(l, t) = l . c(t) + u_bar int_0^tau |e^{A' s} l| ds,   c(t) = e^{A tau} X0 + ...,

``tau = t - t0`` (:class:`~pe_ros.core.capture_game.affine_reach.AffineReachableSet`). With
a constant ``G`` every mean trajectory has the same ``D = A``, so eq. (132) gives one
covariance ``Sigma(tau) = int_0^tau e^{A s} G G' e^{A' s} ds`` for the whole set
(Van Loan's block exponential, :func:`van_loan_covariance`) and the augmented set of Def.
6.3 is the Minkowski sum of the mean set and the confidence ellipse ``{Y : Y' Sigma^-1 Y <=
alpha}``: convex, with support function

    h~(l, t) = h(l, t) + sqrt(alpha l' Sigma(tau) l).

Containment of convex sets is the comparison of their support functions, so (one pursuer,
``v_bar <= u_bar``, capture radius ``r`` dilating the pursuer's set by ``r |l|``) the time
of Prop. 6.1 is the first root of

    m(t) = max_{|l|=1}  l . (c_E - c_P) - (u_bar - v_bar) S(l, tau) - r
                        + sqrt(alpha l' Sigma_E l) - sqrt(alpha l' Sigma_P l).

**Equal covariances cancel.** Both players feel the same ``D = A`` and the same ``G`` and
start with ``Sigma(t0) = 0``, so ``Sigma_P(t) = Sigma_E(t)`` at every t and the two ellipse
terms cancel for every ``l``: the augmented game's T is exactly the mean game's (chapter 4's
game in the drift F), whatever the confidence. Only players whose covariances differ (here:
a diffusion per player, ``diffusion_p``/``diffusion_e``) give a T that depends on alpha.

The maximum over directions is :func:`~pe_ros.core.capture_game.affine_reach.
max_over_directions` (a lattice of 2000 directions refined six times around the best);
the root is bracketed by a scan and solved by Brent's method.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from ..capture_game.affine_reach import (
    _GL_W,
    _GL_X,
    _PANEL_GROWTH,
    COARSE_DIRECTIONS,
    AffineReachableSet,
    Spread,
    fibonacci_directions,
    max_over_directions,
)

CovarianceOfTime = Callable[[float], NDArray[np.float64]]


def batch_expm(M: NDArray[np.float64]) -> NDArray[np.float64]:
    """``e^M`` for a stack of small matrices ``(n, d, d)``: scaling by ``2^-j`` to a norm
    below 1/2, Taylor to order 14 (truncation < 1e-19 relative), ``j`` squarings. Vectorised
    over the stack; scipy's ``expm`` costs ~6 ms per 2x2 call here, more than a front step."""
    M = np.asarray(M, float)
    norm = float(np.max(np.abs(M).sum(axis=-1))) if M.size else 0.0
    j = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0.5 else 0
    X = M / (2.0 ** j)
    eye = np.broadcast_to(np.eye(M.shape[-1]), M.shape)
    E = eye.copy()
    term = eye.copy()
    for n in range(1, 15):
        term = term @ X / n
        E = E + term
    for _ in range(j):
        E = E @ E
    return E


def van_loan_covariance(D: NDArray[np.float64], GGt: NDArray[np.float64], tau: float
                        ) -> NDArray[np.float64]:
    """``Sigma(tau) = int_0^tau e^{D s} G G' e^{D' s} ds`` (eq. 132, constant ``D``) by the
    Van Loan block exponential, with :func:`batch_expm`."""
    d = D.shape[0]
    M = np.block([[-D, GGt], [np.zeros((d, d)), D.T]]) * tau
    E = batch_expm(M[None])[0]
    S = E[d:, d:].T @ E[:d, d:]
    return np.asarray(0.5 * (S + S.T), float)


class AugmentedSpread(Spread):
    """``l -> k S(l, tau) + r |l| + sqrt(alpha l' S_outer l) - sqrt(alpha l' S_inner l)``:
    what the outer augmented set's support exceeds the inner one's by, less ``l . dc``.
    The quadrature of ``S`` is :class:`~pe_ros.core.capture_game.affine_reach.Spread`'s
    (12-point Gauss-Legendre panels of ``|A| s <= 0.25``), its exponentials by
    :func:`batch_expm`."""

    def __init__(self, A: NDArray[np.float64], k: float, tau: float,
                 S_outer: NDArray[np.float64], S_inner: NDArray[np.float64], alpha: float,
                 r: float = 0.0) -> None:
        self.k, self.tau = float(k), float(tau)
        panels = max(1, math.ceil(float(np.linalg.norm(A, 2)) * abs(tau) / _PANEL_GROWTH))
        edges = np.linspace(0.0, tau, panels + 1)
        half = 0.5 * np.diff(edges)
        mid = 0.5 * (edges[1:] + edges[:-1])
        s = (mid[:, None] + half[:, None] * _GL_X).ravel()
        self.weights = (half[:, None] * _GL_W).ravel()
        self.E = batch_expm(A.T[None] * s[:, None, None])      # e^{A^T s} at every node
        self.S_outer = np.asarray(S_outer, float)
        self.S_inner = np.asarray(S_inner, float)
        self.alpha, self.r = float(alpha), float(r)

    def __call__(self, ell: NDArray[np.float64]) -> NDArray[np.float64]:
        """The excess for directions ``ell`` of shape ``(..., d)``."""
        base = super().__call__(ell)

        def ell_term(S: NDArray[np.float64]) -> NDArray[np.float64]:
            q = np.einsum("...i,ij,...j->...", ell, S, ell)
            return np.sqrt(self.alpha * np.clip(q, 0.0, None))

        return (base + self.r * np.linalg.norm(ell, axis=-1) + ell_term(self.S_outer)
                - ell_term(self.S_inner))


@dataclass(frozen=True)
class AffineStochasticGame:
    """One pursuer and one evader in the drift ``A X + b`` with constant diffusions.

    ``A`` ``(d, d)`` [1/s], ``b`` ``(d,)`` [m/s]; ``x_p``, ``x_e`` starts [m]; ``u_bar >=
    v_bar`` [m/s]; ``GGt_p``, ``GGt_e``: ``G G'`` of each player [m^2/s] (equal in the
    chapter's model, where the flow's noise acts on both); ``alpha``: chi-squared radius
    (:func:`~.moments.chi2_radius`); ``capture_radius`` [m]; ``t0`` [s].
    """

    A: NDArray[np.float64]
    b: NDArray[np.float64]
    x_p: NDArray[np.float64]
    u_bar: float
    x_e: NDArray[np.float64]
    v_bar: float
    GGt_p: NDArray[np.float64]
    GGt_e: NDArray[np.float64]
    alpha: float
    capture_radius: float = 0.0
    t0: float = 0.0

    def __post_init__(self) -> None:
        if self.v_bar > self.u_bar:
            raise ValueError("affine reference: needs v_bar <= u_bar (Prop. 6.1's setting)")
        if not self.alpha >= 0 or self.capture_radius < 0:
            raise ValueError("affine reference: alpha and capture_radius must be >= 0")

    def _set(self, x0: NDArray[np.float64], speed: float) -> AffineReachableSet:
        return AffineReachableSet(tuple(map(tuple, np.asarray(self.A, float))),
                                  tuple(np.asarray(self.b, float)),
                                  tuple(np.asarray(x0, float)), float(speed), self.t0)

    @property
    def pursuer(self) -> AffineReachableSet:
        """The pursuer's mean reachable set (Def. 6.1)."""
        return self._set(self.x_p, self.u_bar)

    @property
    def evader(self) -> AffineReachableSet:
        """The evader's mean reachable set (Def. 6.1)."""
        return self._set(self.x_e, self.v_bar)

    def covariances(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(Sigma_P(t), Sigma_E(t))`` by eq. (132) in closed form (``D = A``)."""
        tau = max(0.0, t - self.t0)
        A = np.asarray(self.A, float)
        return (van_loan_covariance(A, np.asarray(self.GGt_p, float), tau),
                van_loan_covariance(A, np.asarray(self.GGt_e, float), tau))

    def augmented_support(self, directions: ArrayLike, t: float, *, who: str
                          ) -> NDArray[np.float64]:
        """``h~(l, t)`` of ``who`` (``"P"`` or ``"E"``) for directions ``(..., d)`` [m]."""
        ell = np.asarray(directions, float)
        S_p, S_e = self.covariances(t)
        reach, S = (self.pursuer, S_p) if who == "P" else (self.evader, S_e)
        q = np.einsum("...i,ij,...j->...", ell, S, ell)
        return reach.support(ell, t) + np.sqrt(self.alpha * np.clip(q, 0.0, None))

    def margin(self, t: float, **kw: int) -> float:
        """``max_l h~_E(l, t) - h~_P(l, t) - r |l|`` [m]: ``<= 0`` iff the evader's augmented
        set lies in the pursuer's (dilated by the capture radius) at ``t``."""
        S_p, S_e = self.covariances(t)
        dc = self.evader.center(t) - self.pursuer.center(t)
        spread = AugmentedSpread(np.asarray(self.A, float), self.u_bar - self.v_bar,
                                 t - self.t0, S_p, S_e, self.alpha, self.capture_radius)
        return float(max_over_directions(dc, spread, **kw))

    def capture_time(self, t_end: float, *, scan: int = 200) -> float:
        """Prop. 6.1's ``T = inf {t : R~_E(t) <= R~_P(t)}`` [s] (``inf`` after ``t_end``):
        the first root of :meth:`margin`, bracketed on ``scan`` steps, then Brent."""
        return first_root(self.margin, self.t0, t_end, scan,
                          lower=lambda t: self.margin(t, directions=COARSE_DIRECTIONS,
                                                      stages=0))

    def capture_direction(self, T: float) -> NDArray[np.float64]:
        """The unit normal ``l*`` at which the two augmented sets touch at ``T`` (the
        maximiser of :meth:`margin`), shape ``(d,)``; X_f is the support point of the
        evader's mean set in that direction."""
        L = fibonacci_directions(20000, len(self.x_p))
        S_p, S_e = self.covariances(T)
        dc = self.evader.center(T) - self.pursuer.center(T)
        spread = AugmentedSpread(np.asarray(self.A, float), self.u_bar - self.v_bar,
                                 T - self.t0, S_p, S_e, self.alpha, self.capture_radius)
        return np.asarray(L[int(np.argmax(L @ dc - spread(L)))], float)


def first_root(f: Callable[[float], float], t0: float, t_end: float, scan: int, *,
               lower: Callable[[float], float] | None = None) -> float:
    """The first ``t`` in ``[t0, t_end]`` with ``f(t) <= 0`` (``inf``: none at the scan
    times): a scan of ``scan`` equal steps, then Brent's method on the first bracket.
    ``lower``: a cheap lower bound of ``f`` (a coarse lattice of directions never exceeds
    the maximum); where it is positive ``f`` is not evaluated."""
    if f(t0) <= 0.0:
        return float(t0)
    ts = np.linspace(t0, t_end, scan + 1)
    for a, b in zip(ts[:-1], ts[1:]):
        if lower is not None and lower(b) > 0.0:
            continue
        fb = f(b)
        if fb <= 0.0:
            return float(b) if fb == 0.0 else float(brentq(f, a, b, xtol=1e-12, rtol=1e-12))
    return math.inf


@dataclass(frozen=True)
class AffineTeamGame:
    """Prop. 6.1 for a team: several pursuers, one evader, by the union (chapters 4-5),
    checked by brute force on the exact convex sets (no grid, no level set).

    ``games``: one :class:`AffineStochasticGame` per pursuer, all with the same drift,
    evader and ``alpha``. The evader's augmented set ``K = R_E + E_E`` and every pursuer's
    ``C_i = R_Pi + E_Pi + B(r)`` are convex with closed-form support functions (:meth:`support`);
    their union is not, so containment is decided point by point: ``dist_i(y) = max_{|l|=1}
    l . y - h_i(l) - r`` is the signed distance to ``C_i`` and ``K`` is covered iff ``f_max =
    max_{y in K} min_i dist_i(y) <= 0``. ``f = min_i dist_i`` is 1-Lipschitz, so a
    branch-and-bound over square cells bounds ``f_max`` rigorously (:meth:`margin_bounds`):
    a cell of half side ``s`` and centre ``c`` holds values ``<= f(c) + s sqrt 2``, cells
    whose centre lies more than ``s sqrt 2`` outside ``K`` or whose bound is below the best
    centre value in ``K`` are dropped, the rest split in four, ``levels`` times. The last
    uncovered spot may be a hole inside ``K`` where three pursuers' sets meet: sampling
    ``K``'s boundary alone (or a few shrunk copies of it) misses it and answers early (seen
    on the team scenario: 0.07 s). The maximum over ``directions`` unit directions
    underestimates a distance ``d`` by ``d (1 - cos(pi / directions))``, ~1e-5 d.

    Unlike one pursuer, equal covariances do not cancel here: a gap between two pursuers'
    sets narrower than the ellipse is closed by ``E``, so the team's ``T`` comes before the
    mean game's.
    """

    games: tuple[AffineStochasticGame, ...]
    directions: int = 720
    cell: float = 0.2
    levels: int = 5

    #: Gauss-Legendre nodes of ``int_0^tau |e^{A' s} l| ds`` (a smooth integrand)
    QUADRATURE = 48

    def _directions(self) -> NDArray[np.float64]:
        th = 2 * np.pi * np.arange(self.directions) / self.directions
        return np.stack([np.cos(th), np.sin(th)], -1)

    def support(self, i: int | None, L: NDArray[np.float64], t: float
                ) -> NDArray[np.float64]:
        """``h~(l, t)`` of pursuer ``i`` (``None``: the evader) at unit directions ``L``
        ``(n, 2)``, without the capture radius: ``l . c(t) + u int_0^tau |e^{A' s} l| ds +
        sqrt(alpha l' Sigma(tau) l)`` (the same as
        :meth:`AffineStochasticGame.augmented_support`, with one Gauss-Legendre rule for
        all directions: that one refines per direction and costs ~100x more here)."""
        g = self.games[0 if i is None else i]
        reach = g.evader if i is None else g.pursuer
        tau = max(0.0, t - g.t0)
        x, w = np.polynomial.legendre.leggauss(self.QUADRATURE)
        s = 0.5 * tau * (x + 1.0)
        E = batch_expm(np.asarray(g.A, float).T[None] * s[:, None, None])   # e^{A' s}
        spread = 0.5 * tau * np.einsum("q,qn->n", w,
                                       np.linalg.norm(np.einsum("qij,nj->qni", E, L), axis=-1))
        S = g.covariances(t)[1 if i is None else 0]
        q = np.einsum("ni,ij,nj->n", L, S, L)
        return L @ reach.center(t) + reach.u_bar * spread + np.sqrt(g.alpha * np.clip(q, 0, None))

    def evader_boundary(self, L: NDArray[np.float64], t: float) -> NDArray[np.float64]:
        """The support points ``(n, 2)`` [m] of the evader's augmented set ``K`` for unit
        directions ``L`` (points of ``K`` where ``l . y = h~_E(l)``): ``c(t) + v int_0^tau
        e^{A s} m(s) ds + sqrt(alpha) Sigma l / sqrt(l' Sigma l)``, ``m = e^{A' s} l /
        |e^{A' s} l|`` (the time-optimal control that ends there)."""
        g = self.games[0]
        tau = max(0.0, t - g.t0)
        x, w = np.polynomial.legendre.leggauss(self.QUADRATURE)
        sq = 0.5 * tau * (x + 1.0)
        Et = batch_expm(np.asarray(g.A, float).T[None] * sq[:, None, None])  # e^{A' s}
        m = np.einsum("qij,nj->qni", Et, L)
        m /= np.linalg.norm(m, axis=-1, keepdims=True)
        drift = 0.5 * tau * np.einsum("q,qji,qnj->ni", w, Et, m)        # e^{A s} = (e^{A' s})'
        S = g.covariances(t)[1]
        SL = L @ S
        q = np.sqrt(np.clip(np.einsum("ni,ni->n", SL, L), 1e-300, None))
        return g.evader.center(t) + g.v_bar * drift + np.sqrt(g.alpha) * SL / q[:, None]

    def _signed(self, points: NDArray[np.float64], L: NDArray[np.float64],
                h: NDArray[np.float64]) -> NDArray[np.float64]:
        out = np.empty(len(points))
        for j in range(0, len(points), 1024):          # bounded temporaries
            out[j:j + 1024] = np.max(points[j:j + 1024] @ L.T - h, axis=1)
        return out

    def distances(self, points: NDArray[np.float64], t: float) -> NDArray[np.float64]:
        """``dist_i(y)`` [m] for points ``(m, 2)``: shape ``(pursuers, m)``; ``<= 0``
        inside ``C_i`` (with the capture radius)."""
        L = self._directions()
        return np.stack([self._signed(points, L, self.support(i, L, t)) - g.capture_radius
                         for i, g in enumerate(self.games)])

    def margin_bounds(self, t: float) -> tuple[float, float]:
        """``(lower, upper)`` bounds of ``f_max(t)`` [m] (class docstring): ``upper <= 0``
        proves the union covers the evader's augmented set, ``lower > 0`` that it does not."""
        L = self._directions()
        h_e = self.support(None, L, t)
        hs = [self.support(i, L, t) for i in range(len(self.games))]
        r = np.array([g.capture_radius for g in self.games])
        # K's box from its support function in the axis directions
        x0, x1 = -self.support(None, np.array([[-1.0, 0.0]]), t)[0], \
            self.support(None, np.array([[1.0, 0.0]]), t)[0]
        y0, y1 = -self.support(None, np.array([[0.0, -1.0]]), t)[0], \
            self.support(None, np.array([[0.0, 1.0]]), t)[0]
        s = 0.5 * self.cell
        gx = np.arange(x0 + s, x1 + s, 2 * s)
        gy = np.arange(y0 + s, y1 + s, 2 * s)
        C = np.stack(np.meshgrid(gx, gy, indexing="ij"), -1).reshape(-1, 2)
        # points of K for the lower bound: its support points (its boundary, where the
        # maximum is for one pursuer) and the centre c_E(t) (u = 0 is admissible)
        B = np.concatenate([self.evader_boundary(L, t), self.games[0].evader.center(t)[None]])
        lower = float(np.max(np.min(np.stack([self._signed(B, L, h) for h in hs])
                                    - r[:, None], axis=0)))
        upper = -np.inf
        for level in range(self.levels + 1):
            g_in = self._signed(C, L, h_e)                     # signed distance to K
            C = C[g_in <= s * np.sqrt(2.0)]
            g_in = g_in[g_in <= s * np.sqrt(2.0)]
            f = np.min(np.stack([self._signed(C, L, h) for h in hs]) - r[:, None], axis=0)
            if np.any(g_in <= 0.0):
                lower = max(lower, float(np.max(f[g_in <= 0.0])))
            bound = f + s * np.sqrt(2.0)
            keep = bound > lower
            upper = float(np.max(bound[keep])) if keep.any() else lower
            if level == self.levels or not keep.any():
                break
            C, s = C[keep], 0.5 * s
            C = np.concatenate([C + [dx * s, dy * s] for dx in (-1, 1) for dy in (-1, 1)])
        return lower, max(upper, lower)

    def capture_interval(self, t_end: float, *, step: float = 0.05, tol: float = 1e-4
                         ) -> tuple[float, float]:
        """``(T_lo, T_hi)`` [s] around Prop. 6.1's team ``T``: the first times (scan of
        ``step``, then bisection to ``tol``) at which the lower / upper bound of
        :meth:`margin_bounds` reaches 0; ``T_hi`` is certified (covered there), ``T_lo``
        is below the true ``T`` (not covered before it). ``inf`` when not before
        ``t_end``."""
        def first(k: int) -> float:
            t0 = self.games[0].t0
            if self.margin_bounds(t0)[k] <= 0.0:
                return float(t0)
            a = t0
            while a < t_end:
                b = min(a + step, t_end)
                if self.margin_bounds(b)[k] <= 0.0:
                    while b - a > tol:
                        m = 0.5 * (a + b)
                        a, b = (a, m) if self.margin_bounds(m)[k] <= 0.0 else (m, b)
                    return float(b)
                a = b
            return math.inf
        return first(0), first(1)
