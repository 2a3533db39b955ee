# Chapter 6, section 6.4 (Fig. 40): one pursuer and one evader in the stochastic flow (138),
# W = A (X - X_s) dt + B dw, A = [[0.2, 0.3], [-0.15, 0.1]], X_s = [15, 15], B = 0.25 I;
# pursuer [12, 12] at 3 m/s, evader [14, 14] at 1 m/s. The text reports the expected capture
# time T = 1.88 with probability 0.95^2 = 90.25 % (Prop. 6.1).
# Not given there, chosen here:
# - domain [0, 30]^2, centred on the singular point X_s: the pursuer's mean reachable set
#   by t = 2 s spans about [6, 19]^2 and the 95 % ellipse adds ~1 m, so the fronts stay
#   more than 5 m inside the box up to t_max;
# - capture radius 0.5 m: near one standard deviation of either vehicle's position noise at
#   the capture time (S(1.88) has sqrt(eigenvalues) 0.44 and 0.36 m), so a capture in the
#   noisy simulator means what the 95 % ellipses mean; point capture (0.01 m) would be a
#   game of luck under this noise;
# - the evader runs on a constant bearing pi/4, straight away from the pursuer;
# - the flow's noise in the simulator is seeded (simulation.seed; each vehicle its own
#   stream), Euler-Maruyama inside each 0.05 s step.
name: chapter6_stochastic
description: "Ch. 6 section 6.4: pursuer 3 vs evader 1 in the stochastic flow (138)"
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
  - {id: p1, role: pursuer, position: [12.0, 12.0], max_speed: 3.0}
  - id: e1
    role: evader
    position: [14.0, 14.0]
    max_speed: 1.0
    behaviour: {type: constant_bearing, bearing: 0.7853981633974483}
