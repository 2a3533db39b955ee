"""Predictive time-to-intercept: eq. (7) for a target moving at a constant velocity.

Eq. (7) times a pursuer to the target's *current* position Y(t). Against a target that
moves at the (estimated) velocity v = Y'(t), the first instant the pursuer can be where
the target will be is

    T = min { T > 0 : | Y + v T - X_P - int_t^{t+T} w | = u_bar T },             (P)

and the Zermelo law towards the predicted intercept point Y + v T is
u = (Y + v T - X_P - int w) / T, of magnitude u_bar (eqs. 8-9, 20 with that point as the
stationary target). (P) is eq. (7) in the target's frame: with W~(T) = W(T) - v T it reads
u_bar T = |Y - X_P - W~(T)|, the time-to-intercept of a stationary target in the flow
w(t) - v. Hence g(T) = u_bar T - |Y - X_P - W~(T)| has g(0) = -|Y - X_P| and
g' >= u_bar - w_bar - |v|, and:

* **u_bar > w_bar + |v|** (eq. 18's condition with q_bar = |v|): one root, bracketed by
  r / (u_bar + w_bar + |v|) <= T <= r / (u_bar - w_bar - |v|), r = |Y - X_P|.
* otherwise g may have no root (the target outruns the pursuer: T = inf) or several; the
  smallest is wanted.

Methods (the flows the relay supports, :mod:`.relay_pursuit`):

* **steady uniform flow** w: closed form. (P) is the quadratic
  (u^2 - |c|^2) T^2 + 2 (R . c) T - |R|^2 = 0 with R = Y - X_P, c = w - v; its smallest
  positive root is 2 |R|^2 / (b + sqrt(b^2 + 4 a |R|^2)) when that denominator is real and
  positive (a = u^2 - |c|^2, b = 2 R . c), else there is none.
* **time-varying uniform flow** w(t): the existing eq. (7) machinery on the shifted table
  W~ = W - v T (:func:`~.zermelo.flow_integral_table`; the cubic Hermite interpolant is
  exact on the linear term, so W~ has W's accuracy). In the monotone case the compiled
  safeguarded Newton iteration of :func:`~.zermelo_kernels.newton_on_table` inside the
  bracket; otherwise the first sign change of g on the table's nodes (step h, default
  0.01 s) within ``horizon``, refined by Brent's method. A grazing root that g crosses and
  re-crosses between two nodes is missed there (the pursuer would pass within
  (u_bar + w_bar + |v|) h / 2 of the predicted point, 1 cm at the defaults).
* **space-dependent flows**: as the relay does, the flow frozen at the pursuer's position
  (:class:`~pe_ros.core.flow.flow_models.FrozenPointFlow`), then the two cases above. This
  is an approximation of (P) whose error grows with the flow's gradient times T; the
  exact space-dependent problem is the level-set planner's (chapter 4).

:func:`predictive_time_to_intercept_brute_force` is the independent reference (dense time
grid, cumulative trapezoid of w, first sign change) used by the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from ..flow.flow_field import FlowField
from ..flow.flow_models import FrozenPointFlow
from .zermelo import FlowIntegralTable, first_root_on_samples, flow_integral_table
from .zermelo_kernels import hermite_coefficients, newton_on_table

#: default search horizon [s] where the target may outrun the pursuer (no bracket)
HORIZON = 60.0


@dataclass(frozen=True)
class PredictiveIntercepts:
    """Result of :func:`predictive_intercept_pairs` for p pursuer-target pairs.

    ``time`` (p,) [s] solves (P), inf where no intercept exists (within ``horizon`` for
    the non-monotone case); ``control`` (p, d) the Zermelo law towards the predicted point
    (zero where T is inf or 0); ``point`` (p, d) [m] the predicted intercept point relative
    to the pursuer, R + v T (add the pursuer's position for the absolute point).
    """

    time: NDArray[np.float64]
    control: NDArray[np.float64]
    point: NDArray[np.float64]
    method: str


def closed_form_time(R: NDArray[np.float64], u: NDArray[np.float64],
                     c: NDArray[np.float64]) -> NDArray[np.float64]:
    """Smallest positive root of |R - c T| = u T for constant c = w - v (module docstring):
    R (p, d), u (p,), c (p, d) or (d,); inf where there is none, 0 where R = 0."""
    c = np.broadcast_to(c, R.shape)
    r2 = np.einsum("pk,pk->p", R, R)
    b = 2.0 * np.einsum("pk,pk->p", R, c)
    a = u * u - np.einsum("pk,pk->p", c, c)
    disc = b * b + 4.0 * a * r2
    root = np.sqrt(np.maximum(disc, 0.0))
    den = b + root
    ok = (disc >= 0.0) & (den > 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        T = np.where(ok, 2.0 * r2 / np.where(ok, den, 1.0), np.inf)
    return np.where(r2 > 0.0, T, 0.0)


def _shifted_table(table: FlowIntegralTable, v: NDArray[np.float64]) -> FlowIntegralTable:
    """The table of W~(T) = W(T) - v T (the flow w - v seen from the target)."""
    nodes = table.step * np.arange(len(table.W))
    return FlowIntegralTable(table.t0, table.step, table.W - nodes[:, None] * v,
                             table.w - v)


def _first_root_on_table(R: NDArray[np.float64], u: float, table: FlowIntegralTable,
                         horizon: float, xtol: float) -> float:
    """Smallest root of g(T) = u T - |R - W~(T)| on the nodes of ``table`` (already W~)."""
    K = min(len(table.W) - 1, int(np.ceil(horizon / table.step)))
    Ts = table.step * np.arange(K + 1)
    g = u * Ts - np.linalg.norm(R - table.W[:K + 1], axis=-1)
    hit = np.flatnonzero(g >= 0.0)
    if len(hit) == 0:
        return float("inf")
    k = int(hit[0])
    if k == 0:
        return 0.0

    def gT(T: float) -> float:
        return u * T - float(np.linalg.norm(R - table.displacement(np.array(T))))

    return float(brentq(gT, Ts[k - 1], Ts[k], xtol=xtol))


def predictive_intercept_pairs(
    R: ArrayLike, V: ArrayLike, max_speeds: ArrayLike, flow: FlowField, t: float, *,
    horizon: float = HORIZON, table_step: float = 0.01, xtol: float = 1e-12,
    max_iterations: int = 60,
) -> PredictiveIntercepts:
    """(P) for p pairs in a uniform flow: R (p, d) = target minus pursuer at ``t``,
    V (p, d) target velocities [m/s], max_speeds u_bar (p,) or scalar (module docstring)."""
    if not flow.is_uniform:
        raise ValueError(f"predictive_intercept_pairs needs a uniform flow; {flow.name} "
                         "depends on X (use predictive_intercept_matrix)")
    R = np.atleast_2d(np.asarray(R, dtype=float))
    p, d = R.shape
    V = np.broadcast_to(np.asarray(V, dtype=float), (p, d))
    u = np.broadcast_to(np.asarray(max_speeds, dtype=float), (p,))
    if p == 0:
        return PredictiveIntercepts(np.zeros(0), np.zeros((0, d)), np.zeros((0, d)), "empty")
    if flow.is_steady:
        w0 = flow.velocity(np.zeros((1, d)), t)[0]
        T = closed_form_time(R, u, w0 - V)
        disp = np.where(np.isfinite(T)[:, None], T[:, None] * w0, 0.0)
        method = "closed form (steady uniform flow)"
    else:
        T, disp = _time_varying(R, V, u, flow, t, horizon, table_step, xtol, max_iterations)
        method = "table (time-varying uniform flow)"
    Tf = np.where(np.isfinite(T), T, 0.0)[:, None]
    point = R + V * Tf
    with np.errstate(divide="ignore", invalid="ignore"):
        U = np.where((Tf > 0.0) & np.isfinite(T)[:, None], (point - disp) / np.where(
            Tf > 0.0, Tf, 1.0), 0.0)
    return PredictiveIntercepts(T, U, point, method)


def _time_varying(R, V, u, flow, t, horizon, step, xtol, max_iterations):  # type: ignore[no-untyped-def]
    """(P) on the flow's integral table; returns T (p,) and W(T) (p, d).

    The bracket's upper end r / (u_bar - w_bar - |v|) can be far beyond the root (166 s for
    the chapter 2 target and u_bar - w_bar - |v| = 0.06 m/s), so the table first covers
    1.5 times the constant-wind guess (+1 s); pairs whose root it provably does not hold
    (g < 0 at its end, or no sign change in the non-monotone scan) are solved again on the
    table of the full bracket / ``horizon``. Beyond the table's end the kernel holds W at its
    end value, which keeps g's sign right there (g(T) >= g(end) >= 0), so bisection is safe.
    """
    p, d = R.shape
    w_bar = float(flow.speed_bound())
    vn = np.linalg.norm(V, axis=-1)
    r = np.linalg.norm(R, axis=-1)
    monotone = u > w_bar + vn
    need = np.where(monotone, r / np.where(monotone, u - w_bar - vn, 1.0), horizon)
    guess = closed_form_time(R, u, flow.velocity(np.zeros((1, d)), t)[0] - V)
    guess = np.minimum(np.where(np.isfinite(guess), guess, need), need)
    full = float(need.max()) * (1 + 1e-9) + step
    first = min(full, 1.5 * float(guess.max()) + 1.0)
    T = np.full(p, np.inf)
    disp = np.zeros((p, d))
    todo = np.arange(p)
    for span in (first, full):
        table = flow_integral_table(flow, t, span, step=step)
        last = span == full
        left = []
        groups, inverse = np.unique(V[todo], axis=0, return_inverse=True)
        for gi, v in enumerate(groups):
            rows = todo[inverse.ravel() == gi]
            shifted = _shifted_table(table, v)
            mono = rows[monotone[rows]]
            if len(mono) and not last:
                H = shifted.horizon
                g_end = u[mono] * H - np.linalg.norm(R[mono] - shifted.W[-1], axis=-1)
                left.extend(mono[g_end < 0.0].tolist())
                mono = mono[g_end >= 0.0]
            if len(mono):
                T0 = closed_form_time(R[mono], u[mono], shifted.w[0])
                Tm, *_ = newton_on_table(
                    np.ascontiguousarray(R[mono]), np.ascontiguousarray(u[mono]),
                    hermite_coefficients(shifted.W, shifted.w, step), step,
                    w_bar + float(np.linalg.norm(v)), np.where(np.isfinite(T0), T0, 0.0),
                    xtol, max_iterations)
                T[mono] = Tm
            for q in rows[~monotone[rows]]:
                T[q] = _first_root_on_table(R[q], float(u[q]), shifted, horizon, xtol)
                if not np.isfinite(T[q]) and not last:
                    left.append(int(q))
        done = np.setdiff1d(todo, left)
        done = done[np.isfinite(T[done])]
        disp[done] = table.displacement(T[done])     # T inside this table (see above)
        todo = np.array(sorted(left), dtype=np.intp)
        if not len(todo):
            break
    return T, disp


def predictive_intercept_matrix(
    pursuers: ArrayLike, max_speeds: ArrayLike, targets: ArrayLike, velocities: ArrayLike,
    flow: FlowField, t: float, *, horizon: float = HORIZON,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(P) for every pursuer i (n, d) and target j (m, d) with velocity (m, d).

    Returns T (n, m) [s], the Zermelo controls (n, m, d) and the absolute predicted
    intercept points (n, m, d) [m]. A space-dependent flow is frozen at each pursuer's
    position (module docstring), as :func:`~.relay_pursuit.time_to_intercept_matrix` does.
    """
    P = np.atleast_2d(np.asarray(pursuers, dtype=float))
    E = np.asarray(targets, dtype=float).reshape(-1, P.shape[1])
    Vt = np.asarray(velocities, dtype=float).reshape(E.shape)
    u = np.broadcast_to(np.asarray(max_speeds, dtype=float), (len(P),))
    n, m, d = len(P), len(E), P.shape[1]
    if n == 0 or m == 0:
        return np.zeros((n, m)), np.zeros((n, m, d)), np.zeros((n, m, d))
    R = (E[None, :, :] - P[:, None, :]).reshape(-1, d)
    V = np.broadcast_to(Vt[None, :, :], (n, m, d)).reshape(-1, d)
    uu = np.repeat(u, m)
    if flow.is_uniform:
        res = predictive_intercept_pairs(R, V, uu, flow, t, horizon=horizon)
        T, U, X = res.time, res.control, res.point
    else:
        T, U, X = np.empty(n * m), np.empty((n * m, d)), np.empty((n * m, d))
        for i in range(n):
            s = slice(i * m, (i + 1) * m)
            res = predictive_intercept_pairs(R[s], V[s], uu[s], FrozenPointFlow(flow, P[i]),
                                             t, horizon=horizon)
            T[s], U[s], X[s] = res.time, res.control, res.point
    X = X.reshape(n, m, d) + P[:, None, :]
    return T.reshape(n, m), U.reshape(n, m, d), X


def predictive_time_to_intercept(
    pursuer: ArrayLike, target: ArrayLike, target_velocity: ArrayLike, max_speed: float,
    flow: FlowField, t: float, *, horizon: float = HORIZON,
) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """(P) for one pair: ``(T [s], Zermelo control (d,), absolute intercept point (d,))``."""
    T, U, X = predictive_intercept_matrix(np.atleast_2d(pursuer), [max_speed],
                                          np.atleast_2d(target), np.atleast_2d(target_velocity),
                                          flow, t, horizon=horizon)
    return float(T[0, 0]), U[0, 0], X[0, 0]


def predictive_time_to_intercept_brute_force(
    pursuer: ArrayLike, target: ArrayLike, target_velocity: ArrayLike, max_speed: float,
    flow: FlowField, t: float, *, horizon: float, samples: int = 200_001,
) -> float:
    """Independent reference for tests: no table, no closed form, no root finder.

    Samples w(X_P, t + s) (the flow at the pursuer, as the module freezes it) on a dense
    grid of [0, horizon], integrates it with the cumulative trapezoid rule, and returns the
    first sign change of g(T) = u_bar T - |Y + v T - X_P - W(T)|, refined linearly.
    """
    P = np.asarray(pursuer, dtype=float)
    R = np.asarray(target, dtype=float) - P
    v = np.asarray(target_velocity, dtype=float)
    Ts = np.linspace(0.0, horizon, samples)
    if flow.is_steady:
        w = np.broadcast_to(flow.velocity(P[None, :], t)[0], (samples, len(P)))
    elif flow.time_vectorized:
        w = flow.velocity(np.broadcast_to(P, (samples, len(P))), t + Ts)  # type: ignore[arg-type]
    else:
        w = np.array([flow.velocity(P[None, :], t + s)[0] for s in Ts])
    W = np.concatenate([np.zeros((1, len(P))),
                        np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(Ts)[:, None], axis=0)])
    return first_root_on_samples(
        Ts, max_speed * Ts - np.linalg.norm(R + Ts[:, None] * v - W, axis=-1))
