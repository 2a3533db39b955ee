"""Problem 5.1 / Prop. 5.1 and the min-max rule (pe_ros.core.capture_game.team_assignment).

Independent references: brute force over assignments, the closed forms of a uniform flow
(:mod:`pe_ros.core.capture_game.ball_cover`: drifting balls), and a nonlinear program for
the ball-cover capture time.
"""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import minimize

from pe_ros.core.capture_game.ball_cover import (
    capture_time,
    covered,
    first_entry_time,
    team_table,
)
from pe_ros.core.capture_game.team_assignment import (
    INTERPOLATED,
    EntryTimes,
    TeamGameProblem,
    assign_teams,
    greedy_teams,
    min_max_partition,
)
from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import AffineFlow, UniformFlow
from pe_ros.core.level_set.settings import LevelSetSettings

COARSE = LevelSetSettings(grid_shape=21, scheme="eno2", rk_order=2, cfl=0.6, reinit_every=0,
                          history_interval=None)
BOX = Box((0.0, 0.0, 0.0), (10.0, 10.0, 10.0))
H = 0.5


def _entry(times: np.ndarray) -> EntryTimes:
    n, m = times.shape
    return EntryTimes(tuple(f"P{i}" for i in range(n)), tuple(f"E{k}" for k in range(m)),
                      times, (), np.zeros((n, m, 2)), np.zeros((n, m, 2)), 1.0)


# --- Prop. 5.1 -----------------------------------------------------------------------------

def test_prop_5_1_teams_are_the_brute_force_partition_of_problem_5_1() -> None:
    """Problem 5.1's condition checked over every assignment: i in I_j iff
    t[i, j] <= t[i, k] for all k. Without ties exactly one assignment satisfies it and it
    must be the greedy one; with ties the greedy one satisfies it and takes the first
    evader listed; a pursuer that reached nobody is idle. Catches an argmin over the wrong
    axis (n = m tables make it look plausible) and ties broken towards the last evader."""
    rng = np.random.default_rng(5)
    for trial in range(60):
        n, m = int(rng.integers(2, 6)), int(rng.integers(2, 4))
        t = rng.uniform(0.5, 3.0, (n, m)).round(1 if trial % 3 == 0 else 6)   # some ties
        if trial % 7 == 0:
            t[0] = np.inf
        teams, idle = greedy_teams(_entry(t))
        a = {p: k for k, e in enumerate(teams) for p in teams[e]}
        valid = [A for A in itertools.product(range(m), repeat=n)
                 if all(t[i, A[i]] <= t[i].min() for i in range(n) if np.isfinite(t[i]).any())]
        live = [i for i in range(n) if np.isfinite(t[i]).any()]
        assert tuple(f"P{i}" for i in range(n) if i not in live) == idle
        assert any(all(A[i] == a[f"P{i}"] for i in live) for A in valid)
        for i in live:
            assert a[f"P{i}"] == min(k for k in range(m) if t[i, k] == t[i].min())


def test_level_set_first_entry_times_are_the_drifting_balls_closed_form() -> None:
    """In a uniform flow R_P(t) = B(X_P0 + w t, u t): the first entry of a fixed point is
    the least root of |X - X_P0 - w t| = u t. The level-set matrix is within one cell of
    front motion (h / (u - |w|)) of it (measured: <= 0.12 of that) and its Prop. 5.1 teams
    equal the closed form's. Catches the evaders' start points sampled in the wrong field or
    an entry that ignores the flow's drift."""
    w = np.array([0.3, -0.2, 0.1])
    P = [("P1", (2.0, 2.0, 2.0), 2.0), ("P2", (8.0, 2.0, 5.0), 2.5), ("P3", (5.0, 8.0, 8.0), 1.8)]
    E = [("E1", (4.0, 4.0, 4.0), 1.0), ("E2", (6.0, 6.0, 6.0), 1.0)]
    got = assign_teams(TeamGameProblem(UniformFlow(w), BOX, P, E, horizon=5.0), COARSE,
                       full_matrix=True)
    ref = np.array([[first_entry_time(p, u, e, w) for _, e, _ in E] for _, p, u in P])
    tol = H / (np.array([u for *_, u in P]) - np.linalg.norm(w))[:, None]
    print("entry error / tolerance\n", np.round(np.abs(got.entry.times - ref) / tol, 3))
    assert np.all(np.abs(got.entry.times - ref) < tol)
    ref_teams, _ = greedy_teams(_entry(ref))                # keys E0, E1; pursuers P0..P2
    assert list(ref_teams.values()) == [("P0",), ("P1", "P2")]
    assert got.teams == {"E1": ("P1",), "E2": ("P2", "P3")}
    assert {h for row in got.entry.how for h in row} == {INTERPOLATED}


def test_entry_times_are_resolved_below_the_time_step() -> None:
    """The entry time is the root of the sampled front value linear in time between two
    steps, not the step's end: runs at CFL 0.3 and 0.9 (steps 3x apart) agree to a tenth of
    the long step (measured: <= 2e-4 s against steps of 0.033-0.038 s), where taking the
    step's end would differ by a uniform fraction of a step. Catches an entry recorded at
    the step after the sign change."""
    A = np.array([[0.2, 0.3, 0.0], [-0.15, 0.1, 0.05], [0.0, 0.1, -0.1]])
    prob = TeamGameProblem(AffineFlow.about(A, [5.0, 5.0, 5.0]), BOX,
                           [("P1", (3.2, 4.0, 4.5), 2.0), ("P2", (7.2, 5.5, 5.0), 2.5)],
                           [("E1", (4.5, 4.8, 5.4), 1.0), ("E2", (6.2, 6.0, 4.4), 0.8)],
                           horizon=3.0)
    fine = assign_teams(prob, replace(COARSE, grid_shape=25, cfl=0.3), full_matrix=True).entry
    long = assign_teams(prob, replace(COARSE, grid_shape=25, cfl=0.9), full_matrix=True).entry
    step = np.diff(long.bracket, axis=-1)[..., 0]
    assert np.all(step > 0.03)
    assert np.all((long.bracket[..., 0] < long.times) & (long.times <= long.bracket[..., 1]))
    np.testing.assert_array_less(np.abs(fine.times - long.times), 0.1 * step)


# --- the min-max rule ----------------------------------------------------------------------

def _partitions_brute_force(table: np.ndarray) -> float:
    """min over partitions of max_j T(I_j, j), by recursion over the pursuers (every
    evader gets a team, possibly empty; an empty team's time is inf)."""
    n = int(np.log2(table.shape[0]))
    m = table.shape[1]
    best = np.inf

    def rec(i: int, teams: list[list[int]]) -> None:
        nonlocal best
        if i == n:
            best = min(best, max(table[sum(1 << p for p in tm), j]
                                 for j, tm in enumerate(teams)))
            return
        for j in range(m):
            teams[j].append(i)
            rec(i + 1, teams)
            teams[j].pop()

    rec(0, [[] for _ in range(m)])
    return best


def test_min_max_partition_is_the_brute_force_minimum() -> None:
    """The vectorised enumeration against a recursion over partitions on random tables
    (monotone set functions, as team times are, plus inf entries): the same least T_o,
    attained by the returned assignment. Catches a bit order that maps pursuer i to the
    wrong bit, sum-before-max in the sort key, or inf teams treated as fast."""
    rng = np.random.default_rng(8)
    for _ in range(40):
        n, m = int(rng.integers(2, 6)), int(rng.integers(1, 4))
        single = rng.uniform(1, 5, (n, m))
        table = np.full((1 << n, m), np.inf)
        for s in range(1, 1 << n):
            idx = [i for i in range(n) if s >> i & 1]
            table[s] = single[idx].min(axis=0) * rng.uniform(0.6, 1.0, m) ** (len(idx) - 1)
        table[rng.random(table.shape) < 0.1] = np.inf
        table[0] = np.inf
        a, T_o = min_max_partition(table)
        assert T_o == _partitions_brute_force(table)
        masks = [sum(1 << i for i in range(n) if a[i] == j) for j in range(m)]
        assert max(table[masks[j], j] for j in range(m)) == T_o


def _random_uniform_game(rng: np.random.Generator, n: int, m: int):  # type: ignore[no-untyped-def]
    P = rng.uniform(0.0, 10.0, (n, 3))
    u = rng.uniform(1.5, 3.0, n)
    E = rng.uniform(2.0, 8.0, (m, 3))
    v = rng.uniform(0.5, 1.4, m)
    return P, u, E, v


def _overall(teams: list[list[int]], P: np.ndarray, u: np.ndarray, E: np.ndarray,
             v: np.ndarray) -> float:
    """T_o of a partition by the closed-form team capture times."""
    return max(capture_time(E[j], v[j], P[t], u[t]) for j, t in enumerate(teams))


def test_min_max_rule_never_loses_to_prop_5_1_on_random_uniform_flow_games() -> None:
    """8 random 3D games of 4 pursuers and 2 evaders in a uniform flow, both rules
    evaluated by the closed-form team capture time (drifting balls), each partition's T_o
    recomputed from its team lists: the min-max rule's T_o is never larger, and strictly
    smaller in some games (it is a real change of rule; benchmarks/team_assignment.py has
    the distribution over more games). Catches a team-to-pursuer mapping error between the
    table and the partition, which makes the chosen partition worse than Prop. 5.1's when
    re-evaluated."""
    rng = np.random.default_rng(21)
    gains = []
    for _ in range(8):
        n, m = 4, 2
        P, u, E, v = _random_uniform_game(rng, n, m)
        entry = np.array([[first_entry_time(P[i], u[i], E[k]) for k in range(m)]
                          for i in range(n)])
        greedy, _ = greedy_teams(_entry(entry))
        a, _ = min_max_partition(team_table(E, v, P, u))
        game = (P, u, E, v)
        g = _overall([[int(p[1:]) for p in greedy[f"E{j}"]] for j in range(m)], *game)
        o = _overall([[i for i in range(n) if a[i] == j] for j in range(m)], *game)
        assert o <= g * (1 + 1e-9)
        gains.append(g - o)
    print("T_o(Prop. 5.1) - T_o(min-max) [s]:", np.round(gains, 3))
    assert sum(x > 1e-6 for x in gains) >= 2


def _cover_time_nlp(e: np.ndarray, v: float, P: np.ndarray, u: np.ndarray) -> float:
    """max s s.t. |Y - E0| <= v s and |Y - P_i| >= u_i s (the last time some point of the
    evader's ball is uncovered), by SLSQP from the best of 20000 random points."""
    rng = np.random.default_rng(0)
    T1 = float(np.min(np.linalg.norm(P - e, axis=1) / (u - v)))
    Y = e + rng.normal(size=(20000, 3)) * v * T1
    tp = np.min(np.linalg.norm(Y[:, None] - P[None], axis=2) / u, axis=1)
    ok = np.linalg.norm(Y - e, axis=1) / v <= tp
    best = -np.inf
    for y in Y[ok][np.argsort(-tp[ok])[:10]]:
        x0 = np.append(y, float(np.min(np.linalg.norm(P - y, axis=1) / u)))
        cons = [{"type": "ineq", "fun": lambda x: v * x[3] - np.linalg.norm(x[:3] - e)}]
        cons += [{"type": "ineq", "fun": lambda x, i=i: np.linalg.norm(x[:3] - P[i]) - u[i] * x[3]}
                 for i in range(len(P))]
        r = minimize(lambda x: -x[3], x0, constraints=cons, method="SLSQP",
                     options={"ftol": 1e-13, "maxiter": 500})
        if r.success and all(c["fun"](r.x) > -1e-9 for c in cons):
            best = max(best, float(r.x[3]))
    return best


def test_ball_cover_capture_time_closed_forms_and_nonlinear_program() -> None:
    """The arrangement test of ball_cover against closed forms (one pursuer: the evader
    flees along the line, T = d / (u - v); twin pursuers at +-3: sqrt(3) (Fig. 23's
    geometry); a regular tetrahedron of pursuers at distance 1, u = 2: the evader stays,
    T = 1/2) and against a nonlinear program for random teams (an independent algorithm:
    a feasible point of it is a lower bound, its optimum the value). Catches a missing
    candidate family (triple points or circle points: the cover is then declared too
    early) or a wrong triple-point formula."""
    z = np.zeros(3)
    assert capture_time(z, 1.0, [[3.0, 0, 0]], [2.0]) == pytest.approx(3.0, rel=1e-9)
    assert capture_time(z, 1.0, [[3.0, 0, 0], [-3.0, 0, 0]], [2.0, 2.0]) == \
        pytest.approx(np.sqrt(3.0), rel=1e-9)
    V = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / np.sqrt(3.0)
    assert capture_time(z, 1.0, V, [2.0] * 4) == pytest.approx(0.5, rel=1e-9)
    assert not covered(z, 0.49, V * 1.0, [0.98] * 4) and covered(z, 0.51, V, [1.02] * 4)
    rng = np.random.default_rng(3)
    for _ in range(4):
        P, u = rng.uniform(-5, 5, (4, 3)), rng.uniform(1.5, 3.0, 4)
        T = capture_time(z, 1.0, P, u)
        assert _cover_time_nlp(z, 1.0, P, u) == pytest.approx(T, rel=1e-6)


def test_level_set_team_table_matches_the_closed_form_in_a_uniform_flow() -> None:
    """The team table the min-max rule reads (eq. 113 for every team, from one run of all
    fronts) against drifting balls: every entry it resolved within one cell per front of
    margin motion at the slowest closing speed, 2 h / (u_min - v) (measured: <= 0.03 of
    that); entries it left unresolved are later than the chosen T_o. Catches a team mask
    read with the wrong pursuers or the wrong evader's field."""
    w = np.array([0.3, -0.2, 0.1])
    P = [("P1", (2.0, 2.0, 2.0), 2.0), ("P2", (8.0, 2.0, 5.0), 2.5), ("P3", (5.0, 8.0, 8.0), 1.8)]
    E = [("E1", (4.0, 4.0, 4.0), 1.0), ("E2", (6.0, 6.0, 6.0), 1.0)]
    got = assign_teams(TeamGameProblem(UniformFlow(w), BOX, P, E, horizon=5.0), COARSE,
                       rule="min_max")
    ref = team_table([e for _, e, _ in E], [v for *_, v in E], [p for _, p, _ in P],
                     [u for *_, u in P])
    tab = got.table
    assert tab is not None and got.overall is not None
    done = np.isfinite(tab.times)
    assert done.sum() >= 6
    tol = 2 * H / (1.8 - 1.0)
    err = np.where(done, np.abs(np.where(done, tab.times, 0.0) - ref), 0.0)
    print("table error / tolerance\n", np.round(err / tol, 3))
    assert np.all(np.abs(tab.times[done] - ref[done]) < tol)
    later = ~done
    later[0] = False                  # the empty team
    assert np.all(ref[later] > got.overall - tol)
    best, T_o = min_max_partition(ref)
    assert got.teams == {"E1": ("P1", "P3"), "E2": ("P2",)}
    assert got.overall == pytest.approx(T_o, abs=tol)
    assert [int(best[i]) for i in range(3)] == [0, 1, 0]
