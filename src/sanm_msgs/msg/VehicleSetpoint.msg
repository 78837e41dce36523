# What vehicle i receives over the downlink each control step (/quad<i>/cable_setpoint):
# the cable controller's u_i, the one output its attitude controller acts on (paper
# Sec. 3.7). The cable controller's other outputs of the step (mu_id, q_id, omega_id,
# u_i's parts, the cable errors) are on /cable_setpoints (CableSetpoints) only.
std_msgs/Header header
uint64 step
uint32 vehicle_id
# u_i = u_par + u_perp, the force vector the vehicle's thrust tracks [N, inertial ENU]
geometry_msgs/Vector3 u
uint8 STATUS_OK=0
uint8 STATUS_HOLD=1
uint8 status
