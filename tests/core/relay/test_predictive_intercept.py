"""Predictive time-to-intercept (P) against independent references: a dense-grid brute force
(no table, no closed form, no root finder), the uniform-flow closed form checked by its own
residual and by a direct minimisation, and eq. (7) itself for a target at rest."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from pe_ros.core.flow.flow_models import (
    RankineFlow,
    Singularity,
    UniformFlow,
    UniformTimeVaryingFlow,
)
from pe_ros.core.relay.predictive_intercept import (
    closed_form_time,
    predictive_intercept_matrix,
    predictive_intercept_pairs,
    predictive_time_to_intercept,
    predictive_time_to_intercept_brute_force,
)
from pe_ros.core.relay.relay_pursuit import time_to_intercept_matrix


@pytest.fixture
def wind() -> UniformTimeVaryingFlow:
    """The chapter 2 wind of section 2.7, |w| <= 0.5."""
    return UniformTimeVaryingFlow(["-0.2 - 0.2*cos(t)", "0.3"], speed_bound=0.5)


def _cases(seed: int, count: int):  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    for _ in range(count):
        P, E = rng.uniform(-2, 12, 2), rng.uniform(2, 8, 2)
        q, h = rng.uniform(0.0, 0.64), rng.uniform(0, 2 * np.pi)
        yield P, E, q * np.array([np.cos(h), np.sin(h)]), float(rng.uniform(0, 6))


def test_time_varying_flow_matches_the_brute_force(wind) -> None:
    """Catches an error in the shifted table W - v T (sign of v, missing the linear term in
    the Hermite rates), in the two-pass table horizon (a root beyond the first table taken
    from the clamped end value) and in the Newton bracket with w_bar + |v|: 12 random pairs,
    u_bar - w_bar - |v| down to 0.06 m/s (brackets of 100+ s), to the brute force's accuracy."""
    for P, E, v, t in _cases(1, 12):
        T, U, X = predictive_time_to_intercept(P, E, v, 1.2, wind, t)
        ref = predictive_time_to_intercept_brute_force(P, E, v, 1.2, wind, t,
                                                       horizon=1.2 * T + 1.0,
                                                       samples=50_001)
        assert T == pytest.approx(ref, abs=2e-6)
        assert np.linalg.norm(U) == pytest.approx(1.2, rel=1e-9)     # Zermelo law, |u| = u_bar
        np.testing.assert_allclose(X, E + v * T, atol=1e-12)           # point on the target's line
        # the pursuer flying U for T with the flow's exact integral lands on the point
        np.testing.assert_allclose(P + U * T + wind.displacement(t, t + T), X, atol=1e-8)


def test_slow_pursuer_first_root_matches_the_brute_force(wind) -> None:
    """u_bar <= w_bar + |v|: g is not monotone and may have several roots or none. Catches
    returning a later root (a bracketing solver started at the far end) or inventing one:
    the scan on the table must give the brute force's first sign change, inf where none."""
    found = 0
    for P, E, v, t in _cases(2, 12):
        v = v * 1.8                              # up to 1.15 m/s against u_bar = 0.9
        T, *_ = predictive_time_to_intercept(P, E, v, 0.9, wind, t, horizon=40.0)
        ref = predictive_time_to_intercept_brute_force(P, E, v, 0.9, wind, t, horizon=40.0,
                                                       samples=80_001)
        if np.isinf(ref):
            assert np.isinf(T)
        else:
            found += 1
            assert T == pytest.approx(ref, abs=2e-6)
    assert 0 < found < 12                        # both kinds of case were exercised


def test_uniform_flow_closed_form_against_direct_minimisation() -> None:
    """Steady uniform flow: the quadratic's smallest positive root. Catches the larger root
    or a sign slip in b = 2 R.c: the residual |R - cT| - uT must vanish and no earlier T may
    come closer (bounded scalar minimisation of |g| on [0, T - 1e-3])."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        w = rng.uniform(-0.35, 0.35, 2)
        P, E, v = rng.uniform(-5, 5, 2), rng.uniform(-5, 5, 2), rng.uniform(-0.5, 0.5, 2)
        T, U, X = predictive_time_to_intercept(P, E, v, 1.2, UniformFlow(w), 0.0)
        R = E - P
        assert abs(np.linalg.norm(R + v * T - w * T) - 1.2 * T) < 1e-10
        g = minimize_scalar(lambda s, R=R, c=v - w: abs(1.2 * s - np.linalg.norm(R + c * s)),
                            bounds=(0.0, max(T - 1e-3, 1e-9)), method="bounded")
        assert g.fun > 1e-6 or T < 1e-3
        np.testing.assert_allclose(P + (U + w) * T, X, atol=1e-10)


def test_closed_form_no_root_and_two_roots() -> None:
    """c faster than u (a = u^2 - |c|^2 < 0): a target running away from a slow pursuer has
    no intercept (inf), one coming towards it is met at the *first* of the two roots.
    Catches returning the second root or nan (sqrt of a negative discriminant)."""
    R = np.array([[10.0, 0.0], [10.0, 0.0]])
    c = np.array([[-2.0, 0.0], [2.0, 0.0]])       # c = w - v: target moves +x / -x at 2
    T = closed_form_time(R, np.array([1.0, 1.0]), c)
    assert np.isinf(T[0])
    assert T[1] == pytest.approx(10.0 / 3.0)      # closing at 1 + 2 m/s, not 10 / (2 - 1)


def test_target_at_rest_is_eq_7(wind) -> None:
    """v = 0 must reduce (P) to eq. (7): the predictive matrix equals the relay's
    time-to-intercept matrix (a different solver path: the relay's batch call), in a
    time-varying and a steady flow."""
    rng = np.random.default_rng(4)
    P, E = rng.uniform(-2, 12, (6, 2)), rng.uniform(2, 8, (3, 2))
    u = np.full(6, 1.2)
    for flow in (wind, UniformFlow([0.3, -0.2])):
        T, U, X = predictive_intercept_matrix(P, u, E, np.zeros((3, 2)), flow, 1.3)
        T7, U7 = time_to_intercept_matrix(P, u, E, flow, 1.3)
        np.testing.assert_allclose(T, T7, rtol=1e-10)
        np.testing.assert_allclose(U, U7, atol=1e-9)
        np.testing.assert_allclose(X, np.broadcast_to(E, X.shape), atol=1e-12)


def test_galilean_invariance(wind) -> None:
    """Moving the target by v and the flow by the same v leaves (P) unchanged (the target's
    frame): T(v, w) = T(0, w - v). Catches v applied with the wrong sign or not at all in
    one of the two code paths (pairs grouped by velocity)."""
    rng = np.random.default_rng(5)
    R, v = rng.uniform(-6, 6, (5, 2)), np.array([0.3, -0.2])
    moved = predictive_intercept_pairs(R, v, 1.2, UniformFlow([0.1, 0.2]), 0.0)
    still = predictive_intercept_pairs(R, np.zeros(2), 1.2, UniformFlow([0.1 - 0.3, 0.2 + 0.2]),
                                       0.0)
    np.testing.assert_allclose(moved.time, still.time, rtol=1e-12)


def test_space_dependent_flow_is_frozen_at_the_pursuer() -> None:
    """The documented approximation: in a Rankine vortex (P) is solved in w(X_P, t). Catches
    freezing at the target or the origin instead: equal to the brute force sampled at the
    pursuer."""
    flow = RankineFlow([0.2, -0.3], [Singularity((14.0, 12.0), 3.0, ((2.0, 1.0), (-2.0, 2.0)))])
    P, E, v = np.array([12.0, 10.5]), np.array([9.0, 13.0]), np.array([0.2, 0.1])
    T, *_ = predictive_time_to_intercept(P, E, v, 1.2, flow, 0.0)
    ref = predictive_time_to_intercept_brute_force(P, E, v, 1.2, flow, 0.0, horizon=20.0)
    assert T == pytest.approx(ref, abs=2e-6)


def test_root_beyond_the_first_table_is_found() -> None:
    """The first table covers 1.5 x the constant-wind guess + 1 s; here the wind helps at t
    (guess 7.3 s, table 12 s) and then turns against the pursuer (root near 13 s). Catches
    a pair whose root lies beyond the first table being solved on it (the kernel would hold
    W at the table's end) instead of on the full bracket's table."""
    flow = UniformTimeVaryingFlow(["0.5*cos(0.5*t)", "0"], speed_bound=0.5)
    P, E, v = np.zeros(2), np.array([8.0, 0.0]), np.array([0.6, 0.0])
    T, *_ = predictive_time_to_intercept(P, E, v, 1.2, flow, 0.0)
    ref = predictive_time_to_intercept_brute_force(P, E, v, 1.2, flow, 0.0, horizon=20.0,
                                                   samples=50_001)
    assert T > 12.0
    assert T == pytest.approx(ref, abs=2e-6)
