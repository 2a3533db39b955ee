"""The dense step of :class:`FrontPropagator` is :func:`tvd_rk_step` front by front, with
the flow evaluated once per stage time for all fronts."""

from __future__ import annotations

import numpy as np
import pytest

from pe_ros.core.flow.flow_field import FlowField
from pe_ros.core.level_set import FrontPropagator, LevelSetSettings
from pe_ros.core.level_set.grid import Grid
from pe_ros.core.level_set.time_integration import stage_times, tvd_rk_step


class RecordingSwirl(FlowField):
    """An unsteady swirl that records the times it is evaluated at."""

    is_steady = False

    def __init__(self) -> None:
        self.times: list[float] = []

    def velocity(self, x, t):  # type: ignore[no-untyped-def]
        self.times.append(t)
        p = np.asarray(x, dtype=float) - 5.0
        return np.stack([0.3 * np.cos(t) - 0.1 * p[..., 1], 0.3 * np.sin(t) + 0.1 * p[..., 0]],
                        axis=-1)

    def speed_bound(self, domain=None) -> float:  # type: ignore[no-untyped-def]
        return 1.5


@pytest.mark.parametrize("order", [1, 2, 3])
@pytest.mark.parametrize("use_numba", [True, False])
def test_dense_step_is_tvd_rk_step_per_front_with_one_flow_per_stage(order, use_numba) -> None:
    g = Grid((0.0, 0.0), (10.0, 10.0), (41, 41))
    s = LevelSetSettings(grid_shape=41, scheme="weno5", rk_order=order, reinit_every=0,
                         use_numba=use_numba)
    flow = RecordingSwirl()
    prop = FrontPropagator(g, flow, s)
    phis = [prop.initial(np.array(c), r) for c, r in (((3.0, 4.0), 1.0), ((6.0, 6.0), 0.7),
                                                      ((5.0, 2.0), 1.3))]
    speeds = [prop.speed_field(u) for u in (1.0, 0.6, 0.8)]
    t = 0.4
    new, dt = prop.step(phis, speeds, t, 5.0)
    assert tuple(flow.times) == stage_times(t, dt, order)     # once per stage, all fronts
    act = prop.active(phis[0])
    for p, u, q in zip(phis, speeds, new):
        ref = tvd_rk_step(lambda x, tt, u=u: prop.rhs(x, u, flow.velocity(g.points, tt),
                                                      act)[0], p, t, dt, order)
        np.testing.assert_array_equal(q, ref)
