"""The fleet in a stochastic flow (eq. 126): Euler-Maruyama with one seeded noise stream per
vehicle; its sampled statistics against eqs. (130)-(132); deterministic flows untouched."""

import numpy as np
from scipy import stats

from pe_ros import scenario_file
from pe_ros.core.sim.fleet import Fleet
from pe_ros.core.stochastic.moments import chi2_radius, mahalanobis_squared, propagate_moments

U_FIG39 = [float(2.0 * np.cos(np.pi / 4)), float(2.0 * np.sin(np.pi / 4))]


def _scenario(n_evaders: int, seed: int = 0, diffusion: bool = True):
    evaders = "".join(
        f"  - {{id: e{i}, role: evader, position: [12, 12], max_speed: 2.0,\n"
        f"     behaviour: {{type: fixed_velocity, velocity: {U_FIG39}}}}}\n"
        for i in range(n_evaders))
    noise = "  diffusion: {model: constant, B: [[0.25, 0.0], [0.0, 0.25]]}\n" if diffusion else ""
    return scenario_file.parse(f"""
name: noisy_fleet
dimension: 2
domain: {{lower: [-100, -100], upper: [100, 100]}}
flow:
  model: affine
  A: [[0.2, 0.3], [-0.15, 0.1]]
  center: [15.0, 15.0]
{noise}simulation: {{dt: 0.05, t_max: 2.0, capture_radius: 0.01, seed: {seed}}}
vehicles:
  - {{id: p1, role: pursuer, position: [-90, -90], max_speed: 1.0}}
{evaders}""")


def _run(fleet: Fleet, steps: int) -> np.ndarray:
    for _ in range(steps):
        fleet.step()
    return fleet.positions.copy()


def test_same_seed_same_run_other_seed_other_run() -> None:
    """Catches noise from an unseeded or global generator (runs not reproducible) and a
    seed that is read but not used; reset() must restart the streams."""
    a = _run(Fleet(_scenario(3, seed=4)), 20)
    fleet = Fleet(_scenario(3, seed=4))
    b = _run(fleet, 20)
    c = _run(Fleet(_scenario(3, seed=5)), 20)
    np.testing.assert_array_equal(a, b)
    assert np.all(a[1:] != c[1:])
    fleet.reset()
    np.testing.assert_array_equal(_run(fleet, 20), a)


def test_each_vehicle_has_its_own_stream() -> None:
    """Vehicle i's noise is stream i of SeedSequence(seed).spawn(n): it does not change when
    another vehicle is added after it or is steered differently, and two vehicles with the
    same start and control part ways. Catches one shared stream (vehicles' noise would
    depend on the vehicle count and order) and identical noise for all."""
    two = Fleet(_scenario(2, seed=9))
    three = Fleet(_scenario(3, seed=9))
    three.set_command("p1", [1.0, 0.0])
    a, b = _run(two, 10), _run(three, 10)
    np.testing.assert_array_equal(a[1:3], b[1:3])
    assert not np.allclose(a[1], a[2])


def test_sampled_statistics_of_the_fleet_match_eqs_130_132() -> None:
    """600 evaders from [12, 12] under u = 2[cos pi/4, sin pi/4] in flow (138), stepped by the
    fleet to t = 2 (dt 0.05 s, 10 Euler-Maruyama sub-steps, seed 0): their mean and
    covariance are within 4 SE of eqs. (130)-(132), and 0.95 lies in the 99 % Clopper-Pearson
    interval of the share inside the 95 % ellipse. Catches increments not scaled by
    sqrt(h) (10x too small a covariance), noise added once per step instead of per
    sub-step, and the drift dropped in the stochastic path."""
    n = 600
    sc = _scenario(n)
    X = _run(Fleet(sc), 40)[1:]
    mom = propagate_moments(sc.flow, [12.0, 12.0], U_FIG39, [2.0])
    m, S = mom.mean[-1], mom.cov[-1]
    se_m = np.sqrt(np.diag(S) / n)
    se_S = np.sqrt((np.outer(np.diag(S), np.diag(S)) + S**2) / (n - 1))
    assert np.all(np.abs(X.mean(axis=0) - m) < 4 * se_m)
    assert np.all(np.abs(np.cov(X.T) - S) < 4 * se_S)
    k = int(np.sum(mahalanobis_squared(S, X - m) <= chi2_radius(0.95, 2)))
    lo = stats.beta.ppf(0.005, k, n - k + 1)
    hi = stats.beta.ppf(0.995, k + 1, n - k)
    assert lo <= 0.95 <= hi


def test_preview_is_the_step_and_continuous() -> None:
    """preview(dt) is where step() puts the vehicles, preview(0) where they are; in between
    the path is continuous. Catches a preview that draws fresh noise (closed-loop events
    would then bracket a root on another path than the one stepped)."""
    fleet = Fleet(_scenario(2, seed=3))
    before = fleet.positions.copy()
    np.testing.assert_array_equal(fleet.preview(0.0), before)
    mid = [fleet.preview(s) for s in np.linspace(0.0, 0.05, 51)]
    # the evaders move at ~3 m/s plus noise of 0.018 m per 5 ms sub-step: a continuous path
    # moves < 0.01 m per 1 ms; a fresh draw per call would jump by ~0.02-0.05 m
    jumps = np.max(np.abs(np.diff(np.array(mid)[:, 1:], axis=0)))
    assert jumps < 0.01
    end = fleet.preview(0.05)
    fleet.step()
    np.testing.assert_array_equal(fleet.positions, end)


def test_deterministic_flow_keeps_the_exact_integrator() -> None:
    """Without a diffusion the fleet integrates the flow exactly as before (advance, DOP853):
    catches an Euler-Maruyama path taken for deterministic flows (an O(dt) error)."""
    from scipy import linalg

    fleet = Fleet(_scenario(1, diffusion=False))
    X = _run(fleet, 40)[1]
    A = np.array([[0.2, 0.3], [-0.15, 0.1]])
    E = linalg.expm(A * 2.0)
    xs, x0, u = np.array([15.0, 15.0]), np.array([12.0, 12.0]), np.array(U_FIG39)
    exact = xs + E @ (x0 - xs) + np.linalg.solve(A, (E - np.eye(2)) @ u)
    np.testing.assert_allclose(X, exact, atol=1e-8)
    assert not fleet.stochastic
