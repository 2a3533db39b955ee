"""The flow-field contract: w(X, t), its Jacobian and its bound.

Every flow model in pe_ros (analytic or gridded, 2D or 3D) is a :class:`FlowField`.
Positions are arrays of shape ``(..., d)`` with ``d = dimension``; velocities have the same
shape; Jacobians have shape ``(..., d, d)`` with ``J[..., i, j] = dw_i / dX_j``. Time ``t`` is
simulation time in seconds and is always passed explicitly (the core never reads a clock).
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class Box:
    """Axis-aligned domain ``lower <= X <= upper`` (metres)."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.lower) != len(self.upper) or len(self.lower) not in (2, 3):
            raise ValueError("domain: lower and upper must both have 2 or 3 entries")
        if any(not (lo < hi) for lo, hi in zip(self.lower, self.upper)):
            raise ValueError("domain: every lower bound must be below its upper bound")

    @property
    def dimension(self) -> int:
        return len(self.lower)

    def contains(self, points: ArrayLike, *, tol: float = 1e-9) -> NDArray[np.bool_]:
        """Boolean mask of shape ``points.shape[:-1]``."""
        p = np.asarray(points, dtype=float)
        lo = np.asarray(self.lower) - tol
        hi = np.asarray(self.upper) + tol
        return np.all((p >= lo) & (p <= hi), axis=-1)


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
    """

    dimension: int = 2
    is_uniform: bool = False
    is_steady: bool = False
    name: str = "flow"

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
