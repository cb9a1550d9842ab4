# Defaults of df_mpc (MpcNodeParameters and MpcParameters in df_mpc/parameters.py; the test
# test_config_yaml_mirrors_the_dataclass_defaults keeps the two equal). Where each number comes
# from: docs/mpc.md. Set use_sim_time at launch in simulation.
mpc_node:
  ros__parameters:
    # --- node (df_common.loop_timing: control_dt and mpc_every must equal df_planner's and df_driver's)
    control_dt: 0.002           # [s] state tick
    mpc_every: 4                # solve on every 4th state tick: 125 Hz of sim time (>= 100 Hz)
    match_stamps: true          # sim: solve from the /robot_state and /plan of one stamp; false: the newest
    max_state_age: 0.02         # [s] /clock minus the state's stamp (use_sim_time only): older, publish nothing
    max_plan_age: 0.1           # [s] state time minus the plan's t0: older, publish nothing
    diagnostics_period: 1.0     # [s] wall time
    realtime_priority: 0        # SCHED_FIFO priority of the process (1-99); 0: the default scheduler
    # --- MPC (df_mpc.parameters.MpcParameters)
    horizon: 15                 # N steps; a plan may cover more (df_planner's 16), the first N are used
    dt: 0.02                    # [s] step; the plan's dt must equal it
    state_weights: [3.27, 0.25, 10.0, 2.0, 72.3, 50.0, 0.01, 0.01, 0.3, 0.2, 2.0, 0.1]
                                # roll pitch yaw x y z wx wy wz vx vy vz
    force_weight: 1.0e-6        # per N^2
    mu: 0.6                     # friction pyramid
    f_min: 1.0                  # [N] normal force of a stance foot (docs/mpc.md "Parameters": was 10.4)
    f_max: 200.0                # [N]
    max_solve_ms: 5.0           # OSQP time limit (wall); over it the previous solution, shifted, is used
    osqp_eps_abs: 1.0e-4        # in the scaled QP (forces / m g)
    osqp_eps_rel: 1.0e-4
    osqp_max_iter: 4000
    osqp_check_termination: 5
    osqp_scaling: 3
    osqp_polishing: false
    accept_inaccurate: true
    disturbance_observer: true  # plan against the estimated external wrench (df_mpc.disturbance, docs/mpc.md)
    disturbance_time_constant: 0.1    # [s] momentum observer low-pass (0.055 tuned without state latency)
    disturbance_max_force: 60.0       # [N] estimate clamped to this
    disturbance_max_torque: 10.0      # [N m]
    force_delay: 0.004          # [s] a solve's forces act on the measured state this long after its state's stamp:
                                # the driver's latency_ticks (1 tick) + the state's own latency (about 1 tick)
    inertia_model: trunk_and_hips  # the body's rotational inertia: trunk_and_hips (the links that turn with the trunk
                                # when the feet stand) | whole_robot (every link, legs welded); docs/mpc.md "Robot numbers"
