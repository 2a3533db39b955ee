"""Prop. 6.1 by level sets (augmented fronts) against the exact affine reference (support
functions, no grid) on section 6.4's game, with equal and with unequal covariances."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pe_ros.core.capture_game.problem import problem_from_arrays
from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import AffineFlow
from pe_ros.core.flow.stochastic_flow import ConstantDiffusion, StochasticFlow
from pe_ros.core.level_set import LevelSetSettings
from pe_ros.core.stochastic.affine_reference import AffineStochasticGame, AffineTeamGame
from pe_ros.core.stochastic.moments import chi2_radius
from pe_ros.core.stochastic.stochastic_game import solve_stochastic_game

A = np.array([[0.2, 0.3], [-0.15, 0.1]])           # section 6.4
X_S = np.array([15.0, 15.0])
DRIFT = AffineFlow.about(A, X_S)
BOX = Box((5.0, 5.0), (22.0, 22.0))
N = 81


def _problem(flow):  # type: ignore[no-untyped-def]
    return problem_from_arrays(flow, BOX, [[12.0, 12.0]], [3.0], [14.0, 14.0], 1.0,
                               horizon=4.0)


def _settings(n: int = N) -> LevelSetSettings:
    return replace(LevelSetSettings(), grid_shape=(n, n))


def _reference(GGt_p: np.ndarray, GGt_e: np.ndarray) -> float:
    g = AffineStochasticGame(A, -A @ X_S, np.array([12.0, 12.0]), 3.0, np.array([14.0, 14.0]),
                             1.0, GGt_p, GGt_e, chi2_radius(0.95, 2))
    return g.capture_time(4.0, scan=80)


@pytest.fixture(scope="module")
def equal_cov():  # type: ignore[no-untyped-def]
    flow = StochasticFlow(DRIFT, ConstantDiffusion(0.25 * np.eye(2)))
    return solve_stochastic_game(_problem(flow), _settings())


def test_equal_covariances_give_the_exact_mean_game_time(equal_cov) -> None:  # type: ignore[no-untyped-def]
    """Section 6.4: Sigma_P = Sigma_E, so the ellipses cancel and T is the mean game's,
    1.71763 s by the support functions. The grid game dilates both fields on its own (it
    cancels nothing), so this catches a dilation that treats the players differently, a wrong
    secant root, or a capture test on the mean fields only at the wrong time. Measured at 81
    nodes: 1.71926 s (error 1.6e-3 s)."""
    T_exact = _reference(0.0625 * np.eye(2), 0.0625 * np.eye(2))
    assert T_exact == pytest.approx(1.71763, abs=1e-4)
    assert equal_cov.captured
    assert equal_cov.covariance_mode == "uniform"
    assert equal_cov.probability == pytest.approx(0.9025)
    assert abs(equal_cov.capture_time - T_exact) < 0.005


def test_equal_covariances_match_the_deterministic_grid_game(equal_cov) -> None:  # type: ignore[no-untyped-def]
    """The same grid, chapter 4's game in the drift (no noise): T agrees to well under a time
    step (measured 6e-4 s at 81 nodes: 1.71926 vs 1.71990 s). Catches an augmented test
    whose bias is not the level set's own (e.g. a fill value inside the test's region, a
    polygon offset)."""
    det = solve_capture_game(_problem(DRIFT), _settings(), classify=False, paths=False)
    assert abs(equal_cov.capture_time - det.capture_time) < 0.002


@pytest.mark.parametrize("scale_p, scale_e", [(4.0, 1.0)])
def test_unequal_covariances_match_the_exact_reference(scale_p: float, scale_e: float) -> None:
    """A noisier pursuer (G_P = 2 G_E: exact T = 1.2883 s; the noisier evader is the next
    test's, with the capture radius): the ellipses no longer cancel and T moves by -0.4 s.
    Catches a wrong ellipse (shape, orientation, alpha), covariances swapped between the
    players, or a covariance at the wrong time. Measured at 81 nodes: 1.2890 s (error 8e-4 s;
    the noisier evader with point capture: 2.3040 against 2.3006 s)."""
    GGt = 0.0625 * np.eye(2)
    T_exact = _reference(scale_p * GGt, scale_e * GGt)
    rates = {"P1": lambda x, t: np.broadcast_to(scale_p * GGt, np.shape(x)[:-1] + (2, 2)),
             "E": lambda x, t: np.broadcast_to(scale_e * GGt, np.shape(x)[:-1] + (2, 2))}
    res = solve_stochastic_game(_problem(DRIFT), _settings(), diffusions=rates)
    assert res.covariance_mode == "uniform"
    assert abs(res.capture_time - T_exact) < 0.01, (res.capture_time, T_exact)


def test_capture_radius_dilates_the_pursuers_augmented_set() -> None:
    """The scenario's 0.5 m capture radius with a noisier evader: exact T = 2.0203 s (point
    capture: 2.3006); measured 2.0232 s at 81 nodes. Catches a radius ignored or applied
    twice, or applied through a field that is no distance: the HJ field's own r-level put T
    13 ms early here (|grad phi| drifts from 1 in this straining flow), the first-order psi
    6 ms late at 101 nodes with equal covariances."""
    GGt = 0.0625 * np.eye(2)
    ref = AffineStochasticGame(A, -A @ X_S, np.array([12.0, 12.0]), 3.0,
                               np.array([14.0, 14.0]), 1.0, GGt, 4 * GGt, chi2_radius(0.95, 2),
                               capture_radius=0.5)
    T_exact = ref.capture_time(4.0, scan=40)
    rates = {"P1": lambda x, t: np.broadcast_to(GGt, np.shape(x)[:-1] + (2, 2)),
             "E": lambda x, t: np.broadcast_to(4 * GGt, np.shape(x)[:-1] + (2, 2))}
    problem = problem_from_arrays(DRIFT, BOX, [[12.0, 12.0]], [3.0], [14.0, 14.0], 1.0,
                                  horizon=4.0, capture_radius=0.5)
    res = solve_stochastic_game(problem, _settings(), diffusions=rates)
    assert abs(res.capture_time - T_exact) < 0.01, (res.capture_time, T_exact)


def test_characteristic_covariances_equal_the_uniform_ones_in_an_affine_drift() -> None:
    """Mode (b), Sigma along the extremals, gives mode (a)'s T in an affine drift with
    constant G (every extremal has D = A): catches a characteristic integration or
    nearest-point lookup that differs from the closed form along the front."""
    flow = StochasticFlow(DRIFT, ConstantDiffusion(np.diag([0.25, 0.5])))
    a = solve_stochastic_game(_problem(flow), _settings(61))
    b = solve_stochastic_game(_problem(flow), _settings(61), covariance_mode="characteristics",
                              characteristics=128)
    assert b.covariance_mode == "characteristics"
    assert abs(a.capture_time - b.capture_time) < 1e-4


def test_bad_input_is_refused() -> None:
    """Confidence outside (0, 1), a faster evader, a uniform mode where G varies: ValueError
    naming the field (the CLI turns it into one line, exit 2)."""
    flow = StochasticFlow(DRIFT, ConstantDiffusion(0.25 * np.eye(2)))
    with pytest.raises(ValueError, match="confidence"):
        solve_stochastic_game(_problem(flow), _settings(31), confidence=1.0)
    fast = problem_from_arrays(flow, BOX, [[12.0, 12.0]], [1.0], [14.0, 14.0], 2.0)
    with pytest.raises(ValueError, match="v_bar"):
        solve_stochastic_game(fast, _settings(31))
    rates = {"E": lambda x, t: np.einsum("...,ij->...ij", 0.01 * np.asarray(x)[..., 0],
                                         np.eye(2))}
    with pytest.raises(ValueError, match="uniform"):
        solve_stochastic_game(_problem(flow), _settings(31), covariance_mode="uniform",
                              diffusions=rates)


def test_two_pursuers_by_the_union_match_chapter_4_without_noise() -> None:
    """Teams: two pursuers (one on each side of the evader) and no diffusion: the augmented
    sets are the mean sets and T is chapter 4's on the same grid, where the union of the
    pursuers' sets covers the evader's (neither alone would by then). Catches a capture test
    on one pursuer's field only, or a union taken as an intersection. Measured at 61 nodes:
    1.3571 vs 1.3565 s (P1 alone: 1.7225 s)."""
    problem = problem_from_arrays(DRIFT, BOX, [[12.0, 12.0], [16.5, 15.5]], [3.0, 2.5],
                                  [14.0, 14.0], 1.0, horizon=4.0)
    res = solve_stochastic_game(problem, _settings(61))
    det = solve_capture_game(problem, _settings(61), classify=False, paths=False)
    assert res.covariance_mode == "none" and res.captured
    assert abs(res.capture_time - det.capture_time) < 0.003, (res.capture_time,
                                                               det.capture_time)
    alone = solve_capture_game(problem.with_pursuers(["P1"]), _settings(61), classify=False,
                               paths=False)
    assert alone.capture_time > res.capture_time + 0.1


def test_team_scenario_matches_the_team_reference_by_the_union() -> None:
    """chapter6_stochastic_team (three pursuers at 2 m/s around the evader, the flow (138)
    with B = 0.25 I, 0.5 m): the augmented-set game on 101 nodes against the team reference
    (no grid: the evader's augmented set against each pursuer's exact support-function set,
    branch and bound over K, AffineTeamGame). Within 0.02 s (the one-pursuer live test's
    tolerance: a tenth of a cell at the closing speed), the reference proves the union does
    not cover K before T - 0.02 and covers it by T + 0.02, while every pursuer alone is far
    from covering it then (so the union is what the grid game found); without the noise the
    reference is still uncovered at T + 0.02 (the ellipses close the gaps between the
    pursuers: for a team the equal covariances do not cancel). Catches a union taken as one
    pursuer or an intersection, a team game that dilates by the ellipses only once, and the
    old reference's early answer (it sampled K's boundary only and missed the hole where
    the three sets meet: 1.2386 s). Measured: grid 1.3121 s, reference T in [1.3058,
    1.3078] s, without noise [1.7267, 1.7297] s (grid 1.7259 s); 151 nodes: 1.3113 s."""
    from pe_ros.scenario_file import load

    sc = load("chapter6_stochastic_team")
    pursuers = list(sc.pursuers)
    e = sc.evaders[0]
    problem = problem_from_arrays(sc.flow, sc.domain, [p.position for p in pursuers],
                                  [p.max_speed for p in pursuers], e.position, e.max_speed,
                                  capture_radius=sc.simulation.capture_radius, horizon=4.0)
    res = solve_stochastic_game(problem, _settings(101))
    assert res.captured and res.covariance_mode == "uniform"
    T = float(res.capture_time)             # type: ignore[arg-type]
    Q = np.asarray(sc.flow.diffusion.covariance_rate(np.zeros((1, 2)), 0.0))[0]

    def games(noise: float) -> tuple[AffineStochasticGame, ...]:
        return tuple(AffineStochasticGame(A, -A @ X_S, np.array(p.position), p.max_speed,
                                          np.array(e.position), e.max_speed, noise * Q,
                                          noise * Q, chi2_radius(0.95, 2),
                                          capture_radius=sc.simulation.capture_radius)
                     for p in pursuers)

    team = AffineTeamGame(games(1.0))
    assert team.margin_bounds(T - 0.02)[0] > 0.0          # not covered yet
    assert team.margin_bounds(T + 0.02)[1] <= 0.0         # covered
    assert min(g.margin(T + 0.02) for g in games(1.0)) > 0.3
    assert AffineTeamGame(games(0.0)).margin_bounds(T + 0.02)[0] > 0.0
