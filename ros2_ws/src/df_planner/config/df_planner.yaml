# df_planner parameters (ROS 2 parameter file). Defaults = df_planner.parameters.NodeParameters and
# PlannerParameters; test_parameters.py checks that this file mirrors them. docs/planner.md explains
# each. gait, duty_factor and swing_time may be changed at run time (ros2 param set): the change
# takes effect at the next gait cycle boundary; anything else is read at start-up.
planner_node:
  ros__parameters:
    # --- node
    map: "maps/beam_0.15.yaml"      # terrain file, the one df_sim loads (relative: from the working directory)
    control_dt: 0.002               # state tick [s] (df_common.loop_timing)
    mpc_every: 4                    # plan on every 4th state tick: 125 Hz of sim time
    match_stamps: true              # sim: every /robot_state is an MPC tick, each planned once; false: newest only
    cmd_vel_timeout: 0.5            # an older /cmd_vel counts as a zero twist [s of state time]
    diagnostics_period: 1.0         # /diagnostics period [s, wall time]
    frame_id: "odom"
    realtime_priority: 0            # SCHED_FIFO priority of the process (1-99); 0: the default scheduler
    # --- gait (docs/conventions.md): swing time fixed, period T = swing_time / (1 - duty_factor)
    gait: "trot"                    # stand | trot | walk
    duty_factor: 0.5                # trot [0.5, 0.75], walk [0.75, 0.9]
    swing_time: 0.15                # [s]
    stand_when_idle: true           # zero twist: all feet down at the next cycle boundary
    idle_speed: 0.02                # [m/s] |(vx, vy)| below this (and |wz| below idle_yaw_rate) is idle
    idle_yaw_rate: 0.05             # [rad/s]
    # --- horizon (the MPC's dt must equal dt; horizon >= the MPC's)
    horizon: 16
    dt: 0.02                        # [s]
    # --- commanded twist limits (base frame), clamped
    max_forward_speed: 0.6          # [m/s]
    max_lateral_speed: 0.3          # [m/s]
    max_yaw_rate: 1.0               # [rad/s]
    max_yaw_error: 0.3              # integrated yaw reference stays this close to the measured yaw [rad]
    # --- terrain raster
    raster_resolution: 0.01         # [m], 1 cm or finer
    raster_margin: 0.5              # raster extent beyond the map's surfaces [m]
    foot_radius: 0.022              # df_sim's foot spheres: a foothold keeps this clearance to every edge [m]
    # --- footholds
    velocity_feedback_gain: 0.18    # k in k (v - v_cmd) [s], about sqrt(h / g)
    lateral_position_gain: 0.0      # k_y in k_y (y - y_ref): footholds follow the body's lateral offset from its reference (the beam axis)
    reach_fraction: 0.9             # fraction of thigh + calf a stance leg may extend to
    continuity_weight: 0.5          # preference for the previous foothold when projecting (< 1)
    stance_width_on_beam: 0.05       # [m] narrowest beam stance: feet at +-this from the axis (docs/conventions.md: 0.05 best on 0.15 m)
    beam_stance_margin: 0.003        # [m] a wider beam: feet as far out as it allows less this (beyond foot_radius)
    beam_edge_margin: 0.0           # extra clearance to a beam's long edges beyond foot_radius [m]
    beam_approach_distance: 0.3     # before/after a beam, stance and body blend towards its axis [m]
    beam_capture_distance: 0.25     # a body/foot this close to a beam's axis is "on the beam" [m]
    swing_apex_height: 0.07         # [m] above the higher end of the swing
    body_height_offset: -0.031      # [m] added to the SRDF standing height (a lower body resists side pushes more)
