# The default live scenario of `pe-ros demo`: chapter 2's relay pursuit (see
# chapter2_one_target.yaml for the choices), paced at 4x real time so that a viewer can
# follow it, with two evaders: the chapter 2 target and a second one on a constant bearing.
name: demo
description: "Relay pursuit of two evaders by 12 pursuers in the chapter 2 wind (4x real time)"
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
  real_time_factor: 4.0
  lockstep: true
planner: {mode: relay, law: zermelo}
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
    # the dissertation's u_T = [-0.4, -0.5] (section 2.7) has speed sqrt(0.41) = 0.64031; a
    # max_speed of 0.64 clamped it (through the loader's 1 % slack): 0.6404 lets it move as
    # printed, and q_bar = 0.6404 < u_bar - w_bar = 0.7 still guarantees capture (eq. 18)
    max_speed: 0.6404
    affected_by_flow: false
    behaviour: {type: fixed_velocity, velocity: [-0.4, -0.5]}
  - id: e2
    role: evader
    position: [13.0, 13.0]
    max_speed: 0.6
    affected_by_flow: false
    behaviour: {type: constant_bearing, bearing: 0.6}
