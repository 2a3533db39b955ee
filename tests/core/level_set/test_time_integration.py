"""TVD Runge-Kutta steps against an analytic solution, and where they evaluate the rhs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pe_ros.core.level_set.time_integration import (
    ORDERS,
    cfl_time_step,
    stage_times,
    tvd_rk_step,
)


def _rhs(phi: np.ndarray, t: float) -> np.ndarray:
    """d phi / dt = -2 t phi: phi(t) = phi(0) exp(-t^2) (the rhs depends on t, so a stage
    evaluated at the wrong time costs the order)."""
    return -2.0 * t * phi


def _solve(order: int, n: int) -> float:
    phi, t, dt = np.array([1.0]), 0.0, 1.0 / n
    for _ in range(n):
        phi = tvd_rk_step(_rhs, phi, t, dt, order)
        t += dt
    return float(abs(phi[0] - math.exp(-1.0)))


@pytest.mark.parametrize("order", ORDERS)
def test_tvd_rk_step_converges_at_its_order(order) -> None:
    e1, e2 = _solve(order, 40), _solve(order, 80)
    assert math.log2(e1 / e2) == pytest.approx(order, abs=0.15), (e1, e2)


@pytest.mark.parametrize("order", ORDERS)
def test_stage_times_are_where_the_step_evaluates_the_rhs(order) -> None:
    seen: list[float] = []

    def rhs(phi: np.ndarray, t: float) -> np.ndarray:
        seen.append(t)
        return _rhs(phi, t)

    tvd_rk_step(rhs, np.ones(3), 0.7, 0.3, order)
    assert tuple(seen) == stage_times(0.7, 0.3, order)
    seen.clear()
    tvd_rk_step(rhs, np.ones(3), 0.7, 0.3, order, first_rhs=_rhs(np.ones(3), 0.7))
    assert tuple(seen) == stage_times(0.7, 0.3, order)[1:]


def test_cfl_time_step_clips_to_the_end_and_refuses_no_motion_without_one() -> None:
    assert cfl_time_step(4.0, 0.5) == 0.125
    assert cfl_time_step(4.0, 0.5, remaining=0.1) == 0.1
    assert cfl_time_step(0.0, 0.5, remaining=0.1) == 0.1
    with pytest.raises(ValueError, match="no motion"):
        cfl_time_step(0.0, 0.5)
    with pytest.raises(ValueError, match="order"):
        tvd_rk_step(_rhs, np.ones(1), 0.0, 0.1, 4)
