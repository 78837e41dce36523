# State of one quadrotor (paper Sec. 2.1).
uint32 vehicle_id
# x_i = x0 + R0 rho_i - d_i q_i [m, inertial ENU] (d_i = l_i when its cable is taut)
geometry_msgs/Point position
# dx_i/dt [m/s, inertial ENU]
geometry_msgs/Vector3 velocity
# R_i, body -> inertial
geometry_msgs/Quaternion orientation
# Omega_i [rad/s, quadrotor body frame]
geometry_msgs/Vector3 angular_velocity
