"""Sampled games of section 6.4 (Prop. 6.1's probability by Monte Carlo): the strategies'
mechanics, checked where the answer is known (no noise: capture exactly at the mean game's
T) - the noisy estimate itself is a measurement, printed by the CLI and the benchmark."""

from __future__ import annotations

import numpy as np
import pytest

from pe_ros.core.stochastic.affine_reference import AffineStochasticGame
from pe_ros.core.stochastic.sampled_games import FeedbackLaw, sample_games

A = np.array([[0.2, 0.3], [-0.15, 0.1]])
B_VEC = -A @ np.array([15.0, 15.0])
R = 0.5                                    # the scenario's capture radius


def _game(q: float) -> AffineStochasticGame:
    Q = q * np.eye(2)
    return AffineStochasticGame(A, B_VEC, np.array([12.0, 12.0]), 3.0, np.array([14.0, 14.0]),
                                1.0, Q, Q, 5.991, capture_radius=R)


@pytest.fixture(scope="module")
def T_mean() -> float:
    return _game(0.0).capture_time(4.0, scan=60)


def test_feedback_table_gives_the_exact_capture_time_and_direction(T_mean: float) -> None:
    """The inverted table at the start ``z0 = X_E0 - X_P0`` returns the mean game's T (the
    support-function root) to 1e-3 s and a control direction at the start that, for a game
    whose evader runs along +-l, points from P toward E. Catches a wrong sign of the costate
    (e^{-A' s} in place of e^{A' s}), a missing capture radius term, a bad table inversion."""
    law = FeedbackLaw(A, 2.0, R, 4.0, ds=2e-3, n_dir=180, n_tau=80)
    tau, d = law(np.array([[2.0, 2.0]]))
    assert abs(tau[0] - T_mean) < 1e-3
    assert d[0] @ np.array([1.0, 1.0]) / np.sqrt(2) > 0.99


@pytest.mark.parametrize("strategy", ["feedback", "open_loop"])
def test_without_noise_every_game_ends_at_the_mean_game_time(T_mean: float,
                                                             strategy: str) -> None:
    """Zero diffusion: every sampled game is captured by T + dt and none by 0.9 T; in fact
    within 2 ms of T (measured 1e-4 s with dt = 0.01). Catches a pursuer strategy that is not
    the mean game's optimum (late or never), an evader that does not play its optimum (caught
    early), a biased step (Euler's O(dt) mean error was 5 ms at dt = 0.005) and a capture test
    that misses in-step approaches."""
    s = sample_games(_game(0.0), 3, seed=0, T=T_mean, t_end=T_mean + 0.05, dt=0.01,
                     pursuer=strategy)
    assert s.probability_by(T_mean + 0.01) == 1.0
    assert s.probability_by(0.9 * T_mean) == 0.0
    assert np.all(np.abs(s.capture_times - T_mean) < 2e-3), s.capture_times - T_mean
    assert s.mean_game_time == pytest.approx(T_mean, abs=1e-9)


def test_same_seed_same_games_and_noise_spreads_the_capture_times(T_mean: float) -> None:
    """The same seed gives the same capture times; noise makes them differ between samples
    (catches a noise never applied, or one stream shared by every sample)."""
    a = sample_games(_game(0.0625), 40, seed=3, T=T_mean, t_end=T_mean + 0.5, dt=0.01)
    b = sample_games(_game(0.0625), 40, seed=3, T=T_mean, t_end=T_mean + 0.5, dt=0.01)
    np.testing.assert_array_equal(a.capture_times, b.capture_times)
    finite = a.capture_times[np.isfinite(a.capture_times)]
    assert len(np.unique(finite)) > 10
