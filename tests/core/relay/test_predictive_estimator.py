"""The constant-velocity estimator of the predictive assignment: exact on a noise-free line,
unbiased with the stated spread under noise, a calibrated turn test, and the track's window."""

from __future__ import annotations

import numpy as np
import pytest

from pe_ros.core.relay.target_velocity import (
    OK,
    TOO_FEW,
    TURNING,
    TargetTrack,
    VelocityEstimatorSettings,
    estimate_velocity,
)

DT = 0.05


def _line(k: int, v=(0.4, -0.5), x0=(3.0, 5.0), t0=2.0):  # type: ignore[no-untyped-def]
    t = t0 + DT * np.arange(k)
    return t, np.asarray(x0) + (t - t0)[:, None] * np.asarray(v)


def test_noise_free_line_is_exact_and_needs_min_samples() -> None:
    """Catches an off-by-one in the sample count and a fit centred at the wrong time (the
    position must be the one at the *newest* observation)."""
    s = VelocityEstimatorSettings(min_samples=5)
    t, X = _line(4)
    assert estimate_velocity(t, X, s).status == TOO_FEW
    t, X = _line(5)
    est = estimate_velocity(t, X, s)
    assert est.status == OK and est.available
    np.testing.assert_allclose(est.velocity, [0.4, -0.5], atol=1e-12)
    np.testing.assert_allclose(est.position, X[-1], atol=1e-12)


def test_noise_unbiased_with_the_stated_spread_and_false_alarm_rate() -> None:
    """Under N(0, sigma^2) noise: the mean velocity error is ~0 and its spread is
    sigma / sqrt(S_tt) (least squares' own formula, checked by sampling 1500 windows), and a
    straight target is flagged turning at about the stated false-alarm rate. Catches a fit
    that differentiates the last two samples (spread ~sigma sqrt(2) / dt, 10x larger here)
    and a chi-squared test with the wrong degrees of freedom or sigma (rate far from 5 %)."""
    sigma, k = 0.1, 20
    s = VelocityEstimatorSettings(position_noise=sigma, residual_floor=1e-9, false_alarm=0.05,
                                  min_samples=5)
    rng = np.random.default_rng(7)
    t, X = _line(k)
    errs, flagged = [], 0
    for _ in range(1500):
        est = estimate_velocity(t, X + rng.normal(0, sigma, X.shape), s)
        errs.append(est.velocity - [0.4, -0.5])
        flagged += est.status == TURNING
    errs = np.array(errs)
    stated = sigma / np.sqrt(np.sum((t - t.mean()) ** 2))
    assert est.velocity_std == pytest.approx(stated, rel=1e-9)
    np.testing.assert_allclose(errs.mean(axis=0), 0.0, atol=4 * stated / np.sqrt(1500))
    np.testing.assert_allclose(errs.std(axis=0), stated, rtol=0.08)
    assert 0.035 < flagged / 1500 < 0.065


def test_turn_is_detected_one_step_after_it_without_noise() -> None:
    """A 90 degree turn at 0.64 m/s: the first observation after it deviates from the line by
    centimetres, far above the 1 mm floor. Catches a test on the raw residual RMS that the
    pre-turn majority of the window dilutes below its threshold."""
    s = VelocityEstimatorSettings()
    t, X = _line(20, v=(0.64, 0.0))
    Xt = X.copy()
    Xt[-1] = X[-2] + DT * np.array([0.0, 0.64])          # the last step went north
    assert estimate_velocity(t, X, s).status == OK
    est = estimate_velocity(t, Xt, s)
    assert est.status == TURNING and "turns" in est.message


def test_turn_under_noise_detected_or_outgrown() -> None:
    """A 90 degree turn at 0.64 m/s. With sigma = 0.02 m it is flagged within 0.3 s (6
    states) in >= 95 % of 60 seeded runs (measured: median 3 states). With sigma = 0.1 m
    the residual test rarely fires (measured: in 8 of 100 runs; the fit's noise hides a
    1 s-old bend), but once the 1 s window has slid past the turn the estimate is the new
    leg's velocity within 4 standard deviations. Catches a test so loose that small noise
    hides every turn (e.g. sigma counted twice) and a window that never forgets."""
    rng = np.random.default_rng(8)
    found = 0
    for _ in range(60):
        track = TargetTrack(VelocityEstimatorSettings(position_noise=0.02))
        x, hit = np.zeros(2), False
        for k in range(32):
            track.observe(k * DT, x + rng.normal(0, 0.02, 2))
            hit |= track.estimate(max_speed=0.64).status == TURNING and 25 < k <= 31
            x = x + DT * (np.array([0.64, 0.0]) if k < 25 else np.array([0.0, 0.64]))
        found += hit
    assert found >= 57
    s = VelocityEstimatorSettings(position_noise=0.1)
    errs = []
    for _ in range(30):
        track = TargetTrack(s)
        x = np.zeros(2)
        for k in range(25 + 22):
            track.observe(k * DT, x + rng.normal(0, 0.1, 2))
            est = track.estimate(max_speed=0.64)
            x = x + DT * (np.array([0.64, 0.0]) if k < 25 else np.array([0.0, 0.64]))
        errs.append(np.abs(est.velocity - [0.0, 0.64]) / est.velocity_std)
    assert np.percentile(np.array(errs), 95) < 4.0


def test_speed_bound_and_track_window() -> None:
    """The fitted speed is scaled down to the target's bound q_bar (noise can only inflate
    it); the track ignores a re-sent state, drops what is older than the window, and after
    a detected turn restarts from the newest observation. Catches the wrong window edge and
    a duplicate state counted twice (which would bias the fit towards it)."""
    t, X = _line(10, v=(1.0, 0.0))
    est = estimate_velocity(t, X, VelocityEstimatorSettings(), max_speed=0.5)
    np.testing.assert_allclose(est.velocity, [0.5, 0.0], atol=1e-12)

    s = VelocityEstimatorSettings(window=0.5, min_samples=3)
    track = TargetTrack(s)
    for ti, xi in zip(*_line(30)):
        track.observe(ti, xi)
        track.observe(ti, xi + 5.0)                       # re-sent time: ignored
    assert len(track.times) == 11                         # 0.5 s at 0.05 s, both ends
    assert track.times[-1] - track.times[0] == pytest.approx(0.5)
    assert track.estimate().status == OK
    track.observe(track.times[-1] + DT, [100.0, 100.0])   # a jump: not a straight line
    assert track.estimate().status == TURNING
    assert len(track.times) == 1                          # restarted
    assert track.estimate().status == TOO_FEW
