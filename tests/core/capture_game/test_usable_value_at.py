"""``psi`` at a point on the fields' Catmull-Rom interpolants (:func:`usable_value_at`), the
witness of the 3D capture test's skipped steps (:func:`~.propagation.advance_fronts`;
issue 13, goal b).

Independent references: the Catmull-Rom (Keys, a = -1/2) interpolant reproduces
quadratics exactly, so on quadratic fields ``psi`` at any point away from the walls is the
closed form; at a node it is the node's value (an interpolant). And the sub-cell test's
polish (:func:`~.usable_set.usable_margin_subcell`) minimises the same function, so its
value is never above ``psi`` at the point it returns."""

from __future__ import annotations

import numpy as np

from pe_ros.core.capture_game.usable_set import (
    polish_from_point,
    usable_margin_subcell,
    usable_value_at,
)
from pe_ros.core.domain import Box
from pe_ros.core.level_set.grid import Grid

GRID = Grid.from_box(Box((0.0, 0.0, 0.0), (2.0, 3.0, 2.5)), (21, 25, 19))


def _quadratic(X: np.ndarray, c, a) -> np.ndarray:
    """``sum_k a_k (X_k - c_k)^2 - 0.2``: a quadratic (an ellipsoid's level function)."""
    return np.sum(np.asarray(a) * (X - np.asarray(c)) ** 2, axis=-1) - 0.2


def test_quadratic_fields_give_the_closed_form_away_from_the_walls() -> None:
    """Random points at least 2 cells inside: ``max(f_E, r - min_i f_P^i)`` of the
    quadratics themselves, to rounding. Catches a wrong stencil origin, weights or patch
    offset (each gives O(h) errors on a curved field)."""
    rng = np.random.default_rng(7)
    ce, ae = (1.0, 1.4, 1.2), (1.0, 0.7, 1.3)
    cps = [((0.6, 1.0, 1.0), (0.9, 1.1, 0.8)), ((1.5, 2.0, 1.4), (1.2, 0.6, 1.0))]
    pts = GRID.points
    phi_e = _quadratic(pts, ce, ae)
    phi_ps = [_quadratic(pts, c, a) for c, a in cps]
    lo = np.array(GRID.lower) + 2 * np.array(GRID.spacing)
    hi = np.array(GRID.upper) - 2 * np.array(GRID.spacing)
    r = 0.05
    for x in rng.uniform(lo, hi, (200, 3)):
        exact = max(_quadratic(x, ce, ae), r - min(_quadratic(x, c, a) for c, a in cps))
        assert abs(usable_value_at(GRID, phi_e, phi_ps, r, x) - exact) < 1e-12


def test_at_a_node_and_at_the_walls_it_is_the_node_value() -> None:
    """At nodes (corners, faces and inside) ``psi`` is the nodes' own ``max(phi_E, r -
    min_i phi_P^i)`` to rounding (a node's cell offset is computed, not exactly 0 or 1);
    catches a stencil clipped wrongly at a wall (an O(1) error on these random fields)."""
    rng = np.random.default_rng(11)
    phi_e = rng.standard_normal(GRID.shape)
    phi_ps = [rng.standard_normal(GRID.shape) for _ in range(3)]
    r = 0.1
    psi = np.maximum(phi_e, r - np.minimum.reduce(phi_ps))
    nodes = [(0, 0, 0), (20, 24, 18), (0, 12, 18), (10, 0, 9), (20, 5, 0), (7, 13, 11)]
    for ijk in nodes:
        x = GRID.points[ijk]
        assert abs(usable_value_at(GRID, phi_e, phi_ps, r, x) - psi[ijk]) < 1e-12


def test_the_sub_cell_minimum_is_not_above_psi_at_its_own_point() -> None:
    """A thin pocket between a ball and two pursuers' balls: the polished minimum equals
    ``psi`` at the point it returns (the same function), to the polish's tolerance.
    Catches a witness read from other interpolants than the test's."""
    pts = GRID.points
    phi_e = np.linalg.norm(pts - np.array([1.0, 1.5, 1.2]), axis=-1) - 0.5
    ps = [np.linalg.norm(pts - np.array(c), axis=-1) - 0.42
          for c in ((0.6, 1.5, 1.2), (1.4, 1.5, 1.2))]
    m, x, polished = usable_margin_subcell(GRID, phi_e, ps, 0.05)
    assert polished
    assert abs(usable_value_at(GRID, phi_e, ps, 0.05, x) - m) < 1e-12


def test_a_polish_from_a_point_goes_down_to_the_pockets_minimum() -> None:
    """:func:`polish_from_point` from points around a thin pocket (its minimum is a ring
    about the x axis: no single point): never above ``psi`` at its start, ``psi`` at the
    point it returns, inside the pocket, and from the whole test's minimiser not above the
    test's value. Catches a polish started elsewhere than ``x`` (it could end above the
    start) and a value that is not the returned point's."""
    pts = GRID.points
    phi_e = np.linalg.norm(pts - np.array([1.0, 1.5, 1.2]), axis=-1) - 0.5
    ps = [np.linalg.norm(pts - np.array(c), axis=-1) - 0.42
          for c in ((0.6, 1.5, 1.2), (1.4, 1.5, 1.2))]
    r = 0.05
    m, x_m, _ = usable_margin_subcell(GRID, phi_e, ps, r)
    rng = np.random.default_rng(5)
    for x0 in x_m + rng.uniform(-0.15, 0.15, (8, 3)):
        v, x = polish_from_point(GRID, phi_e, ps, r, x0)
        assert v <= usable_value_at(GRID, phi_e, ps, r, x0)
        assert abs(usable_value_at(GRID, phi_e, ps, r, x) - v) < 1e-12
        assert m - 1e-3 < v < 0.0
    v, _ = polish_from_point(GRID, phi_e, ps, r, x_m)
    assert v <= m
