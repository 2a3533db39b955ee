"""The exact affine reference of Prop. 6.1: its matrix exponential and covariance against
scipy and the covariance ODE, and its capture time against chapter 5's affine capture time;
the team reference (union of pursuers, brute force on the exact sets) against the one-pursuer
support-function time."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from pe_ros.core.capture_game.affine_reach import AffineReachableSet, capture_time
from pe_ros.core.stochastic.affine_reference import (
    AffineStochasticGame,
    AffineTeamGame,
    batch_expm,
    van_loan_covariance,
)

A = np.array([[0.2, 0.3], [-0.15, 0.1]])
B_VEC = -A @ np.array([15.0, 15.0])


def test_batch_expm_matches_scipy_over_a_range_of_norms() -> None:
    """Random 2x2 and 4x4 matrices scaled from 1e-3 to 40: relative error < 1e-12. Catches
    a missing squaring step or a truncated series (visible at large norms)."""
    rng = np.random.default_rng(5)
    for d in (2, 4):
        M = rng.normal(size=(30, d, d)) * np.logspace(-3, np.log10(40.0), 30)[:, None, None]
        ours = batch_expm(M)
        for k in range(30):
            ref = expm(M[k])
            assert np.linalg.norm(ours[k] - ref) <= 1e-12 * np.linalg.norm(ref)


def test_van_loan_covariance_solves_the_covariance_ode() -> None:
    """Eq. (132) with D = A, G G' non-diagonal, integrated by DOP853: agreement to 1e-10.
    Catches a transposed block (S D' + D S swapped for D' S + S D) or a wrong factor."""
    Q = np.array([[0.0625, 0.02], [0.02, 0.03]])
    sol = solve_ivp(lambda t, y: (A @ y.reshape(2, 2) + y.reshape(2, 2) @ A.T + Q).ravel(),
                    (0.0, 2.3), np.zeros(4), method="DOP853", rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(van_loan_covariance(A, Q, 2.3), sol.y[:, -1].reshape(2, 2),
                               atol=1e-10)


def test_zero_noise_reference_equals_chapter_5s_affine_capture_time() -> None:
    """With alpha = 0 the reference is the mean game, whose T chapter 5's affine reference
    computes by a first entry of ``c_E - c_P`` into ``(u - v) K`` (another formulation):
    1.71763 s for section 6.4. With equal covariances and alpha = 5.991 the same T: the
    ellipse terms cancel. Catches a margin that mixes the players' centres or speeds."""
    Q = 0.0625 * np.eye(2)
    g = AffineStochasticGame(A, B_VEC, np.array([12.0, 12.0]), 3.0, np.array([14.0, 14.0]),
                             1.0, Q, Q, 5.991)
    p = AffineReachableSet(tuple(map(tuple, A)), tuple(B_VEC), (12.0, 12.0), 3.0)
    e = AffineReachableSet(tuple(map(tuple, A)), tuple(B_VEC), (14.0, 14.0), 1.0)
    T5 = capture_time(p, e, 4.0, scan=80)
    assert g.capture_time(4.0, scan=80) == pytest.approx(T5, abs=1e-9)
    assert T5 == pytest.approx(1.71763, abs=1e-5)


Q_138 = 0.0625 * np.eye(2)            # B B', B = 0.25 I (section 6.4)


def _games(pursuers, r: float, noise: float = 1.0, x_e=(14.0, 14.0)):  # type: ignore[no-untyped-def]
    return tuple(AffineStochasticGame(A, B_VEC, np.array(p, float), u, np.array(x_e, float),
                                      1.0, noise * Q_138, noise * Q_138, 5.991,
                                      capture_radius=r) for p, u in pursuers)


@pytest.mark.parametrize("r", [0.0, 0.5])
def test_team_bounds_with_one_pursuer_enclose_the_support_function_margin(r: float) -> None:
    """One pursuer: the team reference's branch-and-bound bounds of max_{y in K} dist(y, C)
    must enclose the support-function margin max_l h~_E - h~_P - r (equal for convex sets)
    before, near and after section 6.4's T, within 0.02 m of each other. Catches a wrong
    support point of K, a Lipschitz slack missing (upper below the truth), cells dropped
    that hold the maximum, the capture radius dropped or doubled, and the players'
    covariances swapped."""
    (g,) = _games((((12.0, 12.0), 3.0),), r)
    team = AffineTeamGame((g,))
    for t in (0.6, 1.45 if r else 1.7, 2.2):
        lo, hi = team.margin_bounds(t)
        m = g.margin(t)
        assert lo - 1e-6 <= m <= hi + 1e-6 and hi - lo <= 0.02, (t, lo, m, hi)
