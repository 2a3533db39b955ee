"""Shipped differential games of chapters 7-8 and their scenarios (initial data, settings).

* :class:`LinearQuadraticGame` -- linear dynamics, quadratic cost; its GT-DDP solution is
  the game Riccati equation (used as the analytic reference in the tests).
* :class:`InvertedPendulumGame` -- sections 7.4.1, 7.4.2 and eq. (208).
* :class:`ScalarGame` -- eq. (207).
* :class:`CartPoleGame` -- eqs. (212)-(215).
* :class:`~pe_ros.core.gtddp.flow_pursuit_game.PursuitEvasionFlowGame` -- section 7.4.3
  in the paper's flow (defined with the game in any flow, imported here for its scenario).

``*_scenario`` functions return a :class:`GameScenario` with the paper's data.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from pe_ros.core.gtddp.differential_game import CostDerivatives, DifferentialGame, FloatArray
from pe_ros.core.gtddp.flow_pursuit_game import PursuitEvasionFlowGame
from pe_ros.core.gtddp.gtddp import GTDDPResult, GTDDPSettings, solve_gtddp
from pe_ros.core.gtddp.gtddp_kernels import njit


def _batch(*arrays: FloatArray) -> tuple[int, ...]:
    return np.broadcast_shapes(*(a.shape[:-1] for a in arrays))


class QuadraticControlCostGame(DifferentialGame):
    """Games with ``L = u^T R_u u - v^T R_v v`` and ``phi = (x - x_f)^T Q_f (x - x_f)``.

    This is the cost of sections 7.4.1-7.4.2 and eqs. (207), (209), (215). Analytic
    derivatives; the subclass supplies the dynamics.
    """

    def __init__(self, Q_f: ArrayLike, R_u: ArrayLike, R_v: ArrayLike, x_target: ArrayLike):
        self.Q_f = np.atleast_2d(np.asarray(Q_f, dtype=float))
        self.R_u = np.atleast_2d(np.asarray(R_u, dtype=float))
        self.R_v = np.atleast_2d(np.asarray(R_v, dtype=float))
        self.x_target = np.asarray(x_target, dtype=float).reshape(-1)

    def running_cost(self, x: Any, u: Any, v: Any, t: Any) -> FloatArray:
        u, v = np.asarray(u), np.asarray(v)
        return np.einsum("...i,ij,...j->...", u, self.R_u, u) - np.einsum(
            "...i,ij,...j->...", v, self.R_v, v
        )

    def terminal_cost(self, x: Any, t: Any) -> FloatArray:
        e = np.asarray(x) - self.x_target
        return np.einsum("...i,ij,...j->...", e, self.Q_f, e)

    def running_cost_derivatives(self, x: Any, u: Any, v: Any, t: Any) -> CostDerivatives:
        x, u, v = (np.asarray(a, dtype=float) for a in (x, u, v))
        b = _batch(x, u, v)
        n, m, q = self.n_x, self.n_u, self.n_v
        z = np.zeros
        return CostDerivatives(
            L=np.broadcast_to(self.running_cost(x, u, v, t), b),
            L_x=z(b + (n,)), L_u=np.broadcast_to(2 * u @ self.R_u.T, b + (m,)),
            L_v=np.broadcast_to(-2 * v @ self.R_v.T, b + (q,)), L_xx=z(b + (n, n)),
            L_uu=np.broadcast_to(2 * self.R_u, b + (m, m)),
            L_vv=np.broadcast_to(-2 * self.R_v, b + (q, q)),
            L_ux=z(b + (m, n)), L_vx=z(b + (q, n)), L_uv=z(b + (m, q)),
        )  # fmt: skip

    def terminal_cost_derivatives(self, x: Any, t: Any) -> tuple[FloatArray, FloatArray]:
        e = np.asarray(x, dtype=float) - self.x_target
        H = self.Q_f + self.Q_f.T
        return e @ H.T, np.broadcast_to(H, e.shape[:-1] + H.shape)


class LinearQuadraticGame(DifferentialGame):
    """``dx = (A x + B u + C v) dt + G dw``, ``L = (x'Qx + u'R_u u - v'R_v v)/2``,
    ``phi = x'Q_f x / 2``. The value is ``x'P(t)x/2`` with the game Riccati equation
    ``-dP/dt = A'P + PA + Q - P (B R_u^-1 B' - C R_v^-1 C') P``, ``P(t_f) = Q_f``.
    """

    def __init__(
        self, A: ArrayLike, B: ArrayLike, C: ArrayLike, Q: ArrayLike, R_u: ArrayLike,
        R_v: ArrayLike, Q_f: ArrayLike, *, G: ArrayLike | None = None,
    ) -> None:  # fmt: skip
        self.A, self.B, self.C = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (A, B, C))
        self.Q, self.R_u, self.R_v, self.Q_f = (
            np.atleast_2d(np.asarray(a, dtype=float)) for a in (Q, R_u, R_v, Q_f)
        )
        self.n_x, self.n_u = self.B.shape
        self.n_v = self.C.shape[1]
        self.G = None if G is None else np.atleast_2d(np.asarray(G, dtype=float))
        self.n_w = 0 if self.G is None else self.G.shape[1]

    def dynamics(self, x: Any, u: Any, v: Any, t: Any) -> FloatArray:
        return np.asarray(x) @ self.A.T + np.asarray(u) @ self.B.T + np.asarray(v) @ self.C.T

    def dynamics_jacobians(
        self, x: Any, u: Any, v: Any, t: Any
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        b = _batch(*(np.asarray(a) for a in (x, u, v)))
        A, B, C = (np.broadcast_to(M, b + M.shape) for M in (self.A, self.B, self.C))
        return A, B, C

    def diffusion(self, x: Any, t: Any) -> FloatArray:
        x = np.asarray(x, dtype=float)
        G = np.zeros((self.n_x, 0)) if self.G is None else self.G
        return np.broadcast_to(G, x.shape[:-1] + G.shape)

    def diffusion_jacobian(self, x: Any, t: Any) -> FloatArray:
        x = np.asarray(x, dtype=float)
        return np.zeros(x.shape[:-1] + (self.n_x, self.n_w, self.n_x))

    def running_cost(self, x: Any, u: Any, v: Any, t: Any) -> FloatArray:
        x, u, v = np.asarray(x), np.asarray(u), np.asarray(v)
        q = "...i,ij,...j->..."
        return 0.5 * (
            np.einsum(q, x, self.Q, x)
            + np.einsum(q, u, self.R_u, u)
            - np.einsum(q, v, self.R_v, v)
        )

    def terminal_cost(self, x: Any, t: Any) -> FloatArray:
        x = np.asarray(x)
        return 0.5 * np.einsum("...i,ij,...j->...", x, self.Q_f, x)

    def running_cost_derivatives(self, x: Any, u: Any, v: Any, t: Any) -> CostDerivatives:
        x, u, v = (np.asarray(a, dtype=float) for a in (x, u, v))
        b = _batch(x, u, v)
        n, m, q = self.n_x, self.n_u, self.n_v

        def bc(a: FloatArray, shape: tuple[int, ...]) -> FloatArray:
            return np.broadcast_to(a, b + shape)

        return CostDerivatives(
            L=bc(self.running_cost(x, u, v, t), ()), L_x=bc(x @ self.Q, (n,)),
            L_u=bc(u @ self.R_u, (m,)), L_v=bc(-v @ self.R_v, (q,)), L_xx=bc(self.Q, (n, n)),
            L_uu=bc(self.R_u, (m, m)), L_vv=bc(-self.R_v, (q, q)), L_ux=np.zeros(b + (m, n)),
            L_vx=np.zeros(b + (q, n)), L_uv=np.zeros(b + (m, q)),
        )  # fmt: skip

    def terminal_cost_derivatives(self, x: Any, t: Any) -> tuple[FloatArray, FloatArray]:
        x = np.asarray(x, dtype=float)
        return x @ self.Q_f, np.broadcast_to(self.Q_f, x.shape[:-1] + self.Q_f.shape)

    def jit_dynamics(self) -> tuple[Any, FloatArray]:
        p = np.concatenate([[self.n_x, self.n_u, self.n_v], self.A.ravel(), self.B.ravel(),
                            self.C.ravel()])  # fmt: skip
        return _linear_f, p


@njit(cache=True)
def _linear_f(x, u, v, t, p, out):  # pragma: no cover - compiled
    n, m, q = int(p[0]), int(p[1]), int(p[2])
    a0, b0 = 3, 3 + n * n
    c0 = b0 + n * m
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += p[a0 + i * n + j] * x[j]
        for j in range(m):
            s += p[b0 + i * m + j] * u[j]
        for j in range(q):
            s += p[c0 + i * q + j] * v[j]
        out[i] = s


class InvertedPendulumGame(QuadraticControlCostGame):
    """``I theta'' + b theta' - m g l sin(theta) = u + s v`` (section 7.4.1: ``s = -1``;
    eq. (208): ``s = +1``), ``x = [theta, theta']``, ``I = m l^2``, with optional noise
    ``G(x) = [0, sigma / I + alpha theta]^T`` (``sigma``: control-channel noise of 7.4.2,
    ``alpha``: state-dependent noise of eq. 208).
    """

    n_x, n_u, n_v = 2, 1, 1

    def __init__(
        self, *, mass: float = 1.0, length: float = 0.5, damping: float = 0.1,
        gravity: float = 9.81, Q_f: ArrayLike = ((100.0, 0.0), (0.0, 5.0)),
        R_u: float = 0.1, R_v: float = 0.2, disturbance_sign: float = -1.0,
        sigma: float = 0.0, alpha: float = 0.0, with_disturbance: bool = True,
    ) -> None:  # fmt: skip
        super().__init__(Q_f, R_u, R_v, (0.0, 0.0))
        self.mass, self.length, self.damping, self.gravity = mass, length, damping, gravity
        self.inertia = mass * length**2
        self.disturbance_sign = disturbance_sign if with_disturbance else 0.0
        if not with_disturbance:
            self.n_v = 0
            self.R_v = np.zeros((0, 0))
        self.sigma, self.alpha = sigma, alpha
        self.n_w = 1 if (sigma or alpha) else 0

    def _split(self, x: Any, u: Any, v: Any) -> tuple[Any, Any, Any, Any]:
        x, u = np.asarray(x), np.asarray(u)
        v = np.asarray(v)
        vv = v[..., 0] if self.n_v else 0.0
        return x[..., 0], x[..., 1], u[..., 0], vv

    def dynamics(self, x: Any, u: Any, v: Any, t: Any) -> FloatArray:
        th, om, uu, vv = self._split(x, u, v)
        acc = (
            self.mass * self.gravity * self.length * np.sin(th) - self.damping * om
            + uu + self.disturbance_sign * vv
        ) / self.inertia  # fmt: skip
        return np.stack(np.broadcast_arrays(om, acc), axis=-1)

    def dynamics_jacobians(
        self, x: Any, u: Any, v: Any, t: Any
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        th, om, uu, vv = self._split(x, u, v)
        b = np.broadcast(th, uu, vv).shape
        Fx = np.zeros(b + (2, 2))
        Fx[..., 0, 1] = 1.0
        Fx[..., 1, 0] = self.mass * self.gravity * self.length * np.cos(th) / self.inertia
        Fx[..., 1, 1] = -self.damping / self.inertia
        Fu = np.zeros(b + (2, 1))
        Fu[..., 1, 0] = 1.0 / self.inertia
        Fv = np.zeros(b + (2, self.n_v))
        if self.n_v:
            Fv[..., 1, 0] = self.disturbance_sign / self.inertia
        return Fx, Fu, Fv

    def diffusion(self, x: Any, t: Any) -> FloatArray:
        x = np.asarray(x)
        G = np.zeros(x.shape[:-1] + (2, self.n_w), dtype=x.dtype)
        if self.n_w:
            G[..., 1, 0] = self.sigma / self.inertia + self.alpha * x[..., 0]
        return G

    def diffusion_jacobian(self, x: Any, t: Any) -> FloatArray:
        x = np.asarray(x, dtype=float)
        Gx = np.zeros(x.shape[:-1] + (2, self.n_w, 2))
        if self.n_w:
            Gx[..., 1, 0, 0] = self.alpha
        return Gx

    def jit_dynamics(self) -> tuple[Any, FloatArray]:
        p = np.array([self.mass * self.gravity * self.length, self.damping, self.inertia,
                      self.disturbance_sign, float(self.n_v)])  # fmt: skip
        return _pendulum_f, p


@njit(cache=True)
def _pendulum_f(x, u, v, t, p, out):  # pragma: no cover - compiled
    vv = v[0] if p[4] > 0 else 0.0
    out[0] = x[1]
    out[1] = (p[0] * np.sin(x[0]) - p[1] * x[1] + u[0] + p[3] * vv) / p[2]


class ScalarGame(QuadraticControlCostGame):
    """Eq. (207): ``dx = (a x^2 + u + v) dt + b x^2 dw``, ``phi = (x - x_f)^2``."""

    n_x, n_u, n_v = 1, 1, 1

    def __init__(
        self, *, a: float = 0.005, b: float = 0.0, R_u: float = 1e-3, R_v: float = 1e-2,
        x_target: float = 2.0,
    ) -> None:  # fmt: skip
        super().__init__(1.0, R_u, R_v, (x_target,))
        self.a, self.b = a, b
        self.n_w = 1 if b else 0

    def dynamics(self, x: Any, u: Any, v: Any, t: Any) -> FloatArray:
        return self.a * np.asarray(x) ** 2 + np.asarray(u) + np.asarray(v)

    def dynamics_jacobians(
        self, x: Any, u: Any, v: Any, t: Any
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        x = np.asarray(x, dtype=float)
        b = _batch(x, np.asarray(u), np.asarray(v))
        one = np.ones(b + (1, 1))
        return np.broadcast_to(2 * self.a * x[..., None], b + (1, 1)), one, one

    def diffusion(self, x: Any, t: Any) -> FloatArray:
        x = np.asarray(x)
        return (self.b * x**2)[..., None][..., : self.n_w]

    def diffusion_jacobian(self, x: Any, t: Any) -> FloatArray:
        x = np.asarray(x, dtype=float)
        return (2 * self.b * x)[..., None, None][..., : self.n_w, :]

    def jit_dynamics(self) -> tuple[Any, FloatArray]:
        return _scalar_f, np.array([self.a])


@njit(cache=True)
def _scalar_f(x, u, v, t, p, out):  # pragma: no cover - compiled
    out[0] = p[0] * x[0] * x[0] + u[0] + v[0]


_CARTPOLE_Q_F = ((0.0, 0, 0, 0), (0, 500.0, 0, 0), (0, 0, 5000.0, 0), (0, 0, 0, 50.0))


class CartPoleGame(QuadraticControlCostGame):
    """Eqs. (212)-(215): ``dx = f(x) dt + G(x)(u + v) dt + noise G(x) dw``,
    ``x = [x, x', theta, theta']``. Derivatives of the dynamics by complex step.
    """

    n_x, n_u, n_v = 4, 1, 1

    def __init__(
        self, *, cart_mass: float = 10.0, pole_mass: float = 1.0, length: float = 0.5,
        gravity: float = 9.8, Q_f: ArrayLike = _CARTPOLE_Q_F,
        R_u: float = 0.01, R_v: float = 0.1, noise: float = 1.0,
    ) -> None:  # fmt: skip
        super().__init__(Q_f, R_u, R_v, np.zeros(4))
        self.M, self.m, self.l, self.g = cart_mass, pole_mass, length, gravity
        self.noise = noise
        self.n_w = 1 if noise else 0

    def _input_gain(self, x: Any) -> Any:
        th = x[..., 2]
        den = self.M + self.m * np.sin(th) ** 2
        return np.stack([0 * th, 1.0 / den, 0 * th, np.cos(th) / (self.l * den)], axis=-1)

    def dynamics(self, x: Any, u: Any, v: Any, t: Any) -> FloatArray:
        x = np.asarray(x)
        th, om = x[..., 2], x[..., 3]
        s, c = np.sin(th), np.cos(th)
        den = self.M + self.m * s**2
        f = np.stack([
            x[..., 1],
            self.m * s * (-self.l * om**2 + self.g * c) / den,
            om,
            (-self.m * self.l * om**2 * c * s + (self.M + self.m) * self.g * s) / (self.l * den),
        ], axis=-1)  # fmt: skip
        w = (np.asarray(u)[..., 0] + np.asarray(v)[..., 0])[..., None]
        return f + self._input_gain(x) * w

    def diffusion(self, x: Any, t: Any) -> FloatArray:
        return (self.noise * self._input_gain(np.asarray(x)))[..., None][..., : self.n_w]

    def jit_dynamics(self) -> tuple[Any, FloatArray]:
        return _cartpole_f, np.array([self.M, self.m, self.l, self.g])


@njit(cache=True)
def _cartpole_f(x, u, v, t, p, out):  # pragma: no cover - compiled
    M, m, ell, g = p[0], p[1], p[2], p[3]
    s, c = np.sin(x[2]), np.cos(x[2])
    den = M + m * s * s
    w = u[0] + v[0]
    out[0] = x[1]
    out[1] = m * s * (-ell * x[3] ** 2 + g * c) / den + w / den
    out[2] = x[3]
    out[3] = (-m * ell * x[3] ** 2 * c * s + (M + m) * g * s) / (ell * den) + c * w / (ell * den)


# ---------------------------------------------------------------------------- scenarios
@dataclass(frozen=True)
class GameScenario:
    """A game with its initial state, horizon, initial controls and solver settings."""

    game: DifferentialGame
    x0: tuple[float, ...]
    t_f: float
    u_init: tuple[float, ...]
    v_init: tuple[float, ...]
    settings: GTDDPSettings = field(default_factory=GTDDPSettings)
    t0: float = 0.0

    def solve(self, **settings_overrides: Any) -> GTDDPResult:
        """Solve with :func:`solve_gtddp`, optionally overriding settings fields."""
        return solve_gtddp(
            self.game, self.x0, self.t0, self.t_f, u_init=self.u_init, v_init=self.v_init,
            settings=replace(self.settings, **settings_overrides),
        )  # fmt: skip


def pendulum_scenario(*, R_v: float = 0.2, sigma: float = 0.0, **settings: Any) -> GameScenario:
    """Section 7.4.1 (``sigma = 0``) and 7.4.2 (``sigma = 4``, ``R_v`` in 10, 0.2, 0.13)."""
    game = InvertedPendulumGame(R_u=0.1, R_v=R_v, sigma=sigma)
    s = GTDDPSettings(**{"gamma": 0.8, "max_iterations": 30, **settings})
    return GameScenario(game, (np.pi, 0.0), 0.5, (0.0,), (0.0,), s)


def sgtddp_pendulum_scenario(
    *, R_v: float = 0.2, alpha: float = 1.0, **settings: Any
) -> GameScenario:
    """Eq. (208)-(210): ``u + v`` in the torque, noise ``alpha theta dw``, ``t_f = 1``."""
    game = InvertedPendulumGame(R_u=0.1, R_v=R_v, alpha=alpha, disturbance_sign=1.0)
    s = GTDDPSettings(**{"gamma": 0.8, "max_iterations": 30, **settings})
    return GameScenario(game, (np.pi, 0.0), 1.0, (0.0,), (0.0,), s)


def scalar_scenario(*, b: float = 0.0, t_f: float = 1.0, **settings: Any) -> GameScenario:
    """Eq. (207) from ``x0 = 0`` to ``x_f = 2``; ``t_f`` and ``gamma`` are not in the text."""
    s = GTDDPSettings(**{"gamma": 0.8, "max_iterations": 30, **settings})
    return GameScenario(ScalarGame(b=b), (0.0,), t_f, (0.0,), (0.0,), s)


def cartpole_scenario(**settings: Any) -> GameScenario:
    """Eqs. (212)-(215): ``x0 = [0, 0, pi, 0]``, ``t_f = 3``, ``gamma = 0.3``."""
    s = GTDDPSettings(**{"gamma": 0.3, "max_iterations": 100, **settings})
    return GameScenario(CartPoleGame(), (0.0, 0.0, np.pi, 0.0), 3.0, (0.0,), (0.0,), s)


PAPER_FLOW = (0.1, -0.2, -0.1, 0.4)


def pursuit_evasion_scenario(*, with_flow: bool = False, **settings: Any) -> GameScenario:
    """Section 7.4.3: ``x0 = [0, 0, 1, 1]``, ``t_f = 2``, ``gamma = 1``; initial headings 0
    without flow and 0.7 with the flow of the paper."""
    game = PursuitEvasionFlowGame(flow_coefficients=PAPER_FLOW if with_flow else (0, 0, 0, 0))
    s = GTDDPSettings(**{"gamma": 1.0, "max_iterations": 30, **settings})
    guess = (0.7,) if with_flow else (0.0,)
    return GameScenario(game, (0.0, 0.0, 1.0, 1.0), 2.0, guess, guess, s)
