# ROS parameters of the pe_ros nodes that do not come from the scenario file, at their
# defaults: copy, edit and pass with `--ros-args --params-file FILE` (ros2 run / pe-ros run),
# `pe-ros launch ... --params-file FILE` or the launch argument params_file:=FILE.
# `/**/<node>` matches the node in any namespace (pe-ros launch --namespace).
# Every key is checked against what the node declares (tests/test_params_file.py): a key a
# node does not declare would be ignored silently by ROS. What each means:
# `ros2 param describe /<node> <name>` or the README's node table. Scenario-derived values
# (the planner's reachability settings, the vehicles) belong in the scenario file.
/**:
  ros__parameters:
    use_sim_time: false            # fleet_sim ignores true: it is the clock's source

/**/fleet_sim:
  ros__parameters:
    real_time_factor: -1.0         # sim s per wall s; 0 = as fast as possible; < 0 = scenario's
    lockstep: scenario             # true | false | scenario
    start_delay: 0.5               # wall s between "every listener is there" and step 0
    frame_id: world                # frame of positions (REP 105 world/map)
    base_frame: "{id}/base_link"   # child frame of each vehicle's odometry and /tf
    publish_tf: true               # world -> <id>/base_link on /tf while it has a subscriber
    stall_timeout: 120.0           # wall s a commanded vehicle may stay unanswered

/**/flow_field_server:
  ros__parameters:
    allow_reset: false

/**/planner:
  ros__parameters:
    assess_pairs: false            # judge assigned pairs by chapter 3's linear-flow game
    assess_period: 0.5             # sim s between assessments
    cells_period: 0.25             # sim s between Zermelo-Voronoi cell publications
    front_snapshots: 5             # reachability: predicted times per plan message

/**/rerun_bridge:
  ros__parameters:
    application_id: pe_ros
    flow_arrow_scale: 1.0          # arrow length per m/s [m]
    trail_every: 1                 # a trail point every this many fleet states
    flow_wait: 5.0                 # wall s to wait for the flow grid

/**/rviz_markers:
  ros__parameters:
    frame_id: world
    every: 1
    line_width: 0.05
    trail_length: 200
    max_arrows: 400
    flow_arrow_scale: 1.0

/**/recorder:
  ros__parameters:
    discovery_period: 0.25         # wall s between topic discoveries
    flush_period: 1.0              # wall s between chunk flushes

/**/run_monitor:
  ros__parameters:
    exit_on_finish: true
