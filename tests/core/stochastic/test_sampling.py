"""Monte Carlo validation of chapter 6's moments (eqs. 130-132) and the 95 % ellipse
(Def. 6.3, Fig. 39) by seeded Euler-Maruyama samples, with the sampling error accounted for:
shares against 99 % Clopper-Pearson intervals, means and covariances within 4 standard
errors (z-bound 4: a false alarm has probability < 1e-4 per entry).

Step choice: Euler-Maruyama's weak error is O(dt). For flow (138) the exact EM recursion
gives the bias at dt = 0.002 as 0.33 SE (mean) and 0.03 SE (covariance) at N = 10^4
(computed in the test below, not assumed)."""

import numpy as np
import pytest
from scipy import linalg, stats

from pe_ros.core.flow.flow_models import AffineFlow, RankineFlow, Singularity
from pe_ros.core.flow.stochastic_flow import AffineDiffusion, ConstantDiffusion, StochasticFlow
from pe_ros.core.stochastic.moments import chi2_radius, mahalanobis_squared, propagate_moments
from pe_ros.core.stochastic.sampling import clopper_pearson, euler_maruyama

A138 = np.array([[0.2, 0.3], [-0.15, 0.1]])
XS = np.array([15.0, 15.0])
B138 = 0.25 * np.eye(2)
FLOW_138 = StochasticFlow(AffineFlow.about(A138, XS), ConstantDiffusion(B138))
U_FIG39 = 2.0 * np.array([np.cos(np.pi / 4), np.sin(np.pi / 4)])
X0 = np.array([12.0, 12.0])
Z = 4.0


def _cov_standard_errors(S: np.ndarray, n: int) -> np.ndarray:
    """SE of the sample covariance entries of n Gaussian samples: sqrt((S_ii S_jj + S_ij^2)
    / (n - 1))."""
    d = np.diag(S)
    return np.sqrt((np.outer(d, d) + S**2) / (n - 1))


def test_fig39_share_in_the_95_ellipse_and_moments_match_eqs_130_132(capsys) -> None:
    """Fig. 39 as a test: 10^4 trajectories from [12, 12] under u = 2[cos pi/4, sin pi/4]
    in flow (138) to t = 2 (dt = 0.002, seed 39). 0.95 must lie in the 99 % CP interval of
    the share inside the 95 % ellipse of (X_bar, S) from eqs. (130)-(132); the sample mean
    and covariance within 4 SE of them. Catches a covariance ODE without the D S + S D'
    terms (S = t B B' holds 88 % of the samples), alpha taken as a radius (sqrt(5.991): 70 %), an
    EM step scaling dW by dt instead of sqrt(dt), and a drift sign error."""
    n, dt, t = 10_000, 0.002, 2.0
    mom = propagate_moments(FLOW_138, X0, U_FIG39, [t])
    m, S = mom.mean[-1], mom.cov[-1]
    # the EM bias at this dt, from the exact EM recursion of the linear SDE (independent of
    # the sampler): it must be small against the standard errors we resolve
    M = np.eye(2) + A138 * dt
    x, P = X0.copy(), np.zeros((2, 2))
    for _ in range(int(round(t / dt))):
        x, P = M @ x + (U_FIG39 - A138 @ XS) * dt, M @ P @ M.T + B138 @ B138.T * dt
    se_m = np.sqrt(np.diag(S) / n)
    se_S = _cov_standard_errors(S, n)
    assert np.all(np.abs(x - m) < 0.5 * se_m) and np.all(np.abs(P - S) < 0.1 * se_S)

    sample = euler_maruyama(FLOW_138, X0, U_FIG39, t, n_paths=n, dt=dt, seed=39)
    X = sample.terminal
    alpha = chi2_radius(0.95, 2)
    k = int(np.sum(mahalanobis_squared(S, X - m) <= alpha))
    lo, hi = clopper_pearson(k, n, 0.99)
    z_mean = (X.mean(axis=0) - m) / se_m
    z_cov = (np.cov(X.T) - S) / se_S
    with capsys.disabled():
        print(f"\nFig. 39 (seed 39, N={n}, dt={dt}): share in the 95 % ellipse {k / n:.4f}, "
              f"99 % CP [{lo:.4f}, {hi:.4f}]; mean z {np.round(z_mean, 2)}, "
              f"cov z {np.round(z_cov[np.triu_indices(2)], 2)}")
    assert lo <= 0.95 <= hi
    assert np.all(np.abs(z_mean) < Z)
    assert np.all(np.abs(z_cov) < Z)


# A Rankine vortex (eqs. 104-105) next to the path and a state-dependent G: the linearised
# moments are an approximation here. eps scales the noise.
VORTEX = RankineFlow([0.0, 0.0], [Singularity((14.0, 13.0), 1.0, ((0.5, -1.5), (1.0, 0.3)))])
_G1 = np.zeros((2, 2, 2))
_G1[0, 0, 0], _G1[1, 1, 1], _G1[0, 1, 1] = 0.015, 0.015, 0.01


def _vortex_flow(eps: float) -> StochasticFlow:
    return StochasticFlow(VORTEX, AffineDiffusion(eps * 0.05 * np.eye(2), eps * _G1))


def test_non_affine_drift_linearised_covariance_error_measured(capsys) -> None:
    """Rankine vortex drift, G(X) affine in X, 10^4 trajectories to t = 2 (dt = 0.005,
    seeds 61, 62). Measured (printed): at full noise the linearised covariance is ~12 % off
    (Frobenius, relative) and the linearised mean ~10 SE off - we assert only that it is
    between 5 % and 20 % and that the share in its 95 % ellipse lies in [0.93, 0.97]; at
    0.35x noise (towards the linear-noise limit) it falls to a few % (4.5 % with seed 62;
    1.9-3 % with other seeds: the sampling floor), asserted < 8 %, and 0.95 is inside the
    99 % CP interval. Catches moments that ignore the drift's Jacobian
    (D = 0: ~100 % off) or freeze the state-dependent G at X0 (13 % off at 0.35x noise), and
    an EM step that applies G(X0) instead of G(X_k)."""
    alpha = chi2_radius(0.95, 2)
    n = 10_000
    rows = []
    for eps, seed in ((1.0, 61), (0.35, 62)):
        flow = _vortex_flow(eps)
        mom = propagate_moments(flow, X0, U_FIG39, [2.0])
        m, S = mom.mean[-1], mom.cov[-1]
        X = euler_maruyama(flow, X0, U_FIG39, 2.0, n_paths=n, dt=0.005, seed=seed).terminal
        C = np.cov(X.T)
        rel = float(np.linalg.norm(C - S) / np.linalg.norm(S))
        z_mean = (X.mean(axis=0) - m) / np.sqrt(np.diag(C) / n)
        k = int(np.sum(mahalanobis_squared(S, X - m) <= alpha))
        rows.append((eps, rel, z_mean, k / n, clopper_pearson(k, n, 0.99)))
    with capsys.disabled():
        for eps, rel, z_mean, share, (lo, hi) in rows:
            print(f"\nvortex, noise x{eps}: linearised cov off by {100 * rel:.1f} %, mean z "
                  f"{np.round(z_mean, 1)}, share in its 95 % ellipse {share:.4f} "
                  f"(99 % CP [{lo:.4f}, {hi:.4f}])")
    (_, rel_full, z_full, share_full, _), (_, rel_small, _, _, (lo, hi)) = rows
    assert 0.05 < rel_full < 0.20
    assert np.max(np.abs(z_full)) > Z          # the linearised mean is measurably off
    assert 0.93 <= share_full <= 0.97
    assert rel_small < 0.08
    assert lo <= 0.95 <= hi


def test_same_seed_same_samples_other_seed_other_samples() -> None:
    """Catches a sampler drawing from a global or unseeded generator."""
    a = euler_maruyama(FLOW_138, X0, U_FIG39, 1.0, n_paths=50, dt=0.01, seed=5)
    b = euler_maruyama(FLOW_138, X0, U_FIG39, 1.0, n_paths=50, dt=0.01, seed=5)
    c = euler_maruyama(FLOW_138, X0, U_FIG39, 1.0, n_paths=50, dt=0.01, seed=6)
    np.testing.assert_array_equal(a.terminal, b.terminal)
    assert not np.any(a.terminal == c.terminal)


def test_paths_stride_times_and_callable_control() -> None:
    """Stored paths at the stride and the end, the last equal to the terminal states; a
    callable u(t, X) equal to the constant gives the same samples; a zero diffusion gives
    the explicit Euler path (checked against the exact solution to O(dt)). Catches an
    off-by-one in the stored steps and a control evaluated at the wrong rows."""
    r = euler_maruyama(FLOW_138, X0, U_FIG39, 1.0, n_paths=20, dt=0.1, seed=1, stride=3)
    np.testing.assert_allclose(r.times, [0.0, 0.3, 0.6, 0.9, 1.0], atol=1e-12)
    assert r.paths is not None and r.paths.shape == (5, 20, 2) and r.steps == 10
    np.testing.assert_array_equal(r.paths[-1], r.terminal)
    np.testing.assert_array_equal(r.paths[0], np.broadcast_to(X0, (20, 2)))
    q = euler_maruyama(FLOW_138, X0, lambda t, X: np.broadcast_to(U_FIG39, X.shape), 1.0,
                       n_paths=20, dt=0.1, seed=1)
    np.testing.assert_array_equal(q.terminal, r.terminal)
    quiet = StochasticFlow(FLOW_138.drift, ConstantDiffusion(np.zeros((2, 2))))
    e = euler_maruyama(quiet, X0, U_FIG39, 1.0, n_paths=3, dt=1e-3, seed=0).terminal
    E = linalg.expm(A138)
    exact = XS + E @ (X0 - XS) + np.linalg.solve(A138, (E - np.eye(2)) @ U_FIG39)
    np.testing.assert_allclose(e, np.broadcast_to(exact, (3, 2)), atol=2e-3)


@pytest.mark.parametrize(("kwargs", "words"), [
    ({"n_paths": 0}, "n_paths"),
    ({"dt": 0.0}, "dt"),
    ({"dt": float("nan")}, "dt"),
    ({"control": np.ones(3)}, "control"),
    ({"t_final": -1.0}, "t_final"),
])
def test_sampler_refuses_bad_arguments(kwargs, words) -> None:
    """Catches a sampler that silently runs zero steps or broadcasts a wrong control."""
    args = {"n_paths": 10, "dt": 0.01, "control": U_FIG39, "t_final": 1.0} | kwargs
    control, t_final = args.pop("control"), args.pop("t_final")
    with pytest.raises(ValueError, match=words):
        euler_maruyama(FLOW_138, X0, control, t_final, seed=0, **args)


def test_clopper_pearson_tail_definition_and_edges() -> None:
    """The interval's ends are where the binomial tails equal (1 - level)/2 (checked with
    scipy.stats.binom, a different function from the beta quantiles used); k = 0 and k = n
    give 0 and 1. Catches swapped beta parameters (an interval not containing k/n)."""
    n, k, level = 1000, 950, 0.99
    lo, hi = clopper_pearson(k, n, level)
    assert lo < k / n < hi
    assert stats.binom.sf(k - 1, n, lo) == pytest.approx(0.005, rel=1e-6)
    assert stats.binom.cdf(k, n, hi) == pytest.approx(0.005, rel=1e-6)
    assert clopper_pearson(0, 10, 0.95)[0] == 0.0 and clopper_pearson(10, 10, 0.95)[1] == 1.0
    with pytest.raises(ValueError, match="level"):
        clopper_pearson(5, 10, 1.0)
    with pytest.raises(ValueError, match="k <= n"):
        clopper_pearson(11, 10, 0.9)


def test_non_square_expression_diffusion_moves_along_its_one_column() -> None:
    """d = 2, m = 1: G = [0.3, 0.1]' (an expression diffusion, the einsum path) in a zero
    drift. Every sample's displacement is a multiple of G's column and its variance is
    t |G|^2 (checked within 4 SE, seed 8). Catches increments drawn with d instead of m
    columns or G applied transposed."""
    from pe_ros.core.flow.flow_models import UniformFlow
    from pe_ros.core.flow.stochastic_flow import ExpressionDiffusion

    flow = StochasticFlow(UniformFlow([0.0, 0.0]), ExpressionDiffusion([["0.3"], ["0.1"]]))
    n, t = 4000, 1.5
    X = euler_maruyama(flow, X0, [0.0, 0.0], t, n_paths=n, dt=0.05, seed=8).terminal - X0
    np.testing.assert_allclose(X[:, 0] * 0.1 - X[:, 1] * 0.3, 0.0, atol=1e-12)
    s = X[:, 0] / 0.3                                   # the Wiener process at t
    assert abs(np.var(s) - t) < 4 * t * np.sqrt(2.0 / n)


def test_exact_affine_transition_has_the_moments_of_eqs_130_132_at_any_step() -> None:
    """``affine_exact`` at a coarse step (dt = 0.25, 8 steps to t = 2, seed 5, N = 2 10^4):
    the sample mean and covariance within 4 SE of eqs. (130)-(132) integrated by the ODE
    solver (propagate_moments, a different method than the transition's matrix
    exponentials), 0.95 in the 99 % CP interval of the 95 %-ellipse share, and every path
    point on the way too (t = 0.5). Euler-Maruyama at this step is off by many SE (checked:
    the test would fail for it), so this catches a transition that is only first order (Phi
    = I + A h), a missing Gamma (drift of the control and gamma), or L with S(h) replaced by
    B B' h. Without noise the samples equal the mean to 1e-9."""
    n, dt, t = 20_000, 0.25, 2.0
    from pe_ros.core.stochastic.sampling import affine_exact

    res = affine_exact(FLOW_138, X0, U_FIG39, t, n_paths=n, dt=dt, seed=5, stride=2)
    assert res.steps == 8 and np.allclose(res.times, [0.0, 0.5, 1.0, 1.5, 2.0])
    mom = propagate_moments(FLOW_138, X0, U_FIG39, res.times[1:])
    alpha = chi2_radius(0.95, 2)
    for j, (m, S) in enumerate(zip(mom.mean, mom.cov), start=1):
        X = res.paths[j]
        assert np.all(np.abs((X.mean(axis=0) - m) / np.sqrt(np.diag(S) / n)) < Z)
        assert np.all(np.abs((np.cov(X.T) - S) / _cov_standard_errors(S, n)) < Z)
    k = int(np.sum(mahalanobis_squared(mom.cov[-1], res.terminal - mom.mean[-1]) <= alpha))
    lo, hi = clopper_pearson(k, n, 0.99)
    assert lo <= 0.95 <= hi
    np.testing.assert_array_equal(res.paths[-1], res.terminal)
    em = euler_maruyama(FLOW_138, X0, U_FIG39, t, n_paths=n, dt=dt, seed=5)
    se = np.sqrt(np.diag(mom.cov[-1]) / n)
    assert np.max(np.abs((em.terminal.mean(axis=0) - mom.mean[-1]) / se)) > Z   # EM is off
    quiet = StochasticFlow(FLOW_138.drift, ConstantDiffusion(np.zeros((2, 2))))
    still = affine_exact(quiet, X0, U_FIG39, t, n_paths=3, dt=dt, seed=0)
    np.testing.assert_allclose(still.terminal, np.broadcast_to(mom.mean[-1], (3, 2)),
                               atol=1e-9)


def test_exact_affine_transition_refuses_what_it_cannot_sample() -> None:
    from pe_ros.core.stochastic.sampling import affine_exact

    with pytest.raises(ValueError, match="affine drift"):
        affine_exact(_vortex_flow(1.0), X0, U_FIG39, 1.0, n_paths=2, dt=0.1, seed=0)
    with pytest.raises(ValueError, match="control"):
        affine_exact(FLOW_138, X0, lambda t, x: x, 1.0, n_paths=2, dt=0.1, seed=0)  # type: ignore[arg-type]
