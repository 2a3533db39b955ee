"""The start fields of a 3D narrow-band game computed on each player's box (issue 13, goal
b; docs/chapter5.md, "2026-12-18, second round: the live replan"): outside the box the
field is set to the level ``far`` it is known to exceed, so everything the solver reads is
the whole-grid field's, bit for bit."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pe_ros.core.capture_game import propagation
from pe_ros.core.capture_game.problem import problem_from_arrays
from pe_ros.core.capture_game.propagation import (
    ellipse_level,
    far_box_radius,
    small_time_ellipse,
    small_time_front,
)
from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import build_flow
from pe_ros.core.level_set import LevelSetSettings
from pe_ros.core.level_set.front_propagator import FrontPropagator
from pe_ros.core.level_set.grid import Grid

BOX3 = Box((0.0, 0.0, 0.0), (4.0, 3.0, 3.0))
#: a steady strain plus rotation: the start ellipses are not balls (M != I)
A = [[0.3, -0.5, 0.1], [0.5, -0.2, 0.0], [0.1, 0.2, -0.1]]


def test_far_box_radius_bounds_the_level_from_below() -> None:
    """Brute force over random ellipses and points: every point farther than
    ``far_box_radius`` from the centre has level >= far. Catches a bound that drops a
    singular value of M (a box too small for a strained ellipse: nodes below ``far`` would
    be filled and the band's first step would start from a wrong field)."""
    rng = np.random.default_rng(7)
    for _ in range(50):
        M = np.eye(3) + 0.4 * rng.standard_normal((3, 3))
        if np.linalg.svd(M, compute_uv=False).min() < 0.2:
            continue
        rho, far = rng.uniform(0.05, 0.5), rng.uniform(0.1, 1.0)
        R = far_box_radius(M, rho, far)
        d = rng.standard_normal((2000, 3))
        d /= np.linalg.norm(d, axis=1)[:, None]
        pts = d * (R * rng.uniform(1.0, 1.5, (2000, 1)))
        assert ellipse_level(pts, np.zeros(3), M, rho).min() >= far


@pytest.mark.parametrize("x0", [(2.0, 1.5, 1.5), (0.15, 2.9, 0.05)])
def test_start_field_on_its_box_is_the_whole_grid_field_below_far(x0) -> None:
    """A start in the middle and one at a corner of the grid (the box clipped to it): the
    field equals the whole-grid one bit for bit wherever that is below ``far``, and is at
    least ``far`` elsewhere. Catches a box not clipped at the grid's edge (the corner start:
    negative slice bounds wrap around), a box that leaves out the band around the ellipse
    (the bound itself is checked above), and box-wise arithmetic that differs from the
    whole grid's in the last bit."""
    flow = build_flow("affine", {"A": A, "center": [2.0, 1.5, 1.5]})
    settings = LevelSetSettings.fast(grid_shape=(41, 31, 31), band_cells=5.0)
    prop = FrontPropagator(Grid.from_box(BOX3, settings.grid_shape), flow, settings)
    far = 0.5
    whole = small_time_front(prop, flow, np.array(x0), 1.0, 0.0, 0.06)
    boxed = small_time_front(prop, flow, np.array(x0), 1.0, 0.0, 0.06, far=far)
    below = whole < far
    assert below.sum() > 100 and (~below).sum() > 1000     # both parts are exercised
    assert np.array_equal(boxed[below], whole[below])
    assert boxed[~below].min() >= far
    # the box is the point: most of the grid is not computed (filled exactly with far)
    assert (boxed == far).mean() > 0.5


def _game(r: float) -> object:
    flow = build_flow("affine", {"A": A, "center": [2.0, 1.5, 1.5]})
    return problem_from_arrays(flow, BOX3, [(0.7, 1.2, 1.5), (3.3, 2.2, 1.1)], 2.0,
                               (2.0, 1.6, 1.6), 1.0, horizon=3.0, capture_radius=r)


@pytest.mark.parametrize("r", [0.0, 0.25])
def test_game_with_boxed_start_fields_is_the_whole_grid_game(r, monkeypatch) -> None:
    """A 3D narrow-band game (point capture and r = 0.25 m) solved with the boxed start
    fields and with the whole-grid ones (``_far_level`` forced to ``None``): T, X_f, the
    steps, the fields at T, the roles and the paths equal bit for bit. Catches a ``far``
    below what the capture test at t_init reads (psi = max(phi_E, r - min phi_P) with a
    pursuer's filled value winning where its true value would not) and a fill that reaches
    the band's first step unclamped (the history's first snapshot and the paths from it)."""
    settings = LevelSetSettings.fast(grid_shape=(33, 25, 25), scheme="weno5", rk_order=2,
                                     cfl=0.75, band_cells=5.0)
    prob = _game(r)
    boxed = solve_capture_game(prob, settings)
    monkeypatch.setattr(propagation, "_far_level", lambda *a, **k: None)
    whole = solve_capture_game(prob, settings)
    assert boxed.captured and whole.captured
    assert boxed.capture_time == whole.capture_time
    assert np.array_equal(boxed.capture_point, whole.capture_point)
    assert boxed.steps == whole.steps and boxed.roles == whole.roles
    assert boxed.fields.keys() == whole.fields.keys()
    for k in whole.fields:
        assert np.array_equal(boxed.fields[k], whole.fields[k])
    assert boxed.paths.keys() == whole.paths.keys()
    for k in whole.paths:
        assert np.array_equal(boxed.paths[k].positions, whole.paths[k].positions)


def test_far_level_is_none_off_the_3d_band() -> None:
    """Dense 3D settings and 2D games keep the whole-grid start fields (2D bit for bit as
    before). Catches the boxed path taken where no band clamps the fields (the dense
    kernels would step from the filled values)."""
    prob = _game(0.25)
    dense = LevelSetSettings.fast(grid_shape=(17, 13, 13), band_cells=float("inf"))
    grid = Grid.from_box(BOX3, dense.grid_shape)
    prop = FrontPropagator(grid, prob.flow, dense)
    assert propagation._far_level(prob, dense, prop, 0.05) is None
    band = replace(dense, band_cells=5.0)
    prop_b = FrontPropagator(grid, prob.flow, band)
    far = propagation._far_level(prob, band, prop_b, 0.05)
    _, M, rho = small_time_ellipse(prob.flow, np.array(prob.evader.position), 1.0, 0.0, 0.05)
    assert far is not None and far >= 5.0 * grid.min_spacing
    assert far >= prob.capture_radius + rho + 8.0 * grid.min_spacing
