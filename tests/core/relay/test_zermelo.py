"""Zermelo time-to-intercept (eq. 7) against an independent brute-force search and the
closed form for constant wind."""

import numpy as np
import pytest

from pe_ros.core.flow.flow_models import UniformFlow, UniformTimeVaryingFlow
from pe_ros.core.relay.zermelo import time_to_intercept, time_to_intercept_brute_force

CH2_WIND = UniformTimeVaryingFlow(["-0.2 - 0.2*cos(t)", "0.3"], speed_bound=0.5)


def test_constant_wind_closed_form() -> None:
    # |Y - w T| = u T  ->  (u^2 - |w|^2) T^2 + 2 (Y.w) T - |Y|^2 = 0
    Y, w, u = np.array([3.0, 4.0]), np.array([0.3, -0.2]), 1.2
    a, b, c = u**2 - w @ w, 2 * (Y @ w), -(Y @ Y)
    T = (-b + np.sqrt(b * b - 4 * a * c)) / (2 * a)
    res = time_to_intercept([0.0, 0.0], Y, u, UniformFlow(w), 0.0)
    assert res.success
    assert res.time == pytest.approx(T, rel=1e-12)
    assert np.linalg.norm(res.control) == pytest.approx(u, rel=1e-12)
    # following the control for T lands on the target (eq. 20)
    np.testing.assert_allclose((res.control + w) * res.time, Y, atol=1e-10)


@pytest.mark.parametrize("seed", range(5))
def test_time_varying_wind_against_brute_force(seed: int) -> None:
    rng = np.random.default_rng(seed)
    P, E = rng.uniform(-5, 5, 2), rng.uniform(-5, 5, 2)
    t0 = rng.uniform(0, 6)
    res = time_to_intercept(P, E, 1.2, CH2_WIND, t0)
    ref = time_to_intercept_brute_force(P, E, 1.2, CH2_WIND, t0, horizon=25.0)
    assert res.time == pytest.approx(ref, abs=1e-6)
    # the landing point is the target
    land = P + res.control * res.time + CH2_WIND.displacement(t0, t0 + res.time)
    np.testing.assert_allclose(land, E, atol=1e-9)


def test_translation_invariance() -> None:
    shift = np.array([100.0, -40.0])
    a = time_to_intercept([1, 2], [4, 7], 1.2, CH2_WIND, 1.3)
    b = time_to_intercept(shift + [1, 2], shift + [4, 7], 1.2, CH2_WIND, 1.3)
    assert a.time == pytest.approx(b.time, rel=1e-13)


def test_needs_a_uniform_flow() -> None:
    from pe_ros.core.flow.flow_models import AffineFlow

    with pytest.raises(ValueError, match="uniform"):
        time_to_intercept([0, 0], [1, 1], 1.0, AffineFlow(np.eye(2)), 0.0)
