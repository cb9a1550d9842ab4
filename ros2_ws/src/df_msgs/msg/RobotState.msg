# The robot state the stack used at one control tick. df_driver publishes it once per MPC tick
# (docs/interfaces.md, loop timing); the planner and the MPC compute from it, so that they see the
# robot at their own rate instead of taking the 500 Hz joint, IMU and contact topics.
std_msgs/Header header          # stamp: the state's time (sim time, or the robot's clock on hardware); frame_id: odom
geometry_msgs/Pose pose         # base pose in odom
geometry_msgs/Twist twist       # base twist in the base frame (REP-105, as nav_msgs/Odometry's child frame)
float64[12] joint_position      # [rad] stack order: FL, FR, RL, RR x hip, thigh, calf
float64[12] joint_velocity      # [rad/s]
bool[4] in_contact              # foot in contact (FL, FR, RL, RR)
float64[12] foot_force          # force from the ground on each foot [N], world frame (FL x y z, ...)
bool mpc_forces_applied         # every command since the previous /robot_state applied the MPC's forces (false while
                                # the driver stands up, damps, or holds a stand on stale forces): the MPC's wrench
                                # observer restarts when it is false (docs/mpc.md, "The external wrench")
