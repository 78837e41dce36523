# Tension planner + cable controller output for one cable/quadrotor (paper Secs. 3.5-3.6).
std_msgs/Header header
uint64 step
uint32 vehicle_id
# mu_id desired tension vector, mu_i = (q_i q_i^T) mu_id [N, inertial ENU]
geometry_msgs/Vector3 mu_d
geometry_msgs/Vector3 mu
# q_id = -mu_id/||mu_id|| [-], omega_id [rad/s], d(omega_id)/dt [rad/s^2] (inertial)
geometry_msgs/Vector3 q_d
geometry_msgs/Vector3 omega_d
geometry_msgs/Vector3 omega_d_dot
# u_i parallel / normal components and u_i = u_par + u_perp [N, inertial]
geometry_msgs/Vector3 u_par
geometry_msgs/Vector3 u_perp
geometry_msgs/Vector3 u
# cable tracking errors e_qi [-], e_omegai [rad/s] (inertial)
geometry_msgs/Vector3 e_q
geometry_msgs/Vector3 e_omega
uint8 STATUS_OK=0
uint8 STATUS_HOLD=1
uint8 status
