# df_driver leg controller (driver_node). Defaults mirror df_driver/parameters.py
# (DriverParameters, DriverNodeParameters); test_parameters.py checks they agree.
# Gains given as [hip, thigh, calf] apply to all four legs. Robot numbers (limits, masses,
# standing pose, link lengths) come from the URDF/SRDF, not from here.
driver_node:
  ros__parameters:
    # --- modes
    start_mode: stand_up            # passive | damping | stand_up | sit_down, entered at the first state
    auto_walk: true                 # after the stand-up, walk once plan and MPC forces are fresh
    damping_kd: 2.0                 # [N m s/rad] the safe stop (kp 0)
    stand_kp: [60.0, 60.0, 60.0]    # [N m/rad] stand, stand-up, sit-down PD
    stand_kd: [3.0, 3.0, 3.0]       # [N m s/rad]
    stand_weight_feedforward: true  # -J^T f for the body weight spread over the feet (no moment about the CoM)
    stand_up_duration: 1.5          # [s] ramp to the SRDF standing pose from whatever pose
    sit_down_duration: 1.5          # [s] ramp to the lying pose
    stand_transition_duration: 0.5  # [s] ramp back to the standing pose when walking stops
    ramp_initial_gain_fraction: 0.6 # stand-up gains (and weight feed-forward) start at this fraction
    ramp_gain_fraction_of_duration: 0.5  # ... and reach full gains at this fraction of the ramp
    lying_thigh: 1.1                # [rad] lying pose; hips keep the standing pose's angle
    lying_calf: -2.7                # [rad] (URDF calf range [-2.7227, -0.8378])
    # --- freshness of /plan and /mpc/forces (sim time; stamps against the state's stamp)
    plan_max_age: 0.1               # [s]
    forces_max_age: 0.05            # [s]
    future_tolerance: 0.01          # [s] inputs stamped further ahead are rejected
    stale_fallback: stand           # stand | damping: what walking becomes on stale or invalid inputs
    # --- stance legs: tau = -J^T f + h_leg, low-gain PD holding the current configuration
    stance_kp: [3.0, 3.0, 3.0]      # [N m/rad]
    stance_kd: [0.5, 0.5, 0.5]      # [N m s/rad]
    stance_nonlinear_effects: true  # the legs' gravity and Coriolis torques (design.md: needed)
    # --- swing legs: IK targets, joint PD = diag(J^T K J) of the Cartesian gains, inverse dynamics
    swing_cartesian_kp: 1500.0      # [N/m]
    swing_cartesian_kd: 30.0        # [N s/m]
    swing_joint_kp_max: 250.0       # [N m/rad] cap on the derived joint gains
    swing_joint_kd_max: 6.0         # [N m s/rad]
    swing_inertial_feedforward: true  # M_leg qdd_des from the swing curve
    early_touchdown_phase: 0.5      # contact after this fraction of the swing ends it (stance)
    late_touchdown_rate: 0.3        # [m/s] a late foot keeps reaching down this fast ...
    late_touchdown_max_depth: 0.06  # [m] ... until contact or this far below the foothold
    use_foot_contacts: true         # false: stance and swing from the schedule alone
    velocity_damping: 0.005         # [m] damping of the 3x3 velocity solves near singularities
    # --- node wiring
    match_stamps: true              # simulation: answer each stamp of /joint_states + /odom (+ /foot_contacts)
    contacts_timeout: 0.05          # [s] wait for /foot_contacts of the stamp while they arrive this fresh
    odom_max_age: 0.05              # [s] match_stamps false (hardware): older /odom counts as missing
    synchronous: false              # true in synchronous simulation: apply (and wait for) the plan and forces
                                    # of the latest MPC tick at least latency_ticks before the state
    control_dt: 0.002               # [s] state tick (df_common.loop_timing), as df_planner's and df_mpc's
    mpc_every: 4                    # MPC tick every 4th state tick: 125 Hz of sim time
    latency_ticks: 1                # plan and forces are applied 1 tick after the state they came from
    sync_wait_timeout: 0.5          # [s] wall time: longest wait for them before applying the newest (< df_sim's sync_timeout)
    diagnostics_period: 1.0         # [s] wall time between periodic /diagnostics
