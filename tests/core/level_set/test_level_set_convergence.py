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
