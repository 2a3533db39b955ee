"""Seeded Euler-Maruyama Monte Carlo of a GT-DDP feedback policy (Figs. 43, 47(c), 48-50).

Runs ``dx = F(x, u, v, t) dt + G(x, t) dw`` on the solver's time grid with the locally
optimal policy (161) ``u = u*(t) + L_u(t)(x - x*(t))``. By default only the minimiser's
policy is applied and ``v = 0`` (the noise plays the disturbance), as in sections 7.4.2 and
8.5; ``apply_maximizer=True`` also applies ``v = v*(t) + L_v(t)(x - x*(t))``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from pe_ros.core.gtddp.differential_game import DifferentialGame, FloatArray
from pe_ros.core.gtddp.gtddp import GTDDPResult


@dataclass(frozen=True)
class MonteCarloResult:
    """``t (N+1,)``; ``mean``/``std`` ``(N+1, n_x)`` over runs; ``samples (runs, N+1, n_x)``."""

    t: FloatArray
    mean: FloatArray
    std: FloatArray
    samples: FloatArray


def simulate_policy(
    game: DifferentialGame,
    result: GTDDPResult,
    x0: ArrayLike,
    *,
    n_runs: int = 100,
    seed: int = 0,
    apply_maximizer: bool = False,
    noise_game: DifferentialGame | None = None,
) -> MonteCarloResult:
    """Euler-Maruyama rollouts of the feedback policy, vectorised over ``n_runs``.

    ``noise_game`` (default ``game``) supplies ``G``: e.g. a GT-DDP policy designed on a
    deterministic game can be evaluated under the noise of a stochastic one (Fig. 49).
    """
    rng = np.random.default_rng(seed)
    noisy = game if noise_game is None else noise_game
    t = result.t
    n_steps = t.size - 1
    x = np.broadcast_to(np.asarray(x0, dtype=float), (n_runs, game.n_x)).copy()
    samples = np.empty((n_runs, n_steps + 1, game.n_x))
    samples[:, 0] = x
    for k in range(n_steps):
        dt = t[k + 1] - t[k]
        dx = x - result.x[k]
        u = result.u[k] + dx @ result.L_u[k].T
        if apply_maximizer:
            v = result.v[k] + dx @ result.L_v[k].T
        else:
            v = np.zeros((n_runs, game.n_v))
        drift = game.dynamics(x, u, v, t[k])
        if noisy.n_w:
            dw = rng.normal(scale=np.sqrt(dt), size=(n_runs, noisy.n_w))
            drift_noise = np.einsum("rij,rj->ri", noisy.diffusion(x, t[k]), dw)
        else:
            drift_noise = 0.0
        x = x + drift * dt + drift_noise
        samples[:, k + 1] = x
    return MonteCarloResult(
        t=t, mean=samples.mean(axis=0), std=samples.std(axis=0, ddof=1), samples=samples
    )
