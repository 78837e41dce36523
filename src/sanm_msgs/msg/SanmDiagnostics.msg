# Internal state of the SANM module (paper Secs. 3.2-3.4), one message per
# control step: what the paper's figure "Outputs of SANM module" shows.
std_msgs/Header header
uint64 step
# l: neurons per RBF slice
uint32 neurons
# weights W_x,j and W_R,j, row-major (3 x l): element [j*l + k]
float64[] w_x
float64[] w_r
# ||W_x,j||, ||W_R,j|| and the projection radii r_x,j, r_R,j
float64[3] w_x_norm
float64[3] w_r_norm
float64[3] r_x
float64[3] r_r
# Gaussian activations h(x_x,j), h(x_R,j), row-major (3 x l)
float64[] h_x
float64[] h_r
# adaptive-law slices: m0_hat^[j] [kg], J0_hat^[j] [kg m^2]
float64[3] m0_hat
float64[3] j0_hat
# active case (1, 2, 3) of the bounded switching laws (Eqs. adaptive law of mass / inertia)
uint8[3] m_case
uint8[3] j_case
# RBF outputs phi_x_hat^[j] [m/s^2, inertial], phi_R_hat^[j] [rad/s^2, body]
float64[3] phi_x
float64[3] phi_r
