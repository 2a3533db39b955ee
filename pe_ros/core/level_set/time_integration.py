"""TVD (strong-stability-preserving) Runge-Kutta steps of Shu & Osher (1988).

``rhs(phi, t)`` returns ``d phi / dt``; the step is a pure function of ``(phi, t, dt)``.
Orders 1 (forward Euler), 2 (Heun) and 3 (SSP-RK3). The propagator chooses ``dt`` from the
CFL condition ``dt = cfl / max_rate`` (:func:`cfl_time_step`), re-evaluated every step, and
evaluates the flow once per :func:`stage_times` entry for all fronts. The dense path steps
with :func:`tvd_rk_step`; the narrow band fuses the same stages, in the Shu-Osher form
``a phi^n + (1 - a) (phi^(i) + dt L)``, into one kernel (:func:`.narrow_band.band_stage`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

Rhs = Callable[[NDArray[np.float64], float], NDArray[np.float64]]
ORDERS = (1, 2, 3)


def cfl_time_step(max_rate: float, cfl: float, *, remaining: float | None = None) -> float:
    """Largest stable step ``cfl / max_rate`` clipped to ``remaining`` (> 0)."""
    dt = cfl / max_rate if max_rate > 0 else np.inf
    if remaining is not None:
        dt = min(dt, remaining)
    if not np.isfinite(dt):
        raise ValueError("time step: no motion anywhere and no end time given")
    return float(dt)


def stage_times(t: float, dt: float, order: int) -> tuple[float, ...]:
    """The times at which :func:`tvd_rk_step` of ``order`` from ``t`` evaluates ``rhs``."""
    return ((t,), (t, t + dt), (t, t + dt, t + 0.5 * dt))[ORDERS.index(order)]


def tvd_rk_step(rhs: Rhs, phi: NDArray[np.float64], t: float, dt: float,
                order: int = 3, *, first_rhs: NDArray[np.float64] | None = None
                ) -> NDArray[np.float64]:
    """One TVD-RK step of ``order`` (1, 2 or 3). ``first_rhs`` reuses ``rhs(phi, t)``."""
    k1 = rhs(phi, t) if first_rhs is None else first_rhs
    p1 = phi + dt * k1
    if order == 1:
        return p1
    if order == 2:
        return 0.5 * (phi + p1 + dt * rhs(p1, t + dt))
    if order == 3:
        p2 = 0.75 * phi + 0.25 * (p1 + dt * rhs(p1, t + dt))
        return phi / 3.0 + 2.0 / 3.0 * (p2 + dt * rhs(p2, t + 0.5 * dt))
    raise ValueError(f"TVD-RK order must be one of {ORDERS}, got {order}")
