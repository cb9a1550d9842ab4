# Foot contact states and ground-reaction forces, legs FL, FR, RL, RR.
std_msgs/Header header   # stamp: measurement time; frame_id: odom (the frame of the forces)
bool[4] in_contact       # foot touches the ground (df_sim: contact force; Go2: foot force sensor over threshold)
float64[12] force        # force from the ground on each foot [N], world frame, (FL x y z, FR x y z, ...)
                         # on the Go2 only the z entries are measured (foot force sensors), x and y are 0
