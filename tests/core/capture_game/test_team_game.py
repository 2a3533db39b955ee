"""Chapter 5's team game (pe_ros.core.capture_game.team_game): assignment, one
multi-pursuer / one-evader game per team, T_o = max_j T_j, roles and paths (eqs. 110-121).

References: the closed-form team capture time of a uniform flow (drifting balls,
:mod:`pe_ros.core.capture_game.ball_cover`), an invariance (a team's T_j does not depend on
the other teams), and forward re-simulation of the backtracked paths with the flow.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pe_ros.core.capture_game.ball_cover import capture_time
from pe_ros.core.capture_game.team_game import TeamGameProblem, solve_team_game
from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import AffineFlow, UniformFlow
from pe_ros.core.level_set.settings import LevelSetSettings
from pe_ros.core.sim.decision import Role

BOX = Box((0.0, 0.0, 0.0), (10.0, 10.0, 10.0))
COARSE = LevelSetSettings(grid_shape=21, scheme="eno2", rk_order=2, cfl=0.6, reinit_every=0,
                          history_interval=None)
H = 0.5
W = np.array([0.3, -0.2, 0.1])
PURSUERS = [("P1", (2.0, 2.0, 2.0), 2.0), ("P2", (8.0, 2.0, 5.0), 2.5),
            ("P3", (5.0, 8.0, 8.0), 1.8)]
EVADERS = [("E1", (4.0, 4.0, 4.0), 1.0), ("E2", (6.0, 6.0, 6.0), 1.0)]


def test_team_capture_times_are_the_drifting_balls_closed_form() -> None:
    """Both rules in a uniform flow: every T_j of the level-set team game within one cell
    per front of margin motion at the slowest closing speed (2 h / (u_min - v)) of the
    closed-form team capture time, T_o the largest T_j, a role for every pursuer (active
    at least one per team). Prop. 5.1 gives E1 <- P1, E2 <- P2, P3 here; the min-max rule
    moves P3 to E1 and lowers T_o from 3.46 to 3.06 s (closed forms). Catches a team game
    that hands the whole fleet to every evader (T_1 would be 2.57 s) or reports T_o as a
    mean or minimum."""
    prob = TeamGameProblem(UniformFlow(W), BOX, PURSUERS, EVADERS, horizon=5.0)
    P = {p: (np.array(x), u) for p, x, u in PURSUERS}
    tol = 2 * H / (1.8 - 1.0)
    out = {}
    for rule, teams in (("prop_5_1", {"E1": ("P1",), "E2": ("P2", "P3")}),
                        ("min_max", {"E1": ("P1", "P3"), "E2": ("P2",)})):
        res = solve_team_game(prob, COARSE, rule=rule, paths=False)
        assert res.captured and res.teams == teams
        for e, x, v in EVADERS:
            team = res.teams[e]
            exact = capture_time(x, v, [P[p][0] for p in team], [P[p][1] for p in team])
            got = res.capture_times[e]
            assert got is not None
            print(f"{rule} {e} <- {team}: T = {got:.4f} s, closed form {exact:.4f} s")
            assert abs(got - exact) < tol
            roles = [res.roles[p] for p in team]
            assert Role.ACTIVE in roles and set(roles) <= {Role.ACTIVE, Role.GUARD,
                                                         Role.REDUNDANT}
        assert res.overall_capture_time == max(res.capture_times.values())
        out[rule] = res.overall_capture_time
    assert out["min_max"] < out["prop_5_1"] - 0.2


def test_a_teams_capture_time_does_not_depend_on_the_other_teams() -> None:
    """The teams do not interact (section 5.2): moving E2 (and so E2's game) leaves E1's
    team, T_1 and X_1 exactly as they were. Catches a team game whose subgames see the
    other evaders' pursuers or share one propagator's state."""
    prob = TeamGameProblem(UniformFlow(W), BOX, PURSUERS, EVADERS, horizon=5.0)
    moved = replace(prob, evaders=(prob.evaders[0], replace(prob.evaders[1],
                                                            position=(6.5, 5.5, 6.5))))
    a = solve_team_game(prob, COARSE, paths=False)
    b = solve_team_game(moved, COARSE, paths=False)
    assert a.teams["E1"] == b.teams["E1"] == ("P1",)
    assert a.capture_times["E2"] != b.capture_times["E2"]
    assert a.capture_times["E1"] == b.capture_times["E1"]
    np.testing.assert_array_equal(a.capture_points["E1"], b.capture_points["E1"])


A3 = np.array([[0.2, 0.3, 0.0], [-0.15, 0.1, 0.05], [0.0, 0.1, -0.1]])


def _replay_closest(flow, path, t_a, x_a, target, t_b):  # type: ignore[no-untyped-def]
    """Integrate dX/dt = u(t) + w(X, t) from (t_a, x_a) with the path's controls (linear
    in time between its samples) to t_b: (time, distance) of the closest approach to
    ``target``."""
    def ode(t, x):  # type: ignore[no-untyped-def]
        u = np.array([np.interp(t, path.times, path.controls[:, k]) for k in range(3)])
        return u + flow.velocity(x, t)

    ts = np.linspace(t_a, t_b, 4001)
    fwd = solve_ivp(ode, (t_a, t_b), x_a, t_eval=ts, rtol=1e-10, atol=1e-10, max_step=0.005)
    dist = np.linalg.norm(fwd.y.T - target, axis=1)
    k = int(np.argmin(dist))
    return float(ts[k]), float(dist[k])


def test_backtracked_paths_return_to_their_starts_and_replay_to_capture() -> None:
    """Eqs. (118)-(121) in a 3D affine flow, for every path of an active pursuer and of
    the evader where its path is unique: (a) integrated back from X_f at T it ends within
    two cells of the player's start (the segment before the fronts' t_init continued with
    the path's last control and the flow; measured 0.23-0.56 h); (b) re-simulated forward
    with its recorded controls and the flow from where it leaves the initial set, it comes
    closest to X_f within 1 % of T and two cells (measured: <= 0.05 % and 0.01 h). The
    replay starts at t_init, not at the start: from the start it carries (a)'s offset
    through the straight first segment, a level-set and small-time error already bounded
    by (a) (printed for the record: 0.3-8 % of T; 8 % for E2, whose fronts start at
    t_init = 0.78 s of a 0.99 s game because the slowest player's initial set must be 2.25
    cells wide). Catches a path backtracked with the flow's sign flipped or with another
    player's field (it then ends cells away from its start), and positions that are not
    the integral of the recorded controls (controls not at full speed or for another
    time)."""
    flow = AffineFlow.about(A3, [5.0, 5.0, 5.0])
    prob = TeamGameProblem(flow, BOX, [("P1", (3.2, 4.0, 4.5), 2.0),
                                       ("P2", (7.2, 5.5, 5.0), 2.5)],
                           [("E1", (4.5, 4.8, 5.4), 1.0), ("E2", (6.2, 6.0, 4.4), 1.2)],
                           horizon=4.0)
    grid_n = 25
    h = 10.0 / (grid_n - 1)
    res = solve_team_game(prob, replace(COARSE, grid_shape=grid_n, history_interval=0.02))
    assert res.captured
    starts = {p.id: np.array(p.position) for p in (*prob.pursuers, *prob.evaders)}
    checked = 0
    for e, game in res.games.items():
        assert game is not None and game.capture_time is not None
        T, X_f = game.capture_time, game.capture_point
        for pid, path in game.paths.items():
            if pid != e and game.roles[pid] != Role.ACTIVE:
                continue
            t_init, x_init = path.times[1], path.positions[1]
            back = solve_ivp(lambda t, x, u=path.controls[1]: u + flow.velocity(x, t),
                             (t_init, 0.0), x_init, rtol=1e-10, atol=1e-10)
            off = np.linalg.norm(back.y[:, -1] - starts[pid])
            assert off < 2 * h, pid

            t_arr, d_arr = _replay_closest(flow, path, t_init, x_init, X_f, 1.3 * T)
            t_0, d_0 = _replay_closest(flow, path, 0.0, starts[pid], X_f, 1.3 * T)
            print(f"{e}/{pid}: back to start {off / h:.2f} h; replay from t_init closest "
                  f"{d_arr / h:.3f} h at {(t_arr - T) / T:+.4%} of T; from the start "
                  f"{d_0 / h:.2f} h at {(t_0 - T) / T:+.3%}")
            assert abs(t_arr - T) < 0.01 * T and d_arr < 2 * h, pid
            checked += 1
    assert checked >= 3
    with pytest.raises(ValueError, match="unknown assignment rule"):
        solve_team_game(prob, COARSE, rule="nearest")


def test_a_game_decided_before_its_fronts_start_is_flagged() -> None:
    """A slow evader (0.3 m/s) on a coarse grid: the fronts start when its initial set is
    2.25 cells wide (here clamped to half the horizon, 2.5 s), after the closed-form
    capture at 3.5 / 1.7 = 2.06 s; T = t_init is then only an upper bound and the result
    says so. Catches that case reported as a plain capture time."""
    from pe_ros.core.capture_game.team_game import CaptureAtFrontStartWarning

    prob = TeamGameProblem(UniformFlow([0.0, 0.0, 0.0]), BOX, [("P1", (2.0, 5.0, 5.0), 2.0)],
                           [("E1", (5.5, 5.0, 5.0), 0.3)], horizon=5.0)
    with pytest.warns(CaptureAtFrontStartWarning, match="E1 captured when the fronts start"):
        res = solve_team_game(prob, replace(COARSE, grid_shape=11), paths=False)
    game = res.games["E1"]
    assert game is not None and res.capture_times["E1"] == game.t_init == 2.5
    assert "refine" in res.message


# the eq. (97) game ends against a wall of this small box (the warning says so): the test
# compares two runs of the same game, not the game with open water
@pytest.mark.filterwarnings("ignore::pe_ros.core.capture_game.problem."
                            "CaptureOnDomainBoundaryWarning")
@pytest.mark.parametrize("v_e", [1.0, 1.9])
def test_skipped_capture_tests_leave_the_game_unchanged(v_e, monkeypatch) -> None:
    """In 3D the whole-grid capture test is skipped at the steps where a node of the
    usable set proves it cannot capture (:func:`~.propagation._uncaught_at`) or, in the
    sub-cell games, where the last test's minimiser is still in the interpolated usable
    set (:func:`~.usable_set.usable_value_at` < 0, the witness rule of
    :func:`~.propagation.advance_fronts`): T, X_f and the steps equal those of the game
    that tests every step without a witness, bit for bit, with most tests skipped - under
    Prop. 4.1 (sub-cell test; the witness rule skips more) and for an evader faster than a
    pursuer (eq. 97, lattice test, whose previous value the secant needs; node rule only).
    Catches a certificate that skips a step where the test would capture (a late T), and
    a secant fed the value of an older test than the previous step's."""
    from pe_ros.core.capture_game import propagation
    from pe_ros.core.capture_game.solve import solve_capture_game

    prob = TeamGameProblem(UniformFlow(W), BOX, PURSUERS, [("E1", (4.0, 4.0, 4.0), v_e)],
                           horizon=8.0).subgame("E1", ("P1", "P3"))
    assert prob.prop_4_1 == (v_e < 1.8)
    calls = {"n": 0}
    for name in ("usable_margin", "usable_margin_subcell"):
        real = getattr(propagation, name)

        def counted(*a, real=real, **k):  # type: ignore[no-untyped-def]
            calls["n"] += 1
            return real(*a, **k)
        monkeypatch.setattr(propagation, name, counted)
    runs = []
    for skip in ("both", "node", "none"):
        if skip == "node":              # no witness point: psi there reads as +inf
            monkeypatch.setattr(propagation, "_witness_psi", lambda g, x, *a: (np.inf, x))
        if skip == "none":
            monkeypatch.setattr(propagation, "_uncaught_at", lambda *a: False)
        calls["n"] = 0
        res = solve_capture_game(prob, COARSE, classify=False, paths=False)
        assert res.captured
        runs.append((res.capture_time, tuple(res.capture_point), res.steps, calls["n"]))
    (T, X, steps, n_both), (T1, X1, steps1, n_node), (T0, X0, steps0, n_all) = runs
    print(f"v_e={v_e}: T={T:.4f} s, {steps} steps, {n_both} tests (node rule only "
          f"{n_node}) against {n_all}")
    assert (T, X, steps) == (T1, X1, steps1) == (T0, X0, steps0)
    assert n_all >= steps and n_node <= n_all - 10     # the skip did happen
    if prob.prop_4_1:                   # the witness point skipped more
        assert n_both < n_node
    else:                               # the lattice games have no witness point
        assert n_both == n_node


# the evaders (0.8 m/s) are slower than the flow (1.2 m/s) on purpose: the warning says so
@pytest.mark.filterwarnings("ignore::pe_ros.core.capture_game.problem."
                            "FlowFasterThanVehicleWarning")
def test_one_sweep_catches_an_evader_before_a_helper_has_joined_its_team() -> None:
    """The one sweep of Prop. 5.1 and the team games (``one_sweep``): a game may end before
    its team is known. In a flow of 1.2 m/s along x, P2 (2 m/s) starts 2 m downstream of
    E1 (0.8 m/s): its ball swallows E1's at 2 / (2 - 0.8) = 1.67 s, but it reaches E1's
    *start* point (Prop. 5.1's entry, against the flow) only at 2 / (2 - 1.2) = 2.5 s, so
    E1 is caught 0.8 s (8 steps) before P2 joins its team; P1 goes to E2. The sweep's T_j
    are within one cell of margin motion (2 h / (u - v)) of the closed form and within a
    tenth of a step (0.1 x 0.1 s) of the separate games (assignment, then each team from
    t0; the two differ in t_init and step sizes only), with the same teams. Catches a
    checkpoint proved against the decided pursuers only (E1 had none before 2.5 s: its
    game would resume after the capture, at T >= 2.4 s) or one taken after the evader's
    capture."""
    flow = UniformFlow([1.2, 0.0, 0.0])
    pursuers = [("P1", (3.0, 8.5, 6.0), 2.0), ("P2", (5.0, 4.0, 4.0), 2.0)]
    evaders = [("E1", (3.0, 4.0, 4.0), 0.8), ("E2", (3.0, 8.5, 8.0), 0.8)]
    prob = TeamGameProblem(flow, BOX, pursuers, evaders, horizon=4.0)
    P = {p: (np.array(x), u) for p, x, u in pursuers}
    sweep = solve_team_game(prob, COARSE, paths=False, one_sweep=True)
    apart = solve_team_game(prob, COARSE, paths=False, one_sweep=False)
    assert sweep.teams == apart.teams == {"E1": ("P2",), "E2": ("P1",)}
    entry = sweep.assignment.entry.times
    assert entry[1, 0] > 2.3          # P2 joins E1's team at ~2.5 s ...
    for e, x, v in evaders:
        team = sweep.teams[e]
        exact = capture_time(x, v, [P[p][0] for p in team], [P[p][1] for p in team])
        got, ref = sweep.capture_times[e], apart.capture_times[e]
        game = sweep.games[e]
        assert got is not None and ref is not None and game is not None
        print(f"{e} <- {team}: sweep T = {got:.4f} s (resumed at "
              f"{game.timings['resumed_at']:.3f} s), separate games {ref:.4f} s, closed "
              f"form {exact:.4f} s; P2's entry {entry[1, 0]:.3f} s")
        assert abs(got - exact) < 2 * H / (2.0 - 0.8)
        assert abs(got - ref) < 0.01
        assert game.timings["resumed_at"] < got
    assert sweep.capture_times["E1"] < 2.0    # ... after E1 was caught
