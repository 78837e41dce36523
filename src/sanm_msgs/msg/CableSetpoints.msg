# All cable setpoints of one control step (for the payload controller's
# integral law and for recording). Per-vehicle copies go to /quad<i>/cable_setpoint.
std_msgs/Header header
uint64 step
CableSetpoint[] cables
