"""The run's clock: the one typed home of ``sim.control_rate`` (config/base_sim.yaml).

Every reader of the control period takes it from :class:`SimClock` - the plant
(cable_sim.run_config.PlantRunConfig.period), the controller nodes
(sanm_payload_controller.node_common: a stamp's step and the first step's dt),
the ROS-free loop (sanm_bringup.analysis.numpy_loop) and the transport floor
(bench/floor.py) - so the period is defined once, as ``1.0 / control_rate``.
The rest of the ``sim`` section is the plant node's (PlantRunConfig, which also
refuses a key nobody reads).

What the period means at run time differs, and is left as it is (docs/architecture.md
"The graph"): the ROS-free loop steps its controllers with ``dt`` and ``t = k dt``
exactly; in the node graph the controllers take ``dt`` as the difference of two
consecutive state stamps (the plant's time ``t += n_sub physics_dt``, rounded to
1 ns), which differs from ``dt`` in the last bits (e.g. 1.0025 - 1.0 =
0.0024999999999999467 for 0.0025): the graph reproduces the loop to 1e-10, not
bit for bit (tests/integration). Pure Python: no rclpy.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

from .config import number, positive, require, section


@dataclass(frozen=True)
class SimClock:
    """``control_rate`` [Hz] and the control period ``dt`` = 1 / control_rate [s]."""

    control_rate: float
    dt: float

    @classmethod
    def from_params(cls, params: Mapping) -> "SimClock":
        """From the run's parameters (section ``sim``); ConfigError naming
        ``sim.control_rate`` when it is missing, not a number or not > 0."""
        sim = params["sim"] if isinstance(params.get("sim"), Mapping) else section(params, "sim")
        rate = number(require(sim, "control_rate", "sim"), "sim.control_rate")
        positive(rate, "sim.control_rate")
        return cls(control_rate=rate, dt=1.0 / rate)

    def steps(self, duration: float) -> int:
        """Control steps in ``duration`` [s] (rounded to the nearest)."""
        return int(round(duration / self.dt))

    def step_at(self, t: float) -> int:
        """The control step of time ``t`` [s] (a header stamp's), rounded to the nearest."""
        return int(round(t / self.dt))
