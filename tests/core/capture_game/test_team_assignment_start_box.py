"""Chapter 5's one sweep (Prop. 5.1, eqs. 114-115) with its start fields computed on each
player's box (issue 13, goal a): outside the box a field is set to a level ``far`` it is
known to exceed (:func:`~pe_ros.core.capture_game.propagation.small_time_front`), and the
samples at the evaders' starts that may read that fill are redone on the whole-grid field
when they decide something; every result must be the whole-grid start's, bit for bit."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest

from pe_ros.core.capture_game import team_assignment
from pe_ros.core.capture_game.optimal_paths import FieldHistory, Snapshots
from pe_ros.core.capture_game.problem import Player
from pe_ros.core.capture_game.propagation import small_time_front
from pe_ros.core.capture_game.team_assignment import (
    SMALL_TIME,
    TeamGameProblem,
    _unsure_samples,
    assign_teams,
    run_assignment_fronts,
)
from pe_ros.core.capture_game.team_game import solve_team_game
from pe_ros.core.domain import Box, Domain
from pe_ros.core.flow.flow_models import build_flow
from pe_ros.core.level_set import LevelSetSettings
from pe_ros.core.level_set.front_propagator import FrontPropagator
from pe_ros.core.level_set.grid import Grid

BOX3 = Box((0.0, 0.0, 0.0), (4.0, 3.0, 3.0))
#: a steady strain plus rotation: the start ellipses are not balls (M != I)
A = [[0.3, -0.5, 0.1], [0.5, -0.2, 0.0], [0.1, 0.2, -0.1]]
FLOW = build_flow("affine", {"A": A, "center": [2.0, 1.5, 1.5]})
BAND = LevelSetSettings.fast(grid_shape=(33, 25, 25), scheme="weno5", rk_order=2, cfl=0.75,
                             band_cells=5.0, history_interval=0.1)


def _problem(r: float = 0.0) -> TeamGameProblem:
    """Three pursuers, two evaders slower than all of them (the one sweep applies); E1
    starts inside P1's start ellipse (a small-time entry, not a capture at t_init; at
    r = 0.2 m P1 captures it in the first step, whose secant reads the start fields)."""
    return TeamGameProblem(FLOW, Domain.of(BOX3),
                           (Player("P1", (1.0, 1.2, 1.5), 2.0),
                            Player("P2", (3.3, 2.2, 1.1), 1.0),
                            Player("P3", (2.9, 0.6, 2.2), 1.5)),
                           (Player("E1", (1.95, 1.4, 1.4), 0.5),
                            Player("E2", (2.4, 1.9, 1.6), 0.5)),
                           capture_radius=r, horizon=2.0)


def _whole_grid(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(team_assignment, "_sweep_far_level", lambda *a, **k: None)


def test_unsure_samples_flag_every_sample_that_may_read_the_fill() -> None:
    """Start fields boxed at a small ``far`` (four cells, so that many evader points
    see the fill) sampled at random points, at the grid's walls and its corners: a sample
    not flagged equals the whole-grid field's bit for bit, a flagged one is at most it
    (so a positive flagged value proves the start outside), and both kinds occur. Catches a
    stencil that misses a node :meth:`Grid.sample` reads (the upper wall, whose cell is the
    last but one) and a flag test on the wrong side of ``far``."""
    prop = FrontPropagator(Grid.from_box(BOX3, BAND.grid_shape), FLOW, BAND)
    grid = prop.grid
    far = 4.0 * grid.min_spacing
    starts = [np.array(p) for p in ((1.0, 1.2, 1.5), (0.05, 2.95, 0.0), (4.0, 3.0, 3.0))]
    rng = np.random.default_rng(3)
    X = np.vstack([rng.uniform(grid.lower, grid.upper, (300, 3)), *starts,
                   np.array([[4.0, 1.0, 1.0], [0.0, 0.0, 0.0], [4.0, 3.0, 3.0]]),
                   [s + rng.normal(0.0, 0.2, 3) for s in starts for _ in range(30)]])
    X = np.clip(X, grid.lower, grid.upper)
    whole = [small_time_front(prop, FLOW, x0, 1.5, 0.0, 0.2) for x0 in starts]
    boxed = [small_time_front(prop, FLOW, x0, 1.5, 0.0, 0.2, far=far) for x0 in starts]
    unsure = _unsure_samples(grid, boxed, X, far)
    assert not _unsure_samples(grid, boxed, X, None).any()
    for i in range(len(starts)):
        vw, vb = grid.sample(whole[i], X), grid.sample(boxed[i], X)
        ok = ~unsure[i]
        assert ok.sum() > 20 and unsure[i].sum() > 20
        assert np.array_equal(vb[ok], vw[ok])
        assert np.all(vb[~ok] <= vw[~ok])
    # a flag is raised by the fill, not by chance: the whole-grid field flags nothing
    # below a far above all of its values
    top = max(float(w.max()) for w in whole) + 1.0
    assert not _unsure_samples(grid, whole, X, top).any()


def _same_game(a, b) -> None:
    assert a.status == b.status and a.capture_times == b.capture_times
    assert a.teams == b.teams and a.roles == b.roles
    ea, eb = a.assignment.entry, b.assignment.entry
    assert np.array_equal(ea.times, eb.times) and ea.how == eb.how
    assert np.array_equal(ea.bracket, eb.bracket, equal_nan=True)
    assert np.array_equal(ea.values, eb.values, equal_nan=True)
    assert a.assignment.steps == b.assignment.steps
    for e, g in a.games.items():
        h = b.games[e]
        assert g is not None and h is not None and g.captured
        assert g.steps == h.steps and g.t_end == h.t_end and g.subgames == h.subgames
        assert np.array_equal(g.capture_point, h.capture_point)
        assert g.fields.keys() == h.fields.keys()
        for k in g.fields:
            assert np.array_equal(g.fields[k], h.fields[k])
        assert g.arrival_times.keys() == h.arrival_times.keys()
        for k in g.arrival_times:
            assert np.array_equal(g.arrival_times[k], h.arrival_times[k])
        assert g.paths.keys() == h.paths.keys() and g.paths
        for k in g.paths:
            assert np.array_equal(g.paths[k].positions, h.paths[k].positions)


@pytest.mark.parametrize("r", [0.0, 0.2])
def test_one_sweep_with_boxed_start_fields_is_the_whole_grid_sweep(r, monkeypatch) -> None:
    """The team game of one sweep (assignment, checkpoints, the games resumed from them,
    classification and paths) on the 3D band, point capture and r = 0.2 m, with the boxed
    start fields and with the whole-grid ones (``_sweep_far_level`` forced to ``None``):
    T_j, X_f, the teams, the entry matrix (times, how, brackets, values), the steps, the
    fields at T, the arrival times and the paths equal bit for bit. Catches a ``far``
    below what a capture test at t_init reads (the sweep's checkpoint test, the resumed
    game's first test) - one evader's level where the other's is larger - and an entry
    decided on a sample that read the fill."""
    prob = _problem(r)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        boxed = solve_team_game(prob, BAND)
        _whole_grid(monkeypatch)
        whole = solve_team_game(prob, BAND)
    assert boxed.assignment.entry.how[0][0] == SMALL_TIME        # E1 inside P1's start
    assert boxed.captured
    _same_game(boxed, whole)


def test_min_max_table_with_boxed_start_fields_is_the_whole_grid_table(monkeypatch) -> None:
    """The min-max rule's team table (every team's coverage test of eq. 113 at t_init and
    after every step, the evaders' fronts beside the pursuers') and the entry matrix with
    the boxed start fields equal the whole-grid start's bit for bit."""
    prob = _problem(0.2)
    settings = replace(BAND, history_interval=None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        boxed = assign_teams(prob, settings, rule="min_max", full_matrix=True)
        _whole_grid(monkeypatch)
        whole = assign_teams(prob, settings, rule="min_max", full_matrix=True)
    assert boxed.table is not None and whole.table is not None
    assert np.isfinite(boxed.table.times[1:]).any()
    assert np.array_equal(boxed.table.times, whole.table.times)
    assert np.array_equal(boxed.entry.times, whole.entry.times)
    assert np.array_equal(boxed.entry.values, whole.entry.values, equal_nan=True)
    assert boxed.teams == whole.teams and boxed.steps == whole.steps


def test_every_sample_redone_on_the_whole_grid_changes_nothing(monkeypatch) -> None:
    """Every sample at an evader start flagged unsure (``_unsure_samples`` forced to
    ``True``): each one that decides something - the small-time entry of E1 into P1 at
    the start, any entry interpolated in the first step - is then recomputed on the
    whole-grid field, and the sweep must not change. Catches a recomputation that differs
    from the first sample where both are exact (the capture radius left out, the boxed
    field sampled again, the wrong pursuer's row)."""
    prob = _problem(0.2)
    settings = replace(BAND, history_interval=None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        ref = run_assignment_fronts(prob, settings, table=True, full_matrix=True)
        calls: list[int] = []
        real = team_assignment.small_time_front

        def counted(*a, **k):
            calls.append(k.get("far") is None)
            return real(*a, **k)
        monkeypatch.setattr(team_assignment, "small_time_front", counted)
        monkeypatch.setattr(team_assignment, "_unsure_samples",
                            lambda g, f, X, far: np.ones((len(f), len(X)), bool))
        got = run_assignment_fronts(prob, settings, table=True, full_matrix=True)
    assert sum(calls) >= 1                      # the start's entry was recomputed
    for name in ("times", "bracket", "values"):
        assert np.array_equal(getattr(got.entry, name), getattr(ref.entry, name),
                              equal_nan=True)
    assert got.entry.how == ref.entry.how and got.steps == ref.steps


def test_sweep_histories_share_a_round_s_snapshots_and_keep_the_paths(monkeypatch) -> None:
    """The sweep's per-evader histories (each holding every undecided pursuer) store a
    round's field once (``FieldHistory.append(shared=...)``): fewer snapshots are
    stored than with the histories apart, and the team game's paths (and all else) equal
    theirs bit for bit. Catches a memo kept across a step (the propagator recycles its
    arrays: a later field would be taken for an earlier one) and a memo keyed by name
    instead of by array."""
    # both games checkpointed after 14 steps, every pursuer undecided in both histories
    # until then
    prob = TeamGameProblem(FLOW, Domain.of(BOX3),
                           (Player("P1", (0.5, 0.6, 1.5), 2.0),
                            Player("P2", (3.5, 2.4, 1.5), 2.0),
                            Player("P3", (2.0, 2.7, 0.5), 1.5)),
                           (Player("E1", (1.5, 1.5, 1.5), 0.5),
                            Player("E2", (2.5, 1.5, 1.5), 0.5)), horizon=2.0)
    stores: list[int] = []
    real_store = Snapshots._store

    def counted(cls: type, v: np.ndarray) -> object:
        stores.append(1)
        return real_store(v)
    monkeypatch.setattr(Snapshots, "_store", classmethod(counted))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        shared = solve_team_game(prob, BAND, classify=False)
        n_shared = len(stores)
        real = FieldHistory.append
        monkeypatch.setattr(FieldHistory, "append",
                            lambda self, t, phis, shared=None: real(self, t, phis))
        apart = solve_team_game(prob, BAND, classify=False)
    assert 0 < n_shared < len(stores) - n_shared
    _same_game(shared, apart)

