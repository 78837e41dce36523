"""Ground-station control chain of sanm-transport (pure numpy/numba, no rclpy).

One paper section per module (Gao, Tomita, Kamimura: SANM):

* :mod:`.params`               ``controller`` / ``sanm`` parameter sections (validated)
* :mod:`.lyapunov`             P_j of Eq. (72) (Lyapunov equations)            - Sec. 4.2
* :mod:`.adaptive_slice`       bounded switching laws m0_bar, J0_bar          - Sec. 3.3
* :mod:`.rbf_slice`            Gaussian RBF slices phi_bar, weight laws        - Sec. 3.4
* :mod:`.integral_compensation`  Delta_bar_x0, Delta_bar_R0, Delta_bar_xi (re-derived) - Sec. 3.1
* :mod:`.payload_control`      e_x0..e_Omega0, U_x, U_R, F_d, M_d; PayloadController - Sec. 3.1
* :mod:`.tension_planner`      min-norm mu_id                                  - Sec. 3.5
* :mod:`.cable_control`        mu_i, q_id, u_i^par (corrected), u_i^perp; CableController - Sec. 3.6
* :mod:`.attitude_control`     R_ic, Omega_ic, f_i, M_i; AttitudeController    - Sec. 3.7
* :mod:`.filters`              log-map differences + exact-discretised low-pass

Equations, corrections and parameter choices: docs/equations.md.
"""

import os as _os

# every node is a single-threaded real-time loop: BLAS worker threads (OpenBLAS spins
# them after each call) only burn the cores the other nodes need (measured: a third
# of a core per controller process). A value the user set is kept.
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_v, "1")

from .attitude_control import AttitudeController
from .cable_control import CableController
from .params import ControllerParams, Params, SanmParams
from .payload_control import PayloadController
from .tension_planner import TensionPlanner

__all__ = ["AttitudeController", "CableController", "ControllerParams", "Params",
           "PayloadController", "SanmParams", "TensionPlanner"]
