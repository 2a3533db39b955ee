"""The moment expansion (eqs. 130-132) against closed forms, and the confidence ellipse of
Def. 6.3 against brute force; the text's g_P is shown not to describe that ellipse."""

import numpy as np
import pytest
from scipy import integrate, linalg, stats

from pe_ros.core.flow.flow_models import AffineFlow
from pe_ros.core.flow.stochastic_flow import ConstantDiffusion, StochasticFlow
from pe_ros.core.stochastic.moments import (
    chi2_radius,
    covariance_rate,
    ellipse_points,
    ellipse_support,
    lyapunov_covariance,
    mahalanobis_squared,
    propagate_moments,
)

A138 = np.array([[0.2, 0.3], [-0.15, 0.1]])
XS = np.array([15.0, 15.0])
B138 = 0.25 * np.eye(2)
FLOW_138 = StochasticFlow(AffineFlow.about(A138, XS), ConstantDiffusion(B138))
U_FIG39 = 2.0 * np.array([np.cos(np.pi / 4), np.sin(np.pi / 4)])


def test_covariance_rate_is_eq_132() -> None:
    """Catches D S + S D (no transpose) or a missing G G' term: checked on a non-symmetric
    D where D S != S D'."""
    D = np.array([[0.2, 0.3], [-0.15, 0.1]])
    S = np.array([[1.0, 0.2], [0.2, 0.5]])
    Q = np.array([[0.1, 0.0], [0.0, 0.2]])
    np.testing.assert_allclose(covariance_rate(D, S, Q), D @ S + S @ D.T + Q, atol=1e-15)


@pytest.mark.parametrize("D", [A138, np.array([[-0.4, 1.0], [-1.0, -0.2]])],
                         ids=["eq138", "stable-focus"])
def test_van_loan_matches_the_integral_by_quadrature(D) -> None:
    """The closed form itself against adaptive quadrature of int e^{Ds} Q e^{D's} ds:
    catches a Van Loan block read the wrong way round (F12 F22' instead of F22' F12)."""
    Q = np.array([[0.0625, 0.01], [0.01, 0.04]])
    for t in (0.3, 2.0, 5.0):
        ref, _ = integrate.quad_vec(lambda s: linalg.expm(D * s) @ Q @ linalg.expm(D.T * s),
                                    0.0, t, epsabs=1e-14, epsrel=1e-12)
        np.testing.assert_allclose(lyapunov_covariance(D, Q, t), ref, rtol=1e-10, atol=1e-14)


def test_van_loan_tends_to_the_lyapunov_steady_state_for_a_stable_d() -> None:
    """Third method: for a stable D, S(inf) solves D S + S D' + Q = 0 (scipy's Bartels-
    Stewart solver). Catches a sign error in the exponent (-D for D) that still agrees at
    small t to first order."""
    D = np.array([[-0.4, 1.0], [-1.0, -0.2]])
    Q = np.array([[0.0625, 0.01], [0.01, 0.04]])
    ref = linalg.solve_continuous_lyapunov(D, -Q)
    np.testing.assert_allclose(lyapunov_covariance(D, Q, 120.0), ref, rtol=1e-9)


def test_covariance_ode_agrees_with_the_closed_form_at_several_times() -> None:
    """Eq. (132) integrated by propagate_moments against Van Loan's closed form for the
    constant D of flow (138), 1e-8 relative at t = 0.25 ... 4. Catches an ODE right-hand side
    with D' S + S D (transposes swapped), a loose integrator, or results at the wrong times."""
    times = np.array([0.0, 0.25, 1.0, 1.88, 2.0, 4.0])
    traj = propagate_moments(FLOW_138, [12.0, 12.0], U_FIG39, times)
    assert traj.success
    ref = lyapunov_covariance(A138, B138 @ B138.T, times)
    for k in range(1, times.size):
        err = np.linalg.norm(traj.cov[k] - ref[k]) / np.linalg.norm(ref[k])
        assert err < 1e-8, (times[k], err)
    np.testing.assert_array_equal(traj.cov[0], np.zeros((2, 2)))


def test_mean_matches_the_affine_closed_form_and_a_callable_control() -> None:
    """Eq. (130) for F = A (X - X_s) and constant u: X(t) = X_s + e^{At}(X0 - X_s) +
    A^-1 (e^{At} - I) u. Catches the control added twice or dropped, and a callable control
    u(t, x) treated differently from the same constant."""
    times = np.array([0.5, 2.0])
    x0 = np.array([12.0, 12.0])
    traj = propagate_moments(FLOW_138, x0, U_FIG39, times)
    for k, t in enumerate(times):
        E = linalg.expm(A138 * t)
        ref = XS + E @ (x0 - XS) + np.linalg.solve(A138, (E - np.eye(2)) @ U_FIG39)
        np.testing.assert_allclose(traj.mean[k], ref, rtol=1e-10)
    again = propagate_moments(FLOW_138, x0, lambda t, x: U_FIG39, times)
    np.testing.assert_allclose(again.mean, traj.mean, rtol=1e-12)
    np.testing.assert_allclose(again.cov, traj.cov, rtol=1e-12)


def test_chi2_radius_against_the_2d_closed_form_and_the_text() -> None:
    """chi^2 with 2 degrees of freedom is exponential: alpha = -2 ln(1 - c). The text's
    5.991 for 95 %. Catches sqrt(alpha) (a radius in sigmas) or dof = 1."""
    assert chi2_radius(0.95, 2) == pytest.approx(5.991, abs=5e-4)
    for c in (0.5, 0.9, 0.99):
        assert chi2_radius(c, 2) == pytest.approx(-2.0 * np.log1p(-c), rel=1e-12)
    assert chi2_radius(0.95, 3) == pytest.approx(7.815, abs=5e-4)


@pytest.mark.parametrize("bad", [0.0, 1.0, -0.1, 1.5, float("nan")])
def test_chi2_radius_refuses_a_confidence_outside_the_open_unit_interval(bad) -> None:
    """Catches a silent inf (c = 1) or nan alpha that would make every set the plane."""
    with pytest.raises(ValueError, match="confidence"):
        chi2_radius(bad, 2)


def test_ellipse_support_is_the_maximum_over_the_boundary() -> None:
    """sqrt(alpha l' S l) against the brute-force max of l'Y over 20000 boundary points of
    the ellipse, for a tilted S; the points lie on (Y' S^-1 Y = alpha). Catches l' S^-1 l in
    the support function or a boundary scaled by alpha instead of sqrt(alpha)."""
    S = np.array([[0.5, 0.3], [0.3, 0.25]])
    alpha = chi2_radius(0.95, 2)
    pts = ellipse_points(S, alpha, 20000)
    np.testing.assert_allclose(mahalanobis_squared(S, pts), alpha, rtol=1e-12)
    angles = np.linspace(0.0, 2 * np.pi, 37)
    L = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    brute = np.max(pts @ L.T, axis=0)
    np.testing.assert_allclose(ellipse_support(S, L, alpha), brute, rtol=1e-7)
    # batched covariances (..., d, d) and a singular S (S(0) = 0: the ellipse is a point)
    both = ellipse_support(np.stack([S, np.zeros((2, 2))]), L, alpha)
    assert both.shape == (2, 37) and np.all(both[1] == 0.0)
    np.testing.assert_allclose(both[0], ellipse_support(S, L, alpha))
    assert ellipse_support(S, L[3], alpha) == pytest.approx(float(brute[3]), rel=1e-7)


def _text_g(S: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """g_P(Y) exactly as printed after Def. 6.3 (centre 0)."""
    lam, V = np.linalg.eigh(S)
    l2, l1 = lam
    v = V[:, 1]
    A = np.arctan(v[1] / v[0])
    c, s = np.cos(A), np.sin(A)
    return (((Y[..., 0] * c + Y[..., 1] * s) / np.sqrt(l1)) ** 2
            + ((Y[..., 0] * s + Y[..., 1] * c) / np.sqrt(l2)) ** 2)


def test_the_texts_g_p_is_not_the_chi_squared_ellipse_unless_axis_aligned() -> None:
    """The text's g_P has (x sin A + y cos A) in its second row: not a rotation. For an
    axis-aligned S it equals the Mahalanobis form; for a major axis at 30 degrees the set
    {g_P <= 5.991} holds a clearly different share of N(0, S) than 95 % (99 % Clopper-
    Pearson interval of 10^5 seeded samples excludes 0.95), while the rotation-based ellipse
    holds 95 %. Catches an implementation that copies the printed formula."""
    alpha = chi2_radius(0.95, 2)
    rng = np.random.default_rng(14)
    S_aligned = np.diag([0.4, 0.1])
    Y = rng.normal(size=(1000, 2))
    np.testing.assert_allclose(_text_g(S_aligned, Y), mahalanobis_squared(S_aligned, Y),
                               rtol=1e-10)
    a = np.pi / 6
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    S = R @ np.diag([0.4, 0.1]) @ R.T
    n = 100_000
    Y = rng.multivariate_normal(np.zeros(2), S, size=n)
    for g, inside_expected in ((_text_g(S, Y), False), (mahalanobis_squared(S, Y), True)):
        k = int(np.sum(g <= alpha))
        lo = stats.beta.ppf(0.005, k, n - k + 1)
        hi = stats.beta.ppf(0.995, k + 1, n - k)
        assert (lo <= 0.95 <= hi) == inside_expected, (k / n, lo, hi)
    # the boundary points of ellipse_points are not on the text's level set
    pts = ellipse_points(S, alpha, 360)
    assert np.max(np.abs(_text_g(S, pts) - alpha)) > 1.0
