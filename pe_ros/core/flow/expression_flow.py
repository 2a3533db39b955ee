"""A flow given by expressions in position and time, w(X, t) = [f_1(x, y, t), f_2(x, y, t)].

Section 7.4.3 uses such a field: w_1 = 0.1 sin(t) x - 0.2 y, w_2 = -0.1 x + 0.4 cos(t) y.
The text of each component is parsed by :class:`pe_ros.core.flow.expression.Expression` (a
whitelist, never ``eval``'d) with the variables ``x, y, t`` (2D) or ``x, y, z, t`` (3D).

Each expression is compiled once (:attr:`Expression.compiled`, closures, no ``eval``).

The Jacobian is exact to rounding by the complex step ``Im w(X + i h e_j) / h`` when every
function used is complex-safe; expressions with ``abs``, ``sign``, ``min``, ``max``,
``arctan2`` or ``%`` (not complex-safe) fall back to central differences.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate

from ..domain import Box
from .expression import Expression
from .flow_field import FlowField

_NOT_COMPLEX_SAFE = {"abs", "sign", "min", "max", "arctan2", "atan2"}
_COMPLEX_STEP = 1e-30
_AXES = ("x", "y", "z")

class ExpressionFlow(FlowField):
    """w(X, t) from one expression per component in ``x, y[, z], t``.

    ``speed_bound(domain)`` is the value given by the user if any; otherwise max |w| sampled
    on a 41^d grid of the domain at 2001 times in [0, ``bound_horizon``], then polished by a
    bounded local maximisation from the best samples (:meth:`_polish_max`): the true maximum
    whenever the grid resolves its basin, still an estimate, not a proof, and blind beyond
    ``bound_horizon``. ``inf`` without a domain when w depends on X.
    """

    name = "expression"
    #: ``velocity``/``jacobian`` accept times broadcastable to ``x.shape[:-1]`` (vectorised
    #: linearisation in :mod:`pe_ros.core.gtddp.flow_pursuit_game`)
    time_vectorized = True

    def __init__(
        self,
        components: Sequence[str | float],
        *,
        speed_bound: float | None = None,
        bound_horizon: float = 100.0,
    ) -> None:
        if len(components) not in (2, 3):
            raise ValueError(f"{self.label}: velocity needs 2 or 3 expressions")
        self.dimension = len(components)
        self.variables = self._variables(self.dimension)
        self.exprs = [Expression(str(c), variables=self.variables) for c in components]
        self._fns = [e.compiled for e in self.exprs]
        used = set().union(*(e.used for e in self.exprs))
        self.is_uniform = not (used & set(_AXES))
        self.is_affine = self.is_uniform   # affine in X cannot be read off in general
        self.is_steady = "t" not in used
        self._complex_safe = not any(
            (_NOT_COMPLEX_SAFE & e.functions) or "%" in e.text for e in self.exprs
        )
        self._bound = speed_bound
        self._bound_horizon = bound_horizon
        if not np.all(np.isfinite(self.velocity(np.zeros(self.dimension), 0.0))):
            raise ValueError(f"{self.label}: {self._origin} is not finite")

    label = "expression flow"
    _origin = "w(0, 0)"

    @staticmethod
    def _variables(dimension: int) -> tuple[str, ...]:
        """The names the expressions may use: ``x, y[, z], t``."""
        return _AXES[:dimension] + ("t",)

    def _eval(self, p: NDArray, t: NDArray) -> NDArray:
        env: dict[str, Any] = {a: p[..., k] for k, a in enumerate(_AXES[: self.dimension])}
        env["t"] = t
        shape = p.shape[:-1] if t.ndim == 0 else np.broadcast_shapes(p.shape[:-1], t.shape)
        out = np.empty(shape + (self.dimension,), dtype=complex if p.dtype.kind == "c" else float)
        with np.errstate(all="ignore"):
            for k, f in enumerate(self._fns):
                out[..., k] = f(env)
        return out

    def velocity(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        p = np.asarray(x, dtype=float)
        if p.shape[-1:] != (self.dimension,):
            raise ValueError(f"positions must have shape (..., {self.dimension}), got {p.shape}")
        return self._eval(p, np.asarray(t, dtype=float))

    def jacobian(self, x: ArrayLike, t: float, *, h: float = 1e-6) -> NDArray[np.float64]:
        if not self._complex_safe:
            return super().jacobian(x, t, h=h)
        p = np.asarray(x, dtype=float)
        d = self.dimension
        out = np.empty(p.shape + (d,))
        for j in range(d):
            z = p.astype(complex)
            z[..., j] += 1j * _COMPLEX_STEP
            out[..., :, j] = np.imag(self._eval(z, np.asarray(t, dtype=float))) / _COMPLEX_STEP
        return out

    def speed_bound(self, domain: Box | None = None) -> float:
        if self._bound is not None:
            return float(self._bound)
        ts = np.linspace(0.0, self._bound_horizon, 2001)
        if self.is_uniform:
            pts = np.zeros((1, self.dimension))
        elif domain is None:
            return float("inf")
        else:
            axes = [np.linspace(lo, hi, 41) for lo, hi in zip(domain.lower, domain.upper)]
            pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, self.dimension)
        peak = np.empty(ts.size)
        where = np.empty((ts.size, self.dimension))
        for k, t in enumerate(ts):
            speed = np.linalg.norm(self.velocity(pts, t), axis=-1)
            i = int(np.argmax(speed))
            peak[k], where[k] = speed[i], pts[i]
        lower = list(domain.lower) if domain is not None else [0.0] * self.dimension
        upper = list(domain.upper) if domain is not None else [0.0] * self.dimension
        return self._polish_max(np.column_stack([where, ts]), peak,
                                lower + [0.0], upper + [self._bound_horizon])

    def _polish_max(self, samples: NDArray[np.float64], speeds: NDArray[np.float64],
                    lower: Sequence[float], upper: Sequence[float], *,
                    starts: int = 5) -> float:
        """max |w| over the samples ``(x..., t)``, refined by L-BFGS-B on ``-|w|^2`` inside
        ``[lower, upper]`` from the ``starts`` best of them: a grid misses a peak between
        its nodes by O(h^2) (sin(10 x) on a 41-point grid of [0, 1]: 7e-4), the polish
        finds it. Variables with ``lower == upper`` stay fixed."""
        from scipy.optimize import minimize

        best = float(np.max(speeds))
        lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        free = hi > lo
        if not free.any():
            return best
        d = self.dimension

        def neg_speed2(z: NDArray[np.float64], base: NDArray[np.float64]) -> float:
            full = base.copy()
            full[free] = z
            w = self.velocity(full[None, :d], float(full[d]))[0]
            return -float(w @ w)

        for k in np.argsort(speeds)[::-1][:starts]:
            base = samples[k].astype(float)
            res = minimize(neg_speed2, base[free], args=(base,), method="L-BFGS-B",
                           bounds=list(zip(lo[free], hi[free], strict=True)))
            if np.isfinite(res.fun):
                best = max(best, float(np.sqrt(-res.fun)))
        return best

    def displacement(self, t0: float, t1: float) -> NDArray[np.float64]:
        if not self.is_uniform:
            return super().displacement(t0, t1)
        zero = np.zeros(self.dimension)
        value, _ = integrate.quad_vec(lambda s: self.velocity(zero, s), t0, t1,
                                      epsabs=1e-13, epsrel=1e-12)
        return np.asarray(value, dtype=float)
