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
"""

from .problem import CaptureGameProblem, CaptureGameResult, Player, problem_from_arrays
from .solve import optimal_control, solve_capture_game

__all__ = ["CaptureGameProblem", "CaptureGameResult", "Player", "optimal_control",
           "problem_from_arrays", "solve_capture_game"]
