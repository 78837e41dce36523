# Command to quadrotor i from its attitude controller (paper Sec. 3.7).
std_msgs/Header header
# the plant applies this command for control step `step` (lockstep)
uint64 step
uint32 vehicle_id
# f_i total thrust along R_i e3 [N]
float64 thrust
# M_i [N m, quadrotor body]
geometry_msgs/Vector3 moment
# diagnostics: R_ic (commanded attitude), Omega_ic [rad/s, body], e_Ri [-], e_Omegai [rad/s]
geometry_msgs/Quaternion attitude_command
geometry_msgs/Vector3 omega_command
geometry_msgs/Vector3 e_r
geometry_msgs/Vector3 e_omega
uint8 STATUS_OK=0
uint8 STATUS_HOLD=1
uint8 status
