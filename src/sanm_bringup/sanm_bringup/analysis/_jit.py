"""numba for the ROS-free loop's compiled path (:func:`sanm_common.jit.jit_for`,
stale-cache safe): its kernel inlines the plant's and the controllers' kernels, so
their packages' sources enter its cache's hash too."""
from sanm_common.jit import jit_for

njit = jit_for(__file__, also=("cable_sim", "sanm_payload_controller"))
