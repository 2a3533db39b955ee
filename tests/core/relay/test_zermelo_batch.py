"""Vectorised eq. (7) against the scalar brentq solver, a brute-force search and the
constant-wind closed form; bad inputs."""

import numpy as np
import pytest

from pe_ros.core.flow.flow_models import AffineFlow, UniformFlow, UniformTimeVaryingFlow
from pe_ros.core.relay.zermelo import (
    flow_integral_table,
    time_to_intercept,
    time_to_intercept_batch,
    time_to_intercept_brute_force,
)

CH2_WIND = UniformTimeVaryingFlow(["-0.2 - 0.2*cos(t)", "0.3"], speed_bound=0.5)


@pytest.mark.parametrize("seed", range(3))
def test_batch_matches_scalar_brentq_from_any_start_time(seed: int) -> None:
    rng = np.random.default_rng(seed)
    P, E = rng.uniform(-8, 8, (7, 2)), rng.uniform(-8, 8, (5, 2))
    u = rng.uniform(0.8, 2.0, 7)
    t_k = rng.uniform(0, 20)
    res = time_to_intercept_batch(P, E, u, CH2_WIND, t_k)
    assert res.success and res.max_residual < 1e-10
    for i in range(7):
        for j in range(5):
            ref = time_to_intercept(P[i], E[j], u[i], CH2_WIND, t_k)
            assert res.time[i, j] == pytest.approx(ref.time, abs=1e-9)
            np.testing.assert_allclose(res.control[i, j], ref.control, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(res.control, axis=-1), u[:, None] + 0 * res.time,
                               rtol=1e-9)


def test_batch_against_brute_force_root_search() -> None:
    rng = np.random.default_rng(7)
    P, E = rng.uniform(-5, 5, (2, 2)), rng.uniform(-5, 5, (2, 2))
    res = time_to_intercept_batch(P, E, 1.2, CH2_WIND, 2.5)
    for i in range(2):
        for j in range(2):
            ref = time_to_intercept_brute_force(P[i], E[j], 1.2, CH2_WIND, 2.5, horizon=25.0,
                                                samples=25001)
            assert res.time[i, j] == pytest.approx(ref, abs=1e-6)


def test_following_the_control_lands_on_the_target() -> None:
    P, E = np.array([[0.0, 0.0], [4.0, -3.0]]), np.array([[3.0, 5.0]])
    res = time_to_intercept_batch(P, E, 1.2, CH2_WIND, 1.0)
    for i in range(2):
        T = res.time[i, 0]
        land = P[i] + res.control[i, 0] * T + CH2_WIND.displacement(1.0, 1.0 + T)
        np.testing.assert_allclose(land, E[0], atol=1e-9)


def test_constant_wind_closed_form_and_zero_distance() -> None:
    w, u = np.array([0.3, -0.2]), 1.2
    Y = np.array([[3.0, 4.0], [0.0, 0.0]])
    res = time_to_intercept_batch(np.zeros((1, 2)), Y, u, UniformFlow(w), 0.0)
    a, b, c = u**2 - w @ w, 2 * (Y[0] @ w), -(Y[0] @ Y[0])
    assert res.time[0, 0] == pytest.approx((-b + np.sqrt(b * b - 4 * a * c)) / (2 * a),
                                           rel=1e-13)
    assert res.time[0, 1] == 0.0 and np.all(res.control[0, 1] == 0.0)


def test_three_dimensional_flow() -> None:
    f = UniformTimeVaryingFlow(["0.1*sin(t)", "0.3", "-0.1*cos(2*t)"], speed_bound=0.5)
    P, E = np.array([[0.0, 0.0, 0.0]]), np.array([[2.0, -1.0, 3.0]])
    res = time_to_intercept_batch(P, E, 1.0, f, 0.3)
    ref = time_to_intercept(P[0], E[0], 1.0, f, 0.3)
    assert res.time[0, 0] == pytest.approx(ref.time, abs=1e-9)


def test_table_is_exact_at_nodes_and_within_its_hermite_bound() -> None:
    tab = flow_integral_table(CH2_WIND, 0.7, 10.0, step=0.01)
    for T in (0.0, 1.0, 3.333, 9.99):
        np.testing.assert_allclose(tab.displacement(T), CH2_WIND.displacement(0.7, 0.7 + T),
                                   atol=1e-11)


def test_pursuer_not_faster_than_the_wind_is_rejected() -> None:
    with pytest.raises(ValueError, match="exceed the flow bound"):
        time_to_intercept_batch([[0, 0]], [[1, 1]], 0.5, CH2_WIND, 0.0)


def test_space_dependent_flow_is_rejected() -> None:
    with pytest.raises(ValueError, match="uniform"):
        time_to_intercept_batch([[0, 0]], [[1, 1]], 1.0, AffineFlow(np.eye(2)), 0.0)


def test_translation_invariance() -> None:
    P, E = np.array([[1.0, 2.0]]), np.array([[4.0, 7.0]])
    s = np.array([50.0, -20.0])
    a = time_to_intercept_batch(P, E, 1.2, CH2_WIND, 1.3).time
    b = time_to_intercept_batch(P + s, E + s, 1.2, CH2_WIND, 1.3).time
    assert a[0, 0] == pytest.approx(b[0, 0], rel=1e-12)
