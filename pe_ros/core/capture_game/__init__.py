"""Chapter 4: the multi-pursuer / one-evader capture game in a general flow (sections 4.3-4.5).

The stages, in the order a solve runs them (chapters 5-6 extend this room):

* :mod:`.problem` - :class:`CaptureGameProblem` (players, domain with obstacles, capture
  radius, horizon) and :class:`CaptureGameResult`.
* :mod:`.propagation` - every player's front advanced by eq. (94), the evader's by the
  modified eqs. (96)-(97) when it is faster than some pursuer, until capture or escape.
* :mod:`.usable_set` - the evader's usable reachable set (Def. 4.3, eqs. 86, 88) and the
  capture test of Theorem 4.1 after every step: capture time T, capture point X_f (eq. 87);
  below the grid scale with :mod:`.subcell_minimax` (the pocket's inradius on the fields'
  cubic interpolants) when Prop. 4.1 holds.
* :mod:`.arrival` - first-arrival times of the fronts.
* :mod:`.classification` - redundant, active and guard pursuers (section 4.4.2, Def. 4.5).
* :mod:`.optimal_paths` - backtracked time-optimal paths (eqs. 99-103).
* :mod:`.solve` - the front door :func:`solve_capture_game` over the stages above.
* :mod:`.front_snapshots` - fronts and usable set at chosen times, for messages and Rerun.
* :mod:`.zermelo_extremals` - the independent second method (extremals of Zermelo's problem);
  :mod:`.extremal_usable_set` - the capture time as the root of the exact margin on
  extremal polygons (Prop. 4.1 games); :mod:`.forbidden_region` - the usable set of eq. (86)
  by the forbidden-region rule on its own semi-Lagrangian grid (the eq. 97 games).
* :mod:`.interception` - interception in the locally frozen flow (the end game).
* :mod:`.reachability_planner` - planner mode ``reachability``: the receding horizon.
* :mod:`.closed_loop_pursuit` - Fig. 31's closed-loop study over the one closed loop.
* :mod:`.reachability_examples` - the problems of section 4.5.

Chapter 5, many pursuers against many evaders (in 2D or 3D):

* :mod:`.team_assignment` - :class:`~.team_assignment.TeamGameProblem`; the pursuers'
  fronts (and the evaders') until Prop. 5.1's first-entry times and the team table are
  known; Prop. 5.1's teams or the min-max partition (least ``T_o``).
* :mod:`.team_game` - the front door :func:`~.team_game.solve_team_game`: assignment, then
  one :func:`solve_capture_game` per team (Theorem 5.1, eqs. 110-121), ``T_o = max_j T_j``.
* :mod:`.affine_reach` - the exact reachable sets of an affine flow (support functions):
  fronts, first-entry times and one-pursuer capture times for the tests;
  :mod:`.ball_cover` - the closed forms of a uniform flow (balls covering a ball): the
  cheap exact team capture time of the assignment benchmark and tests;
  :mod:`.zermelo_shooting` - Zermelo extremals by shooting in 2D/3D: minimum times to reach
  (Problem 5.1) and where the team's fronts meet at capture (the hurricane's second method).
"""

from typing import TYPE_CHECKING

from ..lazy_exports import lazy_getattr

if TYPE_CHECKING:
    from .problem import CaptureGameProblem, CaptureGameResult, Player, problem_from_arrays
    from .solve import optimal_control, solve_capture_game
    from .team_game import TeamGameProblem, TeamGameResult, solve_team_game

__all__ = ["CaptureGameProblem", "CaptureGameResult", "Player", "TeamGameProblem",
           "TeamGameResult", "optimal_control", "problem_from_arrays", "solve_capture_game",
           "solve_team_game"]

# The names above are imported on first use (PEP 562), not with the package: a module that
# needs one stage (a bag conversion, a node) does not pay for every other one's imports.
__getattr__ = lazy_getattr(__name__, {
    ".problem": ("CaptureGameProblem", "CaptureGameResult", "Player", "problem_from_arrays"),
    ".solve": ("optimal_control", "solve_capture_game"),
    ".team_game": ("TeamGameProblem", "TeamGameResult", "solve_team_game"),
}, globals())
