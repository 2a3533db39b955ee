"""Augmented reachable sets on the grid (Def. 6.3, eqs. 136-137, section 6.3.1).

The mean reachable set (Def. 6.1) is the level set of eqs. (139)-(140), which are eq. (94)
with the drift F as the flow: :class:`~pe_ros.core.level_set.front_propagator.
FrontPropagator` advances it (:mod:`.stochastic_game`). The augmented set is that set
dilated by the confidence ellipse of each of its points,

    R~ = R  union  U_{X in dR} (X + E_X),   E_X = {Y : Y' Sigma_X^-1 Y <= alpha},

with ``alpha`` the chi-squared quantile (:func:`~.moments.chi2_radius`). As section 6.3.1
says, the front's points suffice: the ellipse of an interior point lies inside the union.
The ellipse is the quadratic form of ``Sigma`` (the text's ``g_P`` after Def. 6.3 uses the
matrix ``[[c, s], [s, c]]``, not a rotation: :func:`~.moments.ellipse_points`).

**On the grid.** The front is the zero contour of the mean field as segments (marching
squares, :func:`~pe_ros.core.level_set.contour.zero_contour`, compiled bit for bit as
``_contour_kernel``; sub-cell by linear interpolation). Each segment ``k`` carries one
covariance ``Sigma_k`` and its ellipse map ``M_k = sqrt(alpha) Sigma_k^{1/2}``; the segment
swept by its ellipse is the unit neighbourhood of the segment in the metric ``|M_k^-1 .|``,
so for a node ``Y``

    d_k(Y) = min_{X in segment k} |M_k^-1 (Y - X)|       (exact, closed form)

and ``Y`` is in the swept segment iff ``d_k <= 1``. The augmented level function is

    psi(Y) = min_k (d_k - 1) / |M_k^-1 n_k|       (Y outside the mean set)
    psi(Y) = -min_k (d_k + 1) / |M_k^-1 n_k|      (Y inside)

with ``n_k`` the unit direction of ``M_k^-1 (Y - X*)`` (``X*`` the nearest point): dividing
by ``|grad d_k|`` makes ``psi`` a signed distance to first order at its zero set, as
:func:`~pe_ros.core.capture_game.propagation.ellipse_level` does for one ellipse. Its zero
set is the boundary of the augmented set of the polygonal front exactly (no sampling of the
ellipses), so the containment test of Prop. 6.1 is as accurate as the front itself
(``O(h^2)`` for a smooth front). A singular ``Sigma`` (``Sigma(t0) = 0``) is regularised by
``(1e-4 h)^2 I``: ``psi`` is then the distance to the front less ``1e-4 h``.

**Covariances** (:class:`UniformCovariance`, :class:`CharacteristicCovariance`): where the
drift is affine and steady and ``G`` constant, ``D = dF/dX`` is the same along every mean
trajectory and eq. (132) gives one ``Sigma(t)`` for the whole set (in closed form). Otherwise
``Sigma`` differs from point to point and is carried along the characteristics of eq. (139)
from the start: the extremals ``dX/dt = F + u_bar lambda / |lambda|``, ``dlambda/dt = -D'
lambda`` with ``dSigma/dt = D Sigma + Sigma D' + G G'`` integrated along each (RK4), from
``n`` initial directions of ``lambda``; every front point takes the ``Sigma`` of the nearest
characteristic at that time. The extremal that ends at a front point is the mean trajectory
of the time-optimal control that reaches it (Pontryagin), i.e. exactly the mean path along
which eq. (132)'s ``D`` is to be evaluated; "nearest" instead of an interpolation between
neighbouring characteristics costs ``O(spacing |grad Sigma|)``, small next to Sigma itself
for ``n`` in the hundreds. Characteristics that cross (a shock of the front) are not
removed: a front point then takes the nearer one, which may be the one that is no longer
optimal there (a limit, docs/chapter6.md).
"""

from __future__ import annotations

import abc
import functools

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from ..flow.flow_field import FlowField
from ..level_set.grid import Grid
from .moments import lyapunov_covariance

#: regularisation of a singular covariance, in grid cells
REGULARISE_CELLS = 1e-4
#: relative slack of the kernels' lower bounds (rounding; ~1e4 ulp)
BOUND_SLACK = 1e-12


class CovarianceModel(abc.ABC):
    """``Sigma`` at front points: ``at(points, t) -> (k, 2, 2)`` [m^2]."""

    @abc.abstractmethod
    def at(self, points: NDArray[np.float64], t: float) -> NDArray[np.float64]:
        """Covariances at ``points`` (shape ``(k, 2)``) at time ``t`` [s]."""

    def largest_axis(self, t: float) -> float:
        """An upper bound of the largest ellipse semi-axis / sqrt(alpha) at ``t`` [m]."""
        return 0.0


class UniformCovariance(CovarianceModel):
    """One ``Sigma(t)`` for the whole set (eq. 132 with a constant ``D``, constant ``G G'``):
    ``Sigma(t) = int_0^{t - t0} e^{D s} G G' e^{D' s} ds``.

    Tabulated on steps of ``TABLE_STEP`` by the exact semigroup recursion ``Sigma_{k+1} =
    Phi Sigma_k Phi' + Sigma(delta)`` (``Phi = e^{D delta}``, ``Sigma(delta)`` in closed form:
    two matrix exponentials in all) and interpolated linearly, an error ``O(delta^2 |Sigma''|)``
    (~1e-9 m^2 here); a matrix exponential per front step cost more than the step."""

    TABLE_STEP = 1e-3

    def __init__(self, D: NDArray[np.float64], GGt: NDArray[np.float64], t0: float = 0.0
                 ) -> None:
        self.D = np.asarray(D, float)
        self.GGt = np.asarray(GGt, float)
        self.t0 = float(t0)
        delta = self.TABLE_STEP
        self._phi = np.asarray(expm(self.D * delta), float)
        self._s_delta = np.asarray(lyapunov_covariance(self.D, self.GGt, delta), float)
        self._table = [np.zeros_like(self.D)]
        self._last: tuple[float, NDArray[np.float64]] | None = None
        self._last_axis: tuple[float, float] | None = None

    def matrix(self, t: float) -> NDArray[np.float64]:
        """``Sigma(t)``, shape ``(d, d)`` (read-only: the last time's is kept, a front step
        asks for it once per player and pass)."""
        if self._last is not None and self._last[0] == t:
            return self._last[1]
        S = self._matrix(t)
        S.flags.writeable = False
        self._last = (t, S)
        return S

    def _matrix(self, t: float) -> NDArray[np.float64]:
        x = max(0.0, t - self.t0) / self.TABLE_STEP
        k = int(x)
        while len(self._table) < k + 2:
            S = self._table[-1]
            self._table.append(self._phi @ S @ self._phi.T + self._s_delta)
        a = x - k
        return (1 - a) * self._table[k] + a * self._table[k + 1]

    def at(self, points: NDArray[np.float64], t: float) -> NDArray[np.float64]:
        """The same ``Sigma(t)`` at every point."""
        S = self.matrix(t)
        return np.broadcast_to(S, (len(points), *S.shape)).copy()

    def largest_axis(self, t: float) -> float:
        """``sqrt(lambda_max(Sigma(t)))``."""
        if self._last_axis is None or self._last_axis[0] != t:
            self._last_axis = (t, float(np.sqrt(max(0.0, np.linalg.eigvalsh(
                self.matrix(t))[-1]))))
        return self._last_axis[1]


class CharacteristicCovariance(CovarianceModel):
    """``Sigma`` carried along the extremals of eq. (139) from ``x0`` (module docstring).

    ``flow``: the drift (a :class:`FlowField`); ``covariance_rate(x, t) -> (..., d, d)``:
    ``G G'``; ``u_bar`` [m/s]; extremals from ``n`` initial directions on ``[t0, t_end]``
    with RK4 steps of at most ``dt`` [s]. Stores ``X_j(t_i)``, ``Sigma_j(t_i)`` and the unit
    costates ``L_j(t_i)``.
    """

    def __init__(self, flow: FlowField, covariance_rate, x0: ArrayLike,  # type: ignore[no-untyped-def]
                 u_bar: float, t0: float, t_end: float, *, n: int = 512,
                 dt: float = 0.01) -> None:
        steps = max(1, int(np.ceil((t_end - t0) / dt)))
        self.times = np.linspace(t0, t_end, steps + 1)
        h = (t_end - t0) / steps
        th = 2 * np.pi * np.arange(n) / n
        X = np.broadcast_to(np.asarray(x0, float), (n, 2)).copy()
        lam = np.stack([np.cos(th), np.sin(th)], -1)
        S = np.zeros((n, 2, 2))
        self.X = np.empty((steps + 1, n, 2))
        self.S = np.empty((steps + 1, n, 2, 2))
        #: unit costates: ``u_bar * L[i, j]`` is extremal j's control at ``times[i]``
        self.L = np.empty((steps + 1, n, 2))
        self.X[0], self.S[0], self.L[0] = X, S, lam

        def rhs(t: float, X: NDArray[np.float64], lam: NDArray[np.float64],
                S: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
            D = np.asarray(flow.jacobian(X, t), float)
            Q = np.asarray(covariance_rate(X, t), float)
            nl = lam / np.linalg.norm(lam, axis=-1, keepdims=True)
            dX = np.asarray(flow.velocity(X, t), float) + u_bar * nl
            dlam = -np.einsum("nji,nj->ni", D, lam)
            DS = D @ S
            return dX, dlam, DS + np.transpose(DS, (0, 2, 1)) + Q

        for i in range(steps):
            t = self.times[i]
            k1 = rhs(t, X, lam, S)
            k2 = rhs(t + h / 2, *(a + h / 2 * k for a, k in zip((X, lam, S), k1)))
            k3 = rhs(t + h / 2, *(a + h / 2 * k for a, k in zip((X, lam, S), k2)))
            k4 = rhs(t + h, *(a + h * k for a, k in zip((X, lam, S), k3)))
            X, lam, S = (a + h / 6 * (p + 2 * q + 2 * r + s) for a, p, q, r, s in
                         zip((X, lam, S), k1, k2, k3, k4))
            lam = lam / np.linalg.norm(lam, axis=-1, keepdims=True)   # scale-free
            self.X[i + 1], self.S[i + 1] = X, 0.5 * (S + np.transpose(S, (0, 2, 1)))
            self.L[i + 1] = lam

    def _interp(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        i = int(np.clip(np.searchsorted(self.times, t) - 1, 0, len(self.times) - 2))
        a = float(np.clip((t - self.times[i]) / (self.times[i + 1] - self.times[i]), 0, 1))
        return ((1 - a) * self.X[i] + a * self.X[i + 1],
                (1 - a) * self.S[i] + a * self.S[i + 1])

    def at(self, points: NDArray[np.float64], t: float) -> NDArray[np.float64]:
        """The ``Sigma`` of the characteristic nearest each point at ``t``."""
        X, S = self._interp(t)
        p = np.asarray(points, float)
        d2 = np.sum((p[:, None, :] - X[None, :, :]) ** 2, axis=-1)
        return S[np.argmin(d2, axis=1)]

    def largest_axis(self, t: float) -> float:
        """Largest ``sqrt(lambda_max)`` over the characteristics at ``t``."""
        _, S = self._interp(t)
        return float(np.sqrt(max(0.0, float(np.max(np.linalg.eigvalsh(S)[:, -1])))))


def front_segments(grid: Grid, phi: NDArray[np.float64], window: tuple[NDArray[np.float64],
                   NDArray[np.float64]] | None = None) -> NDArray[np.float64]:
    """The zero contour of ``phi`` as segments ``(k, 2, 2)`` [m], found in the box of the
    cells where ``phi`` changes sign (marching squares there only); ``window`` ``(lo, hi)``
    [m]: only the cells that meet that box."""
    x, y = grid.axes
    a0, a1, b0, b1 = 0, phi.shape[0], 0, phi.shape[1]
    if window is not None:
        lo, hi = window
        a0 = max(0, int(np.searchsorted(x, lo[0])) - 1)
        a1 = min(phi.shape[0], int(np.searchsorted(x, hi[0])) + 1)
        b0 = max(0, int(np.searchsorted(y, lo[1])) - 1)
        b1 = min(phi.shape[1], int(np.searchsorted(y, hi[1])) + 1)
        if a1 - a0 < 2 or b1 - b0 < 2:
            return np.zeros((0, 2, 2))
    neg = phi[a0:a1, b0:b1] <= 0.0
    if not neg.any() or neg.all():
        return np.zeros((0, 2, 2))
    rows = np.flatnonzero(neg.any(axis=1)) + a0
    cols = np.flatnonzero(neg.any(axis=0)) + b0
    i0, i1 = max(a0, rows[0] - 1), min(a1, rows[-1] + 2)
    j0, j1 = max(b0, cols[0] - 1), min(b1, cols[-1] + 2)
    xs, ys = np.ascontiguousarray(x[i0:i1], float), np.ascontiguousarray(y[j0:j1], float)
    h = min(float(np.min(np.diff(xs))), float(np.min(np.diff(ys))))
    return _contour_kernel(xs, ys, np.ascontiguousarray(phi[i0:i1, j0:j1], float), 1e-9 * h)


@nb.njit(cache=True)
def _contour_kernel(x, y, f, min_length):  # pragma: no cover
    """:func:`~pe_ros.core.level_set.contour.zero_contour` compiled, bit for bit: the same
    edge crossings ``p0 + clip(f0 / (f0 - f1), 0, 1) (p1 - p0)``, saddle rule, segment order
    (two-crossing cells in C order, then the saddles' first pieces, then their second) and
    zero-length filter (``> min_length``). numpy's version costs ~1 ms per call in small
    windows, three calls per front step."""
    nx, ny = f.shape
    n2 = 0
    n4 = 0
    for i in range(nx - 1):
        for j in range(ny - 1):
            sa, sb = f[i, j] < 0, f[i + 1, j] < 0
            sc, sd = f[i + 1, j + 1] < 0, f[i, j + 1] < 0
            k = int(sa != sb) + int(sb != sc) + int(sd != sc) + int(sa != sd)
            if k == 2:
                n2 += 1
            elif k == 4:
                n4 += 1
    out = np.empty((n2 + 2 * n4, 4))          # rows x0, y0, x1, y1
    px = np.empty(4)
    py = np.empty(4)
    k2 = 0
    k4 = 0
    for i in range(nx - 1):
        for j in range(ny - 1):
            a, b, c, d = f[i, j], f[i + 1, j], f[i + 1, j + 1], f[i, j + 1]
            h0, h1, h2, h3 = (a < 0) != (b < 0), (b < 0) != (c < 0), \
                (d < 0) != (c < 0), (a < 0) != (d < 0)
            k = int(h0) + int(h1) + int(h2) + int(h3)
            if k != 2 and k != 4:
                continue
            x0, x1, y0, y1 = x[i], x[i + 1], y[j], y[j + 1]
            # only crossed edges: there f0 - f1 != 0 (one sign negative, one not)
            if h0:
                px[0], py[0] = x0 + min(max(a / (a - b), 0.0), 1.0) * (x1 - x0), y0
            if h1:
                px[1], py[1] = x1, y0 + min(max(b / (b - c), 0.0), 1.0) * (y1 - y0)
            if h2:
                px[2], py[2] = x0 + min(max(d / (d - c), 0.0), 1.0) * (x1 - x0), y1
            if h3:
                px[3], py[3] = x0, y0 + min(max(a / (a - d), 0.0), 1.0) * (y1 - y0)
            if k == 2:
                # the two crossed edges, in order
                e = 0 if h0 else (1 if h1 else 2)
                g = 3 if h3 else (2 if h2 else 1)
                out[k2, 0], out[k2, 1], out[k2, 2], out[k2, 3] = px[e], py[e], px[g], py[g]
                k2 += 1
            else:
                # join the edges around the corner whose sign differs from the centre
                inside_a = (a < 0) == (((a + b + c + d) / 4.0) < 0)
                e1 = 1 if inside_a else 3
                e2, e3 = (2, 3) if inside_a else (1, 2)
                r1, r2 = n2 + k4, n2 + n4 + k4
                out[r1, 0], out[r1, 1], out[r1, 2], out[r1, 3] = px[0], py[0], px[e1], py[e1]
                out[r2, 0], out[r2, 1], out[r2, 2], out[r2, 3] = px[e2], py[e2], px[e3], py[e3]
                k4 += 1
    m = 0
    for r in range(out.shape[0]):
        dx = out[r, 2] - out[r, 0]
        dy = out[r, 3] - out[r, 1]
        if np.sqrt(dx * dx + dy * dy) > min_length:
            for q in range(4):
                out[m, q] = out[r, q]
            m += 1
    return out[:m].copy().reshape(m, 2, 2)


def ellipse_inverse_maps(S: NDArray[np.float64], alpha: float, h: float
                         ) -> NDArray[np.float64]:
    """``M^-1 = Sigma^{-1/2} / sqrt(alpha)`` for covariances ``(k, 2, 2)``: the ellipse
    ``{Y : Y' Sigma^-1 Y <= alpha}`` is ``{Y : |M^-1 Y| <= 1}``. Symmetric square root by
    eigen-decomposition; eigenvalues floored at ``(REGULARISE_CELLS h)^2 / alpha``."""
    lam, V = np.linalg.eigh(0.5 * (S + np.transpose(S, (0, 2, 1))))
    floor = (REGULARISE_CELLS * h) ** 2 / max(alpha, 1e-300)
    lam = np.maximum(lam, floor)
    return np.einsum("kij,kj,klj->kil", V, 1.0 / np.sqrt(alpha * lam), V)


def _maps_and_axes(S: NDArray[np.float64], alpha: float, h: float
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`ellipse_inverse_maps` of ``(k, 2, 2)`` covariances and their semi-axes
    ``(k, 2)`` (largest, smallest)."""
    Minv = ellipse_inverse_maps(S, alpha, h)
    sv = np.linalg.svd(Minv, compute_uv=False)            # 1 / semi-axes, descending
    axes = np.stack([1.0 / sv[:, 1], 1.0 / sv[:, 0]], -1)
    return np.ascontiguousarray(Minv), np.ascontiguousarray(axes)


@functools.lru_cache(maxsize=64)
def _ellipse_maps(S_bytes: bytes, alpha: float, h: float
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`_maps_and_axes` of one ``(2, 2)`` covariance given by its bytes (the r-pass's
    disk is the same at every step, a uniform Sigma for every player of a step)."""
    M, ax = _maps_and_axes(np.frombuffer(S_bytes, float).reshape(1, 2, 2), alpha, h)
    M.flags.writeable = ax.flags.writeable = False
    return M[0], ax[0]


def augmented_level(grid: Grid, phi: NDArray[np.float64], segments: NDArray[np.float64],
                    covariances: NDArray[np.float64], alpha: float, *,
                    region: NDArray[np.bool_] | None = None, fill: float = 1.0,
                    clip_outside: float | None = None) -> NDArray[np.float64]:
    """``psi`` of the module docstring on the grid's nodes (shape ``grid.shape``) [m].

    ``phi``: the mean set's field (its sign says inside/outside); ``segments`` ``(k, 2, 2)``
    its front; ``covariances`` ``(k, 2, 2)`` one per segment (or ``(2, 2)`` for all).
    ``region``: nodes to compute (default all); elsewhere ``-fill`` inside the mean set and
    ``+fill`` outside (values the capture test never needs, see :mod:`.stochastic_game`).
    Computed values are clipped to ``[-fill, fill]``: a segment whose lower bound (``q =
    dist / a_max - 1`` times ``a_min`` if ``q >= 0``, else ``a_max``; ``dist`` to its bounding
    box, ``a`` its ellipse's semi-axes: ``d_k >= dist / a_max`` and ``1 / |M^-1 n|`` lies in
    ``[a_min, a_max]``) is not below the best value so far is skipped. ``clip_outside``
    (default ``fill``): a lower clip for the computed nodes outside the mean set, for a
    caller that needs only the sign of ``psi`` beyond it (a smaller search radius).
    """
    out = np.where(phi <= 0.0, -float(fill), float(fill))
    k = len(segments)
    if k == 0:
        return out
    S = np.asarray(covariances, float)
    if S.ndim == 2:
        # one covariance for all (a uniform Sigma, the capture radius's disk): its map and
        # axes once (the same LAPACK calls on one matrix: the same bits), then broadcast
        M1, ax1 = _ellipse_maps(S.tobytes(), float(alpha), grid.min_spacing)
        Minv = np.ascontiguousarray(np.broadcast_to(M1, (k, 2, 2)))
        axes = np.ascontiguousarray(np.broadcast_to(ax1, (k, 2)))
    else:
        Minv, axes = _maps_and_axes(S, alpha, grid.min_spacing)
    seg = np.ascontiguousarray(segments, dtype=float)
    bbox = np.ascontiguousarray(np.concatenate([seg.min(axis=1), seg.max(axis=1)], -1))
    a = np.einsum("kij,kj->ki", Minv, seg[:, 0])
    b = np.einsum("kij,kj->ki", Minv, seg[:, 1])
    flat = out.reshape(-1)
    nodes = (np.arange(flat.size) if region is None else np.flatnonzero(region.reshape(-1)))
    pts = np.ascontiguousarray(grid.points.reshape(-1, 2)[nodes])
    inside = np.ascontiguousarray(phi.reshape(-1)[nodes] <= 0.0)
    vals = np.empty(len(nodes))
    _psi_kernel(pts, inside, Minv, np.ascontiguousarray(a), np.ascontiguousarray(b), bbox, axes,
                float(fill), float(fill if clip_outside is None else clip_outside), vals)
    flat[nodes] = vals
    return out


@nb.njit(cache=True)
def _segment_value(y0, y1, inside, Minv, a, b, k):  # pragma: no cover
    """``(d_k + 1) / g`` inside, ``(d_k - 1) / g`` outside, for segment ``k`` (module
    docstring)."""
    m00, m01, m10, m11 = Minv[k, 0, 0], Minv[k, 0, 1], Minv[k, 1, 0], Minv[k, 1, 1]
    p0 = m00 * y0 + m01 * y1
    p1 = m10 * y0 + m11 * y1
    e0 = b[k, 0] - a[k, 0]
    e1 = b[k, 1] - a[k, 1]
    ee = e0 * e0 + e1 * e1
    s = 0.0
    if ee > 0.0:
        s = ((p0 - a[k, 0]) * e0 + (p1 - a[k, 1]) * e1) / ee
        s = min(1.0, max(0.0, s))
    n0 = p0 - a[k, 0] - s * e0
    n1 = p1 - a[k, 1] - s * e1
    d = np.sqrt(n0 * n0 + n1 * n1)
    if d > 0.0:
        n0 /= d
        n1 /= d
    elif ee > 0.0:                   # on the segment: its normal
        ne = np.sqrt(ee)
        n0, n1 = -e1 / ne, e0 / ne
    else:
        n0, n1 = 1.0, 0.0
    g0 = m00 * n0 + m10 * n1         # M^-T n (M^-1 is symmetric: either)
    g1 = m01 * n0 + m11 * n1
    g = np.sqrt(g0 * g0 + g1 * g1)
    return (d + 1.0) / g if inside else (d - 1.0) / g


@nb.njit(cache=True)
def _segment_bound(y0, y1, inside, bbox, axes, k):  # pragma: no cover
    """A lower bound of :func:`_segment_value` from the distance to the segment's box."""
    dx = max(bbox[k, 0] - y0, 0.0, y0 - bbox[k, 2])
    dy = max(bbox[k, 1] - y1, 0.0, y1 - bbox[k, 3])
    dist = np.sqrt(dx * dx + dy * dy)
    q = dist / axes[k, 0] + (1.0 if inside else -1.0)
    lb = q * axes[k, 1] if q >= 0.0 else q * axes[k, 0]   # 1/g in [a_min, a_max]
    # the bound is tight (an isotropic ellipse, the nearest point a box corner): less a
    # rounding slack, so that a segment is never skipped for the last bit and the minimum
    # does not depend on the order the segments are visited in
    return lb - BOUND_SLACK * (1.0 + abs(lb))


@nb.njit(cache=True)
def _psi_kernel_all(pts, inside, Minv, a, b, bbox, axes, cutoff, cutoff_out,  # pragma: no cover
                    out):
    """The reference of :func:`_psi_kernel`: for each point the min over all segments of
    the metric distance (module docstring), clipped at ``cutoff`` (``cutoff_out`` at the
    points outside the mean set); a segment whose lower bound is not below the best so far
    is skipped (it cannot be the minimum)."""
    for i in range(pts.shape[0]):
        y0, y1 = pts[i, 0], pts[i, 1]
        best = cutoff if inside[i] else cutoff_out
        for k in range(Minv.shape[0]):
            if _segment_bound(y0, y1, inside[i], bbox, axes, k) >= best:
                continue
            v = _segment_value(y0, y1, inside[i], Minv, a, b, k)
            if v < best:
                best = v
        out[i] = -best if inside[i] else best


@nb.njit(cache=True)
def _psi_kernel(pts, inside, Minv, a, b, bbox, axes, cutoff, cutoff_out,  # pragma: no cover
                out):
    """:func:`_psi_kernel_all`, warm-started: each point first takes the previous point's
    minimiser (a neighbour, in grid order), so that the bounds prune from the first
    segment. The minimum, hence ``out``, is the reference's bit for bit (the same values,
    a min; the bounds carry a rounding slack, so no order can skip the minimiser)."""
    last = -1
    for i in range(pts.shape[0]):
        y0, y1 = pts[i, 0], pts[i, 1]
        ins = inside[i]
        best = cutoff if ins else cutoff_out
        prev, last = last, -1
        for j in range(-1, Minv.shape[0]):
            k = prev if j < 0 else j
            if k < 0 or _segment_bound(y0, y1, ins, bbox, axes, k) >= best:
                continue
            v = _segment_value(y0, y1, ins, Minv, a, b, k)
            if v < best:
                best, last = v, k
        out[i] = -best if ins else best
