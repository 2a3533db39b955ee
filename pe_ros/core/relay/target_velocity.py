"""Constant-velocity estimate of a target from its observed positions, with a turn test.

The predictive assignment (:mod:`.predictive_planner`) needs the target's velocity Y'(t),
which chapter 2's pursuers do not know (they measure the current position, section 2.3).
Model over a window of the last ``window`` seconds of observations (t_k, Z_k):

    Z_k = a + b (t_k - t_K) + e_k,      e_k ~ N(0, sigma^2 I_d) independent,

a straight line at constant velocity b (eq. 6 with constant u_T) whose value a at the
newest time t_K is the smoothed current position. Both are the least-squares fit
(closed form: b = sum (t - t_bar)(Z - Z_bar) / S_tt, S_tt = sum (t - t_bar)^2), so
observation noise is averaged out; the velocity's standard deviation is sigma / sqrt(S_tt).

**Turn test.** Under the model the normalised residual sum S = sum |Z_k - a - b (t_k - t_K)|^2
/ sigma_eff^2 is chi-squared with d (k - 2) degrees of freedom; the target is declared
*turning* when S exceeds the (1 - ``false_alarm``) quantile. sigma_eff^2 = sigma^2 +
``residual_floor``^2: the floor keeps the test meaningful without noise (a noise-free
straight line has residuals ~1e-15 m; one step after a 90 degree turn at 0.6 m/s they are
centimetres). A turning or too-short track gives no estimate: the planner then falls back
to eq. (7). With ``restart_on_turn`` the window restarts at the newest observation after a
detected turn, so an estimate of the new leg is available ``min_samples`` observations later.

**Speed bound.** An estimate faster than the target's known bound q_bar (eq. 6) is scaled
down to q_bar (noise can only make the fitted speed too large there).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import chdtri

OK, TOO_FEW, TURNING = "ok", "too_few", "turning"


@dataclass(frozen=True)
class VelocityEstimatorSettings:
    """How targets' velocities are estimated (module docstring)."""

    window: float = 1.0               # [s] observations older than this are dropped
    min_samples: int = 5              # fewest observations for an estimate (>= 3)
    position_noise: float = 0.0       # [m] std sigma of each observed coordinate
    residual_floor: float = 1e-3      # [m] model error allowed with noise-free observations
    false_alarm: float = 1e-3         # P(a straight-moving target is flagged turning) per test
    restart_on_turn: bool = True      # restart the window at the newest sample after a turn

    def __post_init__(self) -> None:
        if not self.window > 0:
            raise ValueError(f"window must be > 0 s, got {self.window}")
        if self.min_samples < 3:
            raise ValueError(f"min_samples must be >= 3 (a residual needs 3), got "
                             f"{self.min_samples}")
        if self.position_noise < 0 or self.residual_floor <= 0:
            raise ValueError("position_noise must be >= 0 and residual_floor > 0")
        if not 0 < self.false_alarm < 1:
            raise ValueError(f"false_alarm must be in (0, 1), got {self.false_alarm}")


@dataclass(frozen=True)
class VelocityEstimate:
    """Result of :func:`estimate_velocity`.

    ``available`` is True only for status ``"ok"``; ``position`` (d,) [m] is the fitted
    position at the newest observation time, ``velocity`` (d,) [m/s] the fitted (and
    speed-bounded) velocity; nan for ``"too_few"``. ``statistic`` / ``threshold``: the turn
    test (module docstring).
    """

    status: str                       # "ok" | "too_few" | "turning"
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    samples: int
    rms_residual: float = float("nan")          # [m]
    statistic: float = float("nan")
    threshold: float = float("nan")
    velocity_std: float = float("nan")          # [m/s] per coordinate
    message: str = ""

    @property
    def available(self) -> bool:
        return self.status == OK


def estimate_velocity(times: ArrayLike, positions: ArrayLike,
                      settings: VelocityEstimatorSettings = VelocityEstimatorSettings(), *,
                      max_speed: float | None = None) -> VelocityEstimate:
    """The constant-velocity fit of observations ``times`` (k,) [s], ``positions`` (k, d)
    [m] (module docstring); ``max_speed``: the target's bound q_bar [m/s], if known."""
    t = np.asarray(times, dtype=float)
    Z = np.asarray(positions, dtype=float).reshape(len(t), -1)
    k, d = Z.shape
    nan = np.full(d, np.nan)
    tc = t - t[-1] if k else t
    s_tt = float(np.sum((tc - tc.mean()) ** 2)) if k else 0.0
    if k < settings.min_samples or s_tt <= 0.0:
        return VelocityEstimate(TOO_FEW, nan, nan, k,
                                message=f"{k} observation(s), {settings.min_samples} needed")
    t_bar, Z_bar = tc.mean(), Z.mean(axis=0)
    b = ((tc - t_bar) @ (Z - Z_bar)) / s_tt
    a = Z_bar - b * t_bar
    r = Z - a - tc[:, None] * b
    sigma2 = settings.position_noise ** 2 + settings.residual_floor ** 2
    stat = float(np.sum(r * r) / sigma2)
    dof = d * (k - 2)
    threshold = float(chdtri(dof, settings.false_alarm))
    rms = float(np.sqrt(np.mean(np.sum(r * r, axis=1))))
    std = float(np.sqrt(sigma2 / s_tt))
    speed = float(np.linalg.norm(b))
    if max_speed is not None and speed > max_speed > 0.0:
        b = b * (max_speed / speed)
    if stat > threshold:
        return VelocityEstimate(TURNING, a, b, k, rms, stat, threshold, std,
                                f"residual test failed (chi2 {stat:.3g} > {threshold:.3g}, "
                                f"rms {rms:.3g} m): the target turns")
    return VelocityEstimate(OK, a, b, k, rms, stat, threshold, std)


class TargetTrack:
    """The observations of one target inside the window, fed in time order.

    An observation at a time not after the newest one replaces nothing and is ignored
    (a re-sent fleet state); one more than ``window`` earlier than the newest is dropped.
    A time going backwards by more than the window (a replay started over) clears the track.
    """

    def __init__(self, settings: VelocityEstimatorSettings) -> None:
        self.settings = settings
        self.times: deque[float] = deque()
        self.positions: deque[NDArray[np.float64]] = deque()

    def observe(self, t: float, position: ArrayLike) -> None:
        if self.times and t <= self.times[-1]:
            if t < self.times[-1] - self.settings.window:
                self.clear()
            else:
                return
        self.times.append(float(t))
        self.positions.append(np.array(position, dtype=float))
        while self.times and self.times[0] < t - self.settings.window - 1e-9:
            self.times.popleft()
            self.positions.popleft()

    def clear(self) -> None:
        self.times.clear()
        self.positions.clear()

    def estimate(self, *, max_speed: float | None = None) -> VelocityEstimate:
        """:func:`estimate_velocity` of the window; after a detected turn (with
        ``restart_on_turn``) the window keeps only the newest observation."""
        if not self.times:
            return estimate_velocity(np.zeros(0), np.zeros((0, 1)), self.settings)
        est = estimate_velocity(np.array(self.times), np.array(self.positions), self.settings,
                                max_speed=max_speed)
        if est.status == TURNING and self.settings.restart_on_turn:
            while len(self.times) > 1:
                self.times.popleft()
                self.positions.popleft()
        return est
