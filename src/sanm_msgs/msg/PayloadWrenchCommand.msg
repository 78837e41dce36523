# Desired payload wrench {F_d, M_d} (paper Sec. 3.1) with its breakdown.
std_msgs/Header header
uint64 step
# force = F_d [N, inertial ENU]; torque = M_d [N m, payload body]
geometry_msgs/Wrench wrench
# PD/SANM parts: U_x [N, inertial], U_R [N m, body]
geometry_msgs/Vector3 u_x
geometry_msgs/Vector3 u_r
# integral estimates: Delta_x0 [N, inertial], Delta_R0 [N m, body], Delta_xi per quadrotor [N, inertial]
geometry_msgs/Vector3 delta_x0
geometry_msgs/Vector3 delta_r0
geometry_msgs/Vector3[] delta_xi
# SANM outputs: m0_hat per axis [kg], J0_hat diagonal [kg m^2], phi_x [m/s^2, inertial], phi_R [rad/s^2, body]
geometry_msgs/Vector3 m0_hat
geometry_msgs/Vector3 j0_hat
geometry_msgs/Vector3 phi_x
geometry_msgs/Vector3 phi_r
# tracking errors: e_x0 [m], e_v0 [m/s] (inertial), e_R0 [-], e_Omega0 [rad/s] (body)
geometry_msgs/Vector3 e_x
geometry_msgs/Vector3 e_v
geometry_msgs/Vector3 e_r
geometry_msgs/Vector3 e_omega
# reference at this step: x0d [m], R0d (as pose)
geometry_msgs/Pose reference
bool sanm_enabled
# STATUS_OK: computed from this step's input; STATUS_HOLD: input rejected, last valid wrench held
uint8 STATUS_OK=0
uint8 STATUS_HOLD=1
uint8 status
