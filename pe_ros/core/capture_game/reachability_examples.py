"""The examples of section 4.5 as problem definitions (values printed in the text beside).

The dissertation's numbers are quoted for comparison only; tests assert this code's own
grid-converged values and the agreement with the extremal method
(:mod:`.zermelo_extremals`), never the printed numbers (see docs/reachability.md).
"""

from __future__ import annotations

from ..domain import Box
from ..flow.flow_models import AffineFlow, RankineFlow, Singularity
from .problem import CaptureGameProblem, problem_from_arrays

DOMAIN = Box((0.0, 0.0), (25.0, 25.0))


def rankine_flow() -> RankineFlow:
    """Eqs. (104)-(105) with the section 4.5 parameters."""
    return RankineFlow([0.2, -0.3], [
        Singularity((18.0, 18.0), 3.0, ((0.0, 3.0), (-1.5, 0.0))),
        Singularity((12.0, 19.0), 2.0, ((4.0, 2.0), (0.0, -2.0))),
        Singularity((14.0, 12.0), 3.0, ((2.0, 1.0), (-2.0, 2.0))),
    ])


def rankine_three_pursuers(u3: float = 0.5, *, pursuers: tuple[int, ...] = (1, 2, 3),
                           horizon: float = 8.0) -> CaptureGameProblem:
    """Fig. 25 (u3 = 0.5; text: T = 4.25, P1 active, P2 and P3 guards; T12 = 5.33,
    T13 = 5.04, T1 = 5.38) and Fig. 26 (u3 = 2; text: T = 1.31, all active)."""
    pos = {1: (13, 13), 2: (16, 14), 3: (14, 17)}
    spd = {1: 1.5, 2: 1.2, 3: u3}
    prob = problem_from_arrays(rankine_flow(), DOMAIN, [pos[k] for k in (1, 2, 3)],
                               [spd[k] for k in (1, 2, 3)], (14, 15), 1.0, horizon=horizon)
    return prob.with_pursuers(tuple(f"P{k}" for k in pursuers))


FOUR = ((13, 13), (15, 13), (15, 15), (13, 15))


def rankine_four_slow_pursuers(horizon: float = 6.0) -> CaptureGameProblem:
    """Fig. 27: four pursuers at 0.9 m/s vs an evader at 1 m/s (text: T = 1.99)."""
    return problem_from_arrays(rankine_flow(), DOMAIN, FOUR, 0.9, (14, 14), 1.0,
                               horizon=horizon)


def affine_106_flow() -> AffineFlow:
    """Eq. (106): w = A (X - X_s), A = [[-0.2, 0.3], [-0.15, -0.1]], X_s = [17, 17]."""
    return AffineFlow.about([[-0.2, 0.3], [-0.15, -0.1]], [17.0, 17.0])


def faster_evader(with_flow: bool = True, horizon: float = 6.0) -> CaptureGameProblem:
    """Figs. 28-29: pursuers 0.65, 0.65, 0.95, 0.95 vs evader 1 (text: T = 1.71 in flow
    (106); without flow the evader escapes)."""
    from ..flow.flow_models import UniformFlow
    flow = affine_106_flow() if with_flow else UniformFlow([0.0, 0.0])
    return problem_from_arrays(flow, DOMAIN, FOUR, [0.65, 0.65, 0.95, 0.95], (14, 14), 1.0,
                               horizon=horizon)


def affine_107_flow() -> AffineFlow:
    """Eq. (107): A = [[0, 0.3], [-0.15, 0]], X_s = [5, 5]."""
    return AffineFlow.about([[0.0, 0.3], [-0.15, 0.0]], [5.0, 5.0])


def one_on_one_107(horizon: float = 4.0) -> CaptureGameProblem:
    """Fig. 31: pursuer [2, 2] at 4 m/s, evader [4, 4] at 1 m/s (text: value T = 1.08)."""
    return problem_from_arrays(affine_107_flow(), Box((0.0, 0.0), (10.0, 10.0)), [(2, 2)],
                               4.0, (4, 4), 1.0, horizon=horizon)
