"""Zermelo navigation in a uniform flow w = w(t): time-to-intercept and heading.

Time-to-intercept of a stationary target seen at time t_k (eq. 7, and its shifted form in
the proof of Prop. 2.3):

    T = min { T > 0 : u_bar T - | Y - int_{t_k}^{t_k+T} w | = 0 },   Y = X_T - X_P,

and the Zermelo control (eqs. 8-9, 20): u = (Y - int w) / T, of magnitude u_bar.

g(T) = u_bar T - |Y - W(T)| has g(0) = -|Y| <= 0 and g'(T) >= u_bar - |w| > 0 whenever
u_bar > w_bar, so the root is unique and lies in [|Y| / (u_bar + w_bar), |Y| / (u_bar - w_bar)].
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from ..flow.flow_field import FlowField
from .zermelo_kernels import hermite_coefficients, newton_on_table


@dataclass(frozen=True)
class Intercept:
    """Result of :func:`time_to_intercept`."""

    time: float                       # T [s]; inf when no intercept exists
    control: NDArray[np.float64]      # Zermelo control u (eq. 20), |u| = u_bar [m/s]
    success: bool
    message: str = ""
    evaluations: int = 0


def time_to_intercept(
    pursuer: ArrayLike,
    target: ArrayLike,
    max_speed: float,
    flow: FlowField,
    t: float,
    *,
    xtol: float = 1e-12,
) -> Intercept:
    """Eq. (7) from time ``t`` for a uniform flow (``flow.is_uniform``)."""
    if not flow.is_uniform:
        raise ValueError(f"time_to_intercept needs a uniform flow; {flow.name} depends on X")
    Y = np.asarray(target, dtype=float) - np.asarray(pursuer, dtype=float)
    dist = float(np.linalg.norm(Y))
    d = Y.shape[0]
    if dist == 0.0:
        return Intercept(0.0, np.zeros(d), True, "already at the target")
    w_bar = flow.speed_bound()
    count = 0

    def g(T: float) -> float:
        nonlocal count
        count += 1
        return max_speed * T - float(np.linalg.norm(Y - flow.displacement(t, t + T)))

    lo = dist / (max_speed + w_bar)
    if max_speed > w_bar:
        hi = dist / (max_speed - w_bar)
    else:
        # Not controllable everywhere (eq. 5 fails): search outward for a sign change.
        hi = max(lo, 1e-9) * 2.0
        while g(hi) < 0.0:
            hi *= 2.0
            if hi > 1e6:
                return Intercept(np.inf, np.zeros(d), False, "target unreachable", count)
    g_lo, g_hi = g(lo), g(hi)
    if g_lo >= 0.0:
        T = lo
    elif g_hi <= 0.0:
        T = hi
    else:
        T = float(brentq(g, lo, hi, xtol=xtol, rtol=4 * np.finfo(float).eps))
    u = (Y - flow.displacement(t, t + T)) / T
    return Intercept(T, u, True, "", count)


def time_to_intercept_brute_force(
    pursuer: ArrayLike, target: ArrayLike, max_speed: float, flow: FlowField, t: float,
    *, horizon: float, samples: int = 40_001,
) -> float:
    """Independent reference for tests: no quadrature, no root finder.

    Samples w on a dense time grid, integrates it with the cumulative trapezoid rule, and
    returns the first sign change of g(T) = u_bar T - |Y - W(T)|, refined linearly.
    """
    Y = np.asarray(target, dtype=float) - np.asarray(pursuer, dtype=float)
    Ts = np.linspace(0.0, horizon, samples)
    origin = np.zeros((1, Y.shape[0]))
    w = np.array([flow.velocity(origin, t + s)[0] for s in Ts])
    W = np.concatenate([origin, np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(Ts)[:, None], 0)])
    return first_root_on_samples(Ts, max_speed * Ts - np.linalg.norm(Y - W, axis=-1))


def first_root_on_samples(Ts: NDArray[np.float64], g: NDArray[np.float64]) -> float:
    """The first T where the sampled ``g`` (on the increasing ``Ts``) reaches 0, refined
    linearly between the two samples around it; 0 if g(Ts[0]) >= 0, inf if never."""
    k = int(np.argmax(g >= 0.0))
    if g[k] < 0.0:
        return float("inf")
    if k == 0:
        return 0.0
    return float(Ts[k - 1] - g[k - 1] * (Ts[k] - Ts[k - 1]) / (g[k] - g[k - 1]))


# -- vectorised eq. (7): N pursuers x M targets ---------------------------------------------

_GL10_X, _GL10_W = np.polynomial.legendre.leggauss(10)


def _rate_function(flow: FlowField):  # type: ignore[no-untyped-def]
    """w(t) for an array of times, shape (k, d), for a uniform flow."""
    at = getattr(flow, "at", None)
    if callable(at):
        return lambda ts: np.asarray(at(np.asarray(ts, dtype=float)), dtype=float).reshape(
            -1, flow.dimension)
    origin = np.zeros((1, flow.dimension))
    if flow.is_steady:
        w0 = flow.velocity(origin, 0.0)[0]
        return lambda ts: np.broadcast_to(w0, (np.size(ts), flow.dimension)).copy()
    return lambda ts: np.array([flow.velocity(origin, float(s))[0] for s in np.ravel(ts)])


@dataclass(frozen=True)
class FlowIntegralTable:
    """W(T) = int_{t0}^{t0+T} w(tau) dtau of a uniform flow on nodes T_k = k h, k = 0..K.

    Node values are exact to rounding (10-point Gauss-Legendre per interval for smooth
    w(t), as :class:`UniformTimeVaryingFlow.displacement`); in between, W is the cubic
    Hermite interpolant of (W_k, w_k), whose error is at most h^4 / 384 max|w'''| (1e-11 for
    the chapter 2 wind and h = 0.01 s). Its derivative is the interpolated w(t0 + T).
    """

    t0: float
    step: float
    W: NDArray[np.float64]            # (K + 1, d)
    w: NDArray[np.float64]            # (K + 1, d)

    @property
    def horizon(self) -> float:
        return self.step * (len(self.W) - 1)

    @cached_property
    def coefficients(self) -> NDArray[np.float64]:
        """(K, d, 4) cubic coefficients per interval (:func:`hermite_coefficients`)."""
        return hermite_coefficients(self.W, self.w, self.step)

    def _basis(self, T: NDArray[np.float64]):  # type: ignore[no-untyped-def]
        h = self.step
        x = np.clip(np.asarray(T, dtype=float), 0.0, self.horizon) / h
        k = np.minimum(x.astype(np.intp), len(self.W) - 2)
        return k, x - k

    def displacement(self, T: ArrayLike) -> NDArray[np.float64]:
        """W(T): shape ``T.shape + (d,)``; T is clipped to [0, horizon]."""
        k, s = self._basis(np.asarray(T))
        s = s[..., None]
        s2 = s * s
        h = self.step
        return ((2 * s2 * s - 3 * s2 + 1) * self.W[k] + (s2 * s - 2 * s2 + s) * h * self.w[k]
                + (3 * s2 - 2 * s2 * s) * self.W[k + 1] + (s2 * s - s2) * h * self.w[k + 1])

    def rate(self, T: ArrayLike) -> NDArray[np.float64]:
        """dW/dT = w(t0 + T) of the interpolant, shape ``T.shape + (d,)``."""
        k, s = self._basis(np.asarray(T))
        s = s[..., None]
        s2 = s * s
        h = self.step
        return ((6 * s2 - 6 * s) / h * (self.W[k] - self.W[k + 1])
                + (3 * s2 - 4 * s + 1) * self.w[k] + (3 * s2 - 2 * s) * self.w[k + 1])


def flow_integral_table(flow: FlowField, t0: float, horizon: float, *,
                        step: float = 0.01) -> FlowIntegralTable:
    """Tabulate W(T) = int_{t0}^{t0+T} w for T in [0, horizon] (see :class:`FlowIntegralTable`)."""
    if not flow.is_uniform:
        raise ValueError(f"flow_integral_table needs a uniform flow; {flow.name} depends on X")
    if not (step > 0 and np.isfinite(horizon) and horizon >= 0):
        raise ValueError(f"need step > 0 and a finite horizon >= 0 (got {step}, {horizon})")
    K = max(1, int(np.ceil(horizon / step)))
    rate = _rate_function(flow)
    nodes = t0 + step * np.arange(K + 1)
    w_nodes = rate(nodes)
    mid = nodes[:-1] + 0.5 * step
    ts = (mid[:, None] + 0.5 * step * _GL10_X).ravel()
    per = (0.5 * step * _GL10_W) @ rate(ts).reshape(K, 10, -1)   # (K, d) per interval
    W = np.concatenate([np.zeros((1, flow.dimension)), np.cumsum(per, axis=0)])
    return FlowIntegralTable(float(t0), float(step), W, w_nodes)


@dataclass(frozen=True)
class InterceptBatch:
    """Result of :func:`time_to_intercept_batch`: every pursuer i against every target j."""

    time: NDArray[np.float64]         # (n, m) T_ZN [s] (eq. 7)
    control: NDArray[np.float64]      # (n, m, d) Zermelo control (eq. 20), |u| = u_bar
    success: bool
    status: int                       # 0 converged, 1 iteration limit
    message: str
    iterations: int
    max_residual: float               # max |u_bar T - |Y - W(T)|| over all pairs [m]


def constant_wind_time(Y: NDArray[np.float64], u: NDArray[np.float64],
                        w: NDArray[np.float64]) -> NDArray[np.float64]:
    """Root of |Y - w T| = u T for constant w, in the cancellation-free form 2c/(b + sqrt)."""
    r2 = np.einsum("...k,...k->...", Y, Y)
    b = 2.0 * (Y @ w)
    a = u * u - w @ w
    den = b + np.sqrt(b * b + 4.0 * a * r2)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(r2 > 0.0, 2.0 * r2 / np.where(den > 0, den, 1.0), 0.0)


def pair_positions(flow: FlowField, pursuers: ArrayLike, targets: ArrayLike, caller: str,
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pursuer and target positions as float arrays ``(n, d)``, ``(m, d)`` for a batch of
    eq. (7) pairs; ValueError for a flow that depends on X or a wrong shape."""
    if not flow.is_uniform:
        raise ValueError(f"{caller} needs a uniform flow; {flow.name} depends on X")
    P = np.atleast_2d(np.asarray(pursuers, dtype=float))
    E = np.atleast_2d(np.asarray(targets, dtype=float))
    d = flow.dimension
    if P.shape[1:] != (d,) or E.shape[1:] != (d,):
        raise ValueError(f"pursuers and targets must have shape (k, {d})")
    return P, E


def time_to_intercept_batch(
    pursuers: ArrayLike,
    targets: ArrayLike,
    max_speeds: ArrayLike,
    flow: FlowField,
    t: float,
    *,
    speed_bound: float | None = None,
    xtol: float = 1e-12,
    max_iterations: int = 60,
    table_step: float = 0.01,
) -> InterceptBatch:
    """Eq. (7) from start time ``t`` (the shifted form of the proof of Prop. 2.3), vectorised.

    pursuers: (n, d) positions X_P^i(t); targets: (m, d) stationary targets X_T^j(t);
    max_speeds: u_bar, scalar or (n,). The flow must be uniform (w = w(t)).

    g(T) = u_bar T - |Y - W(T)| is strictly increasing (g' >= u_bar - w_bar > 0), so its
    root is unique and bracketed by [|Y| / (u_bar + w_bar), |Y| / (u_bar - w_bar)].
    Every pair runs a safeguarded Newton iteration inside its own bracket (bisection when a
    step leaves it), started from the constant-wind solution with w = w(t). A steady flow
    is solved in closed form; a time-varying one uses :func:`flow_integral_table`.

    Raises ``ValueError`` when a pursuer is not faster than the wind bound (eq. 5 fails:
    the target may be unreachable) or when the flow depends on X.
    """
    P, E = pair_positions(flow, pursuers, targets, "time_to_intercept")
    n, m, d = len(P), len(E), flow.dimension
    u = np.broadcast_to(np.asarray(max_speeds, dtype=float), (n,))
    w_bar = float(flow.speed_bound() if speed_bound is None else speed_bound)
    if n and not np.all(u > w_bar):
        raise ValueError(
            f"pursuer max speed {float(u.min()):.6g} must exceed the flow bound "
            f"w_bar = {w_bar:.6g} (eq. 5); otherwise eq. (7) may have no root")
    Y = E[None, :, :] - P[:, None, :]                                  # (n, m, d)
    if n == 0 or m == 0:
        return InterceptBatch(np.zeros((n, m)), np.zeros((n, m, d)), True, 0, "empty", 0, 0.0)
    uu = np.broadcast_to(u[:, None], (n, m))
    T, U, it, res, msg = solve_intercept_pairs(
        Y.reshape(-1, d), uu.ravel(), flow, t, w_bar, xtol=xtol,
        max_iterations=max_iterations, table_step=table_step)
    status = 0 if it < max_iterations else 1
    return InterceptBatch(T.reshape(n, m), U.reshape(n, m, d), status == 0, status, msg,
                          int(it), float(res))


def solve_intercept_pairs(
    Y: NDArray[np.float64], u: NDArray[np.float64], flow: FlowField, t: float, w_bar: float,
    *, xtol: float = 1e-12, max_iterations: int = 60, table_step: float = 0.01,
) -> tuple[NDArray[np.float64], NDArray[np.float64], int, float, str]:
    """Eq. (7) for a flat list of pairs: Y (p, d) = X_T - X_P, u (p,) with u > w_bar.

    Back door of :func:`time_to_intercept_batch` (no input checks); returns
    ``(T (p,), U (p, d), iterations, max residual, message)``.
    """
    p, d = Y.shape
    if p == 0:
        return np.zeros(0), np.zeros((0, d)), 0, 0.0, "empty"
    if flow.is_steady:
        T, U, gaps = steady_pairs(Y, u, flow.velocity(np.zeros((1, d)), t)[0])
        return T, U, 0, float(gaps.max()), "closed form (steady uniform flow)"
    table = flow_integral_table(flow, t, table_horizon(Y, u, w_bar, table_step),
                                step=table_step)
    T, U, it, res, _ = pairs_on_table(Y, u, table, w_bar, xtol=xtol,
                                      max_iterations=max_iterations)
    msg = "converged" if it < max_iterations else f"iteration limit {max_iterations} reached"
    return T, U, int(it), float(res), msg


# Each pair's result below depends on that pair's Y, u alone (elementwise arithmetic and a
# per-pair kernel), and on the table only through the intervals its iterates visit: a table
# of longer horizon agrees with a shorter one on the shorter one's nodes (same nodes t0 + k h,
# sequential cumulative sum). So solving a subset of pairs on any table that extends past
# every T the kernel read (its ``reach``) gives the subset's results bit for bit
# (pair_pruning.py relies on it; tests/core/relay/test_pair_pruning.py checks it).

def steady_pairs(Y: NDArray[np.float64], u: NDArray[np.float64], w0: NDArray[np.float64],
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Eq. (7) in the constant wind w0 in closed form: ``(T (p,), U (p, d), |g(T)| (p,))``."""
    T = constant_wind_time(Y, u, w0)
    Z = Y - T[:, None] * w0
    res = np.abs(u * T - np.linalg.norm(Z, axis=-1))
    with np.errstate(invalid="ignore", divide="ignore"):
        U = np.where(T[:, None] > 0, Z / np.where(T > 0, T, 1.0)[:, None], 0.0)
    return T, U, res


def table_horizon(Y: NDArray[np.float64], u: NDArray[np.float64], w_bar: float,
                  table_step: float) -> float:
    """The table horizon the pairs (Y, u) need: past every bracket end |Y| / (u - w_bar)."""
    r = np.sqrt(np.einsum("pk,pk->p", Y, Y))
    return float(np.max(r / (u - w_bar))) * (1 + 1e-9) + table_step


def pairs_on_table(
    Y: NDArray[np.float64], u: NDArray[np.float64], table: FlowIntegralTable, w_bar: float,
    *, xtol: float = 1e-12, max_iterations: int = 60,
) -> tuple[NDArray[np.float64], NDArray[np.float64], int, float, float]:
    """Eq. (7) for the pairs (Y (p, d), u (p,)) on ``table`` by
    :func:`~.zermelo_kernels.newton_on_table`: ``(T, U, iterations, max residual, reach)``.

    ``reach`` is the largest T at which the table was read; the results are those of any
    longer table when reach < horizon - step (always so with horizon >= :func:`table_horizon`,
    since every iterate stays in its bracket)."""
    T0 = constant_wind_time(Y, u, table.w[0])
    T, U, it, res, reach = newton_on_table(np.ascontiguousarray(Y), np.ascontiguousarray(u),
                                           table.coefficients, table.step, w_bar, T0, xtol,
                                           max_iterations)
    return T, U, int(it), float(res), float(reach)
