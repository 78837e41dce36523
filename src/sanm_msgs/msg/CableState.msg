# State of one taut cable (Lee 2018; paper Sec. 2.1).
# q: unit vector from quadrotor i to its attachment point C_i [-, inertial ENU]
geometry_msgs/Vector3 q
# omega: cable angular velocity, dq/dt = omega x q, omega . q = 0 [rad/s, inertial ENU]
geometry_msgs/Vector3 omega
# tension: cable tension T_i, positive when taut [N]
float64 tension
