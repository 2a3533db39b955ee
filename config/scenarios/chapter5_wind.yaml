# Chapter 5, section 5.5, second example (Figs. 36-37): four pursuers against two evaders in a
# gridded 3D wind field. The text used MATLAB's sample `wind` data, which is not available;
# the field here is config/flows/synthetic_wind.nc, made by tools/make_wind_field.py (a
# log-law boundary layer, a vertical eddy and a roll vortex, periodic in time with T = 8 s;
# docs/gridded_wind.md). On its own data the text reports P3, P4 -> E1 with T1 = 1.00 and
# P1, P2 -> E2 with T2 = 0.98; this field is a different one, so those are not targets.
# The capture radius is for the live simulator; the dissertation's examples use point capture.
name: chapter5_wind
description: "Ch. 5 Fig. 37, 4 pursuers (40, 30, 30, 35) vs 2 evaders (15, 20) in gridded wind"
dimension: 3
domain: {lower: [0.0, 0.0, 0.0], upper: [128.0, 128.0, 128.0]}
flow:
  model: gridded
  file: ../flows/synthetic_wind.nc    # relative to this file
  time_outside: periodic              # the record repeats every 8 s
simulation:
  dt: 0.02
  t_max: 3.0
  capture_radius: 1.0
  real_time_factor: 0.0
  lockstep: true
planner: {mode: reachability}
grid: {shape: [17, 17, 17], publish_period: 0.5}
vehicles:
  - {id: p1, role: pursuer, position: [45.0, 20.0, 30.0], max_speed: 40.0}
  - {id: p2, role: pursuer, position: [55.0, 45.0, 45.0], max_speed: 30.0}
  - {id: p3, role: pursuer, position: [50.0, 70.0, 35.0], max_speed: 30.0}
  - {id: p4, role: pursuer, position: [45.0, 95.0, 40.0], max_speed: 35.0}
  - {id: e1, role: evader, position: [70.0, 40.0, 40.0], max_speed: 15.0}
  - {id: e2, role: evader, position: [60.0, 90.0, 30.0], max_speed: 20.0}
