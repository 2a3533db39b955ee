"""Analytic flow models of the dissertation.

* :class:`UniformFlow` - constant w.
* :class:`UniformTimeVaryingFlow` - w = w(t) given by expressions in t; chapter 2 uses
  w(t) = [-0.2 - 0.2 cos t, 0.3] (section 2.7).
* :class:`AffineFlow` - w(X) = A X + gamma (eqs. 37-38, 42) or A (X - X_s) (eq. 98).
* :class:`RankineFlow` - the multi-vortex model w(X) = w0 + sum_i omega_i A_i (X - X_si),
  omega_i = 1 / max(r_si^2, |X - X_si|^2) (eqs. 104-105).
* :class:`HurricaneFlow` - 3D, w(X) = sqrt(z / h) A (X - X_s) (eqs. 123-124).
* :class:`FrozenPointFlow` - the uniform flow w(t) = w(X0, t) seen at one point; used where
  a method needs a uniform flow (eq. 7) but the field depends on space.

:func:`build_flow` also builds the ``gridded`` model (:mod:`.gridded_flow`, wind sampled on a
grid, section 5.5) from the samples its caller's file reader returns.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import PurePath
from typing import cast

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate

from ..domain import Box
from .expression_flow import ExpressionFlow
from .flow_field import FlowField
from .gridded_flow import WindSamples, gridded_flow

_QUAD_OPTS = {"epsabs": 1e-13, "epsrel": 1e-12, "limit": 200}
_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)
#: functions whose kinks would spoil Gauss-Legendre; expressions using them use quad
_NON_SMOOTH = {"abs", "sign", "min", "max"}


def _as_points(x: ArrayLike, d: int) -> NDArray[np.float64]:
    p = np.asarray(x, dtype=float)
    if p.shape[-1:] != (d,):
        raise ValueError(f"positions must have shape (..., {d}), got {p.shape}")
    return p


class UniformFlow(FlowField):
    """Constant flow ``w`` [m/s] everywhere and always."""

    is_uniform = True
    is_steady = True
    is_affine = True
    name = "uniform"

    def __init__(self, velocity: Sequence[float]) -> None:
        self.w = np.asarray(velocity, dtype=float)
        if self.w.ndim != 1 or self.w.size not in (2, 3) or not np.all(np.isfinite(self.w)):
            raise ValueError("uniform flow: velocity must be 2 or 3 finite numbers")
        self.dimension = self.w.size

    def velocity(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        p = _as_points(x, self.dimension)
        return np.broadcast_to(self.w, p.shape).copy()

    def jacobian(self, x: ArrayLike, t: float, *, h: float = 0.0) -> NDArray[np.float64]:
        p = _as_points(x, self.dimension)
        return np.zeros(p.shape + (self.dimension,))

    def speed_bound(self, domain: Box | None = None) -> float:
        return float(np.linalg.norm(self.w))

    def displacement(self, t0: float, t1: float) -> NDArray[np.float64]:
        return self.w * (t1 - t0)


class UniformTimeVaryingFlow(ExpressionFlow):
    """w = w(t), one expression in ``t`` per component: an :class:`ExpressionFlow` whose
    expressions may not use the position.

    ``displacement`` is exact to rounding for smooth expressions (composite Gauss-Legendre)
    and uses adaptive Gauss-Kronrod quadrature (~1e-12) for ones with kinks (abs, min, ...).
    ``speed_bound`` is the value given by the user if any, else max |w(t)| sampled
    densely on [0, bound_horizon] and polished by a local maximisation from the best
    samples (an estimate, stated as such in the scenario docs).
    """

    is_uniform = True
    is_steady = False
    is_affine = True
    name = "uniform_time_varying"
    label = "uniform_time_varying flow"
    _origin = "w(0)"

    def __init__(
        self,
        components: Sequence[str | float],
        *,
        speed_bound: float | None = None,
        bound_horizon: float = 100.0,
    ) -> None:
        super().__init__(components, speed_bound=speed_bound, bound_horizon=bound_horizon)
        # a constant expression would make ExpressionFlow call the flow steady; the
        # quadrature below handles both
        self.is_uniform, self.is_steady, self.is_affine = True, False, True
        self._smooth = not any(_NON_SMOOTH & e.functions for e in self.exprs)

    @staticmethod
    def _variables(dimension: int) -> tuple[str, ...]:
        return ("t",)

    def at(self, t: float | NDArray[np.float64]) -> NDArray[np.float64]:
        """w(t): shape ``(d,)`` for scalar t, ``(n, d)`` for an array of times."""
        return self._eval(np.zeros(self.dimension), np.asarray(t, dtype=float))

    def velocity(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        p = _as_points(x, self.dimension)
        if np.ndim(t) == 0:
            return np.broadcast_to(self.at(float(t)), p.shape).copy()
        return self._eval(p, np.asarray(t, dtype=float))     # times per point

    def jacobian(self, x: ArrayLike, t: float, *, h: float = 0.0) -> NDArray[np.float64]:
        p = _as_points(x, self.dimension)
        return np.zeros(p.shape + (self.dimension,))

    def speed_bound(self, domain: Box | None = None) -> float:
        if self._bound is not None:
            return float(self._bound)
        ts = np.linspace(0.0, self._bound_horizon, 200_001)
        speeds = np.linalg.norm(self.at(ts), axis=-1)
        zero = [0.0] * self.dimension
        samples = np.column_stack([np.zeros((ts.size, self.dimension)), ts])
        return self._polish_max(samples, speeds, zero + [0.0], zero + [self._bound_horizon])

    def displacement(self, t0: float, t1: float) -> NDArray[np.float64]:
        if t1 == t0:
            return np.zeros(self.dimension)
        if self._smooth:
            # Composite 10-point Gauss-Legendre on panels of at most 0.5 s: exact to
            # rounding for analytic w(t) (error ~ (h/2)^20 / 20!), and vectorised.
            n = max(1, int(np.ceil(abs(t1 - t0) / 0.5)))
            edges = np.linspace(t0, t1, n + 1)
            half = 0.5 * np.diff(edges)
            mid = 0.5 * (edges[1:] + edges[:-1])
            ts = (mid[:, None] + half[:, None] * _GL_X).ravel()
            wts = (half[:, None] * _GL_W).ravel()
            return wts @ self.at(ts)
        out = np.empty(self.dimension)
        for i, e in enumerate(self.exprs):
            out[i] = integrate.quad(lambda s, e=e: float(e(t=s)), t0, t1, **_QUAD_OPTS)[0]
        return out


class AffineFlow(FlowField):
    """w(X) = A X + gamma (eqs. 37-38, 42); build ``A (X - X_s)`` with :meth:`about`."""

    is_steady = True
    is_affine = True
    name = "affine"

    def __init__(self, A: ArrayLike, gamma: ArrayLike | None = None) -> None:
        self.A = np.asarray(A, dtype=float)
        d = self.A.shape[0]
        if self.A.shape not in ((2, 2), (3, 3)) or not np.all(np.isfinite(self.A)):
            raise ValueError("affine flow: A must be a finite 2x2 or 3x3 matrix")
        self.gamma = np.zeros(d) if gamma is None else np.asarray(gamma, dtype=float)
        if self.gamma.shape != (d,) or not np.all(np.isfinite(self.gamma)):
            raise ValueError(f"affine flow: gamma must be {d} finite numbers")
        self.dimension = d
        self.is_uniform = bool(np.all(self.A == 0.0))

    @classmethod
    def about(cls, A: ArrayLike, center: ArrayLike) -> AffineFlow:
        """w(X) = A (X - X_s), eq. (98)."""
        A_ = np.asarray(A, dtype=float)
        return cls(A_, -A_ @ np.asarray(center, dtype=float))

    def velocity(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        p = _as_points(x, self.dimension)
        return p @ self.A.T + self.gamma

    def jacobian(self, x: ArrayLike, t: float, *, h: float = 0.0) -> NDArray[np.float64]:
        p = _as_points(x, self.dimension)
        return np.broadcast_to(self.A, p.shape + (self.dimension,)).copy()

    def speed_bound(self, domain: Box | None = None) -> float:
        if domain is None:
            return float(np.linalg.norm(self.gamma)) if self.is_uniform else float("inf")
        # |A X + gamma| is convex in X, so its maximum over a box is at a vertex.
        corners = np.array(np.meshgrid(*zip(domain.lower, domain.upper))).reshape(
            domain.dimension, -1
        ).T
        return float(np.max(np.linalg.norm(self.velocity(corners, 0.0), axis=-1)))

    def displacement(self, t0: float, t1: float) -> NDArray[np.float64]:
        if not self.is_uniform:
            return super().displacement(t0, t1)
        return self.gamma * (t1 - t0)


@dataclass(frozen=True)
class Singularity:
    """One vortex of the Rankine model (eqs. 104-105)."""

    center: tuple[float, float]
    radius: float
    A: tuple[tuple[float, float], tuple[float, float]]


class RankineFlow(FlowField):
    """w(X) = w0 + sum_i omega_i A_i (X - X_si), omega_i = 1/max(r_i^2, |X - X_si|^2).

    Eqs. (104)-(105), section 4.5. Linear inside each disk, decaying as 1/distance outside.
    """

    is_steady = True
    name = "rankine"

    def __init__(self, w0: Sequence[float], singularities: Sequence[Singularity]) -> None:
        self.w0 = np.asarray(w0, dtype=float)
        if self.w0.shape != (2,):
            raise ValueError("rankine flow: w0 must be 2 numbers")
        if not singularities:
            raise ValueError("rankine flow: needs at least one singularity")
        if any(len(s.center) != 2 for s in singularities):
            raise ValueError("rankine flow: every singularity center must be 2 numbers")
        self.centers = np.array([s.center for s in singularities], dtype=float)
        self.radii = np.array([s.radius for s in singularities], dtype=float)
        self.As = np.array([s.A for s in singularities], dtype=float)
        if np.any(self.radii <= 0) or self.As.shape[1:] != (2, 2):
            raise ValueError("rankine flow: radii must be > 0 and every A a 2x2 matrix")
        self.dimension = 2

    def velocity(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        p = _as_points(x, 2)
        d = p[..., None, :] - self.centers  # (..., n_s, 2)
        omega = 1.0 / np.maximum(self.radii**2, np.sum(d * d, axis=-1))
        return self.w0 + np.einsum("...s,sij,...sj->...i", omega, self.As, d)

    def jacobian(self, x: ArrayLike, t: float, *, h: float = 0.0) -> NDArray[np.float64]:
        p = _as_points(x, 2)
        d = p[..., None, :] - self.centers
        r2 = np.sum(d * d, axis=-1)
        inside = r2 <= self.radii**2
        omega = 1.0 / np.maximum(self.radii**2, r2)
        Ad = np.einsum("sij,...sj->...si", self.As, d)
        # outside: d/dX [A d / |d|^2] = A/|d|^2 - 2 (A d) d^T / |d|^4
        grad_omega = np.where(inside[..., None], 0.0, -2.0 * d * omega[..., None] ** 2)
        J = omega[..., None, None] * self.As + Ad[..., :, None] * grad_omega[..., None, :]
        return J.sum(axis=-3)

    def speed_bound(self, domain: Box | None = None) -> float:
        # |omega A d| <= ||A|| |d| / max(r^2, |d|^2) <= ||A|| / r
        norms = np.linalg.norm(self.As, ord=2, axis=(1, 2))
        return float(np.linalg.norm(self.w0) + np.sum(norms / self.radii))


class HurricaneFlow(FlowField):
    """3D hurricane approximation w(X) = sqrt(z / h) A (X - X_s) (eqs. 123-124).

    Below z = 0 the factor is taken as 0 (the model is defined for z in [0, h]).
    """

    is_steady = True
    name = "hurricane"
    dimension = 3

    def __init__(self, A: ArrayLike, center: Sequence[float], height: float) -> None:
        self.A = np.asarray(A, dtype=float)
        self.center = np.asarray(center, dtype=float)
        if self.A.shape != (3, 3) or self.center.shape != (3,):
            raise ValueError("hurricane flow: A must be 3x3 and center 3 numbers")
        if not height > 0:
            raise ValueError("hurricane flow: height must be > 0")
        self.h = float(height)

    def _scale(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.sqrt(np.clip(z, 0.0, None) / self.h)

    def velocity(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        p = _as_points(x, 3)
        return self._scale(p[..., 2])[..., None] * ((p - self.center) @ self.A.T)

    def jacobian(self, x: ArrayLike, t: float, *, h: float = 0.0) -> NDArray[np.float64]:
        p = _as_points(x, 3)
        z = p[..., 2]
        s = self._scale(z)
        Ad = (p - self.center) @ self.A.T
        with np.errstate(divide="ignore"):
            ds = np.where(z > 0, 0.5 / np.sqrt(np.where(z > 0, z, 1.0) * self.h), 0.0)
        J = s[..., None, None] * self.A
        J[..., :, 2] += Ad * ds[..., None]
        return J

    def speed_bound(self, domain: Box | None = None) -> float:
        if domain is None:
            return float("inf")
        corners = np.array(np.meshgrid(*zip(domain.lower, domain.upper))).reshape(3, -1).T
        # sqrt(z/h) <= sqrt(z_max/h), and |A (X - X_s)| is convex: its max is at a vertex.
        scale = float(np.sqrt(max(domain.upper[2], 0.0) / self.h))
        return scale * float(np.max(np.linalg.norm((corners - self.center) @ self.A.T, axis=-1)))


class FrozenPointFlow(FlowField):
    """The uniform flow w(t) = w(X0, t) that a vehicle at X0 feels (space frozen)."""

    is_uniform = True
    is_affine = True

    def __init__(self, flow: FlowField, point: ArrayLike) -> None:
        self.flow = flow
        self.point = np.asarray(point, dtype=float)
        self.dimension = flow.dimension
        self.is_steady = flow.is_steady
        self.name = f"{flow.name}@point"

    def velocity(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        p = _as_points(x, self.dimension)
        return np.broadcast_to(self.flow.velocity(self.point, t), p.shape).copy()

    def jacobian(self, x: ArrayLike, t: float, *, h: float = 0.0) -> NDArray[np.float64]:
        p = _as_points(x, self.dimension)
        return np.zeros(p.shape + (self.dimension,))

    def speed_bound(self, domain: Box | None = None) -> float:
        return self.flow.speed_bound(domain)

    def displacement(self, t0: float, t1: float) -> NDArray[np.float64]:
        if self.flow.is_uniform:
            return self.flow.displacement(t0, t1)
        if self.is_steady:
            return self.flow.velocity(self.point, t0) * (t1 - t0)
        def component(i: int) -> float:
            return integrate.quad(lambda s: float(self.flow.velocity(self.point, s)[i]),
                                  t0, t1, **_QUAD_OPTS)[0]

        return np.array([component(i) for i in range(self.dimension)])


FLOW_MODELS = ("uniform", "uniform_time_varying", "affine", "rankine", "hurricane",
               "expression", "channel", "gridded")


def build_flow(model: str, params: dict, *,
               read_samples: Callable[[str], WindSamples] | None = None) -> FlowField:
    """Construct a flow model from its scenario-file name and parameters.

    ``gridded`` reads ``params["file"]`` with ``read_samples`` (the edge's
    :func:`pe_ros.wind_files.read_wind_file`: NetCDF needs xarray, which the core does not
    import) and takes ``time_outside`` (:data:`.gridded_flow.TIME_OUTSIDE`).
    Raises ``KeyError(name)`` for a missing parameter and ``ValueError`` for a bad one; the
    scenario loader turns both into a message naming the field.
    """
    if model == "uniform":
        return UniformFlow(params["velocity"])
    if model == "uniform_time_varying":
        return UniformTimeVaryingFlow(params["velocity"], speed_bound=params.get("speed_bound"))
    if model == "affine":
        if "center" in params:
            return AffineFlow.about(params["A"], params["center"])
        return AffineFlow(params["A"], params.get("gamma"))
    if model == "rankine":
        # the file's A is taken as given; RankineFlow rejects any that is not 2x2
        sings = [
            Singularity(tuple(s["center"]), float(s["radius"]),
                        cast("tuple[tuple[float, float], tuple[float, float]]",
                             tuple(map(tuple, s["A"]))))
            for s in params["singularities"]
        ]
        return RankineFlow(params.get("w0", [0.0, 0.0]), sings)
    if model == "hurricane":
        return HurricaneFlow(params["A"], params["center"], params["height"])
    if model == "expression":
        return ExpressionFlow(params["velocity"], speed_bound=params.get("speed_bound"))
    if model == "channel":
        from .channel_flow import channel_flow  # channel_flow builds on this module

        return channel_flow(params)
    if model == "gridded":
        file = params["file"]
        if not isinstance(file, str) or not file:
            raise ValueError(f"gridded flow: file must be a path, got {file!r}")
        if read_samples is None:
            raise ValueError("gridded flow: no reader for its file was given "
                             "(read_samples, e.g. pe_ros.wind_files.read_wind_file)")
        return gridded_flow(read_samples(file), params,
                            name=f"gridded:{PurePath(file).name}")
    raise ValueError(f"unknown flow model {model!r} (known: {', '.join(FLOW_MODELS)})")
