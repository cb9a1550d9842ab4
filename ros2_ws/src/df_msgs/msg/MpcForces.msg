# The MPC's ground-reaction forces over the horizon and the body trajectory it predicts.
std_msgs/Header header           # stamp: time of the robot state the solve started from; frame_id: odom
builtin_interfaces/Time plan_stamp  # t0 of the plan it solved against
float64 dt                       # horizon step [s]
uint32 horizon                   # N
float64[] forces                 # N*12 force from the ground on each foot [N], world frame; the first 12 are applied now
float64[] predicted_state        # N*12 body state (Plan.body_reference layout) at stamp + (k+1) dt
float64 solve_time_ms            # OSQP's own solve time
float64 total_time_ms            # matrix update + solve
uint32 iterations                # OSQP iterations
string status                    # OSQP status ("solved", ...) or the reason of a fallback
bool fallback                    # true: these are the previous forces shifted by one step
uint32 fallback_count            # fallbacks since the MPC started
