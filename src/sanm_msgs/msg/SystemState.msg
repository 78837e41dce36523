# Full state of the payload-cable-quadrotor system, published by cable_sim
# every control period. header.stamp = simulation time of `step`.
std_msgs/Header header
# control step index k (t = k * control_period)
uint64 step
# payload pose: x0 [m, inertial ENU], R0 (body -> inertial)
geometry_msgs/Pose payload_pose
# payload twist: linear = v0 [m/s, inertial ENU]; angular = Omega0 [rad/s, payload BODY frame]
geometry_msgs/Twist payload_twist
CableState[] cables
QuadrotorState[] quadrotors
# min_i T_i [N] over the physics-step boundaries of the period that ended at `step`
# (0 while a cable is slack); slack = true when some cable is slack now
float64 min_tension
bool slack
