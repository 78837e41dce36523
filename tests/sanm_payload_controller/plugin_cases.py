"""Controller plug-ins for the tests (loaded by file: ``<this file>:Class``; the tests of
sanm_payload_controller.plugins, the ROS-free loop, the node graph and the sweeps).
Each reads its knobs from ``params["plugins"]["case"]`` (tests set them)."""
from __future__ import annotations

import numpy as np

from sanm_payload_controller.examples.pd_wrench import PDWrench

PATH = __file__


def kind(cls: str) -> str:
    """The controller.kind of one of these classes."""
    return f"{PATH}:{cls}"


def _own(params) -> dict:
    return (params.get("plugins") or {}).get("case") or {}


class Fixed:
    """A fixed wrench: plugins.case.F (3,) [N, inertial], M (3,) [N m, body]."""

    def __init__(self, params):
        own = _own(params)
        self.F = np.asarray(own.get("F", [0.0, 0.0, 9.81]), dtype=float)
        self.M = np.asarray(own.get("M", [0.0, 0.0, 0.0]), dtype=float)

    def update(self, t, dt, state, reference, cable_errors):
        return {"F_d": self.F, "M_d": self.M}


class Hover(Fixed):
    """m0' g e3 and no moment, with every optional output given (plugins.case.extra)."""

    def __init__(self, params):
        super().__init__(params)
        c = params["controller"]
        self.F = np.array([0.0, 0.0, c["m0_ref"] * c["g"]])
        self.extra = {k: np.asarray(v, dtype=float) for k, v in _own(params).get("extra", {}).items()}

    def update(self, t, dt, state, reference, cable_errors):
        return {"F_d": self.F, "M_d": self.M, **self.extra}


class FailsLater(PDWrench):
    """The example PD until plugins.case.t_fail [s], then plugins.case.how: raise | nan | shape."""

    def __init__(self, params):
        super().__init__(params)
        self.own = _own(params)

    def update(self, t, dt, state, reference, cable_errors):
        own = self.own
        if t >= own["t_fail"] - 1e-9:
            if own["how"] == "raise":
                raise ZeroDivisionError("the plug-in's own bug\non two lines")
            if own["how"] == "nan":
                return {"F_d": np.array([0.0, np.nan, 9.81]), "M_d": np.zeros(3)}
            return {"F_d": np.zeros(2), "M_d": np.zeros(3)}
        return super().update(t, state, reference)


class Raises:
    def __init__(self, params):
        pass

    def update(self, t, dt, state, reference, cable_errors):
        raise RuntimeError("always")


class RaisesInInit:
    def __init__(self, params):
        raise KeyError("plugins.case.gain")

    def update(self, t, dt, state, reference, cable_errors):
        return {}


class TwoArgs(Raises):
    """update takes neither form of the payload stage's arguments."""

    def update(self, t, state):
        return {"F_d": np.zeros(3), "M_d": np.zeros(3)}


class ShortForm(Fixed):
    """update(t, state, reference) (the form without dt and the cable errors): keeps t."""

    def __init__(self, params):
        super().__init__(params)
        self.calls = []

    def update(self, t, state, reference):
        self.calls.append(t)
        return {"F_d": self.F, "M_d": self.M}


class NoUpdate:
    def __init__(self, params):
        pass


class ReturnsList(Raises):
    def update(self, t, dt, state, reference, cable_errors):
        return [0.0, 0.0, 9.81]


class NoMoment(Raises):
    def update(self, t, dt, state, reference, cable_errors):
        return {"F_d": np.zeros(3)}


class WrongShape(Raises):
    def update(self, t, dt, state, reference, cable_errors):
        return {"F_d": np.zeros(3), "M_d": np.zeros(4)}


class ReturnsNaN(Raises):
    def update(self, t, state, reference):
        return {"F_d": np.array([0.0, 0.0, np.nan]), "M_d": np.zeros(3)}


class NegativeMass(Raises):
    def update(self, t, dt, state, reference, cable_errors):
        return {"F_d": np.zeros(3), "M_d": np.zeros(3), "m0_hat": -np.ones(3)}


class Mutates(Fixed):
    """Writes into every input it is given (the loop's plant must not notice)."""

    def update(self, t, dt, state, reference, cable_errors):
        for d in (state, reference):
            for v in d.values():
                v[...] = 1e6
        return super().update(t, dt, state, reference, cable_errors)


class Records(Fixed):
    """Keeps what it was given: the params' sections, each step's inputs."""

    def __init__(self, params):
        super().__init__(params)
        self.sections = sorted(params)
        self.calls = []

    def update(self, t, dt, state, reference, cable_errors):
        self.calls.append((t, dt, {k: v.copy() for k, v in state.items()}, cable_errors))
        return super().update(t, dt, state, reference, cable_errors)


not_a_class = 3


# ---- the cable stage
class CableDelegate:
    """The cable stage as a plug-in that calls the built-in CableController and returns its
    u, mu_d, q_d, w_d, w_d_dot: the adapter's derived outputs must then be the built-in's."""

    def __init__(self, params):
        from sanm_payload_controller.cable_control import CableController
        self.cc = CableController(params)

    def update(self, t, dt, state, F_d, M_d, payload):
        o = self.cc.update(t, dt, state, F_d, M_d, payload["delta_xi"], payload=payload)
        return {k: o[k] for k in ("u", "mu_d", "q_d", "w_d", "w_d_dot")}


class CableUOnly(CableDelegate):
    """Only u (the built-in's): the adapter plans mu_d and q_d itself."""

    def update(self, t, dt, state, F_d, M_d, payload):
        return {"u": super().update(t, dt, state, F_d, M_d, payload)["u"]}


class CableNaN(CableDelegate):
    def update(self, t, dt, state, F_d, M_d, payload):
        u = super().update(t, dt, state, F_d, M_d, payload)["u"].copy()
        u[0, 0] = np.nan
        return {"u": u}


class CableShortForm(CableDelegate):
    """update(t, state, F_d, M_d): the built-in's u for the nominal payload (no payload dict)."""

    def __init__(self, params):
        super().__init__(params)
        c = params["controller"]
        self.dt = 1.0 / float(params["sim"]["control_rate"])      # [s]
        self.nominal = {"U_x": None, "U_R": None, "m0_hat": np.full(3, c["m0_ref"]),
                        "J0_hat": np.asarray(c["J0_ref"], dtype=float)}

    def update(self, t, state, F_d, M_d):
        payload = {**self.nominal, "U_x": F_d, "U_R": M_d}
        return {"u": self.cc.update(t, self.dt, state, F_d, M_d, None, payload=payload)["u"]}
