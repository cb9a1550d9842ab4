# The planner's output: contact schedule, body reference and footholds over the MPC horizon,
# and the current or next swing of every leg. Arrays are row-major, step k outer, leg inner.
std_msgs/Header header           # stamp: t0, the start of step 0 (the time of the state planned from); frame_id: odom
bool valid                       # false: no safe plan (status says why); consumers hold or stop
string status
GaitParameters gait
float64 gait_phase               # phi at t0
float64 dt                       # length of one horizon step [s]
uint32 horizon                   # N
bool[] contact                   # N*4: leg in stance during [t0 + k dt, t0 + (k+1) dt)
float64[] body_reference         # N*12: roll pitch yaw [rad], x y z [m], wx wy wz [rad/s, world], vx vy vz [m/s, world] at t0 + (k+1) dt
float64[] foot_positions         # N*12: each foot's world position [m] during step k: where it stands, or where it will land
float64[4] liftoff_time          # start of each leg's current swing, or of its next one for a stance leg [s]
float64[4] touchdown_time        # end of that swing [s]
float64[12] liftoff_position     # foot position at that lift-off [m, world]
float64[12] foothold             # planned touchdown position of that swing [m, world]
bool[4] foothold_valid           # a traversable cell was found for that foothold
float64 swing_apex_height        # swing apex above the higher end [m]
uint32 clipped_footholds         # footholds moved onto traversable terrain since the planner started
