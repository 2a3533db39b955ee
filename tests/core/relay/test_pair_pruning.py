"""Pruned eq. (7) (pair_pruning.best_intercepts) against the full pursuer-target matrix.

The reference is the unpruned solve, ``time_to_intercept_batch`` over every pair with
``np.argmin`` (itself checked against brentq, a brute-force root search and the closed form
in test_zermelo_batch.py): the claim under test is that pruning changes no bit of the
minima, the argmins (ties included) or the controls, not that eq. (7) is solved right.
"""

from dataclasses import replace

import numpy as np
import pytest

from pe_ros import scenario_file
from pe_ros.core.flow.flow_models import AffineFlow, UniformFlow, UniformTimeVaryingFlow
from pe_ros.core.relay import pair_pruning
from pe_ros.core.relay.pair_pruning import best_intercepts
from pe_ros.core.relay.relay_pursuit import relay_assignment
from pe_ros.core.relay.zermelo import (
    flow_integral_table,
    pairs_on_table,
    table_horizon,
    time_to_intercept_batch,
)
from pe_ros.core.sim.fleet import Fleet

CH2_WIND = UniformTimeVaryingFlow(["-0.2 - 0.2*cos(t)", "0.3"], speed_bound=0.5)
#: |w| up to 0.9 for pursuers of 0.95-1.6 m/s: bracket ends 20-30x the roots, and the
#: Euclidean nearest pursuer is often not the fastest (a loose distance bound)
STRONG_WIND = UniformTimeVaryingFlow(["0.9*cos(0.7*t)", "0.9*sin(0.7*t)"], speed_bound=0.9)
STEADY = UniformFlow([0.45, -0.3])
WIND_3D = UniformTimeVaryingFlow(["0.3*cos(t)", "0.2", "-0.1*sin(2*t)"], speed_bound=0.4)
FLOWS = {"chapter2": CH2_WIND, "strong": STRONG_WIND, "steady": STEADY, "3d": WIND_3D}


def _fleet(seed: int, flow, n: int = 120, m: int = 30):  # type: ignore[no-untyped-def]
    """Random pursuers (speeds from just above w_bar to 1.6 m/s), targets, exact ties (a
    block of pursuers duplicated after the originals, same speeds) and a target on a pursuer."""
    rng = np.random.default_rng(seed)
    d = flow.dimension
    P = rng.uniform(-25.0, 25.0, (n, d))
    u = rng.uniform(flow.speed_bound() + 0.05, 1.6, n)
    P[n - 10:], u[n - 10:] = P[:10], u[:10]          # rows n-10.. tie rows 0..9 exactly
    E = rng.uniform(-30.0, 30.0, (m, d))
    E[0] = P[3]                                        # T = 0 for pursuers 3 and n-7
    return P, u, E, float(rng.uniform(0.0, 20.0))


def _full(P, u, E, flow, t):  # type: ignore[no-untyped-def]
    batch = time_to_intercept_batch(P, E, u, flow, t)
    best = np.argmin(batch.time, axis=0)
    cols = np.arange(len(E))
    return best, batch.time[best, cols], batch.control[best, cols]


def _same(found, full) -> bool:  # type: ignore[no-untyped-def]
    best, T, U = full
    return (np.array_equal(found.pursuer, best) and np.array_equal(found.time, T)
            and np.array_equal(found.control, U))


@pytest.mark.parametrize("name", sorted(FLOWS))
@pytest.mark.parametrize("seed", range(4))
def test_minima_argmins_and_controls_are_those_of_the_full_matrix(name: str, seed: int) -> None:
    """Bug caught: a disk test that drops a minimiser (wrong centre sign, radius without the
    pursuer's own speed, slack below the solver's tolerance), a tie sent to a higher index
    than np.argmin's, or a table that changes a pair's bits (clipped, rebuilt differently)."""
    flow = FLOWS[name]
    P, u, E, t = _fleet(seed, flow)
    found = best_intercepts(P, u, E, flow, t)
    assert found.pruned and found.pairs_solved < found.pairs_total / 3
    assert _same(found, _full(P, u, E, flow, t))


def test_ties_go_to_the_lowest_pursuer_index() -> None:
    """Bug caught: argmin over the pruned pairs in k-d tree order (not by pursuer index):
    two pursuers at the same position with the same speed tie exactly for every target."""
    P = np.array([[5.0, 5.0], [-3.0, 2.0], [5.0, 5.0], [-3.0, 2.0]])
    E = np.array([[9.0, 9.0], [-6.0, 0.0], [1.0, 3.5]])
    for order in (P, P[::-1]):
        found = best_intercepts(order, 1.2, E, CH2_WIND, 2.0)
        full = _full(order, np.full(4, 1.2), E, CH2_WIND, 2.0)
        assert _same(found, full)
        assert set(found.pursuer) <= {0, 1}           # the first of each identical pair


def test_the_bound_pair_is_often_not_the_minimiser_in_these_fleets() -> None:
    """Guards the test above: were stage B's pair always the fastest, a disk test that kept
    nothing else would pass it. In the strong wind with mixed speeds it is not."""
    misses = 0
    for seed in range(4):
        P, u, E, t = _fleet(seed, STRONG_WIND)
        found = best_intercepts(P, u, E, STRONG_WIND, t)
        misses += len(E) - found.bound_was_best
    assert misses >= 10


def test_a_disk_test_that_is_too_tight_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """The equality test's own check: with the slack negative (the disk 3 % of its scale
    too small, as if the lower bound of a pair were too high) some minimiser is dropped and
    the pruned answer differs from the full matrix on these fleets."""
    monkeypatch.setattr(pair_pruning, "SLACK", -0.03)
    differ = 0
    for seed in range(4):
        P, u, E, t = _fleet(seed, STRONG_WIND)
        differ += not _same(best_intercepts(P, u, E, STRONG_WIND, t),
                            _full(P, u, E, STRONG_WIND, t))
    assert differ >= 1


def test_a_short_first_table_is_lengthened_and_changes_nothing(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Bug caught: a solve whose Newton iterates read past the table's end (W clipped
    there) kept as it is instead of repeated on a table that reaches them."""
    monkeypatch.setattr(pair_pruning, "TABLE_PADDING", 0.3)
    P, u, E, t = _fleet(1, CH2_WIND)
    found = best_intercepts(P, u, E, CH2_WIND, t)
    assert found.tables >= 2
    assert _same(found, _full(P, u, E, CH2_WIND, t))


def test_a_table_longer_than_the_kernel_read_gives_the_same_bits() -> None:
    """The property pruning rests on (zermelo.pairs_on_table): results depend on the table
    only where the kernel read it. Bug caught: a change of the table's quadrature or of
    the kernel that makes a pair's result depend on the table length or on the other
    pairs in the batch; and a reach that under-reports (a clipped table must show it)."""
    P, u, E, t = _fleet(2, CH2_WIND, n=40, m=10)
    Y = (E[None] - P[:, None]).reshape(-1, 2)
    uu = np.repeat(u, len(E))
    need = table_horizon(Y, uu, 0.5, 0.01)
    long = flow_integral_table(CH2_WIND, t, 3 * need)
    T, U, _, _, reach = pairs_on_table(Y, uu, long, 0.5)
    part = np.arange(0, len(Y), 7)
    for horizon in (need, reach + 0.03):
        Tp, Up, *_ = pairs_on_table(Y[part], uu[part], flow_integral_table(CH2_WIND, t, horizon),
                                    0.5)
        assert np.array_equal(Tp, T[part]) and np.array_equal(Up, U[part])
    short = flow_integral_table(CH2_WIND, t, 0.5 * float(np.median(T)))
    Ts, _, _, _, reach_short = pairs_on_table(Y, uu, short, 0.5)
    assert reach_short >= short.horizon - 0.02
    assert not np.array_equal(Ts, T)


def test_iteration_limit_falls_back_to_every_pair() -> None:
    """Bug caught: pruning on unconverged roots (the monotonicity argument needs |g| within
    tolerance at every kept pair); with one Newton step allowed it must solve every pair."""
    P, u, E, t = _fleet(0, CH2_WIND, n=30, m=6)
    found = best_intercepts(P, u, E, CH2_WIND, t, max_iterations=1)
    assert not found.pruned and found.pairs_solved == found.pairs_total
    batch = time_to_intercept_batch(P, E, u, CH2_WIND, t, max_iterations=1)
    best = np.argmin(batch.time, axis=0)
    assert np.array_equal(found.pursuer, best)
    assert np.array_equal(found.time, batch.time[best, np.arange(6)])


def test_a_pursuer_near_the_wind_bound_is_not_pruned(monkeypatch: pytest.MonkeyPatch) -> None:
    """Bug caught: the guard for u within MONOTONE_MARGIN of w_bar (where the interpolated
    wind may make g_ij non-monotone) not applied. The margin is raised to 0.2 m/s here, as
    the full matrix's table at u - w_bar = 1e-6 would be 10^8 s long."""
    monkeypatch.setattr(pair_pruning, "MONOTONE_MARGIN", 0.2)
    P, u, E, t = _fleet(3, CH2_WIND, n=30, m=6)
    u[4] = 0.6
    found = best_intercepts(P, u, E, CH2_WIND, t)
    assert not found.pruned
    assert _same(found, _full(P, u, E, CH2_WIND, t))


def test_empty_fleets_and_bad_inputs() -> None:
    """Bug caught: a k-d tree built on no pursuers (it raises) or positions with NaN pruned
    silently (the tree's distances are undefined); non-uniform flows and pursuers not
    faster than the wind are refused as time_to_intercept_batch refuses them."""
    assert best_intercepts(np.zeros((0, 2)), 1.2, np.ones((2, 2)), CH2_WIND, 0.0).pairs_solved == 0
    assert len(best_intercepts(np.ones((3, 2)), 1.2, np.zeros((0, 2)), CH2_WIND, 0.0).time) == 0
    with pytest.raises(ValueError, match="uniform"):
        best_intercepts([[0.0, 0.0]], 1.2, [[1.0, 1.0]], AffineFlow(np.eye(2)), 0.0)
    with pytest.raises(ValueError, match="exceed the flow bound"):
        best_intercepts([[0.0, 0.0]], 0.5, [[1.0, 1.0]], CH2_WIND, 0.0)
    with pytest.raises(ValueError, match="finite"):
        best_intercepts([[np.nan, 0.0]], 1.2, [[1.0, 1.0]], CH2_WIND, 0.0)


def _decision_bytes(decision) -> list:  # type: ignore[no-untyped-def]
    out = [(a.pursuer_id, a.target_id, a.role, np.float64(a.time_to_intercept).tobytes(),
            np.asarray(a.intercept_point).tobytes()) for a in decision.assignments]
    out += [(k, np.asarray(v).tobytes()) for k, v in sorted(decision.controls.items())]
    return out + [decision.target_ids]


def _lattice_scenario(n: int, m: int) -> str:
    """The live-loop benchmark's kind of fleet: a 1.5 m lattice, evaders fleeing 20 m away."""
    side = int(np.ceil(np.sqrt(n)))
    lines = ["name: pruning", "dimension: 2",
             "domain: {lower: [-100.0, -100.0], upper: [400.0, 400.0]}",
             "flow: {model: uniform_time_varying, velocity: [\"-0.2 - 0.2*cos(t)\", \"0.3\"],"
             " speed_bound: 0.5}",
             "simulation: {dt: 0.05, t_max: 100.0, capture_radius: 0.1}",
             "planner: {mode: relay}", "vehicles:"]
    lines += [f"  - {{id: p{k}, role: pursuer, position: [{1.5 * (k % side):.2f}, "
              f"{1.5 * (k // side):.2f}], max_speed: {1.2 + 0.1 * (k % 3):.1f}}}"
              for k in range(n)]
    lines += [f"  - {{id: e{k}, role: evader, position: [40.0, {2.0 * k:.1f}], max_speed: "
              "0.64, affected_by_flow: false, behaviour: {type: fixed_velocity, "
              "velocity: [0.5, 0.0]}}" for k in range(m)]
    return "\n".join(lines) + "\n"


def test_relay_decisions_along_a_closed_loop_are_those_of_the_full_matrix() -> None:
    """Bug caught: relay_assignment wiring (a target column mixed up with a pursuer row,
    Method I's choice among a pursuer's targets made on other times, captured evaders
    solved for). 144 pursuers of three speeds, 36 evaders, 6 steps of the closed loop, and
    the last state again with a third of the evaders captured."""
    sc = scenario_file.parse(_lattice_scenario(144, 36))
    fleet = Fleet(sc)
    for _ in range(6):
        snap = fleet.snapshot()
        pruned = relay_assignment(snap, sc.flow)
        assert _decision_bytes(pruned) == _decision_bytes(
            relay_assignment(snap, sc.flow, prune=False))
        ids = list(pruned.controls)
        fleet.set_commands(fleet.index_of(ids), np.array([pruned.controls[v] for v in ids]))
        fleet.step()
    active = {a.pursuer_id for a in pruned.assignments if a.target_id}
    assert 5 < len(active) < 36                        # some pursuers chase several targets
    caught = snap.captured.copy()
    caught[np.flatnonzero(np.array(snap.roles) == "evader")[::3]] = True
    some = replace(snap, captured=caught)
    pruned = relay_assignment(some, sc.flow)
    assert len(pruned.target_ids) == 24
    assert _decision_bytes(pruned) == _decision_bytes(relay_assignment(some, sc.flow,
                                                                       prune=False))
