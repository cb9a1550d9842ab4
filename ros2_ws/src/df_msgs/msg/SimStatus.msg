# df_sim's trial status: fall detection, watchdog and pacing.
std_msgs/Header header           # stamp: sim time
bool fallen                      # latched until reset
string fall_reason               # e.g. "floor contact: FL_calf", "roll 0.71 rad > 0.60"; empty while standing
float64 fall_time                # sim time of the fall [s]; 0 while standing
bool watchdog_active             # no leg command for the watchdog period: damping
bool synchronous                 # stepping only on leg commands
float64 realtime_factor          # sim seconds per wall second over the last second
uint32 rejected_commands         # leg commands refused (non-finite, wrong size) since reset
float64 base_x                   # base position along the beam [m]
uint32 trial_seed                # seed of the current trial
