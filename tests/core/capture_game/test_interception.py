"""Interception in a frozen flow: closed form, eq. (7) of chapter 2, and a simulated check."""

import math

import numpy as np
import pytest

from pe_ros.core.capture_game.interception import interception_time
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.relay.zermelo import solve_intercept_pairs


def test_interception_time_analytic() -> None:
    assert interception_time(np.array([3.0, 0.0]), np.zeros(2), 1.0, 0.0) == pytest.approx(3)
    # evader fleeing at 1 from a pursuer at 2: closing speed 1
    assert interception_time(np.array([3.0, 0.0]), np.array([1.0, 0.0]), 2.0, 0.0) == \
        pytest.approx(3.0)
    # crossing: |[3, t]| = 2 t  ->  t = sqrt(3)
    assert interception_time(np.array([3.0, 0.0]), np.array([0.0, 1.0]), 2.0, 0.0) == \
        pytest.approx(math.sqrt(3.0))
    # capture radius 1: |3 + t| = 1 + 2 t  ->  t = 2
    assert interception_time(np.array([3.0, 0.0]), np.array([1.0, 0.0]), 2.0, 1.0) == \
        pytest.approx(2.0)
    assert interception_time(np.array([3.0, 0.0]), np.array([2.0, 0.0]), 1.0, 0.0) == math.inf



def test_a_stationary_target_in_steady_wind_is_eq_7() -> None:
    """A target unaffected by a steady uniform flow w: its velocity relative to the flow is
    q = -w and eq. (7) applies; the relay's cancellation-free closed form (an independent
    formula) agrees with the quadratic here."""
    rng = np.random.default_rng(7)
    Y = rng.uniform(-5.0, 5.0, (200, 2))
    u = rng.uniform(1.0, 2.0, 200)
    w = np.array([0.3, -0.4])
    T, _, _, _, msg = solve_intercept_pairs(Y, u, UniformFlow(w), 0.0, float(np.hypot(*w)))
    assert "closed form" in msg
    ours = np.array([interception_time(Y[k], -w, float(u[k]), 0.0) for k in range(200)])
    assert np.allclose(ours, T, rtol=1e-12, atol=0.0)


def test_heading_at_the_aim_point_meets_the_evader() -> None:
    """Steering at d + q tau at full speed in a uniform flow closes the gap to r at tau."""
    d, q, u_bar, r = np.array([4.0, 1.0]), np.array([0.3, 0.5]), 1.5, 0.2
    tau = interception_time(d, q, u_bar, r)
    aim = (d + q * tau) / np.linalg.norm(d + q * tau)
    gap = d + q * tau - u_bar * aim * tau
    assert np.linalg.norm(gap) == pytest.approx(r, abs=1e-12)
    assert math.isfinite(tau) and tau > 0
