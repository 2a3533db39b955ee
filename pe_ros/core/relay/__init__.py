"""Chapter 2: relay pursuit and Zermelo-Voronoi diagrams in a uniform, time-varying flow.

* :mod:`.zermelo` + :mod:`.zermelo_kernels` - time-to-intercept of eq. (7) and the Zermelo
  control (eqs. 8-9, 20), scalar, vectorised and brute force.
* :mod:`.rols` - the ROLS law (eqs. 13-14).
* :mod:`.capture_guarantee` - Prop. 2.3 / Cor. 2.3 (eq. 32).
* :mod:`.relay_pursuit` - planner mode ``relay`` (section 2.3).
* :mod:`.pair_pruning` - the pursuer-target pairs of eq. (7) that can be a target's fastest
  (exact pruning for the relay: eq. 7's g increases in T, so a disk test bounds them).
* :mod:`.zermelo_voronoi` - the Zermelo-Voronoi diagram (Definition 2.1).
* :mod:`.kinetic_delaunay` - its kinetic Delaunay maintenance (Algorithm 1).
* :mod:`.multi_target_assignment` - planner mode ``zvd``: Methods I and II (section 2.6).
* :mod:`.method_comparison` - Method I vs II over random scenarios.

Beyond chapter 2 (issue 18):

* :mod:`.predictive_intercept` - eq. (7) for a moving target (its velocity held).
* :mod:`.target_velocity` - constant-velocity estimate and turn test.
* :mod:`.predictive_planner` - planner mode ``predictive`` (relay / Methods I-II on the
  predicted times, eq. 7's decision as the fallback).
"""
