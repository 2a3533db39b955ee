"""Game-theoretic continuous-time DDP for two-player zero-sum games (chapters 7-8).

One stage per module, in the order of the pipeline:

* :mod:`.differential_game` - the contract: ``min_u max_v phi + int L dt`` subject to
  ``dx = F dt`` (eqs. 141-142) or ``dx = f dt + G dw`` (eqs. 174-175), with the derivatives
  the expansions need (eqs. 146, 153) and numerical defaults for them.
* :mod:`.gtddp` - GT-DDP (Algorithm 2, section 7.3): linearise about the nominal (146, 153),
  integrate the value ODEs (169)-(170) backward from (172) with the Q-terms (158) and the
  gains (162)-(165), then the forward pass; settings, result, feedback law (161) and
  :func:`~.gtddp.warm_start` for receding horizon.
* :mod:`.gtddp_kernels` - its compiled sweeps: backward RK4 of (169)/(170)/(197), linearised
  (146) and nonlinear rollouts.
* :mod:`.sgtddp` - SGT-DDP (Algorithm 3, chapter 8): the same solver with the noise terms of
  eqs. (197)-(198).
* :mod:`.game_problems` - the shipped games and their scenarios: the inverted pendulum
  (sections 7.4.1-7.4.2, eq. 208), the scalar game (207), the cart-pole (212)-(215) and the
  pursuit-evasion game of section 7.4.3.
* :mod:`.monte_carlo` - seeded Euler-Maruyama of a feedback policy (Figs. 43, 47-50).
* :mod:`.flow_pursuit_game` - the pursuit-evasion game of section 7.4.3 in any planar flow
  field, and in the paper's flow with a compiled drift.
* :mod:`.receding_horizon` - re-solving that game for every pursuer-evader pair of a live
  fleet and applying (161) in between (section 7.3).

Import names from their modules: the package re-exports nothing, because importing the
whole room (every shipped game's kernels, the flow and fleet models: about 0.9 s) would
double the import time of the solver alone (about 0.4 s).
"""
