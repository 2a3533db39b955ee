"""The capture test's serial work taken off the live 3D replan (issue 13, goal b): the
sub-cell polishes of the five candidates in two threads, and ``validate``'s flow speeds in
one compiled pass. Both the same bit for bit as before."""

from __future__ import annotations

import numpy as np

from pe_ros.core.capture_game.propagation import _flow_speed_stats
from pe_ros.core.capture_game.usable_set import (
    _polish_candidate,
    _sub_lattice,
    _usable_field,
    usable_margin_subcell,
)
from pe_ros.core.domain import Box
from pe_ros.core.level_set.grid import Grid


def _ball(grid: Grid, c, rho: float) -> np.ndarray:
    return np.linalg.norm(grid.points - np.asarray(c, float), axis=-1) - rho


def _serial(grid: Grid, phi_e, ps, r: float):
    """The polished branch as it was: the candidates one after another, ``if v < best_v``."""
    psi = np.empty(phi_e.size)
    _usable_field(phi_e.reshape(-1), np.stack([p.reshape(-1) for p in ps]), r, psi)
    cand = np.argpartition(psi, 4)[:5]
    offs = _sub_lattice(tuple(grid.spacing))
    best_v, best_x = np.inf, None
    for c in cand:
        v, xp = _polish_candidate(grid, [phi_e, *ps], int(c), r, offs, grid.min_spacing)
        if v < best_v:
            best_v, best_x = v, xp
    return best_v, best_x


def test_polishes_in_two_threads_give_the_serial_result() -> None:
    """Thin pockets (every call polished) with 2-3 pursuers, one of them symmetric (equal
    candidate values: the first in the original order must win, as before)."""
    rng = np.random.default_rng(5)
    grid = Grid.from_box(Box((0.0, 0.0, 0.0), (2.0, 2.0, 2.0)), (21, 21, 21))
    cases = [(_ball(grid, (1.0, 1.0, 1.0), 0.5),
              [_ball(grid, (1.0 + s * 0.6, 1.0, 1.0), 0.45) for s in (-1.0, 1.0)])]
    for n_p in (2, 2, 3, 3):
        # a thin slab between two large balls, and small balls
        e = rng.uniform(0.9, 1.1, 3)
        u = rng.standard_normal(3)
        u /= np.linalg.norm(u)
        a = rng.uniform(0.06, 0.09)
        ps = [_ball(grid, e + s * (3.0 + a) * u, 3.0) for s in (1.0, -1.0)]
        ps += [_ball(grid, e + rng.uniform(-0.6, 0.6, 3), 0.3) for _ in range(n_p - 2)]
        cases.append((_ball(grid, e, 0.5), ps))
    n_polished = 0
    for phi_e, ps in cases:
        v, x, polished = usable_margin_subcell(grid, phi_e, ps, 0.05)
        if not polished:
            continue
        n_polished += 1
        ref_v, ref_x = _serial(grid, phi_e, ps, 0.05)
        assert v == ref_v
        assert np.array_equal(x, ref_x)
    assert n_polished >= 4


def test_flow_speed_stats_match_numpy_norm() -> None:
    """``max |w|`` and the counts ``|w| >= u`` as ``np.linalg.norm(w, axis=-1)`` gives them,
    in 1-3 dimensions, with speeds equal to node speeds (the ``>=`` and ``<=`` ties) and a
    NaN (``np.max`` propagates it)."""
    rng = np.random.default_rng(11)
    for d in (1, 2, 3):
        w = rng.standard_normal((5000, d)) * rng.uniform(0.0, 3.0, (5000, 1))
        norm = np.linalg.norm(w, axis=-1)
        speeds = np.array([norm.max(), norm[17], norm[4000], 0.5, 0.0, 10.0])
        counts = np.zeros(speeds.size, np.int64)
        wmax = _flow_speed_stats(w, speeds, counts)
        assert wmax == norm.max()
        assert np.array_equal(counts, [(norm >= u).sum() for u in speeds])
        assert np.array_equal(counts / w.shape[0], [np.mean(norm >= u) for u in speeds])
        w[100, 0] = np.nan
        assert np.isnan(_flow_speed_stats(w, speeds, np.zeros(speeds.size, np.int64)))
        assert np.isnan(np.max(np.linalg.norm(w, axis=-1)))


def test_reduction_in_candidate_order_first_of_ties(monkeypatch) -> None:
    """Candidates finishing out of order (the first ones slowest), equal values: the first
    candidate in ``argpartition``'s order of least value wins (``if v < best_v``, as the
    serial loop had it), whichever thread polished it."""
    import time

    from pe_ros.core.capture_game import usable_set

    grid = Grid.from_box(Box((0.0, 0.0, 0.0), (2.0, 2.0, 2.0)), (21, 21, 21))
    phi_e = _ball(grid, (1.0, 1.0, 1.0), 0.5)
    ps = [_ball(grid, (1.0 + s * 3.07, 1.0, 1.0), 3.0) for s in (-1.0, 1.0)]
    seen: list[int] = []
    values = [0.3, -0.2, 0.1, -0.2, -0.2]          # ties at the 2nd, 4th and 5th

    def fake(grid, fields, c, r, offs, h):
        k = len(seen)
        seen.append(c)
        time.sleep(0.02 * (5 - k))
        return values[k], np.full(3, float(c))

    monkeypatch.setattr(usable_set, "_polish_candidate", fake)
    v, x, polished = usable_margin_subcell(grid, phi_e, ps, 0.05)
    assert polished and len(seen) == 5
    psi = np.empty(phi_e.size)
    _usable_field(phi_e.reshape(-1), np.stack([p.reshape(-1) for p in ps]), 0.05, psi)
    cand = [int(c) for c in np.argpartition(psi, 4)[:5]]
    assert sorted(seen) == sorted(cand)
    # the value each candidate got, in the candidates' order; the first least one wins
    got = {c: values[k] for k, c in enumerate(seen)}
    first = min(range(5), key=lambda k: (got[cand[k]], k))
    assert v == got[cand[first]]
    assert np.array_equal(x, np.full(3, float(cand[first])))
