"""The CFL rate of the compiled 3D step (``LevelSetSettings.cfl_rate``; issue 13, goal b):
``"axes"`` ``sum_i (u + |w_i|) / h_i`` and ``"directional"`` ``u |1/h|_2 + sum_i |w_i| /
h_i``, the least bound over unit normals ``n`` of the scheme's ``sum_i |u n_i + w_i| / h_i``
(Osher & Fedkiw's CFL condition for ``H = u |p| + p . w``, eq. 114).

References: the two formulas in numpy, and the bound itself sampled over normals (never
exceeded, and reached at ``n`` along ``1/h`` when ``w = 0``)."""

from __future__ import annotations

import numpy as np
import pytest

from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import build_flow
from pe_ros.core.level_set import LevelSetSettings
from pe_ros.core.level_set.front_propagator import FrontPropagator
from pe_ros.core.level_set.grid import Grid
from pe_ros.core.level_set.kernels_3d import rate_3d

H = np.array([0.5, 0.4, 0.25])


def _fields(seed: int, shape=(6, 7, 5)) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(0.0, 3.0, shape), rng.uniform(-4.0, 4.0, (*shape, 3))


def test_both_rates_are_their_formulas_on_every_node_or_on_a_band() -> None:
    """The kernel's max over all nodes and over a list of nodes against numpy's. Catches
    a mode code read the wrong way round and a rate that skips the listed nodes."""
    u, w = _fields(1)
    axes = ((u[..., None] + np.abs(w)) / H).sum(-1)
    directional = u * np.sqrt(np.sum(1.0 / H ** 2)) + (np.abs(w) / H).sum(-1)
    idx = np.array([3, 17, 40, 41, 150, 209], np.int64)
    for mode, ref in ((0, axes), (1, directional)):
        assert rate_3d(u, w, H, np.empty(0, np.int64), mode) == pytest.approx(ref.max(),
                                                                             rel=1e-15)
        assert rate_3d(u, w, H, idx, mode) == pytest.approx(ref.reshape(-1)[idx].max(),
                                                            rel=1e-15)


def test_the_directional_rate_bounds_the_schemes_rate_over_all_normals() -> None:
    """At random nodes, ``sum_i |u n_i + w_i| / h_i`` over 2000 random unit normals never
    exceeds the directional rate (the step is stable wherever the front points), and with
    ``w = 0`` the bound is reached at ``n = (1/h) / |1/h|``; the axis rate is larger by up
    to ``sqrt(3)`` in its ``u`` part. Catches a bound that is too small (an unstable step)
    or not the least one."""
    rng = np.random.default_rng(2)
    n = rng.standard_normal((2000, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    for _ in range(20):
        u = rng.uniform(0.1, 3.0)
        w = rng.uniform(-4.0, 4.0, 3)
        one = np.full((1, 1, 1), u)
        rate = rate_3d(one, w.reshape(1, 1, 1, 3), H, np.empty(0, np.int64), 1)
        assert (np.abs(u * n + w) / H).sum(-1).max() <= rate * (1 + 1e-12)
    u = 2.0
    nh = (1.0 / H) / np.linalg.norm(1.0 / H)
    still = rate_3d(np.full((1, 1, 1), u), np.zeros((1, 1, 1, 3)), H, np.empty(0, np.int64), 1)
    assert (np.abs(u * nh) / H).sum() == pytest.approx(still, rel=1e-14)
    axes = rate_3d(np.full((1, 1, 1), u), np.zeros((1, 1, 1, 3)), H, np.empty(0, np.int64), 0)
    assert axes / still == pytest.approx(np.sum(1 / H) / np.linalg.norm(1 / H), rel=1e-14)


def test_a_directional_step_is_longer_and_unknown_rates_or_2d_grids_are_refused() -> None:
    """The propagator's dt with each rate on one 3D step (the directional one longer by
    the ratio of the two rates), a misspelt rate refused by the settings and the
    directional rate refused where no 3D kernel runs (2D, numpy path)."""
    grid = Grid.from_box(Box((0.0, 0.0, 0.0), (2.0, 2.0, 2.0)), (17, 17, 17))
    flow = build_flow("uniform", {"velocity": [0.3, 0.0, 0.0]})
    phi = np.linalg.norm(grid.points - 1.0, axis=-1) - 0.4
    dts = {}
    for rate in ("axes", "directional"):
        s = LevelSetSettings.fast(grid_shape=17, band_cells=5.0, cfl_rate=rate)
        prop = FrontPropagator(grid, flow, s)
        _, dts[rate] = prop.step([phi], [prop.speed_field(1.0)], 0.0, 10.0)
    h = 2.0 / 16
    ratio = (3 * 1.0 + 0.3) / (np.sqrt(3) * 1.0 + 0.3)
    assert dts["directional"] / dts["axes"] == pytest.approx(ratio, rel=1e-12)
    assert dts["axes"] == pytest.approx(0.6 * h / (3 * 1.0 + 0.3), rel=1e-12)
    with pytest.raises(ValueError, match="cfl_rate"):
        LevelSetSettings(cfl_rate="diagonal")
    grid2 = Grid.from_box(Box((0.0, 0.0), (2.0, 2.0)), (17, 17))
    with pytest.raises(ValueError, match="compiled 3D kernels only"):
        FrontPropagator(grid2, build_flow("uniform", {"velocity": [0.0, 0.0]}),
                        LevelSetSettings.fast(grid_shape=17, cfl_rate="directional"))
    with pytest.raises(ValueError, match="compiled 3D kernels only"):
        FrontPropagator(grid, flow, LevelSetSettings.fast(grid_shape=17, use_numba=False,
                                                          band_cells=float("inf"),
                                                          cfl_rate="directional"))
