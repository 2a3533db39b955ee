# Chapter 4, section 4.5, Fig. 31: one pursuer replanning by level sets against an evader
# on a constant bearing, in the affine flow (107) w(X) = A (X - X_s),
# A = [[0, 0.3], [-0.15, 0]], X_s = [5, 5]; pursuer [2, 2] at 4 m/s, evader [4, 4] at 1 m/s.
# The text reports capture at 0.93 (bearing pi/2) and 1.04 (pi/4), value of the game 1.08.
# Not given there, chosen here: capture radius 0.1 m, dt = 0.05 s, domain [0, 10]^2; the
# pursuer replans at every step (replan_period = dt) until it is within three grid cells
# or one step of capture, then intercepts in the locally frozen flow
# (pe_ros.core.reachability_planner, end game).
name: chapter4_flow107_bearing_pi2
description: "Ch. 4 Fig. 31: level-set pursuer vs constant-bearing evader (pi2), flow (107)"
dimension: 2
domain: {lower: [0.0, 0.0], upper: [10.0, 10.0]}
flow: {model: affine, A: [[0.0, 0.3], [-0.15, 0.0]], center: [5.0, 5.0]}
simulation: {dt: 0.05, t_max: 5.0, capture_radius: 0.1, real_time_factor: 0.0, lockstep: true,
             lockstep_timeout: 60.0}
planner: {mode: reachability, replan_period: 0.05}
grid: {shape: [21, 21], publish_period: 1.0}
vehicles:
  - {id: p1, role: pursuer, position: [2.0, 2.0], max_speed: 4.0}
  - id: e1
    role: evader
    position: [4.0, 4.0]
    max_speed: 1.0
    behaviour: {type: constant_bearing, bearing: 1.5707963267948966}
