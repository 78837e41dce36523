# Run status of the plant (one per control step and on every state change).
std_msgs/Header header
uint64 step
uint8 STATE_STARTING=0
uint8 STATE_RUNNING=1
uint8 STATE_DONE=2
uint8 STATE_FAILED=3
uint8 state
string scenario
string controller
float64 sim_time
float64 duration
# real-time factor: simulated seconds per wall second since start
float64 real_time_factor
float64 min_tension
# true once any cable went slack during the run
bool slack_seen
# taut -> slack switches so far (all cables), the time the cables spent slack so far
# (summed over the cables) [s], the largest impact impulse so far [N s]
uint32 slack_episodes
float64 slack_time
float64 max_impulse
# commands rejected so far (NaN/inf, wrong vehicle id)
uint32 rejected_commands
string message
