"""Zermelo extremals: analytic fronts and agreement with the level-set fronts."""

from __future__ import annotations

import numpy as np

from pe_ros.core.capture_game.reachability_examples import rankine_flow
from pe_ros.core.capture_game.zermelo_extremals import inside_polygon, shoot_extremals
from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.level_set import LevelSetSettings, propagate
from pe_ros.core.level_set.grid import Grid


def test_uniform_flow_extremals_are_translated_circle() -> None:
    fan = shoot_extremals(UniformFlow([0.3, -0.2]), [1.0, 2.0], 1.5, 0.0, [2.0], n_headings=64)
    r = np.linalg.norm(fan.positions[0] - (np.array([1.0, 2.0]) + [0.6, -0.4]), axis=-1)
    np.testing.assert_allclose(r, 3.0, atol=1e-10)


def test_inside_polygon_square() -> None:
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    assert inside_polygon([[0.5, 0.5], [1.5, 0.5]], sq).tolist() == [True, False]


def test_level_set_front_agrees_with_extremals_in_rankine_flow() -> None:
    flow = rankine_flow()
    fan = shoot_extremals(flow, [13.0, 13.0], 1.5, 0.0, [1.5], n_headings=90)
    g = Grid.from_box(Box((0.0, 0.0), (25.0, 25.0)), 101)
    phi, _ = propagate(flow, g, np.array([13.0, 13.0]), 1.5, 1.5,
                       LevelSetSettings(grid_shape=101, reinit_every=0))
    v = g.interpolate(phi, fan.positions[0])
    assert np.max(np.abs(v)) < 0.5 * g.min_spacing
