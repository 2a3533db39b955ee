"""The fronts' initial condition: the small-time reachable set, a drifted disk.

Eqs. (94)-(95) start from ``phi(X, t0) = |X - X0|``, a point that no grid resolves. The
fronts therefore start at ``t_init > t0`` from the reachable set of ``dX/dt = u + w`` with
``|u| <= u_bar`` after ``t_init - t0``: the disk of radius ``u_bar (t_init - t0)`` around
the start point carried by the flow (:func:`drift`), as a signed distance (eq. 93,
:func:`disk_sdf`). It is exact for a spatially uniform w and first-order accurate in
``t_init - t0`` otherwise; ``t_init`` is a cell or two of travel
(:attr:`.LevelSetSettings.initial_radius_cells`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..flow.flow_field import FlowField
from .grid import Grid


def drift(flow: FlowField, x0: NDArray[np.float64], t0: float, t1: float,
          substeps: int = 8) -> NDArray[np.float64]:
    """Position of a passive particle carried by the flow from ``t0`` to ``t1`` (RK4).

    Fixed-step classical RK4 (``substeps`` steps) for ``u = 0``. Not
    :func:`pe_ros.core.flow.flow_integrator.advance`, which integrates the same ODE with
    the exact displacement (uniform w) or adaptive DOP853: its result differs in the last
    bits for a uniform w and by the RK4 error otherwise, and would move every front."""
    x = np.asarray(x0, dtype=float).copy()
    h = (t1 - t0) / substeps
    t = t0
    for _ in range(substeps):
        k1 = flow.velocity(x, t)
        k2 = flow.velocity(x + 0.5 * h * k1, t + 0.5 * h)
        k3 = flow.velocity(x + 0.5 * h * k2, t + 0.5 * h)
        k4 = flow.velocity(x + h * k3, t + h)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
    return x


def disk_sdf(grid: Grid, center: NDArray[np.float64], radius: float) -> NDArray[np.float64]:
    """Signed distance of the disk ``|X - center| <= radius`` on the grid nodes."""
    return np.linalg.norm(grid.points - np.asarray(center, dtype=float), axis=-1) - radius
