"""cable_sim: pure-numpy/numba plant of n quadrotors carrying a rigid payload
on rigid cables (Lee 2018 model in ENU, the seed paper's disturbances).
Never imports rclpy; the ROS node wraps :class:`Plant`.

Modules: params (PlantParams), state (PlantState, flat layout), dynamics
(derivative, accelerations, energy), integrators (ode3 / rk4 on the
manifold), disturbances (DisturbanceModel, Disturbances), initial
(state_on_reference, inputs_on_reference, hover_thrusts), plant (Plant).
"""

import os as _os

# every node is a single-threaded real-time loop: BLAS worker threads (OpenBLAS spins
# them after each call) only burn the cores the other nodes need (measured: a third
# of a core per controller process). A value the user set is kept.
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_v, "1")

from .params import PlantParams
from .state import PlantState, state_size, offsets
from .dynamics import derivative, accelerations, energy
from .disturbances import Disturbances, DisturbanceModel
from .integrators import integrate, stage_times
from .initial import state_on_reference, inputs_on_reference, hover_thrusts
from .plant import Plant, PlantDiverged

__all__ = [
    "PlantParams", "PlantState", "state_size", "offsets",
    "derivative", "accelerations", "energy",
    "Disturbances", "DisturbanceModel", "integrate", "stage_times",
    "state_on_reference", "inputs_on_reference", "hover_thrusts",
    "Plant", "PlantDiverged",
]
