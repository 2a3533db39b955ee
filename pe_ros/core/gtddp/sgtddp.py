"""Stochastic game-theoretic DDP (SGT-DDP, chapter 8, Algorithm 3).

SGT-DDP is GT-DDP with the noise terms of eq. (198) in the backward equations (197):
``Q_0 = L + tr(V_xx G G^T) / 2``, ``Q_x += sum_j G^(j)T V_xx grad G^(j)`` and
``Q_xx += sum_j grad G^(j)T V_xx grad G^(j)`` for ``dx = f dt + G(x) dw``. The kernels of
:mod:`pe_ros.core.gtddp.gtddp_kernels` carry these terms whenever the game has ``n_w > 0``; this
module is the front door that makes the choice explicit.
"""

from __future__ import annotations

from dataclasses import replace

from numpy.typing import ArrayLike

from pe_ros.core.gtddp.differential_game import DifferentialGame
from pe_ros.core.gtddp.gtddp import GTDDPResult, GTDDPSettings, solve_gtddp


def solve_sgtddp(
    game: DifferentialGame,
    x0: ArrayLike,
    t0: float,
    t_f: float,
    *,
    u_init: ArrayLike | None = None,
    v_init: ArrayLike | None = None,
    settings: GTDDPSettings | None = None,
) -> GTDDPResult:
    """SGT-DDP (Algorithm 3): :func:`solve_gtddp` with the stochastic terms of eq. (198).

    The returned ``x`` is the mean (noise-free) nominal trajectory of eq. (178).
    """
    if game.n_w == 0:
        raise ValueError("SGT-DDP needs a game with noise (n_w > 0); use solve_gtddp")
    return solve_gtddp(
        game, x0, t0, t_f, u_init=u_init, v_init=v_init,
        settings=replace(settings or GTDDPSettings(), stochastic=True),
    )  # fmt: skip
