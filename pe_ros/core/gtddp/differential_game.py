"""The differential-game contract used by GT-DDP and SGT-DDP (chapters 7-8).

A two-player zero-sum game on a fixed horizon ``[t0, t_f]`` (eqs. 141-142, 174-175)::

    min_u max_v  E[ phi(x(t_f), t_f) + int L(x, u, v, t) dt ]
    dx = F(x, u, v, t) dt + G(x, t) dw,        x(t0) = x0

``u`` (``n_u`` entries) minimises, ``v`` (``n_v`` entries) maximises, ``w`` is an ``n_w``
dimensional standard Wiener process (``n_w = 0`` for the deterministic game of chapter 7).

Contract for subclasses of :class:`DifferentialGame`
----------------------------------------------------
* ``n_x``, ``n_u``, ``n_v`` and ``n_w`` are fixed integers (``n_v = 0`` gives an ordinary
  optimal-control problem, ``n_w = 0`` a deterministic game).
* Every method is vectorised over leading axes: ``x`` has shape ``(..., n_x)``, ``u``
  ``(..., n_u)``, ``v`` ``(..., n_v)``, ``t`` is a scalar or has shape ``(...)``. Methods are
  pure (no hidden state) and take time explicitly.
* Required: :meth:`dynamics` (``(..., n_x)``), :meth:`running_cost` (``(...)``),
  :meth:`terminal_cost` (``(...)``); for ``n_w > 0`` also :meth:`diffusion`
  (``(..., n_x, n_w)``).
* Optional analytic derivatives (override for speed and exactness):
  :meth:`dynamics_jacobians` -> ``(F_x, F_u, F_v)`` of shapes ``(..., n_x, n_x)``,
  ``(..., n_x, n_u)``, ``(..., n_x, n_v)`` with ``F_x[..., i, j] = dF_i/dx_j``;
  :meth:`running_cost_derivatives` -> :class:`CostDerivatives`;
  :meth:`terminal_cost_derivatives` -> ``(phi_x, phi_xx)``;
  :meth:`diffusion_jacobian` -> ``(..., n_x, n_w, n_x)`` with
  ``G_x[..., i, j, k] = dG_ij/dx_k`` (so ``G_x[..., :, j, :]`` is grad G^(j) of eq. 179).
* Defaults compute the derivatives numerically. With ``derivative_method = "complex_step"``
  (the default) first derivatives use the complex step ``Im f(x + i h e_k) / h``
  (``h = 1e-30``, exact to rounding, no subtractive cancellation) and second derivatives are
  fourth-order central differences of that gradient (step ``1e-3 (1 + |x_k|)``, error about
  ``1e-10``). This needs the user functions to be complex-safe (numpy ufuncs are; ``abs``,
  ``maximum`` and comparisons are not). Set ``derivative_method = "central"`` for
  fourth-order central differences everywhere (first derivatives about ``1e-11`` relative,
  second about ``1e-8``).
* Optional :meth:`jit_dynamics` returns ``(f, params)`` where ``f(x, u, v, t, params, out)``
  is a numba ``njit`` function writing ``F`` for one state into ``out``; the solver then runs
  its rollouts in compiled code. Returning ``None`` (default) makes the solver call
  :meth:`dynamics` from Python, which is correct but slower.
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

_COMPLEX_STEP = 1e-30
_CENTRAL_STEP = 1e-3


@dataclass(frozen=True)
class CostDerivatives:
    """First and second derivatives of the running cost L (eq. 153), vectorised over ``...``.

    Shapes: ``L (...)``, ``L_x (..., n_x)``, ``L_u (..., n_u)``, ``L_v (..., n_v)``,
    ``L_xx (..., n_x, n_x)``, ``L_uu (..., n_u, n_u)``, ``L_vv (..., n_v, n_v)``,
    ``L_ux (..., n_u, n_x)``, ``L_vx (..., n_v, n_x)``, ``L_uv (..., n_u, n_v)``.
    """

    L: FloatArray
    L_x: FloatArray
    L_u: FloatArray
    L_v: FloatArray
    L_xx: FloatArray
    L_uu: FloatArray
    L_vv: FloatArray
    L_ux: FloatArray
    L_vx: FloatArray
    L_uv: FloatArray


def _steps(z: FloatArray) -> FloatArray:
    return _CENTRAL_STEP * (1.0 + np.abs(z))


def _five_point(f: Callable[[Any], Any], z: FloatArray, step: FloatArray) -> FloatArray:
    """``12 |step|`` times the fourth-order central derivative of ``f`` along ``step``."""
    return (-np.asarray(f(z + 2 * step)) + 8 * np.asarray(f(z + step))
            - 8 * np.asarray(f(z - step)) + np.asarray(f(z - 2 * step)))


def numerical_jacobian(
    f: Callable[[Any], Any], z: ArrayLike, *, method: str = "complex_step"
) -> FloatArray:
    """Jacobian of ``f: (..., k) -> (..., r)`` (or ``(...)``) at ``z``, shape ``(..., r, k)``.

    ``method`` is ``"complex_step"`` (exact to rounding; ``f`` must be complex-safe) or
    ``"central"`` (fourth-order five-point stencil). A scalar-valued ``f`` returns
    ``(..., k)``.
    """
    z = np.asarray(z, dtype=float)
    k = z.shape[-1]
    columns = []
    for j in range(k):
        e = np.zeros(k)
        e[j] = 1.0
        if method == "complex_step":
            columns.append(np.imag(f(z + 1j * _COMPLEX_STEP * e)) / _COMPLEX_STEP)
        elif method == "central":
            h = _steps(z[..., j])[..., None]
            d = _five_point(f, z, h * e)
            hh = h[..., 0].reshape(h.shape[:-1] + (1,) * (d.ndim - h.ndim + 1))
            columns.append(d / (12.0 * hh))
        else:
            raise ValueError(f"unknown derivative method {method!r}")
    return np.stack([np.asarray(c, dtype=float) for c in columns], axis=-1)


def numerical_hessian(
    f: Callable[[Any], Any], z: ArrayLike, *, method: str = "complex_step"
) -> FloatArray:
    """Hessian ``(..., k, k)`` of a scalar ``f: (..., k) -> (...)``, symmetrised.

    Fourth-order central differences of the gradient from :func:`numerical_jacobian`.
    """
    z = np.asarray(z, dtype=float)
    k = z.shape[-1]

    def grad(y: FloatArray) -> FloatArray:
        return numerical_jacobian(f, y, method=method)

    rows = []
    for j in range(k):
        e = np.zeros(k)
        e[j] = 1.0
        h = _steps(z[..., j])[..., None]
        rows.append(_five_point(grad, z, h * e) / (12.0 * h))
    hess = np.stack(rows, axis=-2)
    return 0.5 * (hess + np.swapaxes(hess, -1, -2))


class DifferentialGame(abc.ABC):
    """Zero-sum differential game ``min_u max_v`` (eqs. 141-142 and 174-175).

    See the module docstring for the full contract (shapes, vectorisation, derivatives).
    """

    n_x: int
    n_u: int
    n_v: int
    n_w: int = 0
    derivative_method: ClassVar[str] = "complex_step"

    # ----------------------------------------------------------------- required
    @abc.abstractmethod
    def dynamics(self, x: ArrayLike, u: ArrayLike, v: ArrayLike, t: ArrayLike) -> FloatArray:
        """Drift ``F(x, u, v, t)`` of eq. (142) / ``f`` of eq. (175), shape ``(..., n_x)``."""

    @abc.abstractmethod
    def running_cost(
        self, x: ArrayLike, u: ArrayLike, v: ArrayLike, t: ArrayLike
    ) -> FloatArray:
        """Running cost ``L(x, u, v, t)`` of eq. (141), shape ``(...)``."""

    @abc.abstractmethod
    def terminal_cost(self, x: ArrayLike, t: ArrayLike) -> FloatArray:
        """Terminal cost ``phi(x, t)`` of eq. (141), shape ``(...)``."""

    def diffusion(self, x: ArrayLike, t: ArrayLike) -> FloatArray:
        """Noise matrix ``G(x)`` of eq. (175), shape ``(..., n_x, n_w)``; zero by default."""
        x = np.asarray(x, dtype=float)
        return np.zeros(x.shape + (self.n_w,))

    # ------------------------------------------------------- optional derivatives
    def dynamics_jacobians(
        self, x: ArrayLike, u: ArrayLike, v: ArrayLike, t: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(F_x, F_u, F_v)`` used in the linearisation (146); numerical by default."""
        x, u, v, z = self._stack(x, u, v)
        f = self._of_stacked(self.dynamics, np.asarray(t, dtype=float))
        jac = numerical_jacobian(f, z, method=self.derivative_method)
        nx, nu = self.n_x, self.n_u
        return jac[..., :nx], jac[..., nx : nx + nu], jac[..., nx + nu :]

    def running_cost_derivatives(
        self, x: ArrayLike, u: ArrayLike, v: ArrayLike, t: ArrayLike
    ) -> CostDerivatives:
        """Value, gradient and Hessian blocks of ``L`` (eq. 153); numerical by default."""
        x, u, v, z = self._stack(x, u, v)
        t = np.asarray(t, dtype=float)
        f = self._of_stacked(self.running_cost, t)
        g = numerical_jacobian(f, z, method=self.derivative_method)
        h = numerical_hessian(f, z, method=self.derivative_method)
        a, b = self.n_x, self.n_x + self.n_u
        return CostDerivatives(
            L=np.asarray(self.running_cost(x, u, v, t), dtype=float),
            L_x=g[..., :a],
            L_u=g[..., a:b],
            L_v=g[..., b:],
            L_xx=h[..., :a, :a],
            L_uu=h[..., a:b, a:b],
            L_vv=h[..., b:, b:],
            L_ux=h[..., a:b, :a],
            L_vx=h[..., b:, :a],
            L_uv=h[..., a:b, b:],
        )

    def terminal_cost_derivatives(
        self, x: ArrayLike, t: ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """``(phi_x, phi_xx)`` for the terminal conditions (172)/(199); numerical by default."""
        x = np.asarray(x, dtype=float)

        def f(xx: Any) -> Any:
            return self.terminal_cost(xx, t)

        return (
            numerical_jacobian(f, x, method=self.derivative_method),
            numerical_hessian(f, x, method=self.derivative_method),
        )

    def diffusion_jacobian(self, x: ArrayLike, t: ArrayLike) -> FloatArray:
        """``G_x[..., i, j, k] = dG_ij/dx_k`` (eq. 179), shape ``(..., n_x, n_w, n_x)``."""
        x = np.asarray(x, dtype=float)
        if self.n_w == 0:
            return np.zeros(x.shape + (0, self.n_x))
        nx, nw = self.n_x, self.n_w

        def f(xx: Any) -> Any:
            g = self.diffusion(xx, t)
            return g.reshape(g.shape[:-2] + (nx * nw,))

        jac = numerical_jacobian(f, x, method=self.derivative_method)
        return jac.reshape(jac.shape[:-2] + (nx, nw, nx))

    def jit_dynamics(self) -> tuple[Callable[..., None], FloatArray] | None:
        """Optional compiled drift ``(f(x, u, v, t, params, out), params)``; ``None`` here."""
        return None

    # ------------------------------------------------------------------ helpers
    def _of_stacked(self, fn: Callable[..., Any], t: FloatArray) -> Callable[[Any], Any]:
        """``fn(x, u, v, t)`` as a function of the stacked ``z = [x, u, v]`` (``(..., n)``)."""
        nx, nu = self.n_x, self.n_u
        return lambda z: fn(z[..., :nx], z[..., nx : nx + nu], z[..., nx + nu :], t)

    def _stack(
        self, x: ArrayLike, u: ArrayLike, v: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        v = np.asarray(v, dtype=float)
        batch = np.broadcast_shapes(x.shape[:-1], u.shape[:-1], v.shape[:-1])
        x = np.broadcast_to(x, batch + (self.n_x,))
        u = np.broadcast_to(u, batch + (self.n_u,))
        v = np.broadcast_to(v, batch + (self.n_v,))
        return x, u, v, np.concatenate([x, u, v], axis=-1)
