# One command per motor, the five numbers the Go2's low-level interface takes.
# Index 3*leg + joint, legs FL, FR, RL, RR, joints hip, thigh, calf (names as in the Go2 URDF).
# The motor applies tau = kp (position - q) + kd (velocity - dq) + torque, clamped to its effort limit.

uint8 MODE_PASSIVE=0     # zero gains, zero torque
uint8 MODE_DAMPING=1     # kp 0, kd > 0: the safe stop
uint8 MODE_STAND_UP=2    # ramping to the SRDF standing pose
uint8 MODE_STAND=3       # holding the standing pose
uint8 MODE_WALK=4        # following the plan and the MPC forces
uint8 MODE_SIT_DOWN=5    # ramping down to the lying pose

std_msgs/Header header   # stamp: time of the robot state this command answers
uint8 mode               # the driver mode that produced it (MODE_*)
float64[12] position     # target joint position [rad]
float64[12] velocity     # target joint velocity [rad/s]
float64[12] kp           # position gain [N m / rad]
float64[12] kd           # velocity gain [N m s / rad]
float64[12] torque       # feed-forward torque [N m]
builtin_interfaces/Time forces_stamp  # stamp of the MPC forces (MpcForces.header.stamp) these torques apply; 0 when none
