"""Value of the linear-flow game (time to capture), optimal feedback, simulation, live check.

Independent of the characteristics of eqs. (72)-(79): with both players on their optimal
headings (eq. 70) the optimal Hamiltonian (71) is ``1 - (v_P - v_E)|V_x| + V_x . A x``, the
Hamiltonian of the single-player minimum-time problem ``dx/dt = A x + (v_P - v_E) w``,
``|w| <= 1``, to reach the ball ``|x| <= l``. Its reachable set is convex, so capture at time
``t`` from ``x`` is possible iff (support functions, unit ``eta``)

    g(x, t) = max_eta [ eta . e^{A t} x - h_t(eta) ] <= l,
    h_t(eta) = (v_P - v_E) int_0^t |e^{A^T q} eta| dq,

and the value is ``V(x) = min {t : g(x, t) <= l}``. By the envelope theorem
``V_x`` is parallel to ``e^{A^T V} eta*`` (``eta*`` the maximiser): the feedback of eq. (70).
Nothing here needs ``A`` to be invertible, so the live check also handles uniform flows.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import cumulative_simpson

from pe_ros.core.linear_game.linear_flow_game import LinearGameProblem

Strategy = Callable[[NDArray[np.float64]], NDArray[np.float64]]
"""Heading rule: relative position ``x_E - x_P`` (shape (2,)) -> unit heading (shape (2,))."""


@dataclass(frozen=True)
class ValueResult:
    """Value at one relative position: ``time`` [s] (``inf`` beyond the horizon), the value
    gradient ``grad`` [s/m] (``nan`` outside the capture zone), the common optimal heading
    ``heading`` of eq. (70) (in the escape zone: ascent of the capture margin) and ``margin``
    [m] = ``min_t g(x, t) - l`` over the horizon (``<= 0`` iff capturable)."""

    time: float
    grad: NDArray[np.float64]
    heading: NDArray[np.float64]
    margin: float

    @property
    def capturable(self) -> bool:
        return math.isfinite(self.time)


def expm_2x2(A: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    """``e^{A t}`` for a 2x2 ``A`` and times ``t`` (shape (n,)) -> (n, 2, 2), in closed form.

    With ``a = tr(A)/2``, ``N = A - a I`` and ``d^2 = -det N``: ``e^{A t} = e^{a t} [C I + S N]``
    where ``C = cosh(d t)``, ``S = sinh(d t)/d`` (``cos``/``sin`` when ``d^2 < 0``).
    """
    a = 0.5 * np.trace(A)
    N = A - a * np.eye(2)
    d2 = -np.linalg.det(N)
    d = math.sqrt(abs(d2))
    if d * max(float(np.max(np.abs(t))), 1e-300) < 1e-8:
        C, S = np.ones_like(t), t + d2 * t ** 3 / 6.0
    elif d2 > 0:
        C, S = np.cosh(d * t), np.sinh(d * t) / d
    else:
        C, S = np.cos(d * t), np.sin(d * t) / d
    ea = np.exp(a * t)
    return ea[:, None, None] * (C[:, None, None] * np.eye(2) + S[:, None, None] * N)


def _parabolic_max(G: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """Row-wise max over a periodic angle grid, refined by a parabola through 3 samples."""
    i = G.argmax(axis=1)
    r = np.arange(G.shape[0])
    n = G.shape[1]
    a, b, c = G[r, (i - 1) % n], G[r, i], G[r, (i + 1) % n]
    den = a - 2 * b + c
    off = np.where(den < 0, 0.5 * (a - c) / np.where(den < 0, den, -1.0), 0.0)
    return b - 0.25 * (a - c) * off, i + off


class MinTimeValue:
    """Tables of ``e^{A t}`` and ``h_t(eta)`` on ``[0, horizon]``; queries are cheap.

    ``A`` [1/s] any 2x2 matrix, ``k = v_P - v_E > 0`` [m/s], ``l`` capture radius [m].
    """

    def __init__(self, A: ArrayLike, k: float, l: float,  # noqa: E741 - paper's symbol
                 *, horizon: float = 20.0, n_time: int = 1001, n_angle: int = 256) -> None:
        A = np.asarray(A, dtype=float)
        if k <= 0.0 or l <= 0.0:
            raise ValueError("need v_P - v_E > 0 and l > 0")
        self.A, self.k, self.l = A, float(k), float(l)
        self.t = np.linspace(0.0, horizon, n_time)
        ang = np.linspace(0.0, 2 * math.pi, n_angle, endpoint=False)
        self.eta = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        self.dang = ang[1]
        fine = np.linspace(0.0, horizon, 2 * (n_time - 1) + 1)
        eAf = expm_2x2(A, fine)
        growth = np.abs(eAf).max(axis=(1, 2))
        if np.any(growth > 1e100):
            raise ValueError("horizon too long for this A: e^{A t} overflows; shorten it")
        speed = np.linalg.norm(np.einsum("tba,nb->tna", eAf, self.eta), axis=-1)
        h = k * cumulative_simpson(speed, x=fine, axis=0, initial=0.0)
        self.eAt = eAf[::2]
        self.h = h[::2]
        self._fine_t, self._fine_eAt = fine, eAf

    @classmethod
    def from_problem(cls, problem: LinearGameProblem, **kwargs) -> MinTimeValue:
        return cls(problem.A, problem.k, problem.l, **kwargs)

    def separation(self, x: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``g(x, t)`` on the time grid and the maximising angle index (fractional)."""
        q = self.eAt @ np.asarray(x, dtype=float)
        return _parabolic_max(q @ self.eta.T - self.h)

    def _eta(self, idx: float) -> NDArray[np.float64]:
        a = idx * self.dang
        return np.array([math.cos(a), math.sin(a)])

    def _support_gap(self, angle: float, x: NDArray[np.float64], time: float) -> float:
        """``eta . e^{A t} x - h_t(eta)`` for one angle, by Simpson on the fine table."""
        from scipy.integrate import simpson

        eta = np.array([math.cos(angle), math.sin(angle)])
        n = int(np.searchsorted(self._fine_t, time))
        ts = np.append(self._fine_t[:n], time)
        E = np.concatenate([self._fine_eAt[:n], expm_2x2(self.A, np.array([time]))])
        speed = np.linalg.norm(np.einsum("tba,b->ta", E, eta), axis=-1)
        h = self.k * simpson(speed, x=ts) if ts.size > 1 else 0.0
        return float(eta @ E[-1] @ x - h)

    def _refine_eta(self, x: NDArray[np.float64], time: float, idx: float) -> NDArray:
        """Maximiser ``eta*`` at ``time`` to full precision: ``e^{A^T t}`` amplifies any
        angle error of the grid into the heading when ``A`` has eigenvalues of both signs."""
        from scipy.optimize import minimize_scalar

        a0 = idx * self.dang
        res = minimize_scalar(lambda a: -self._support_gap(a, x, time),
                              bounds=(a0 - 1.5 * self.dang, a0 + 1.5 * self.dang),
                              method="bounded", options={"xatol": 1e-10})
        return np.array([math.cos(res.x), math.sin(res.x)])

    def evaluate(self, x: ArrayLike) -> ValueResult:
        """Value, gradient and optimal heading at relative position ``x`` (shape (2,))."""
        x = np.asarray(x, dtype=float)
        g, idx = self.separation(x)
        gap = g - self.l
        below = np.nonzero(gap <= 0.0)[0]
        nan2 = np.full(2, np.nan)
        if below.size == 0:
            j = int(gap.argmin())
            d = self.eAt[j].T @ self._eta(idx[j])
            return ValueResult(math.inf, nan2, d / np.linalg.norm(d), float(gap[j]))
        j = int(below[0])
        if j == 0:
            return ValueResult(0.0, nan2, x / max(np.linalg.norm(x), 1e-300), float(gap[0]))
        dt = self.t[1] - self.t[0]
        frac = gap[j - 1] / (gap[j - 1] - gap[j])
        time = self.t[j - 1] + frac * dt
        eta = self._refine_eta(x, time, idx[j - 1] + frac * (idx[j] - idx[j - 1]))
        E = expm_2x2(self.A, np.array([time]))[0]
        d = E.T @ eta
        # implicit differentiation of g(x, V(x)) = l: V_x = -g_x / g_t, with the envelope
        # theorem g_x = e^{A^T V} eta*, g_t = eta* . A e^{A V} x - (v_P - v_E)|e^{A^T V} eta*|
        g_t = eta @ self.A @ E @ x - self.k * np.linalg.norm(d)
        grad = -d / g_t
        return ValueResult(float(time), grad, d / np.linalg.norm(d), float(gap.min()))

    def times(self, points: ArrayLike, *, chunk: int = 256) -> NDArray[np.float64]:
        """Values [s] for points of shape ``(..., 2)`` (``inf`` beyond the horizon)."""
        p = np.asarray(points, dtype=float)
        flat = p.reshape(-1, 2)
        out = np.empty(flat.shape[0])
        dt = self.t[1] - self.t[0]
        for a in range(0, flat.shape[0], chunk):
            q = np.einsum("tab,nb->nta", self.eAt, flat[a:a + chunk])
            G = q @ self.eta.T - self.h[None]
            n, nt, na = G.shape
            g, _ = _parabolic_max(G.reshape(n * nt, na))
            gap = g.reshape(n, nt) - self.l
            hit = gap <= 0.0
            j = np.where(hit.any(axis=1), hit.argmax(axis=1), -1)
            jm = np.maximum(j - 1, 0)
            r = np.arange(n)
            frac = np.where(j > 0, gap[r, jm] / np.where(j > 0, gap[r, jm] - gap[r, j], 1.0), 0)
            out[a:a + chunk] = np.where(j < 0, np.inf, self.t[jm] + frac * dt * (j > 0))
        return out.reshape(p.shape[:-1])


def optimal_strategy(value: MinTimeValue) -> Strategy:
    """Common optimal heading of eq. (70) for either player, from the value gradient.

    Both players query the same state each step, so the last answer is reused."""
    last: list = [None, None]

    def rule(x: NDArray[np.float64]) -> NDArray[np.float64]:
        if last[0] is None or not np.array_equal(last[0], x):
            last[0], last[1] = np.array(x, copy=True), value.evaluate(x).heading
        return last[1]

    return rule


def pure_pursuit(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pursuer heads straight at the evader (a non-optimal comparison strategy)."""
    return x / np.linalg.norm(x)


def random_heading(rng: np.random.Generator) -> Strategy:
    """Uniformly random headings (a non-optimal comparison strategy)."""
    def rule(_x: NDArray[np.float64]) -> NDArray[np.float64]:
        a = rng.uniform(0.0, 2 * math.pi)
        return np.array([math.cos(a), math.sin(a)])

    return rule


@dataclass(frozen=True)
class GameTrajectory:
    """Inertial-frame play (eqs. 33-36): ``t`` (n,) [s], ``x_P``, ``x_E`` (n, 2) [m],
    headings ``phi``, ``psi`` (n,) [rad]. ``status`` 0 = captured (``success``), 1 = horizon
    reached without capture."""

    t: NDArray[np.float64]
    x_P: NDArray[np.float64]
    x_E: NDArray[np.float64]
    phi: NDArray[np.float64]
    psi: NDArray[np.float64]
    captured: bool
    capture_time: float
    status: int
    message: str

    @property
    def success(self) -> bool:
        return self.captured

    @property
    def relative(self) -> NDArray[np.float64]:
        return self.x_E - self.x_P


def simulate_game(problem: LinearGameProblem, pursuer_position: ArrayLike,
                  evader_position: ArrayLike, *, pursuer: Strategy, evader: Strategy,
                  horizon: float = 10.0, dt: float = 0.01) -> GameTrajectory:
    """Integrate eqs. (33)-(36) with ``w = A x + gamma`` (eq. 42) under feedback headings held
    over each step (RK4 for the flow), until ``|x_E - x_P| <= l`` or ``horizon``."""
    xp = np.asarray(pursuer_position, dtype=float).copy()
    xe = np.asarray(evader_position, dtype=float).copy()
    ts, P, E, PH, PS = [0.0], [xp.copy()], [xe.copy()], [], []

    def f(z: NDArray[np.float64], vel: NDArray[np.float64]) -> NDArray[np.float64]:
        return vel + problem.flow(z)

    captured, t_cap = bool(np.linalg.norm(xe - xp) <= problem.l), 0.0
    n = int(math.ceil(horizon / dt))
    for i in range(n if not captured else 0):
        u, v = pursuer(xe - xp), evader(xe - xp)
        PH.append(math.atan2(u[1], u[0]))
        PS.append(math.atan2(v[1], v[0]))
        z, vel = np.stack([xp, xe]), np.stack([problem.v_P * u, problem.v_E * v])
        k1 = f(z, vel)
        k2 = f(z + 0.5 * dt * k1, vel)
        k3 = f(z + 0.5 * dt * k2, vel)
        k4 = f(z + dt * k3, vel)
        z_new = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        r0, r1 = np.linalg.norm(z[1] - z[0]), np.linalg.norm(z_new[1] - z_new[0])
        xp, xe = z_new
        ts.append((i + 1) * dt)
        P.append(xp.copy())
        E.append(xe.copy())
        if r1 <= problem.l:
            # r0, r1: norms of float64 vectors are float64 (a float); the stubs say floating
            captured = True
            t_cap = i * dt + dt * (r0 - problem.l) / (r0 - r1)  # type: ignore[assignment]
            break
    PH.append(PH[-1] if PH else math.nan)
    PS.append(PS[-1] if PS else math.nan)
    status, msg = (0, "captured") if captured else (1, "horizon reached without capture")
    return GameTrajectory(np.array(ts), np.array(P), np.array(E), np.array(PH), np.array(PS),
                          captured, t_cap if captured else math.inf, status, msg)


@dataclass(frozen=True)
class EncounterAssessment:
    """Live answer for one pursuer/evader pair: ``capture`` (in the capture zone within the
    horizon), predicted ``capture_time`` [s] (``inf`` if escape), optimal ``heading`` [rad]
    for both players (eq. 70) and the ``relative_position`` ``x_E - x_P`` [m]."""

    capture: bool
    capture_time: float
    heading: float
    relative_position: NDArray[np.float64]
    flow_jacobian: NDArray[np.float64]
    message: str


def assess_encounter(pursuer_position: ArrayLike, evader_position: ArrayLike,
                     flow_velocity: ArrayLike, flow_jacobian: ArrayLike, *,
                     pursuer_speed: float, evader_speed: float, capture_radius: float,
                     horizon: float = 30.0, n_time: int = 601,
                     n_angle: int = 128) -> EncounterAssessment:
    """Capture zone or escape zone, and time to capture, under the affine flow
    ``w(x) ~ w_mid + J (x - x_mid)`` linearised at the players' midpoint (eq. 42).

    ``flow_velocity`` (the flow at the midpoint) only shifts both players and cancels in the
    relative game; it is accepted to keep the call site explicit. Runs in a few ms.
    """
    xp = np.asarray(pursuer_position, dtype=float)
    xe = np.asarray(evader_position, dtype=float)
    J = np.asarray(flow_jacobian, dtype=float)
    if not (np.all(np.isfinite(J)) and np.all(np.isfinite(flow_velocity))):
        raise ValueError("flow velocity and Jacobian must be finite")
    if evader_speed >= pursuer_speed:
        raise ValueError("need evader_speed < pursuer_speed")
    value = MinTimeValue(J, pursuer_speed - evader_speed, capture_radius, horizon=horizon,
                         n_time=n_time, n_angle=n_angle)
    res = value.evaluate(xe - xp)
    head = math.atan2(res.heading[1], res.heading[0])
    msg = (f"capture in {res.time:.3f} s" if res.capturable
           else f"escape (no capture within {horizon:g} s)")
    return EncounterAssessment(res.capturable, res.time, head, xe - xp, J, msg)
