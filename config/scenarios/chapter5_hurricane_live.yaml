# Chapter 5 live: the hurricane example of section 5.5 (chapter5_hurricane.yaml) played by the
# planner's team game (planner mode reachability in 3D with several evaders: Prop. 5.1 teams
# fixed at t = 0, one receding-horizon capture game per team, core/capture_game/team_planner.py).
# The evaders hold u = 0 and drift with the hurricane (suboptimal play: the game's T_j is an
# upper bound of their capture times). The capture radius (3 m) is resolved by the game's
# 33^3 grid (4 m cells; the solver refuses r < half a cell), so game and simulator agree.
# level_set_preset fast is, in 3D, WENO5 + TVD-RK2 at CFL 0.75 on the 5-cell band
# (reachability_planner.FAST_3D; docs/chapter5.md, "2026-12-18: the live replan"). The
# deviation tolerance (2 m), not replan_period, sets how often a team replans here: the
# evaders hold u = 0 and leave their predicted (optimal) paths, so a replan comes every
# ~0.12 s of sim time, one team at a time.
# Chapter 5, section 5.5, Figs. 34-35: five pursuers and two evaders in the hurricane flow of
# eqs. (123)-(124), w(X) = sqrt(z / h) A (X - X_s), D = [0, 128]^3, h = 128, X_s = [55, 40, 0].
# The text reports the teams P1, P2, P5 -> E1 and P3, P4 -> E2 (Prop. 5.1), T_1 = 1.20,
# T_2 = 0.76, T_o = 1.20; docs/chapter5.md has the values this repository reproduces:
#   pe-ros solve reach chapter5_hurricane --grid 33 --json
# |w| reaches ~41 m/s at the far corner, faster than P1 and P2 (30 m/s): there a point is
# reachable at exactly t but not later, so first-entry times come from the fronts, not from
# an arrival-time (fast-marching) shortcut.
# The capture radius is for the live simulator; the dissertation's examples use point capture,
# and `pe-ros solve reach` uses point capture when the radius is below half a grid cell.
name: chapter5_hurricane_live
description: "Ch. 5 hurricane (123)-(124) played live: Prop. 5.1 teams, one receding-horizon capture game per team"
dimension: 3
domain: {lower: [0.0, 0.0, 0.0], upper: [128.0, 128.0, 128.0]}
flow:
  model: hurricane
  A: [[0.2, 0.3, 0.0], [-0.15, 0.1, 0.0], [0.0, 0.0, 0.0]]
  center: [55.0, 40.0, 0.0]
  height: 128.0
simulation:
  dt: 0.02
  t_max: 2.5
  capture_radius: 3.0
  real_time_factor: 0.0
  lockstep: true
planner: {mode: reachability, level_set_preset: fast, replan_period: 0.5, deviation_tolerance: 2.0, horizon: 3.0}
grid: {shape: [17, 17, 17], publish_period: 0.5}
vehicles:
  - {id: p1, role: pursuer, position: [60.0, 20.0, 30.0], max_speed: 30.0}
  - {id: p2, role: pursuer, position: [70.0, 60.0, 50.0], max_speed: 30.0}
  - {id: p3, role: pursuer, position: [90.0, 80.0, 70.0], max_speed: 40.0}
  - {id: p4, role: pursuer, position: [50.0, 80.0, 60.0], max_speed: 50.0}
  - {id: p5, role: pursuer, position: [25.0, 70.0, 45.0], max_speed: 40.0}
  - {id: e1, role: evader, position: [50.0, 50.0, 40.0], max_speed: 20.0,
     behaviour: {type: fixed_velocity, velocity: [0.0, 0.0, 0.0]}}
  - {id: e2, role: evader, position: [70.0, 90.0, 75.0], max_speed: 15.0,
     behaviour: {type: fixed_velocity, velocity: [0.0, 0.0, 0.0]}}
