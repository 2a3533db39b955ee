# Chapter 6 with chapters 4-5's team: three pursuers and one evader in the stochastic flow
# (138) of section 6.4, W = A (X - X_s) dt + B dw, A = [[0.2, 0.3], [-0.15, 0.1]],
# X_s = [15, 15], B = 0.25 I. Prop. 6.1 by the union: T is the first time the evader's
# augmented set (Def. 6.3) lies in the union of the pursuers' (docs/chapter6.md, "Teams").
# Not in the text, chosen here:
# - three pursuers at 2 m/s around the evader (left, right, above), none of which alone
#   covers the evader's augmented set before ~4 s: the team's T (~1.5 s) needs the union;
# - the same domain, capture radius, seed and steps as chapter6_stochastic; the evader runs
#   on a constant bearing pi/4.
name: chapter6_stochastic_team
description: "Ch. 6 team: 3 pursuers (2 m/s) vs 1 evader (1 m/s) in the stochastic flow (138)"
dimension: 2
domain: {lower: [0.0, 0.0], upper: [30.0, 30.0]}
flow:
  model: affine
  A: [[0.2, 0.3], [-0.15, 0.1]]
  center: [15.0, 15.0]
  diffusion: {model: constant, B: [[0.25, 0.0], [0.0, 0.25]]}
simulation: {dt: 0.05, t_max: 5.0, capture_radius: 0.5, real_time_factor: 0.0, lockstep: true,
             lockstep_timeout: 60.0, seed: 0}
planner: {mode: reachability, replan_period: 0.25}
grid: {shape: [31, 31], publish_period: 1.0}
vehicles:
  - {id: p1, role: pursuer, position: [11.0, 12.5], max_speed: 2.0}
  - {id: p2, role: pursuer, position: [17.0, 12.5], max_speed: 2.0}
  - {id: p3, role: pursuer, position: [14.0, 17.5], max_speed: 2.0}
  - id: e1
    role: evader
    position: [14.0, 14.0]
    max_speed: 1.0
    behaviour: {type: constant_bearing, bearing: 0.7853981633974483}
