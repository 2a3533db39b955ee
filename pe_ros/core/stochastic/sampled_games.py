"""Prop. 6.1's probability checked by sampling whole games (affine drift, constant G).

Prop. 6.1 says the pursuer captures by ``T`` with probability ``beta^2``. Its proof picks the
pursuer's control after the evader's terminal position is known; a real pursuer must play a
causal strategy. The one sampled here is the planner's mean game replanned at every step
from the observed (noisy) states:

* **Evader**: its optimal mean-game strategy, open loop - it heads for the capture point
  X_f of the mean game along its time-optimal path, ``u_E(s) = v_bar e^{A'(T0 - s)} l0 /
  |e^{A'(T0 - s)} l0|`` (``T0``, ``l0``: the mean game's capture time and the normal at
  which the sets touch; Pontryagin for eq. 134 with the costate of eq. 139). It does not
  react to the noise, as the mean game's evader would not.
* **Pursuer** (``"feedback"``): at every step the mean game is solved again from the
  observed relative position ``z = X_E - X_P`` and the pursuer applies the first control of
  its optimal path, ``u_P = u_bar e^{A' tau*} l* / |e^{A' tau*} l*|``. In the affine drift
  the relative mean motion is ``dz/dt = A z + u_E - u_P`` (X_s cancels), so the mean game is
  a function of ``z`` alone: capture at remaining time ``tau`` with normal ``l`` happens from

      z(tau, l) = e^{-A tau} ((u_bar - v_bar) int_0^tau e^{A s} e^{A' s} l / |e^{A' s} l| ds
                              + r l),

  the boundary of ``{z : e^{A tau} z in (u_bar - v_bar) K(tau) + B(r)}``. That map is
  tabulated once on a (tau, l) lattice and inverted by piecewise-linear interpolation over
  its Delaunay triangulation (:class:`FeedbackLaw`), so a step costs one interpolation for
  all samples. Outside the table the pursuer heads straight at the evader.
  ``"open_loop"``: the pursuer flies its mean-game path without looking (a contrast: the
  noise then decides alone).

Both vehicles move by the exact transition of the affine SDE over a step with the control
held (zero-order hold): ``X' = e^{A dt} X + Phi (b + u) + Sigma(dt)^{1/2} xi``, ``Phi =
int_0^dt e^{A s} ds``, ``Sigma(dt)`` of eq. (132) (Euler-Maruyama's O(dt) bias of the mean
moved a noiseless capture one 5 ms step late), independent noise per vehicle and sample
(``numpy.random.Generator`` seeded by ``seed``). Capture: ``|X_P - X_E| <= r`` at the
closest approach within a step (relative motion linear over the step). The share captured by
``T`` gets a Clopper-Pearson interval (:func:`~.sampling.clopper_pearson`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import LinearNDInterpolator
from scipy.linalg import expm

from .affine_reference import AffineStochasticGame, batch_expm, van_loan_covariance
from .sampling import clopper_pearson

STRATEGIES = ("feedback", "open_loop")


class FeedbackLaw:
    """The mean game's pursuer control as a function of ``z = X_E - X_P`` (module docstring).

    ``A`` ``(2, 2)``; ``k = u_bar - v_bar``; ``r`` capture radius [m]; the table spans
    remaining times ``[0, tau_max]`` (``n_tau`` values, denser near 0) and ``n_dir``
    normals; integrals by the trapezoid rule on steps of ``ds``.
    """

    def __init__(self, A: NDArray[np.float64], k: float, r: float, tau_max: float, *,
                 n_tau: int = 120, n_dir: int = 256, ds: float = 1e-3) -> None:
        A = np.asarray(A, float)
        steps = max(2, int(np.ceil(tau_max / ds)))
        ds = tau_max / steps
        E1 = expm(A * ds)
        s_E = np.empty((steps + 1, 2, 2))
        s_E[0] = np.eye(2)
        for i in range(steps):
            s_E[i + 1] = s_E[i] @ E1                    # e^{A s_i}
        th = 2 * np.pi * np.arange(n_dir) / n_dir
        L = np.stack([np.cos(th), np.sin(th)], -1)      # (n_dir, 2)
        v = np.einsum("sji,nj->sni", s_E, L)            # e^{A' s} l
        f = np.einsum("sij,snj->sni", s_E, v / np.linalg.norm(v, axis=-1, keepdims=True))
        cum = np.concatenate([np.zeros((1, n_dir, 2)),
                              np.cumsum(0.5 * ds * (f[1:] + f[:-1]), axis=0)])
        idx = np.unique(np.round(np.linspace(0, 1, n_tau) ** 2 * steps).astype(int))
        taus = idx * ds
        Einv = np.linalg.inv(s_E[idx])                  # e^{-A tau}
        z = np.einsum("tij,tnj->tni", Einv, k * cum[idx] + r * L[None])
        lam = v[idx]                                    # e^{A' tau} l: the control direction
        ctrl = lam / np.linalg.norm(lam, axis=-1, keepdims=True)
        vals = np.concatenate([np.broadcast_to(taus[:, None, None], (len(idx), n_dir, 1)),
                               ctrl], -1)
        self.tau_max = float(taus[-1])
        self._interp = LinearNDInterpolator(z.reshape(-1, 2), vals.reshape(-1, 3))

    def __call__(self, z: NDArray[np.float64]) -> tuple[NDArray[np.float64],
                                                        NDArray[np.float64]]:
        """``(tau*, unit control direction)`` for relative positions ``z`` ``(n, 2)``;
        outside the table ``tau* = nan`` and the direction is ``z / |z|``."""
        out = self._interp(z)
        tau = out[:, 0]
        d = out[:, 1:]
        bad = ~np.isfinite(tau)
        if bad.any():
            d[bad] = z[bad] / np.maximum(np.linalg.norm(z[bad], axis=-1, keepdims=True),
                                         1e-300)
        d = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-300)
        return tau, d


@dataclass(frozen=True)
class SampledGames:
    """Outcome of :func:`sample_games`.

    ``capture_times`` ``(n,)`` [s] (``inf``: not captured by ``t_end``); ``T`` [s]: the time
    the probability is taken at; ``captured``: samples captured by ``T``; ``probability``
    and its Clopper-Pearson ``interval`` at ``level``; ``seed``, ``dt`` [s],
    ``pursuer_strategy``; ``mean_game_time`` ``T0`` [s] and ``capture_normal`` ``l0`` of
    the mean game the evader plays; ``final_positions``: id -> ``(n, 2)`` at ``T`` [m].
    """

    n: int
    seed: int
    dt: float
    pursuer_strategy: str
    T: float
    captured: int
    probability: float
    interval: tuple[float, float]
    level: float
    capture_times: NDArray[np.float64]
    mean_game_time: float
    capture_normal: NDArray[np.float64]
    final_positions: dict[str, NDArray[np.float64]]

    def probability_by(self, t: float) -> float:
        """Share of samples captured by ``t``."""
        return float(np.mean(self.capture_times <= t))


def _sqrt_psd(Q: NDArray[np.float64]) -> NDArray[np.float64]:
    lam, V = np.linalg.eigh(0.5 * (Q + Q.T))
    return np.asarray(V * np.sqrt(np.clip(lam, 0.0, None)), float)


def sample_games(game: AffineStochasticGame, n: int, *, seed: int, T: float,
                 t_end: float | None = None, dt: float = 0.005, pursuer: str = "feedback",
                 level: float = 0.99, chunk: int = 20000) -> SampledGames:
    """``n`` games of :class:`~.affine_reference.AffineStochasticGame` ``game``'s players
    (module docstring), captures counted up to ``T`` (and simulated to ``t_end``, default
    ``T``). ``game.GGt_p``/``GGt_e`` are the noise (the law of the constant-G process
    depends on ``G G'`` only)."""
    if pursuer not in STRATEGIES:
        raise ValueError(f"pursuer strategy must be one of {STRATEGIES}, got {pursuer!r}")
    if int(n) != n or n < 1:
        raise ValueError(f"monte carlo: n must be a positive integer, got {n!r}")
    if not dt > 0 or not T > 0:
        raise ValueError("monte carlo: dt and T must be > 0")
    t_end = T if t_end is None else max(float(t_end), T)
    A = np.asarray(game.A, float)
    b = np.asarray(game.b, float)
    r = float(game.capture_radius)
    mean = replace(game, alpha=0.0)                        # the mean game (no ellipses)
    T0 = mean.capture_time(max(4.0 * T, 1.0), scan=120)
    l0 = mean.capture_direction(T0)
    law = FeedbackLaw(A, game.u_bar - game.v_bar, r, 2.0 * max(T0, t_end), ds=2e-3,
                      n_dir=180, n_tau=100) \
        if pursuer == "feedback" else None
    # the step's exact transition: [[A, I], [0, 0]] dt -> e^{A dt} and Phi
    blk = np.zeros((4, 4))
    blk[:2, :2], blk[:2, 2:] = A * dt, np.eye(2) * dt
    EB = batch_expm(blk[None])[0]
    E_dt, Phi = EB[:2, :2], EB[:2, 2:]
    G_p = _sqrt_psd(van_loan_covariance(A, np.asarray(game.GGt_p, float), dt))
    G_e = _sqrt_psd(van_loan_covariance(A, np.asarray(game.GGt_e, float), dt))
    rng = np.random.default_rng(seed)
    steps = int(np.ceil((t_end - game.t0) / dt))
    times = game.t0 + dt * np.arange(steps + 1)
    # the open-loop controls of the mean game's optimal paths (the evader's always)
    lam = batch_expm(A.T[None] * np.maximum(0.0, T0 - (times - game.t0))[:, None, None]) @ l0
    unit = lam / np.linalg.norm(lam, axis=-1, keepdims=True)

    def open_loop(speed: float, i: int) -> NDArray[np.float64]:
        return np.asarray(speed * unit[i], float)

    cap = np.full(n, np.inf)
    final: dict[str, list[NDArray[np.float64]]] = {"P": [], "E": []}
    k_T = int(round((T - game.t0) / dt))
    for a in range(0, n, chunk):
        m = min(chunk, n - a)
        XP = np.broadcast_to(np.asarray(game.x_p, float), (m, 2)).copy()
        XE = np.broadcast_to(np.asarray(game.x_e, float), (m, 2)).copy()
        c = np.full(m, np.inf)
        fin_p, fin_e = XP.copy(), XE.copy()
        for i in range(steps):
            t = times[i]
            uE = open_loop(game.v_bar, i)
            if law is None:
                uP = np.broadcast_to(open_loop(game.u_bar, i), (m, 2))
            else:
                _, d = law(XE - XP)
                uP = game.u_bar * d
            z0 = XE - XP
            XP = XP @ E_dt.T + (b + uP) @ Phi.T + rng.standard_normal((m, 2)) @ G_p.T
            XE = XE @ E_dt.T + (b + uE) @ Phi.T + rng.standard_normal((m, 2)) @ G_e.T
            z1 = XE - XP
            dz = z1 - z0
            dd = np.sum(dz * dz, axis=-1)
            s = np.clip(np.where(dd > 0, -np.sum(z0 * dz, axis=-1) / np.maximum(dd, 1e-300),
                                 0.0), 0.0, 1.0)
            closest = np.linalg.norm(z0 + s[:, None] * dz, axis=-1)
            hit = (closest <= r) & ~np.isfinite(c)
            c[hit] = t + s[hit] * dt
            if i + 1 == k_T:
                fin_p, fin_e = XP.copy(), XE.copy()
        cap[a:a + m] = c
        final["P"].append(fin_p)
        final["E"].append(fin_e)
    k = int(np.sum(cap <= T))
    return SampledGames(int(n), int(seed), float(dt), pursuer, float(T), k, k / n,
                        clopper_pearson(k, int(n), level), float(level), cap, float(T0),
                        l0, {key: np.concatenate(v) for key, v in final.items()})
