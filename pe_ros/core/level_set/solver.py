"""The front door: one vehicle's reachable set at a given time (eq. 94).

:func:`propagate` builds a :class:`.FrontPropagator`, starts from the small-time solution
(:mod:`.initial_front`) and steps to ``t_end``. Several fronts advanced together (the
capture game, section 4.4) use :class:`.FrontPropagator` directly.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..flow.flow_field import FlowField
from .front_propagator import FrontPropagator
from .grid import Grid
from .initial_front import drift
from .settings import LevelSetSettings


def propagate(flow: FlowField, grid: Grid, start: NDArray[np.float64], u_bar: float,
              t_end: float, settings: LevelSetSettings, *, t_init: float | None = None,
              obstacle_distance: NDArray[np.float64] | None = None
              ) -> tuple[NDArray[np.float64], int]:
    """Reachable set of one vehicle at ``t_end`` (phi on the nodes, steps taken).

    Starts from the small-time solution (:mod:`.initial_front`): a disk of radius
    ``u_bar t_init`` around the start point moved by the flow (RK4 over ``[0, t_init]``).
    """
    prop = FrontPropagator(grid, flow, settings, obstacle_distance)
    if t_init is None:
        t_init = settings.initial_radius_cells * grid.min_spacing / u_bar
    c = drift(flow, np.asarray(start, float), 0.0, t_init)
    phi = prop.initial(c, u_bar * t_init)
    u = prop.speed_field(u_bar)
    t = t_init
    while t < t_end - 1e-12:
        (phi,), dt = prop.step([phi], [u], t, t_end)
        t += dt
    return phi, prop.steps
