"""Chapter 6: pursuit-evasion in stochastic flows dX = (u + F(X)) dt + G(X) dw (eqs. 125-127).

The stages, in the order a solve runs them:

* :mod:`.moments` - the moment expansion (eqs. 129-135): the mean trajectory and its
  covariance ODE dS/dt = D S + S D' + G G', the closed-form (Van Loan) covariance for a
  constant D, chi-squared radii and the confidence ellipse (support function, boundary).
* :mod:`.augmented_sets` - mean and augmented reachable sets on the grid (Defs. 6.1-6.3).
* :mod:`.stochastic_game` - the expected capture time of Prop. 6.1 and its probability.
* :mod:`.affine_reference` - the exact Prop. 6.1 time for an affine drift with constant G
  (support functions, no grid): the independent reference of :mod:`.stochastic_game`.
* :mod:`.stochastic_planner` - Prop. 6.1's game at a replan of the live planner.
* :mod:`.sampling` - Euler-Maruyama samples of eqs. (125)/(127) and Clopper-Pearson
  intervals: the Monte Carlo check of every probability the chapter states.
* :mod:`.sampled_games` - whole games sampled, Prop. 6.1's probability checked.

The flow itself (drift plus diffusion) is :class:`pe_ros.core.flow.stochastic_flow.StochasticFlow`.
"""
