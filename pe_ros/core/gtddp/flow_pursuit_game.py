"""The two-player pursuit-evasion game of section 7.4.3 in any 2D flow.

Game (section 7.4.3, ``x = [x_P, y_P, x_E, y_E]``, headings ``u`` of the pursuer and ``v``
of the evader)::

    dP/dt = v_P [cos u, sin u] + w(P, t),      dE/dt = v_E [cos v, sin v] + w(E, t)
    min_u max_v  int (L_1 + L_2) dt,           L_1 + L_2 = (P - E) . (dP/dt - dE/dt)

so the cost is ``(|P - E|^2(t_f) - |P - E|^2(t_0)) / 2``. In :class:`FlowFieldPursuitGame`
``w`` is any :class:`FlowField`: the dynamics use ``flow.velocity`` and the derivatives
(eq. 153) use ``flow.jacobian``, analytically except for the flow's second derivatives in
``L_xx``, which are central differences of the Jacobian (zero for the linear flow of
7.4.3). :class:`PursuitEvasionFlowGame` is the same game in the paper's bilinear flow with
a compiled drift for the solver's rollouts (the scenarios of
:func:`pe_ros.core.gtddp.game_problems.pursuit_evasion_scenario`).

Its receding-horizon controller for a live fleet is
:mod:`pe_ros.core.gtddp.receding_horizon`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..flow.expression_flow import ExpressionFlow
from ..flow.flow_field import FlowField
from .differential_game import CostDerivatives, DifferentialGame, FloatArray
from .gtddp_kernels import njit

_HESSIAN_STEP = 1e-4


def _unit(a: Any) -> tuple[Any, Any]:
    return np.cos(a), np.sin(a)


class FlowFieldPursuitGame(DifferentialGame):
    """Section 7.4.3 with the flow ``w(X, t)`` of a :class:`FlowField` (2D).

    ``pursuer_in_flow`` / ``evader_in_flow`` switch the flow off for a vehicle that does
    not feel it (eq. 6). Analytic derivatives; no compiled dynamics (the flow is Python;
    :class:`PursuitEvasionFlowGame` compiles the paper's).
    """

    n_x, n_u, n_v = 4, 1, 1

    def __init__(
        self, flow: FlowField, *, pursuer_speed: float, evader_speed: float,
        pursuer_in_flow: bool = True, evader_in_flow: bool = True,
        flow_hessian: bool | None = None,
    ) -> None:  # fmt: skip
        if flow.dimension != 2:
            raise ValueError("the pursuit-evasion game of section 7.4.3 is planar")
        self.flow = flow
        self.v_P, self.v_E = float(pursuer_speed), float(evader_speed)
        self.in_flow = np.array([float(pursuer_in_flow), float(evader_in_flow)])
        # the Hessian of w is zero for uniform and affine fields; skip its differences there
        self.flow_hessian = not flow.is_affine if flow_hessian is None else flow_hessian

    def _w(self, x: FloatArray, t: Any) -> FloatArray:
        """Flow at P and E, shape ``(..., 2, 2)`` (vehicle, component)."""
        pts = x.reshape(x.shape[:-1] + (2, 2))
        return self._per_time(self.flow.velocity, pts, t) * self.in_flow[:, None]

    def _J(self, x: FloatArray, t: Any) -> FloatArray:
        """Flow Jacobians at P and E, shape ``(..., 2, 2, 2)``."""
        pts = x.reshape(x.shape[:-1] + (2, 2))
        return self._per_time(self.flow.jacobian, pts, t) * self.in_flow[:, None, None]

    def _per_time(self, fn: Any, pts: FloatArray, t: Any) -> FloatArray:
        """``fn(points, t)`` for points ``(..., k, 2)`` and times broadcastable to ``(...)``.

        The contract takes one time per call; steady fields and fields that declare
        ``time_vectorized`` (times broadcastable to the points) are called once.
        """
        t = np.asarray(t, dtype=float)
        if t.ndim == 0 or self.flow.is_steady:
            return np.asarray(fn(pts, float(t.flat[0])))
        tb = np.broadcast_to(t, pts.shape[:-2])
        if self.flow.time_vectorized:
            return np.asarray(fn(pts, tb[..., None]))
        flat = pts.reshape((-1,) + pts.shape[-2:])
        out = [np.asarray(fn(flat[k], float(tk))) for k, tk in enumerate(tb.ravel())]
        return np.stack(out).reshape(pts.shape[:-2] + out[0].shape)

    def dynamics(self, x: Any, u: Any, v: Any, t: Any) -> FloatArray:
        x = np.asarray(x, dtype=float)
        if x.ndim == 1 and np.ndim(t) == 0:       # one state: the solver's rollouts
            w = self.flow.velocity(x.reshape(2, 2), float(t)) * self.in_flow[:, None]
            a, b = float(np.asarray(u).flat[0]), float(np.asarray(v).flat[0])
            return np.array([self.v_P * math.cos(a) + w[0, 0], self.v_P * math.sin(a) + w[0, 1],
                             self.v_E * math.cos(b) + w[1, 0], self.v_E * math.sin(b) + w[1, 1]])
        w = self._w(x, t)
        cu, su = _unit(np.asarray(u, dtype=float)[..., 0])
        cv, sv = _unit(np.asarray(v, dtype=float)[..., 0])
        own = np.stack(np.broadcast_arrays(self.v_P * cu, self.v_P * su,
                                           self.v_E * cv, self.v_E * sv), axis=-1)
        return own + w.reshape(w.shape[:-2] + (4,))

    def dynamics_jacobians(
        self, x: Any, u: Any, v: Any, t: Any
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        x = np.asarray(x, dtype=float)
        J = self._J(x, t)
        Fx = np.zeros(J.shape[:-3] + (4, 4))
        Fx[..., 0:2, 0:2] = J[..., 0, :, :]
        Fx[..., 2:4, 2:4] = J[..., 1, :, :]
        cu, su = _unit(np.asarray(u, dtype=float)[..., 0])
        cv, sv = _unit(np.asarray(v, dtype=float)[..., 0])
        b = Fx.shape[:-2]
        Fu, Fv = np.zeros(b + (4, 1)), np.zeros(b + (4, 1))
        Fu[..., 0, 0], Fu[..., 1, 0] = -self.v_P * su, self.v_P * cu
        Fv[..., 2, 0], Fv[..., 3, 0] = -self.v_E * sv, self.v_E * cv
        return Fx, Fu, Fv

    def running_cost(self, x: Any, u: Any, v: Any, t: Any) -> FloatArray:
        x = np.asarray(x, dtype=float)
        f = self.dynamics(x, u, v, t)
        r, g = x[..., 0:2] - x[..., 2:4], f[..., 0:2] - f[..., 2:4]
        return np.sum(r * g, axis=-1)

    def running_cost_derivatives(self, x: Any, u: Any, v: Any, t: Any) -> CostDerivatives:
        """Eq. (153) for ``L = r . g``, ``r = P - E``, ``g = dP/dt - dE/dt``."""
        x = np.asarray(x, dtype=float)
        u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
        f = self.dynamics(x, u, v, t)
        J = self._J(x, t)
        JP, JE = J[..., 0, :, :], J[..., 1, :, :]
        r, g = x[..., 0:2] - x[..., 2:4], f[..., 0:2] - f[..., 2:4]
        b = r.shape[:-1]
        JPt_r = np.einsum("...ij,...i->...j", JP, r)
        JEt_r = np.einsum("...ij,...i->...j", JE, r)
        L_x = np.concatenate([g + JPt_r, -g - JEt_r], axis=-1)
        JPs, JEs = JP + np.swapaxes(JP, -1, -2), JE + np.swapaxes(JE, -1, -2)
        L_xx = np.zeros(b + (4, 4))
        L_xx[..., 0:2, 0:2] = JPs
        L_xx[..., 2:4, 2:4] = JEs
        # d(L_P)/dE = dg/dE + (d(J_P^T r)/dE) = -J_E - J_P^T; the transpose, -J_P - J_E^T,
        # differs from it by the vorticity difference of the two points (zero only in affine
        # flows, which is why the comparison with the paper's linear field missed it)
        L_xx[..., 0:2, 2:4] = -JE - np.swapaxes(JP, -1, -2)
        L_xx[..., 2:4, 0:2] = np.swapaxes(L_xx[..., 0:2, 2:4], -1, -2)
        if self.flow_hessian:
            L_xx[..., 0:2, 0:2] += self._r_hessian(x, r, t, 0)
            L_xx[..., 2:4, 2:4] -= self._r_hessian(x, r, t, 1)
        cu, su = _unit(u[..., 0])
        cv, sv = _unit(v[..., 0])
        du = self.v_P * np.stack([-su, cu], axis=-1)     # d/du of v_P [cos u, sin u]
        dv = self.v_E * np.stack([-sv, cv], axis=-1)
        L_u = np.sum(r * du, axis=-1)[..., None]
        L_v = -np.sum(r * dv, axis=-1)[..., None]
        L_uu = (-self.v_P * (r[..., 0] * cu + r[..., 1] * su))[..., None, None]
        L_vv = (self.v_E * (r[..., 0] * cv + r[..., 1] * sv))[..., None, None]
        L_ux = np.concatenate([du, -du], axis=-1)[..., None, :]
        L_vx = np.concatenate([-dv, dv], axis=-1)[..., None, :]
        return CostDerivatives(
            L=np.sum(r * g, axis=-1), L_x=L_x, L_u=L_u, L_v=L_v, L_xx=L_xx,
            L_uu=L_uu, L_vv=L_vv, L_ux=L_ux, L_vx=L_vx, L_uv=np.zeros(b + (1, 1)),
        )  # fmt: skip

    def _r_hessian(self, x: FloatArray, r: FloatArray, t: Any, k: int) -> FloatArray:
        """``sum_i r_i d^2 w_i / dX dX`` at vehicle ``k`` by central differences of J."""
        p = x[..., None, 2 * k : 2 * k + 2]           # (..., 1, 2) for _per_time
        out = np.zeros(r.shape[:-1] + (2, 2))
        for j in range(2):
            e = np.zeros(2)
            e[j] = _HESSIAN_STEP
            dJ = (self._per_time(self.flow.jacobian, p + e, t)
                  - self._per_time(self.flow.jacobian, p - e, t))[..., 0, :, :] / (
                      2 * _HESSIAN_STEP)
            out[..., :, j] = np.einsum("...ia,...i->...a", dJ, r) * self.in_flow[k]
        return 0.5 * (out + np.swapaxes(out, -1, -2))

    def terminal_cost(self, x: Any, t: Any) -> FloatArray:
        return np.zeros(np.asarray(x).shape[:-1])

    def terminal_cost_derivatives(self, x: Any, t: Any) -> tuple[FloatArray, FloatArray]:
        x = np.asarray(x, dtype=float)
        return np.zeros_like(x), np.zeros(x.shape + (4,))


class PursuitEvasionFlowGame(FlowFieldPursuitGame):
    """Section 7.4.3 in the flow of the text, ``w_1 = c_1 sin(t) x + c_2 y``,
    ``w_2 = c_3 x + c_4 cos(t) y`` (the paper: ``c = (0.1, -0.2, -0.1, 0.4)``).

    The game is :class:`FlowFieldPursuitGame` with an :class:`ExpressionFlow` of that field;
    this class only adds the compiled drift (:meth:`jit_dynamics`), so that the solver's
    rollouts run in numba instead of calling the flow from Python. The field is linear in
    ``X``, so ``L_xx`` needs no second derivatives of ``w``.
    """

    def __init__(
        self, *, pursuer_speed: float = 1.0, evader_speed: float = 0.8,
        flow_coefficients: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
    ) -> None:  # fmt: skip
        c1, c2, c3, c4 = (float(c) for c in flow_coefficients)
        flow = ExpressionFlow((f"{c1!r}*sin(t)*x + {c2!r}*y", f"{c3!r}*x + {c4!r}*cos(t)*y"))
        super().__init__(flow, pursuer_speed=pursuer_speed, evader_speed=evader_speed,
                         flow_hessian=False)
        self.flow_coefficients = (c1, c2, c3, c4)

    def jit_dynamics(self) -> tuple[Any, FloatArray]:
        return _paper_flow_drift, np.array([self.v_P, self.v_E, *self.flow_coefficients])


@njit(cache=True)
def _paper_flow_drift(x, u, v, t, p, out):  # pragma: no cover - compiled
    st, ct = np.sin(t), np.cos(t)
    out[0] = p[0] * np.cos(u[0]) + p[2] * st * x[0] + p[3] * x[1]
    out[1] = p[0] * np.sin(u[0]) + p[4] * x[0] + p[5] * ct * x[1]
    out[2] = p[1] * np.cos(v[0]) + p[2] * st * x[2] + p[3] * x[3]
    out[3] = p[1] * np.sin(v[0]) + p[4] * x[2] + p[5] * ct * x[3]


def line_of_sight(x: FloatArray) -> float:
    """Heading from P to E: the saddle of 7.4.3 without flow (both players)."""
    return float(np.arctan2(x[3] - x[1], x[2] - x[0]))
