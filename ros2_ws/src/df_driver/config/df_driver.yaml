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
    fault_stand_time: 1.0           # [s] a state-source fault (estimator at ERROR): stand this long, then damp
    # --- stance legs: tau = -J^T f + h_leg, low-gain PD holding the current configuration
    stance_kp: [3.0, 3.0, 3.0]      # [N m/rad]
    stance_kd: [0.5, 0.5, 0.5]      # [N m s/rad]
    stance_nonlinear_effects: true  # the legs' gravity and Coriolis torques (docs/conventions.md: needed)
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
    touchdown_contact_ticks: 3      # early/late touchdown: the contact flag in this many consecutive states (a flicker is no landing)
    velocity_damping: 0.005         # [m] damping of the 3x3 velocity solves near singularities
    # --- node wiring
    link: go2                       # the driver owns the Go2 link: rt/lowstate -> controller -> rt/lowcmd (go2.*),
                                    # with the robot and with df_sim as a Go2 (the only link)
    realtime_priority: 0            # SCHED_FIFO priority of the link thread, the rest of the process 5 below (1-99); 0: default
    odom_max_age: 0.05              # [s] older /mocap/odom (motion capture) counts as missing
    synchronous: false              # true: lockstep with df_sim's Go2 (trials): on the LowStates' clock, each state
                                    # answered with the plan and forces of the latest MPC tick at least latency_ticks
                                    # before it, waiting for them; false (the robot): the newest ones
    control_dt: 0.002               # [s] state tick (df_common.loop_timing), as df_planner's and df_mpc's
    mpc_every: 4                    # MPC tick every 4th state tick: 125 Hz of sim time
    latency_ticks: 1                # plan and forces are applied 1 tick after the state they came from
    sync_wait_timeout: 0.5          # [s] wall time: a wait for them longer than this is reported (it goes on: lockstep)
    diagnostics_period: 1.0         # [s] wall time between periodic /diagnostics
    start_subscribers: 0            # link go2 in lockstep: answer the first state once /joint_states, /foot_contacts
                                    # and /leg_command have this many subscribers (a trial's recorder: 1)
    # --- the state the stack uses (df_driver.state_source.StateSourceParameters, docs/driver.md "State sources")
    state_source: mocap             # mocap: base pose and twist from motion capture (/mocap/odom), orientation from the IMU;
                                    # estimator: IMU + leg kinematics (state_estimator below; motion capture only places the start);
                                    # fused: the estimator with motion capture's position and yaw at fused_rate_hz
    fused_rate_hz: 10.0             # [Hz] fused: motion capture taken at most this often
    fused_position_std: 0.005       # [m] fused: motion capture's position, per axis
    fused_yaw_gain: 0.2             # fused: share of the yaw error removed per sample
    fused_max_latency: 0.2          # [s] fused: older samples are not used
    start_pose: [0.0, 0.0, 0.0]     # [m, m, rad] x, y, yaw where the estimator starts without motion capture
                                    # (odom = the map frame: place the robot there, on the ground)
    # df_driver.state_estimator.StateEstimatorParameters: the onboard estimator (IMU + leg
    # kinematics, docs/driver.md "State estimation"). Sensor noise levels: docs/driver.md.
    state_estimator:
      # --- orientation: gyro integrated, roll/pitch pulled to the IMU's, yaw from the gyro alone
      tilt_correction_time: 1.0       # [s] time constant of the roll/pitch correction
      tilt_bias_time: 2.0             # [s] roll/pitch rate biases: that correction integrated (Mahony)
      # yaw-rate bias: a scalar Kalman filter on the still samples (zero angular-rate update)
      initial_gyro_bias_std: 0.01     # [rad/s] before the first still sample
      gyro_noise: 0.004               # [rad/s] white noise of one 2 ms gyro sample (docs/driver.md, sensor levels)
      gyro_bias_noise: 1.0e-4         # [rad/s/sqrt(s)] random walk of the bias
      max_gyro_bias: 0.1              # [rad/s] learnt bias clamped to this per axis
      still_gyro_rate: 0.05           # [rad/s] still (reported): |gyro - bias| below this on every axis ...
      still_joint_speed: 0.3          # [rad/s] ... RMS joint speed below this, four feet loaded
      # --- Kalman filter: x = [p, v, accelerometer bias, four foot centres] per axis
      acceleration_noise: 0.5         # [m/s^2/sqrt(Hz)] process noise of the base velocity
      position_noise: 0.002           # [m/sqrt(Hz)] of the base position
      stance_foot_noise: 0.002        # [m/sqrt(Hz)] of a stance foot's anchor
      swing_foot_noise: 10.0          # [m/sqrt(Hz)] of an untrusted foot's anchor (free)
      kinematic_position_std: 0.005   # [m] foot from the base by leg kinematics
      kinematic_velocity_std: 0.05    # [m/s] base velocity from one stance leg
      foot_height_std: 0.005          # [m] stance foot height on flat ground
      use_foot_height: true           # stance feet at the ground height of the reset (one level, as the beam maps)
      foot_radius: 0.022              # [m] the foot sphere, rolling in stance; 0: point feet
      initial_velocity_std: 0.1       # [m/s]
      accel_bias_noise: 0.01          # [m/s^2/sqrt(s)] random walk of the accelerometer bias (world)
      initial_accel_bias_std: 0.2     # [m/s^2]
      # --- stance
      contact_force_low: 10.0         # [N] foot force: trust 0 below ...
      contact_force_high: 40.0        # [N] ... 1 above
      trust_ramp_time: 0.02           # [s] after touchdown and before the plan's lift-off
      unscheduled_contact_trust: 0.3  # a loaded foot the plan has in swing
      slip_gate: 16.27                # chi-square (3 dof, 0.1 %) of a foot's velocity innovation: slipping
      # --- faults (ERROR latched until reset: stand, then damp)
      frozen_input_time: 0.05         # [s] bit-identical IMU or encoder readings this long; 0: off
      max_velocity_std: 0.5           # [m/s]
      max_position_std: 1.0           # [m]
      divergence_nis: 30.0            # low-passed normalised velocity innovation per axis
      divergence_time: 0.2            # [s] its time constant
      max_flight_time: 0.5            # [s] no trusted foot this long
      contact_mismatch_time: 0.2      # [s] force contact against the plan this long: WARN
      max_tick_gap: 0.05              # [s] longer gaps: WARN, prediction capped
    # --- link go2: the robot link and its safety rules (df_driver.go2_bridge_core.BridgeParameters).
    # These defaults are loopback-only (df_sim with interface unitree_dds); for the real Go2 see
    # docs/hardware.md (go2.dds.interface, go2.dds.domain_id 0, go2.dds.peers ["192.168.123.161"]).
    go2:
      dds:
        interface: lo                # network interface to the robot
        domain_id: 1                 # DDS domain of rt/lowcmd, rt/lowstate (the Go2 uses 0)
        peers: ["127.0.0.1"]         # unicast discovery peers, "ip" or "ip:port"
        allow_multicast: "false"     # "false", "spdp" (discovery only) or "true"
        max_participant_index: 20
      rate_hz: 500.0                 # LowCmd rate when LowState stops coming (otherwise one per LowState) [Hz]
      state_rate_hz: 50.0            # /joint_states, /foot_contacts, /leg_command (/imu/data) [Hz] for viewers and TF;
                                     # bags take every LowState and LowCmd from the recorder's go2_tap
      watchdog_timeout: 0.05         # no leg command for this long -> damping [s]
      watchdog_latch: true           # damping holds until a new stand-up request
      state_timeout: 0.1             # no LowState for this long -> damping [s]
      damping_kd: 2.0                # [N m s/rad]
      gain_ramp_time: 1.0            # kp, kd, tau_ff rise from 0 after arming [s]
      position_rate_scale: 1.0       # target speed limit, fraction of the URDF velocity limit
      joint_limit_margin: 0.02       # inside the URDF position limits [rad]
      kp_max: 100.0                  # [N m/rad]
      kd_max: 10.0                   # [N m s/rad]
      contact_force_threshold: 20.0  # foot_force above this -> contact (sensor units; N in df_sim)
      foot_force_scale: 1.0          # N per foot_force unit for /foot_contacts
      use_foot_force_est: false
      check_lowstate_crc: true
