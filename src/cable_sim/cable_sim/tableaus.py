"""The fixed-step Runge-Kutta methods of the plant (``plant.integrator``): their
Butcher tableaus, read by cable_sim.integrators (the stepping) and
cable_sim.dynamics (the stage count of its constants). Pure numpy."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Tableau(NamedTuple):
    """A Butcher tableau: A (S,S) strictly lower triangular, b (S,) weights, c (S,) nodes."""
    A: np.ndarray
    b: np.ndarray
    c: np.ndarray


_BS3 = Tableau(np.array([[0.0, 0.0, 0.0],
                  [1.0 / 2.0, 0.0, 0.0],
                  [0.0, 3.0 / 4.0, 0.0]]),
        np.array([2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0]),
        np.array([0.0, 1.0 / 2.0, 3.0 / 4.0]))
_RK4 = Tableau(np.array([[0.0, 0.0, 0.0, 0.0],
                  [1.0 / 2.0, 0.0, 0.0, 0.0],
                  [0.0, 1.0 / 2.0, 0.0, 0.0],
                  [0.0, 0.0, 1.0, 0.0]]),
        np.array([1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0]),
        np.array([0.0, 1.0 / 2.0, 1.0 / 2.0, 1.0]))
TABLEAUS = {"ode3": _BS3, "rk4": _RK4}
for _tab in TABLEAUS.values():
    for _a in _tab:
        _a.flags.writeable = False
