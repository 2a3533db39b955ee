"""Grid refinement of the level-set front at the schemes' orders (issue #4, eq. 94).

Exact solution for a constant flow: the disk of radius u_bar t moved by w t. All grids
start from the same exact disk at t_init = 0.5 s, so the error measured is the
propagation's. The study with a fourth grid (401) is ``benchmarks/level_set_convergence.py``
(README table); there WENO5's order falls to ~2.3 between 201 and 401 because the error
(1e-4 m) reaches the bilinear interpolation of the measurement itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.level_set import LevelSetSettings, propagate
from pe_ros.core.level_set.accuracy import front_error
from pe_ros.core.level_set.grid import Grid

BOX = Box((0.0, 0.0), (25.0, 25.0))
C, W = np.array([12.5, 12.5]), np.array([0.3, -0.2])
U, T_INIT, T_END = 1.5, 0.5, 3.0


def _errors(scheme: str, rk: int, sizes: tuple[int, ...]) -> list[float]:
    out = []
    for n in sizes:
        g = Grid.from_box(BOX, n)
        s = LevelSetSettings(grid_shape=n, scheme=scheme, rk_order=rk, reinit_every=0)
        phi, _ = propagate(UniformFlow(W), g, C, U, T_END, s, t_init=T_INIT)
        out.append(front_error(g, phi, C + W * T_END, U * T_END))
    return out


# nominal order of the slower of space and time (RK3 caps WENO5 at 3); measured at
# 51 -> 101 -> 201: first 1.23, 1.35; ENO2 2.05, 2.24; WENO5 2.83, 3.97
@pytest.mark.parametrize("scheme, rk, nominal", [("first", 1, 1), ("eno2", 2, 2),
                                                 ("weno5", 3, 3)])
def test_front_error_converges_at_the_scheme_order(scheme: str, rk: int, nominal: int
                                                   ) -> None:
    sizes = (51, 101, 201)
    errs = _errors(scheme, rk, sizes)
    orders = [math.log2(a / b) for a, b in zip(errs, errs[1:])]
    assert all(o > nominal - 0.25 for o in orders), (errs, orders)
    # within one cell at the default grid's spacing or finer (101 / 201 here)
    h = [25.0 / (n - 1) for n in sizes]
    if scheme != "first":
        assert errs[1] < h[1] and errs[2] < h[2]


def test_error_measure_sees_a_shifted_circle() -> None:
    g = Grid.from_box(BOX, 101)
    phi = np.linalg.norm(g.points - C, axis=-1) - 4.0
    # the exact distance, bilinearly interpolated: error ~ h^2 / (8 R) (0.002 m here)
    bound = g.min_spacing ** 2 / (4 * 4.0)
    assert front_error(g, phi, C, 4.0) < bound
    assert front_error(g, phi, C, 4.1) == pytest.approx(0.1, abs=bound)


def _fast_errors(sizes: tuple[int, ...], t_init: float | None, **overrides: object
                 ) -> list[float]:
    out = []
    for n in sizes:
        g = Grid.from_box(BOX, n)
        s = LevelSetSettings.fast(grid_shape=n, **overrides)
        phi, _ = propagate(UniformFlow(W), g, C, U, T_END, s, t_init=t_init)
        out.append(front_error(g, phi, C + W * T_END, U * T_END))
    return out


def test_fast_preset_error_shrinks_with_the_grid_from_its_own_start() -> None:
    """The ``fast`` preset as the game runs it (its start disk 1.5 cells wide, ENO2 + RK2
    on the 6-cell band, re-initialised every 10 steps): 0.073 -> 0.040 m from 101 to 201
    (issue 17). Catches a preset whose error stalls with the grid: without the
    re-initialisation the same preset gives 0.143 -> 0.124 m (a start disk a fixed number
    of cells wide keeps the edge of its flat interior - the viscosity solution does not go
    below the disk's minimum - that many cells behind the front, inside the stencil, so
    the error per step is fixed in cells and the total fixed in metres)."""
    e101, e201 = _fast_errors((101, 201), None)
    assert e101 / e201 > 1.5, (e101, e201)


def test_band_eno2_converges_from_one_start_disk() -> None:
    """ENO2 + RK2 on the 6-cell band from the same 0.75 m disk on both grids and without
    re-initialisation (the fair benchmark's start): 0.041 -> 0.0145 m. Catches an error of
    the band itself that does not shrink with the grid (a band thinner than the stencil,
    stale off-band values), which the preset test's re-initialisation could mask."""
    e101, e201 = _fast_errors((101, 201), T_INIT, reinit_every=0)
    assert e101 / e201 > 2.2, (e101, e201)
