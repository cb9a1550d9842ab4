# go2_bridge_node parameters; defaults mirror df_driver.unitree.bridge_core.BridgeParameters
# (test_bridge_config.py checks). These defaults are loopback-only (df_sim with interface
# unitree_dds); for the real Go2 see docs/hardware.md (dds.interface, dds.domain_id 0,
# dds.peers ["192.168.123.161"]).
go2_bridge_node:
  ros__parameters:
    dds:
      interface: lo                  # network interface to the robot
      domain_id: 1                   # DDS domain of rt/lowcmd, rt/lowstate (the Go2 uses 0)
      peers: ["127.0.0.1"]           # unicast discovery peers, "ip" or "ip:port"
      allow_multicast: "false"       # "false", "spdp" (discovery only) or "true"
      max_participant_index: 20
    rate_hz: 500.0                   # LowCmd rate [Hz]
    state_rate_hz: 500.0             # /joint_states, /imu/data, /foot_contacts rate [Hz], at most one per LowState
    watchdog_timeout: 0.05           # no leg command for this long -> damping [s]
    watchdog_latch: true             # damping holds until a new stand-up request
    state_timeout: 0.1               # no LowState for this long -> damping [s]
    damping_kd: 2.0                  # [N m s/rad]
    gain_ramp_time: 1.0              # kp, kd, tau_ff rise from 0 after arming [s]
    position_rate_scale: 1.0         # target speed limit, fraction of the URDF velocity limit
    joint_limit_margin: 0.02         # inside the URDF position limits [rad]
    kp_max: 100.0                    # [N m/rad]
    kd_max: 10.0                     # [N m s/rad]
    contact_force_threshold: 20.0    # foot_force above this -> contact (sensor units; N in df_sim)
    foot_force_scale: 1.0            # N per foot_force unit for /foot_contacts
    use_foot_force_est: false
    check_lowstate_crc: true
