"""Chapter 3: the pursuit-evasion game in a linear (affine) flow.

* :mod:`.linear_flow_game` - the game in the pursuer's frame (eqs. 33-43), the usable part
  of the terminal circle (sigma, zeta, BUP: eqs. 48-55) and the retrogressive path
  equations (eqs. 60, 72-79).
* :mod:`.linear_flow_barrier` - barriers and capture/escape zones (sections 3.3.2, 3.4).
* :mod:`.linear_flow_value` - the value (time to capture) by support functions of the
  reachable set, the optimal feedback (eq. 70) and simulated play.
* :mod:`.encounter_assessment` - a live pair judged in the affine approximation of any flow.
"""
