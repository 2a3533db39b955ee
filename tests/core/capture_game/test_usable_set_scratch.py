"""The 3D capture test with buffers kept across the steps (:class:`MarginScratch`; issue 13,
goal b; docs/chapter5.md, "2026-12-18, second round: the live replan"): the same margin,
point and polish flag bit for bit as with fresh arrays."""

from __future__ import annotations

import numpy as np

from pe_ros.core.capture_game.usable_set import MarginScratch, usable_margin_subcell
from pe_ros.core.domain import Box
from pe_ros.core.level_set.grid import Grid


def _ball(grid: Grid, c, rho: float) -> np.ndarray:
    return np.linalg.norm(grid.points - np.asarray(c, float), axis=-1) - rho


def test_scratch_reused_across_calls_gives_the_fresh_result() -> None:
    """One scratch through a sequence of calls: fields that change between calls, the
    pursuer count going 3 -> 2 -> 3, a grid of another size, a polished and an unpolished
    test. Catches rows kept from the previous call (a pursuer dropped but its row still
    read), a buffer not resized with the pursuer count or the grid, and ``psi`` read before
    it is written."""
    rng = np.random.default_rng(3)
    g1 = Grid.from_box(Box((0.0, 0.0, 0.0), (2.0, 2.0, 2.0)), (21, 21, 21))
    g2 = Grid.from_box(Box((0.0, 0.0, 0.0), (2.0, 2.0, 2.0)), (17, 19, 15))
    scratch = MarginScratch()
    polished = set()
    for grid, n_p in ((g1, 3), (g1, 2), (g1, 3), (g2, 3), (g1, 1)):
        for gap, rho_p in ((0.3, 0.45), (0.55, 0.3)):
            e = rng.uniform(0.9, 1.1, 3)
            phi_e = _ball(grid, e, 0.5)
            # pursuers overlapping the evader's set, all of them moving the margin: nearly
            # covering it (a thin pocket: polished) or a part of it (the lattice value)
            dirs = rng.standard_normal((n_p, 3))
            dirs /= np.linalg.norm(dirs, axis=1)[:, None]
            ps = [_ball(grid, e + gap * u, rho_p + rng.uniform(0.0, 0.05)) for u in dirs]
            fresh = usable_margin_subcell(grid, phi_e, ps, 0.05)
            kept = usable_margin_subcell(grid, phi_e, ps, 0.05, scratch=scratch)
            assert fresh[0] == kept[0]
            assert np.array_equal(fresh[1], kept[1])
            assert fresh[2] == kept[2]
            polished.add(fresh[2])
    assert polished == {True, False}      # both branches were exercised
