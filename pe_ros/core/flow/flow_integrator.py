"""Advance vehicles over one step of dX/dt = u + w(X, t) with u held constant (eq. 1).

The fleet simulator holds each command for one fixed step, so the only error source is the
flow. For uniform flows w = w(t) the step is exact up to quadrature:
X(t + dt) = X + u dt + int_t^{t+dt} w. Otherwise all moving vehicles are integrated together
with an adaptive 8th-order Runge-Kutta (DOP853) at tight tolerances - not Euler on w.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .flow_field import FlowField


def advance(
    positions: NDArray[np.float64],
    controls: NDArray[np.float64],
    t: float,
    dt: float,
    flow: FlowField,
    *,
    in_flow: NDArray[np.bool_] | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> NDArray[np.float64]:
    """Positions after ``dt`` seconds.

    positions, controls: ``(n, d)``; ``in_flow``: ``(n,)`` mask of vehicles the flow acts on
    (chapter 2 targets are not affected by the wind, eq. 6); default all.
    """
    x0 = np.asarray(positions, dtype=float)
    u = np.asarray(controls, dtype=float)
    n, d = x0.shape
    mask = np.ones(n, dtype=bool) if in_flow is None else np.asarray(in_flow, dtype=bool)
    out = x0 + u * dt
    if dt == 0.0 or not mask.any():
        return out
    if flow.is_uniform:
        out[mask] += flow.displacement(t, t + dt)
        return out
    # imported here: scipy.integrate costs ~1 s cold, and the bag tools that import this
    # module through core.sim never integrate (issue 17's cold `replay --to-rrd`)
    from scipy.integrate import solve_ivp

    sub_x, sub_u = x0[mask], u[mask]

    def rhs(s: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        p = y.reshape(-1, d)
        return (sub_u + flow.velocity(p, s)).ravel()

    sol = solve_ivp(rhs, (t, t + dt), sub_x.ravel(), method="DOP853", rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"flow integration failed at t={t}: {sol.message}")
    out[mask] = sol.y[:, -1].reshape(-1, d)
    return out
