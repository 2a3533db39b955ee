"""Sampling a flow on a regular Cartesian grid (what the flow server publishes)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..domain import Box
from .flow_field import FlowField


def grid_axes(domain: Box, shape: tuple[int, ...]) -> list[NDArray[np.float64]]:
    """Node coordinates along each axis, endpoints included."""
    return [np.linspace(lo, hi, n) for lo, hi, n in zip(domain.lower, domain.upper, shape)]


def sample_on_grid(
    flow: FlowField, domain: Box, shape: tuple[int, ...], t: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(origin (d,), spacing (d,), values shape + (d,)) of w at time t."""
    axes = grid_axes(domain, shape)
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    origin = np.array(domain.lower, dtype=float)
    spacing = np.array([(hi - lo) / (n - 1) for lo, hi, n in
                        zip(domain.lower, domain.upper, shape)])
    return origin, spacing, flow.velocity(pts, t)
