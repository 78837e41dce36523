# State of one cable (Lee 2018; paper Sec. 2.1), taut or slack (docs/equations.md §P).
# q: unit vector from quadrotor i to its attachment point C_i [-, inertial ENU]
geometry_msgs/Vector3 q
# omega: rate of that direction, dq/dt = omega x q, omega . q = 0 [rad/s, inertial ENU]
geometry_msgs/Vector3 omega
# tension: cable tension T_i [N]; > 0 when taut, 0 when slack (never negative)
float64 tension
# taut: true when the cable is taut (its length is l_i), false when slack
bool taut
# length: distance d_i = |C_i - x_i| from quadrotor i to C_i [m]; = l_i when taut, < l_i when slack
float64 length
# impulse: tension impulse of the impacts on this cable in the period that ended at `step` [N s]
# (a slack cable coming taut, or a taut one loaded by another's impact; 0 without one)
float64 impulse
