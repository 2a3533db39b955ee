"""Shipped games of chapters 7-8 against the values and claims of the dissertation."""

from __future__ import annotations

import numpy as np
import pytest

from pe_ros.core.gtddp.game_problems import (
    cartpole_scenario,
    pursuit_evasion_scenario,
    scalar_scenario,
    sgtddp_pendulum_scenario,
)
from pe_ros.core.gtddp.monte_carlo import simulate_policy


def test_pursuit_evasion_without_flow_moves_along_line_of_sight() -> None:
    # Section 7.4.3: u = v = 0.7854 (pi/4), cost converged in 4 iterations (Fig. 44).
    r = pursuit_evasion_scenario().solve()
    assert r.status == "converged"
    np.testing.assert_allclose(r.u, np.pi / 4, atol=1e-3)
    np.testing.assert_allclose(r.v, np.pi / 4, atol=1e-3)
    # analytic: the distance shrinks at v_P - v_E = 0.2 along the line of sight
    d0 = np.sqrt(2.0)
    assert r.cost == pytest.approx(0.5 * ((d0 - 0.2 * 2.0) ** 2 - d0**2), rel=1e-6)
    # "The convergence of the cost is achieved in 4 iterations" (Fig. 44d); measured: every
    # cost from the 4th update on within 1e-6 (relative) of the last, within 1e-2 from the
    # 2nd. Catches a solve that is not the text's full step: gamma 0.9 needs 5, 0.8 needs 6.
    J = r.cost_history
    assert next(k for k in range(J.size)
                if np.all(np.abs(J[k:] - J[-1]) <= 1e-6 * abs(J[-1]))) <= 4


def test_pursuit_evasion_in_flow_converges_to_time_varying_headings() -> None:
    r = pursuit_evasion_scenario(with_flow=True).solve()
    assert r.status == "converged"
    assert np.ptp(r.u) > 0.05 and np.ptp(r.v) > 0.05  # the flow bends the headings
    no_flow = pursuit_evasion_scenario().solve()
    assert abs(r.cost - no_flow.cost) > 1e-4


def test_scalar_game_noise_pulls_mean_away_from_target() -> None:
    # Fig. 47(a): the state-dependent noise b x^2 dw changes the mean trajectory.
    finals = []
    for b in (0.0, 0.2, 0.4, 0.6, 1.0):
        r = scalar_scenario(b=b).solve()
        assert r.status == "converged", r.message
        finals.append(r.x[-1, 0])
    assert finals[0] == pytest.approx(2.0, abs=0.01)
    assert np.all(np.diff(finals) < 0)


def test_smaller_R_v_steers_mean_earlier_and_reduces_variance() -> None:
    # Chapter 8 (Fig. 48): "as R_v decreases, the feed-forward control steers the mean
    # trajectory towards the desired state earlier [and] the feedback gains reduce the
    # variability". Minimiser's feedback policy only, 200 seeded runs.
    stats = {}
    for R_v in (0.13, 10.0):
        sc = sgtddp_pendulum_scenario(R_v=R_v, n_steps=250)
        r = sc.solve()
        assert r.status == "converged"
        mc = simulate_policy(sc.game, r, sc.x0, n_runs=200, seed=7)
        stats[R_v] = mc
    k = 50  # t = 0.2 s
    assert stats[0.13].mean[k, 0] < stats[10.0].mean[k, 0] - 0.3
    assert np.mean(stats[0.13].std[:, 0]) < 0.8 * np.mean(stats[10.0].std[:, 0])


def test_sgtddp_steers_mean_earlier_than_gtddp() -> None:
    # Fig. 49: R_v = 1, alpha = 4; SGT-DDP drives the mean to the target earlier.
    sc = sgtddp_pendulum_scenario(R_v=1.0, alpha=4.0, n_steps=250)
    sto, det = sc.solve(), sc.solve(stochastic=False)
    m_sto = simulate_policy(sc.game, sto, sc.x0, n_runs=200, seed=11)
    m_det = simulate_policy(sc.game, det, sc.x0, n_runs=200, seed=11)
    assert m_sto.mean[50, 0] < m_det.mean[50, 0] - 0.1


def test_cartpole_swings_up() -> None:
    # Eqs. (212)-(215), gamma = 0.3: no published numbers; check the pole ends upright.
    r = cartpole_scenario(max_iterations=60).solve()
    assert r.success
    assert r.cost_history[-1] < 1e-2 * r.cost_history[0]
    assert abs(r.x[-1, 2]) < 0.05 and abs(r.x[-1, 1]) < 0.05
