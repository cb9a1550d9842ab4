# df_sim parameters (ROS 2 parameter file). Defaults = df_sim.params.SimNodeParameters and
# SimParameters; tests check that this file mirrors them. docs/sim.md explains each group.
sim_node:
  ros__parameters:
    # --- node
    map: "maps/beam_0.15.yaml"      # terrain file (relative paths: from the working directory)
    interface: "unitree_dds"        # "unitree_dds" (the Go2's rt/lowcmd, rt/lowstate; the driver's link answers, in
                                    # real time or synchronous) | "ros" (/leg_command, state topics: a controller
                                    # outside the stack, docs/sim.md)
    dds:                            # unitree_dds: as the driver's go2.dds.* (loopback defaults)
      interface: "lo"               # network interface
      domain_id: 1                  # CycloneDDS domain of rt/lowcmd, rt/lowstate
      peers: ["127.0.0.1"]          # unicast discovery peers, "ip" or "ip:port"
      allow_multicast: "false"      # "false", "spdp" (discovery only) or "true"
      max_participant_index: 20
    odom_rate: 250.0                # unitree_dds: /mocap/odom (motion-capture stand-in) rate [Hz of sim time]; ros: every tick
    publish_clock: false            # unitree_dds: also /clock, /mocap/odom stamped with sim time (stack on use_sim_time)
    clock_rate: 125.0               # /clock rate [Hz of sim time] (at most one per control tick): states carry their
                                    # own stamps, the clock only drives the nodes' timers (docs/sim.md)
    realtime_factor: 1.0            # real time: sim seconds per wall second (< 1 on a machine too slow for
                                    # robot and stack at full speed; with unitree_dds needs publish_clock)
    realtime_priority: 0            # real time: SCHED_FIFO priority of the process (1-99), the robot's own computer; 0: default
    synchronous: false              # step only on the leg command answering the last state (unitree_dds: the
                                    # LowCmd echoing its tick: lockstep over the Go2 link, as trials run)
    sync_timeout: 1.0               # [s] wall: a longer wait for that command is reported (lockstep waits on)
    start_subscribers: 0            # synchronous: hold the start until each state topic has this many subscribers;
                                    # unitree_dds: no LowState (real time) or no step (synchronous) until
                                    # /mocap/odom and /sim/status have them
    status_rate: 50.0               # /sim/status rate in sim time [Hz]
    diagnostics_period: 1.0         # /diagnostics period in wall time [s]
    viewer: false                   # MuJoCo passive viewer (needs a display)
    record_video: ""                # write the trial to this .gif or .mp4 ("" = no video)
    video_fps: 25.0
    video_width: 480
    video_height: 360
    # --- simulation core
    timestep: 0.001                 # physics step (physics_dt) [s]
    control_dt: 0.002               # one control tick: state out, command in [s]; multiple of timestep
    integrator: "implicitfast"      # MuJoCo integrator; implicitfast treats the motors' kd implicitly
    foot_radius: 0.022              # contact sphere at each URDF foot frame [m]
    friction: 0.9                   # sliding friction of feet, legs and terrain
    contact_timeconst: 0.005        # MuJoCo contact solref time constant [s] (>= 2 timesteps)
    impratio: 1.0                   # MuJoCo elliptic-cone impedance ratio (>1: stiffer friction)
    joint_damping: 0.0              # extra viscous joint damping [N m s/rad]; the URDF has none
    joint_armature: 0.0             # extra reflected rotor inertia [kg m^2]; the URDF has none
    contact_force_threshold: 1.0    # a foot is "in contact" above this normal force [N]
    motor_limits: true              # torque-speed line of the motors to zero at the URDF velocity limit (docs/sim.md)
    lateral_offset: 0.0             # start offset from the beam axis (map start.y) [m]
    yaw_offset: 0.0                 # start yaw added to the map's start.yaw [rad]
    seed: 0                         # seeds pushes, state noise and the trial's variation
    variation:                      # drawn per trial from the seed; levels and sources: docs/sim.md "Trial variation"
                                    # (sensor levels: docs/driver.md "Sensor levels", the estimator bench's)
      enabled: true                 # false: no variation at all (deterministic trial, every seed the same)
      start_lateral: 0.02           # start pose uniform in +- [m] across the beam
      start_yaw: 0.0524             # and +- [rad] (3 deg)
      gyro_noise: 0.004             # IMU gyro white noise, standard deviation per sample [rad/s]
      gyro_bias: 0.005              # gyro bias per trial, standard deviation [rad/s]
      accel_noise: 0.03             # accelerometer white noise [m/s^2]
      accel_bias: 0.1               # accelerometer bias per trial [m/s^2]
      joint_position_noise: 0.0005  # encoder white noise [rad]
      joint_position_bias: 0.003    # encoder offset per joint and trial [rad]
      joint_velocity_noise: 0.1     # joint velocity white noise [rad/s]
      foot_force_noise: 5.0         # foot force white noise per axis [N]
      foot_force_gain: 0.1          # foot force gain error per foot and trial, standard deviation [-]
      sensor_contact_threshold: 20.0  # contact flag: noisy vertical foot force above this [N] (driver: go2.contact_force_threshold)
      contact_flicker: 0.01         # probability per state that a foot's contact flag is flipped
      latency_min_ticks: 0          # state latency per trial, uniform in [min, max] control ticks
      latency_max_ticks: 2          # (added to latency_ticks)
      friction_min: 0.5             # friction per trial, uniform in [min, max] (replaces friction)
      friction_max: 1.25
      payload_mass_min: -1.0        # payload on the trunk per trial, uniform in [min, max] [kg]
      payload_mass_max: 1.0
      payload_com_x: 0.02           # at an offset from the trunk's centre of mass uniform in +- [m]
      payload_com_y: 0.02
      payload_com_z: 0.01
    watchdog_timeout: 0.1           # sim time without a leg command before damping [s]
    watchdog_kd: 2.0                # damping gain while the watchdog holds [N m s/rad]
    hold_until_first_command: true  # robot held at the start pose until the first command
    push_enabled: false
    push_force_max: 25.0            # force magnitude up to this [N]
    push_force_min: 0.0             # and at least this [N] (after the ramp)
    push_torque_max: 0.0            # torque magnitude up to this [N m]
    push_duration_min: 0.1          # each push is held for a random time in [min, max] [s]
    push_duration_max: 0.4
    push_start_time: 1.0            # no pushes during the first seconds of a trial [s]
    push_ramp_time: 2.0             # envelope ramps from 0 to 1 over this after the start [s]
    push_lateral_only: false        # pushes along world y only (no torque)
    noise_joint_position: 0.0       # standard deviations [rad], [rad/s], [m], [rad], ...
    noise_joint_velocity: 0.0
    noise_base_position: 0.0
    noise_base_orientation: 0.0
    noise_base_linear_velocity: 0.0
    noise_base_angular_velocity: 0.0
    noise_imu_acceleration: 0.0
    latency_ticks: 0                # published state is this many control ticks old
    fall_min_base_height: 0.15      # base origin above the ground under it [m]
    fall_max_roll: 0.6              # [rad]
    fall_max_pitch: 0.6             # [rad]
