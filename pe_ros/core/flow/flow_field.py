"""The flow-field contract: w(X, t), its Jacobian and its bound.

Every flow model in pe_ros (analytic or gridded, 2D or 3D) is a :class:`FlowField`.
Positions are arrays of shape ``(..., d)`` with ``d = dimension``; velocities have the same
shape; Jacobians have shape ``(..., d, d)`` with ``J[..., i, j] = dw_i / dX_j``. Time ``t`` is
simulation time in seconds and is always passed explicitly (the core never reads a clock).
"""

from __future__ import annotations

import abc

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..domain import Box, Obstacle


class FlowField(abc.ABC):
    """A known flow ``w(X, t)`` acting on vehicles as ``dX/dt = u + w(X, t)`` (eq. 1).

    Contract for subclasses:

    * ``dimension`` is 2 or 3 and fixed for the lifetime of the object.
    * ``velocity(x, t)`` accepts ``x`` of shape ``(..., d)`` and returns the same shape.
      It must be pure (no hidden state) and vectorised over leading axes.
    * ``jacobian(x, t)`` returns ``(..., d, d)``. The default is a central finite
      difference; analytic models override it.
    * ``speed_bound(domain)`` returns ``w_bar`` with ``|w(X, t)| <= w_bar`` for all X in
      the domain and all t >= 0 (eq. 5); used by capture guarantees such as eq. (18).
    * ``is_uniform`` is True when w does not depend on X (w = w(t)); then
      ``displacement(t0, t1)`` must return the exact integral of w over [t0, t1].
    * ``is_steady`` is True when w does not depend on t.
    * ``is_affine`` is True when w is affine in X, ``w = A(t) X + b(t)`` (uniform flows
      included): the Jacobian does not depend on X and the Hessian is zero, so methods that
      linearise the flow (GT-DDP, eq. 178) need no second derivatives.
    * ``time_vectorized`` is True when ``velocity`` and ``jacobian`` also accept an array
      of times broadcastable to ``x.shape[:-1]`` (one time per point); otherwise ``t`` is a
      float and callers evaluate several times one by one.
    * ``obstacles`` are the field's own solid regions (w = 0 there, vehicles cannot enter:
      the channel's island); the scenario's :class:`~pe_ros.core.domain.Domain` carries
      them, and consumers read the domain, never the flow.
    * ``is_stochastic`` is True for a :class:`~.stochastic_flow.StochasticFlow` (drift plus
      diffusion, eq. 126); its ``velocity`` is the drift, its ``diffusion`` the noise.
    * ``name`` is for messages and logs only; no behaviour depends on it.
    """

    dimension: int = 2
    is_uniform: bool = False
    is_steady: bool = False
    is_affine: bool = False
    time_vectorized: bool = False
    is_stochastic: bool = False
    name: str = "flow"

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        """The field's own solid regions; none unless a model overrides this (read-only)."""
        return ()

    @abc.abstractmethod
    def velocity(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        """Flow velocity [m/s] at positions ``x`` (shape ``(..., d)``) and time ``t``."""

    def jacobian(self, x: ArrayLike, t: float, *, h: float = 1e-6) -> NDArray[np.float64]:
        """dw/dX at ``x``: shape ``(..., d, d)``; central differences unless overridden."""
        p = np.asarray(x, dtype=float)
        d = p.shape[-1]
        out = np.empty(p.shape + (d,))
        for j in range(d):
            step = np.zeros(d)
            step[j] = h
            out[..., :, j] = (self.velocity(p + step, t) - self.velocity(p - step, t)) / (2 * h)
        return out

    @abc.abstractmethod
    def speed_bound(self, domain: Box | None = None) -> float:
        """Upper bound ``w_bar`` of |w| over ``domain`` (or everywhere) and t >= 0."""

    def displacement(self, t0: float, t1: float) -> NDArray[np.float64]:
        """Integral of w over [t0, t1]; defined only for uniform flows (w = w(t))."""
        raise NotImplementedError(f"{self.name}: displacement() needs a uniform flow")
