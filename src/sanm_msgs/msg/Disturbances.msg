# Disturbances applied by the plant at header.stamp (ground truth, for logging).
std_msgs/Header header
uint64 step
# Delta_x0 [N, inertial ENU], Delta_R0 [N m, payload body]
geometry_msgs/Vector3 payload_force
geometry_msgs/Vector3 payload_moment
# Delta_xi [N, inertial ENU], Delta_Ri [N m, quadrotor body], one per quadrotor
geometry_msgs/Vector3[] quad_force
geometry_msgs/Vector3[] quad_moment
# acceleration-level phi_x [m/s^2, inertial], phi_R [rad/s^2, payload body]
geometry_msgs/Vector3 phi_x
geometry_msgs/Vector3 phi_r
