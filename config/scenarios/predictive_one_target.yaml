# Issue 18: chapter2_one_target.yaml (section 2.7's setting, same pursuers, target and wind)
# in planner mode predictive: the relay rule on predicted intercepts of the target moving at
# its estimated velocity (1 s window, 5 observations; eq. 7 until then and after a detected
# turn). Offline the same run is `pe-ros solve relay chapter2_one_target --predictive`
# (capture at 3.55 s against the relay's 5.90 s); see docs/predictive_assignment.md.
name: predictive_one_target
description: "Issue 18: predictive relay, chapter 2's one-target scenario (12 pursuers, w(t) = [-0.2 - 0.2 cos t, 0.3])"
dimension: 2
domain: {lower: [-10.0, -10.0], upper: [20.0, 20.0]}
flow:
  model: uniform_time_varying
  velocity: ["-0.2 - 0.2*cos(t)", "0.3"]
  speed_bound: 0.5
simulation:
  dt: 0.05
  t_max: 30.0
  capture_radius: 0.1
  real_time_factor: 0.0
  lockstep: true
planner: {mode: predictive, method: I, law: zermelo}
grid: {shape: [31, 31], publish_period: 0.5}
vehicles:
  - {id: p1, role: pursuer, position: [11.8, 6.8], max_speed: 1.2}
  - {id: p2, role: pursuer, position: [9.9, 9.9], max_speed: 1.2}
  - {id: p3, role: pursuer, position: [6.8, 11.8], max_speed: 1.2}
  - {id: p4, role: pursuer, position: [7.9, 8.4], max_speed: 1.2}
  - {id: p5, role: pursuer, position: [0.1, 9.9], max_speed: 1.2}
  - {id: p6, role: pursuer, position: [-1.8, 6.8], max_speed: 1.2}
  - {id: p7, role: pursuer, position: [-1.8, 3.2], max_speed: 1.2}
  - {id: p8, role: pursuer, position: [0.1, 0.1], max_speed: 1.2}
  - {id: p9, role: pursuer, position: [3.2, -1.8], max_speed: 1.2}
  - {id: p10, role: pursuer, position: [6.8, -1.8], max_speed: 1.2}
  - {id: p11, role: pursuer, position: [9.9, 0.1], max_speed: 1.2}
  - {id: p12, role: pursuer, position: [11.8, 3.2], max_speed: 1.2}
  - id: e1
    role: evader
    position: [5.0, 5.0]
    max_speed: 0.64
    affected_by_flow: false
    behaviour: {type: fixed_velocity, velocity: [-0.4, -0.5]}
