"""The Cartesian grid on which the level-set functions live (nodes include the box edges).

:meth:`Grid.interpolate` and :meth:`Grid.gradient` are the dimension-generic numpy
reference. :meth:`Grid.sample` and :meth:`Grid.sample_gradient` are compiled versions for
the per-step capture test and the path backtracking, which evaluate a few hundred points
(or one) per call: they repeat the reference's floating-point operations in the same order,
so they return the same bits (tested), in any dimension.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..domain import Box


@dataclass(frozen=True)
class Grid:
    """Nodes ``lower + k * spacing``, ``k = 0 .. shape - 1`` along every axis.

    Node arrays are indexed ``[i, j(, k)]`` with ``i`` along x (``indexing="ij"``).
    """

    lower: tuple[float, ...]
    upper: tuple[float, ...]
    shape: tuple[int, ...]

    def __post_init__(self) -> None:
        if not (len(self.lower) == len(self.upper) == len(self.shape)):
            raise ValueError("grid: lower, upper and shape must have the same length")
        if any(n < 8 for n in self.shape):
            raise ValueError(f"grid: need at least 8 nodes per axis, got {self.shape}")
        if any(not hi > lo for lo, hi in zip(self.lower, self.upper)):
            raise ValueError("grid: every upper bound must exceed its lower bound")

    @classmethod
    def from_box(cls, box: Box, shape: int | tuple[int, ...]) -> Grid:
        if isinstance(shape, int):
            shape = (shape,) * box.dimension
        return cls(tuple(map(float, box.lower)), tuple(map(float, box.upper)),
                   tuple(int(n) for n in shape))

    @property
    def dimension(self) -> int:
        return len(self.shape)

    @cached_property
    def spacing(self) -> NDArray[np.float64]:
        """Node spacing per axis, shape ``(d,)`` [m]."""
        return np.array([(hi - lo) / (n - 1) for lo, hi, n in
                         zip(self.lower, self.upper, self.shape)])

    @property
    def min_spacing(self) -> float:
        return float(self.spacing.min())

    @cached_property
    def axes(self) -> tuple[NDArray[np.float64], ...]:
        return tuple(np.linspace(lo, hi, n) for lo, hi, n in
                     zip(self.lower, self.upper, self.shape))

    @cached_property
    def points(self) -> NDArray[np.float64]:
        """Node coordinates, shape ``shape + (d,)``."""
        return np.stack(np.meshgrid(*self.axes, indexing="ij"), axis=-1)

    def contains(self, x: ArrayLike) -> NDArray[np.bool_]:
        p = np.asarray(x, dtype=float)
        return np.all((p >= np.array(self.lower) - 1e-12)
                      & (p <= np.array(self.upper) + 1e-12), axis=-1)

    def interpolate(self, values: NDArray[np.float64], x: ArrayLike) -> NDArray[np.float64]:
        """Multilinear interpolation of node ``values`` (shape ``shape + extra``) at ``x``.

        ``x`` has shape ``(..., d)``; points outside the box are clamped to it. Returns
        shape ``x.shape[:-1] + extra``.
        """
        p = np.asarray(x, dtype=float)
        d = self.dimension
        s = (p - np.array(self.lower)) / self.spacing
        n = np.array(self.shape)
        s = np.clip(s, 0.0, n - 1.0)
        i0 = np.minimum(np.floor(s).astype(int), n - 2)
        f = s - i0
        extra = values.shape[d:]
        out = np.zeros(p.shape[:-1] + extra)
        for corner in range(2**d):
            bits = [(corner >> k) & 1 for k in range(d)]
            weight = np.ones(p.shape[:-1])
            idx = []
            for k, b in enumerate(bits):
                weight = weight * (f[..., k] if b else 1.0 - f[..., k])
                idx.append(i0[..., k] + b)
            out += weight.reshape(weight.shape + (1,) * len(extra)) * values[tuple(idx)]
        return out

    def gradient(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        """Second-order finite-difference gradient, shape ``shape + (d,)``."""
        g = np.gradient(values, *self.spacing, edge_order=2)
        return np.stack(g if isinstance(g, (list, tuple)) else [g], axis=-1)

    @cached_property
    def kernel_args(self) -> tuple[NDArray[np.int64], NDArray[np.float64],
                                   NDArray[np.float64]]:
        """``(shape, lower, spacing)`` as arrays, the grid as the compiled kernels take it."""
        return (np.array(self.shape, np.int64), np.array(self.lower, float),
                np.ascontiguousarray(self.spacing))

    @cached_property
    def axes_array(self) -> NDArray[np.float64]:
        """:attr:`axes` as one array ``(d, max(shape))`` (rows padded with nan)."""
        out = np.full((self.dimension, max(self.shape)), np.nan)
        for k, a in enumerate(self.axes):
            out[k, :len(a)] = a
        return out

    def sample(self, values: NDArray[np.floating], x: ArrayLike) -> NDArray[np.float64]:
        """:meth:`interpolate` of scalar node ``values`` (float64 or float32, grid shape) at
        points ``x`` of shape ``(..., d)``; returns shape ``x.shape[:-1]``, bit-identical
        (for finite values)."""
        shape, lower, spacing = self.kernel_args
        p = np.asarray(x, dtype=float)
        out = np.empty(p.shape[:-1])
        _interp_kernel(_flat(values), shape, lower, spacing,
                       np.ascontiguousarray(p.reshape(-1, self.dimension)), out.reshape(-1))
        return out

    def sample_gradient(self, values: NDArray[np.floating], x: NDArray[np.float64]
                        ) -> NDArray[np.float64]:
        """``interpolate(gradient(values), x)`` at one point ``x`` (shape ``(d,)``) without
        differentiating the whole grid: the :func:`numpy.gradient` formulas (second-order
        one-sided at the walls) at the ``2^d`` corner nodes only; bit-identical (for finite
        values)."""
        shape, lower, spacing = self.kernel_args
        out = np.empty(self.dimension)
        _grad_interp_kernel(_flat(values), shape, lower, spacing,
                            np.ascontiguousarray(x, dtype=float), out)
        return out


def _flat(values: NDArray[np.floating]) -> NDArray[np.floating]:
    v = np.ascontiguousarray(values)
    if v.dtype != np.float32:
        v = v.astype(np.float64, copy=False)
    return v.reshape(-1)


@nb.njit(cache=True)
def strides(shape):  # pragma: no cover - compiled
    """C-order strides (in elements) of an array of ``shape``."""
    d = len(shape)
    stride = np.ones(d, np.int64)
    for k in range(d - 2, -1, -1):
        stride[k] = stride[k + 1] * shape[k + 1]
    return stride


@nb.njit(cache=True, inline="always")
def cell_scratch(d):  # pragma: no cover - compiled
    """Work arrays of :func:`corner_weights` in ``d`` dimensions: cell index, fractions,
    the 2^d corner weights and flat corner indices."""
    return np.empty(d, np.int64), np.empty(d), np.empty(1 << d), np.empty(1 << d, np.int64)


@nb.njit(cache=True, inline="always")
def corner_weights(x, shape, lower, spacing, stride, i0, f, w, idx):  # pragma: no cover
    """Weights ``w`` and flat indices ``idx`` (length ``2^d``) of the multilinear
    interpolation at ``x``, computed as :meth:`Grid.interpolate` does (``i0``, ``f``:
    scratch of length d). The value is then ``sum_c w[c] values[idx[c]]`` in order."""
    d = len(shape)
    for k in range(d):
        s = (x[k] - lower[k]) / spacing[k]
        s = min(max(s, 0.0), shape[k] - 1.0)
        i0[k] = min(np.int64(np.floor(s)), shape[k] - 2)
        f[k] = s - i0[k]
    for corner in range(1 << d):
        wc = 1.0
        ic = 0
        for k in range(d):
            b = (corner >> k) & 1
            wc = wc * (f[k] if b else 1.0 - f[k])
            ic += (i0[k] + b) * stride[k]
        w[corner] = wc
        idx[corner] = ic


@nb.njit(cache=True, inline="always")
def weighted(values, w, idx):  # pragma: no cover - compiled
    """``sum_c w[c] values[idx[c]]``, summed in corner order from 0 (as the reference)."""
    acc = 0.0
    for c in range(len(w)):
        acc += w[c] * np.float64(values[idx[c]])
    return acc


@nb.njit(cache=True)
def _interp_kernel(values, shape, lower, spacing, x, out):  # pragma: no cover - compiled
    """Multilinear interpolation of flat C-order ``values`` at the rows of ``x``."""
    d = len(shape)
    stride = strides(shape)
    i0, f, w, idx = cell_scratch(d)
    for q in range(x.shape[0]):
        corner_weights(x[q], shape, lower, spacing, stride, i0, f, w, idx)
        out[q] = weighted(values, w, idx)


@nb.njit(cache=True)
def _grad_interp_kernel(values, shape, lower, spacing, x, out):  # pragma: no cover
    """``out[j]`` = interpolated d phi / d x_j at ``x``, gradient by numpy's formulas."""
    d = len(shape)
    stride = strides(shape)
    i0, f, w, idx = cell_scratch(d)
    corner_weights(x, shape, lower, spacing, stride, i0, f, w, idx)
    for j in range(d):
        out[j] = 0.0
    for corner in range(1 << d):
        n = idx[corner]
        for j in range(d):
            m = i0[j] + ((corner >> j) & 1)
            dx = spacing[j]
            st = stride[j]
            if m == 0:
                g = (-1.5 / dx * np.float64(values[n]) + 2.0 / dx * np.float64(values[n + st])
                     + -0.5 / dx * np.float64(values[n + 2 * st]))
            elif m == shape[j] - 1:
                g = (0.5 / dx * np.float64(values[n - 2 * st])
                     + -2.0 / dx * np.float64(values[n - st])
                     + 1.5 / dx * np.float64(values[n]))
            else:
                g = (np.float64(values[n + st]) - np.float64(values[n - st])) / (2.0 * dx)
            out[j] += w[corner] * g
