"""Stochastic flows W(X, dt, dw) = F(X, t) dt + G(X, t) dw (eq. 126, chapter 6).

A vehicle in such a flow moves as dX = (u + F(X, t)) dt + G(X, t) dw (eqs. 125, 127), with
w a standard Wiener process of dimension m (``noise_dimension``). The drift F is any
:class:`~pe_ros.core.flow.flow_field.FlowField`; the diffusion G is a :class:`Diffusion`.

* :class:`Diffusion` - the contract: ``matrix(x, t)`` of shape ``(..., d, m)``,
  ``covariance_rate(x, t) = G G'`` of shape ``(..., d, d)``, ``is_constant``.
* :class:`ConstantDiffusion` - G = B (eq. 138's B = 0.25 I).
* :class:`AffineDiffusion` - G(X)_ij = G0_ij + sum_k G1_ijk X_k.
* :class:`ExpressionDiffusion` - every entry of G an expression of ``x, y[, z], t``
  (:mod:`.expression`, a whitelist, never ``eval``'d).
* :class:`StochasticFlow` - a :class:`FlowField` whose velocity, Jacobian, bound and flags
  are the drift's: every deterministic consumer sees the mean field F (eq. 130) and keeps
  working; ``.diffusion`` carries G for the consumers that know about noise (moments,
  sampling, the fleet simulator).
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..domain import Box, Obstacle
from .expression import Expression
from .flow_field import FlowField

_AXES = ("x", "y", "z")


def _points(x: ArrayLike, d: int) -> NDArray[np.float64]:
    p = np.asarray(x, dtype=float)
    if p.shape[-1:] != (d,):
        raise ValueError(f"positions must have shape (..., {d}), got {p.shape}")
    return p


class Diffusion(abc.ABC):
    """The diffusion G(X, t) of a stochastic flow (eq. 126): a ``d x m`` matrix field.

    Contract for subclasses:

    * ``dimension`` (d, 2 or 3) and ``noise_dimension`` (m >= 1) are fixed for the lifetime
      of the object; d must equal the drift's dimension.
    * ``matrix(x, t)`` accepts ``x`` of shape ``(..., d)`` and returns ``(..., d, m)``; pure
      and vectorised over leading axes, like :meth:`FlowField.velocity`.
    * ``covariance_rate(x, t)`` is ``G G'``, shape ``(..., d, d)``: the rate at which the
      covariance grows (the last term of eq. 132).
    * ``is_constant`` is True when G depends on neither X nor t.
    * ``is_steady`` is True when G does not depend on t.
    * ``name`` is for messages and logs only.
    """

    dimension: int = 2
    noise_dimension: int = 2
    is_constant: bool = False
    is_steady: bool = True
    name: str = "diffusion"

    @abc.abstractmethod
    def matrix(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        """G at positions ``x`` (shape ``(..., d)``) and time ``t``: shape ``(..., d, m)``."""

    def covariance_rate(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        """G G' at ``x``: shape ``(..., d, d)`` (eq. 132's last term)."""
        g = self.matrix(x, t)
        return np.einsum("...ik,...jk->...ij", g, g)


def _check_dimension(d: int, label: str) -> None:
    if d not in (2, 3):
        raise ValueError(f"{label}: the state dimension d must be 2 or 3, got {d}")


class ConstantDiffusion(Diffusion):
    """G(X, t) = B, a constant ``d x m`` matrix (eq. 138: B = 0.25 I)."""

    is_constant = True
    name = "constant"

    def __init__(self, B: ArrayLike) -> None:
        b = np.array(B, dtype=float)
        if b.ndim != 2:
            raise ValueError(f"constant diffusion: B must be a d x m matrix, got shape {b.shape}")
        _check_dimension(b.shape[0], "constant diffusion")
        if b.shape[1] < 1:
            raise ValueError("constant diffusion: B needs at least one column (noise input)")
        if not np.all(np.isfinite(b)):
            raise ValueError("constant diffusion: B has a non-finite entry")
        self.B = b
        self.B.setflags(write=False)
        self.dimension, self.noise_dimension = b.shape

    def matrix(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        p = _points(x, self.dimension)
        return np.broadcast_to(self.B, p.shape[:-1] + self.B.shape).copy()

    def covariance_rate(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        p = _points(x, self.dimension)
        bbt = self.B @ self.B.T
        return np.broadcast_to(bbt, p.shape[:-1] + bbt.shape).copy()


class AffineDiffusion(Diffusion):
    """G(X)_ij = G0_ij + sum_k G1_ijk X_k: a diffusion affine in the position.

    Layout: ``G0`` has shape ``(d, m)``; ``G1`` has shape ``(d, m, d)`` with
    ``G1[i, j, k] = dG_ij / dX_k`` (the last axis runs over the position's coordinates).
    Example in 2D: G(X) = diag(0.1 + 0.01 x, 0.1) is ``G0 = 0.1 I``, ``G1[0, 0, 0] = 0.01``.
    """

    is_steady = True
    name = "affine"

    def __init__(self, G0: ArrayLike, G1: ArrayLike) -> None:
        g0 = np.array(G0, dtype=float)
        g1 = np.array(G1, dtype=float)
        if g0.ndim != 2:
            raise ValueError(f"affine diffusion: G0 must be a d x m matrix, got shape {g0.shape}")
        _check_dimension(g0.shape[0], "affine diffusion")
        d, m = g0.shape
        if m < 1:
            raise ValueError("affine diffusion: G0 needs at least one column (noise input)")
        if g1.shape != (d, m, d):
            raise ValueError(
                f"affine diffusion: G1 must have shape (d, m, d) = {(d, m, d)}, got {g1.shape}")
        if not np.all(np.isfinite(g0)):
            raise ValueError("affine diffusion: G0 has a non-finite entry")
        if not np.all(np.isfinite(g1)):
            raise ValueError("affine diffusion: G1 has a non-finite entry")
        self.G0, self.G1 = g0, g1
        self.G0.setflags(write=False)
        self.G1.setflags(write=False)
        self.dimension, self.noise_dimension = d, m
        self.is_constant = bool(np.all(g1 == 0.0))

    def matrix(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        p = _points(x, self.dimension)
        return self.G0 + np.einsum("ijk,...k->...ij", self.G1, p)


class ExpressionDiffusion(Diffusion):
    """G(X, t) with every entry an expression of ``x, y[, z], t``.

    ``entries`` is a list of d rows of m entries each (strings or numbers), e.g.
    ``[["0.25", "0"], ["0", "0.1*x"]]``. G at the origin and t = 0 must be finite.
    """

    name = "expression"

    def __init__(self, entries: Sequence[Sequence[str | float]]) -> None:
        if isinstance(entries, str) or not isinstance(entries, Sequence) or not all(
                isinstance(r, Sequence) and not isinstance(r, str) for r in entries):
            raise ValueError("expression diffusion: G must be a list of rows (d x m)")
        d = len(entries)
        _check_dimension(d, "expression diffusion")
        m = len(entries[0])
        if m < 1 or any(len(r) != m for r in entries):
            raise ValueError(
                "expression diffusion: G must be d x m with m >= 1 and every row of the "
                f"same length, got rows of lengths {[len(r) for r in entries]}")
        self.dimension, self.noise_dimension = d, m
        self.variables = _AXES[:d] + ("t",)
        self.exprs = [[Expression(str(e), variables=self.variables) for e in row]
                      for row in entries]
        used = set().union(*(e.used for row in self.exprs for e in row))
        self.is_constant = not used
        self.is_steady = "t" not in used
        if not np.all(np.isfinite(self.matrix(np.zeros(d), 0.0))):
            raise ValueError("expression diffusion: G(0, 0) is not finite")

    def matrix(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        p = _points(x, self.dimension)
        env: dict[str, Any] = {a: p[..., k] for k, a in enumerate(_AXES[: self.dimension])}
        env["t"] = np.asarray(t, dtype=float)
        out = np.empty(p.shape[:-1] + (self.dimension, self.noise_dimension))
        with np.errstate(all="ignore"):
            for i, row in enumerate(self.exprs):
                for j, e in enumerate(row):
                    out[..., i, j] = e.compiled(env)
        return out


class StochasticFlow(FlowField):
    """A drift F (any :class:`FlowField`, eq. 126's F) plus a :class:`Diffusion` G.

    ``velocity``, ``jacobian``, ``speed_bound``, ``displacement``, ``obstacles`` and the
    capability flags are the drift's, so a deterministic consumer (the level set of eqs.
    139-140, a planner, a plot) sees the mean field of eq. (130). ``is_stochastic`` is True;
    noise-aware consumers read ``.drift`` and ``.diffusion``.
    """

    is_stochastic = True

    def __init__(self, drift: FlowField, diffusion: Diffusion) -> None:
        if not isinstance(drift, FlowField):
            raise ValueError(f"stochastic flow: the drift must be a FlowField, got {drift!r}")
        if drift.is_stochastic:
            raise ValueError("stochastic flow: the drift is itself stochastic")
        if not isinstance(diffusion, Diffusion):
            raise ValueError(
                f"stochastic flow: the diffusion must be a Diffusion, got {diffusion!r}")
        if diffusion.dimension != drift.dimension:
            raise ValueError(
                f"stochastic flow: the diffusion has {diffusion.dimension} rows but the drift "
                f"is {drift.dimension}D")
        self.drift = drift
        self.diffusion = diffusion
        self.dimension = drift.dimension
        self.noise_dimension = diffusion.noise_dimension
        self.is_uniform = drift.is_uniform
        self.is_steady = drift.is_steady
        self.is_affine = drift.is_affine
        self.time_vectorized = drift.time_vectorized
        self.name = f"{drift.name} + {diffusion.name} diffusion"

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        return self.drift.obstacles

    def velocity(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        return self.drift.velocity(x, t)

    def jacobian(self, x: ArrayLike, t: float, *, h: float = 1e-6) -> NDArray[np.float64]:
        return self.drift.jacobian(x, t, h=h)

    def speed_bound(self, domain: Box | None = None) -> float:
        """The drift's bound: |F| <= w_bar (the noise has no bound)."""
        return self.drift.speed_bound(domain)

    def displacement(self, t0: float, t1: float) -> NDArray[np.float64]:
        return self.drift.displacement(t0, t1)
