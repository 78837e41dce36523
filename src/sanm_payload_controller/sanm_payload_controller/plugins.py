"""Bring your own controller: plain-Python plug-ins of the payload wrench stage and of the
cable stage, loaded by name from the parameters (docs/plugins.md walks through one).

Which stage runs what (sanm_common.run_params):

* ``controller.kind: package.module:Class`` (importable from PYTHONPATH or the current
  directory, e.g. ``sanm_payload_controller.examples.pd_wrench:PDWrench``) or ``path/to/file.py:Class``
  (a path relative to the process's current directory, or absolute) replaces the payload
  wrench stage {F_d, M_d} (SANM or the baseline, :class:`~.payload_control.PayloadController`)
  by the class's :meth:`PayloadStage.update`.
* ``controller.cable_kind`` (same forms; "" = the built-in) replaces the tension planner +
  cable controllers (:class:`~.cable_control.CableController`) by :meth:`CableStage.update`.

A plug-in is a class; no numba, no ROS, no base class needed (the :class:`typing.Protocol`
classes below are the contract, to read and to type-check against). The node (every layout:
the plug-in is loaded in whichever process runs the payload, or cable, controller node), the
ROS-free loop (sanm_bringup.analysis.numpy_loop) and the sweeps call the *adapters*
:class:`PluginPayloadController` / :class:`PluginCableController`, which stand where
PayloadController / CableController stand (same ``update``, ``step``, ``packed``,
``packed_index``, ``outputs``, ``cases``, ``warm_up``) and fill every output the rest of the
chain, the messages and the bags need that a plug-in does not give (each choice below).
:func:`payload_controller` / :func:`cable_controller` choose between built-in and plug-in.

**Loading** (:func:`load_class`) is one :class:`~sanm_common.errors.ConfigError` line, never
a traceback: no such module or file, the module raising on import, no such class, not a
class, no ``update`` method, ``__init__`` raising, an ``update`` taking neither form of the
stage's arguments. Then the adapter *probes* the contract:
a throw-away instance (so ``__init__`` must not have effects beyond its instance) gets one
``update`` at the reference's start (t = 0, the payload on its reference at rest, cables
vertical); its raising or returning a wrong key, shape or a non-finite value is a
ConfigError too. **At run time** the same faults are an
:class:`~sanm_common.errors.InputRejected` naming the plug-in: the node logs it and holds its
last valid output (status HOLD, sanm_payload_controller.node_common), the ROS-free loop ends
the run ``rejected`` (as for every rejected input).

**What a plug-in is given**: ``params`` the run's nested parameters without the plant's truth
(the sections ``plant``, ``disturbances``, ``initial`` and the tools' ``recorder``, ``live``
are left out: a ground station does not know them), a deep copy; by convention a plug-in's
own parameters are ``plugins.<name>.*`` (config/base_controller.yaml has the example's). At
each step it gets copies of its inputs (changing them changes nothing).
"""
from __future__ import annotations

import copy
import importlib
import importlib.util
import sys
from pathlib import Path
from typing import Any, Mapping, Protocol, runtime_checkable

import numpy as np

from sanm_common.errors import ConfigError, InputRejected
from sanm_common.run_params import is_plugin, plugin_parts

from . import cable_control as _cc
from . import payload_control as _pc
from ._kernel import KernelController
from .params import as_controller_params, as_params
from .tension_planner import plan_tensions_to, tension_pinv


# ============================================================================ the interfaces
@runtime_checkable
class PayloadStage(Protocol):
    """A plug-in of the payload wrench stage (``controller.kind: package.module:Class``).

    ``Class(params)``: ``params`` a dict, the run's nested parameters without the plant's
    truth (module docstring), e.g. ``params["controller"]["m0_ref"]`` (m0' [kg]),
    ``params["plugins"]["<name>"]`` (its own).

    ``update(t, state, reference) -> dict``, once per control period, or, for a plug-in that
    wants the control period and the cable stage's errors too, ``update(t, dt, state,
    reference, cable_errors) -> dict`` (the adapter calls the form the method's signature
    takes, :func:`update_arity`; another signature is a ConfigError at loading):

    Inputs (numpy float64 arrays, copies)
        t            sim time [s] (the time the state describes; with the link's delay
                     compensation, the time the command will act)
        dt           control period [s] (> 0)
        state        dict: x0 (3,) payload position [m, inertial ENU], v0 (3,) its velocity
                     [m/s, inertial], R0 (3,3) payload attitude (payload body -> inertial),
                     W0 (3,) Omega0 payload angular velocity [rad/s, payload body],
                     q (n,3) cable directions, unit, from the vehicle to the attachment
                     point [-, inertial]
        reference    dict: x (3,) x0d [m], v (3,) x0d' [m/s], a (3,) x0d'' [m/s^2]
                     (inertial); R (3,3) R0d; W (3,) Omega0d [rad/s], W_dot (3,) Omega0d'
                     [rad/s^2] (R0d's body frame)
        cable_errors (e_q (n,3) [-], e_w (n,3) [rad/s]) the cable stage's errors e_qi,
                     e_omegai (Eq. (49)) of the previous period (inertial), None at the
                     first step

    Returns a mapping with
        F_d (3,)     desired force on the payload [N, inertial ENU]     (required)
        M_d (3,)     desired moment on the payload [N m, payload body]  (required)
      optional (default in brackets; other keys are ignored):
        delta_xi (n,3)  [N, inertial] a per-cable force estimate whose part normal to each
                     cable the cable controller subtracts (Eq. (46) -Delta_bar_xi^perp)  [0]
        U_x (3,) [N, inertial], U_R (3,) [N m, body], m0_hat (3,) [kg] > 0, J0_hat (3,)
                     [kg m^2] > 0: the cable controller's acceleration estimate
                     (``controller.accel_estimate: command``: x0'' = U_x / m0_hat - g e3,
                     Omega0' = U_R / J0_hat)  [U_x = F_d, U_R = M_d, m0_hat = m0',
                     J0_hat = J0': the plug-in's wrench through the nominal model]

    Every value finite and of the shape given, else the step is rejected.
    """

    def __init__(self, params: dict) -> None: ...

    def update(self, t: float, state: dict, reference: dict) -> Mapping[str, Any]: ...


@runtime_checkable
class CableStage(Protocol):
    """A plug-in of the cable stage (``controller.cable_kind: package.module:Class``): the
    tension planner and the n cable controllers, wrench -> each vehicle's control force.

    ``Class(params)`` as :class:`PayloadStage`.

    ``update(t, state, F_d, M_d) -> dict``, once per control period, or ``update(t, dt,
    state, F_d, M_d, payload) -> dict`` (as :class:`PayloadStage`, the form its signature takes):

    Inputs (numpy float64 arrays, copies)
        t, dt        sim time [s], control period [s] (> 0)
        state        dict: v0 (3,) [m/s, inertial], R0 (3,3) body -> inertial, W0 (3,)
                     [rad/s, payload body], q (n,3) unit cable directions [-, inertial],
                     w (n,3) cable angular velocities omega_i [rad/s, inertial]
        F_d (3,)     desired payload force [N, inertial];  M_d (3,) [N m, payload body]
        payload      dict: the payload stage's F_d, M_d, delta_xi (n,3) [N, inertial],
                     U_x (3,) [N], U_R (3,) [N m], m0_hat (3,) [kg], J0_hat (3,) [kg m^2]
                     (what /payload/wrench_command carries)

    Returns a mapping with
        u (n,3)      each vehicle's control force u_i [N, inertial ENU]  (required)
      optional (other keys are ignored):
        mu_d (n,3)   desired cable tension vectors [N, inertial]  [the built-in tension
                     planner's min-norm plan of (F_d, M_d), Sec. 3.5]
        q_d (n,3)    desired cable directions, unit [-]  [-mu_d / ||mu_d||; q_i below
                     controller.mu_min]
        w_d, w_d_dot (n,3)  desired cable rates [rad/s], their derivatives [rad/s^2]  [0]

    The adapter derives the rest (CableSetpoints, the payload stage's cable errors):
    mu = (q q^T) mu_d, u_par = (q q^T) u, u_perp = u - u_par, e_q = q_d x q,
    e_w = w_perp + [q]x^2 w_d (Eq. (49)); a, x0_ddot_hat, W0_dot_hat are 0.
    """

    def __init__(self, params: dict) -> None: ...

    def update(self, t: float, state: dict, F_d: np.ndarray, M_d: np.ndarray) -> Mapping[str, Any]: ...


# ============================================================================ loading
#: the sections a plug-in is not given: the plant's truth and the tools' own
HIDDEN_SECTIONS = ("plant", "disturbances", "initial", "recorder", "live")


def plugin_params(params: Mapping) -> dict:
    """What a plug-in's ``__init__`` gets: a deep copy of ``params`` without
    :data:`HIDDEN_SECTIONS`."""
    return copy.deepcopy({k: v for k, v in params.items() if k not in HIDDEN_SECTIONS})


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _import_file(path: str, where: str, spec: str):
    p = Path(path).expanduser()
    p = p if p.is_absolute() else Path.cwd() / p
    if not p.is_file():
        raise ConfigError(f"{where} = {spec!r}: no such file {p}")
    name = "sanm_plugin_" + "".join(ch if ch.isalnum() else "_" for ch in str(p.resolve()))
    if name in sys.modules:
        return sys.modules[name]
    mspec = importlib.util.spec_from_file_location(name, p)
    if mspec is None or mspec.loader is None:
        raise ConfigError(f"{where} = {spec!r}: {p} cannot be imported as Python")
    module = importlib.util.module_from_spec(mspec)
    sys.modules[name] = module
    try:
        mspec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[name]
        raise ConfigError(f"{where} = {spec!r}: importing {p} raised {_one_line(exc)}") from None
    return module


def _import_module(mod: str, where: str, spec: str):
    # importable from PYTHONPATH or the current directory, alike in every process: `python -m`
    # puts the current directory on sys.path, a node started by `ros2 run` does not
    import os
    cwd = os.getcwd()
    if cwd not in sys.path and "" not in sys.path:
        sys.path.append(cwd)
    try:
        return importlib.import_module(mod)
    except ModuleNotFoundError as exc:
        if exc.name and (mod == exc.name or mod.startswith(exc.name + ".")):
            raise ConfigError(f"{where} = {spec!r}: no module named {exc.name!r} (is it on PYTHONPATH? "
                              "or give path/to/file.py:Class)") from None
        raise ConfigError(f"{where} = {spec!r}: importing {mod} raised {_one_line(exc)}") from None
    except Exception as exc:
        raise ConfigError(f"{where} = {spec!r}: importing {mod} raised {_one_line(exc)}") from None


def load_class(spec: str, where: str = "controller.kind") -> type:
    """The plug-in class ``spec`` names (``package.module:Class`` or ``path/to/file.py:Class``);
    ConfigError, one line naming ``where`` and the fault, for anything that cannot be one."""
    parts = plugin_parts(spec)
    if parts is None:
        raise ConfigError(f"{where} = {spec!r} is no plug-in name: give package.module:Class or "
                          "path/to/file.py:Class")
    src, cls_name = parts
    module = (_import_file(src, where, spec) if src.endswith(".py") else _import_module(src, where, spec))
    obj: Any = module
    for attr in cls_name.split("."):
        try:
            obj = getattr(obj, attr)
        except AttributeError:
            raise ConfigError(f"{where} = {spec!r}: {src} has no {cls_name!r}") from None
    if not isinstance(obj, type):
        raise ConfigError(f"{where} = {spec!r}: {cls_name} is a {type(obj).__name__}, not a class")
    if not callable(getattr(obj, "update", None)):
        raise ConfigError(f"{where} = {spec!r}: class {cls_name} has no update() method "
                          "(sanm_payload_controller.plugins, docs/plugins.md)")
    return obj


def source_digest(spec: str, where: str = "controller.kind") -> str:
    """A hash (16 hex digits) of the source of the plug-in ``spec`` names: the file (or the
    module's file) the name points to and the file that defines the class, when another:
    what the sweeps keep beside their results, so results made with another version of a
    plug-in are not taken for this one's. ConfigError as :func:`load_class`."""
    import hashlib
    import inspect
    cls = load_class(spec, where)
    src, _cls_name = plugin_parts(spec)
    named = (Path(src).expanduser() if src.endswith(".py") else Path(getattr(sys.modules.get(src), "__file__", "")))
    h = hashlib.sha256()
    try:
        files = dict.fromkeys(str(Path(f).resolve()) for f in (named, inspect.getsourcefile(cls) or named))
        for f in files:
            h.update(Path(f).read_bytes())
    except (OSError, TypeError) as exc:
        raise ConfigError(f"{where} = {spec!r}: cannot read the source of {cls.__name__} ({_one_line(exc)})") from None
    return h.hexdigest()[:16]


def update_arity(plugin: Any, forms: Mapping[int, str], spec: str, where: str) -> int:
    """The number of positional arguments ``plugin.update`` takes, the largest key of ``forms``
    it can be called with; ConfigError in one line naming the forms when it takes none."""
    import inspect
    try:
        sig = inspect.signature(plugin.update)
    except (TypeError, ValueError):
        return max(forms)                      # (a builtin or C callable: the full form, as documented)
    for k in sorted(forms, reverse=True):
        try:
            sig.bind(*range(k))
            return k
        except TypeError:
            continue
    want = " or ".join(f"update(self, {forms[k]})" for k in sorted(forms))
    raise ConfigError(f"{where} = {spec!r}: {type(plugin).__name__}.update{sig} cannot be called as {want}")


def instantiate(cls: type, spec: str, params: Mapping, where: str):
    """``cls(plugin_params(params))``; ConfigError in one line when it raises."""
    try:
        return cls(plugin_params(params))
    except Exception as exc:
        raise ConfigError(f"{where} = {spec!r}: {cls.__name__}(params) raised {_one_line(exc)}") from None


# ============================================================================ results
def _result(res: Any, kind: str) -> Mapping:
    if not isinstance(res, Mapping):
        raise InputRejected(f"controller plug-in {kind}: update returned a {type(res).__name__}, not a dict")
    return res


def _value(res: Mapping, key: str, shape: tuple, kind: str, positive: bool = False) -> np.ndarray | None:
    """res[key] as a float64 array of ``shape`` (None when absent); InputRejected naming the
    plug-in and the key for a value that is not numbers, of another shape or not finite."""
    if key not in res:
        return None
    try:
        a = np.asarray(res[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise InputRejected(f"controller plug-in {kind}: update returned {key} that is not numbers") from None
    if a.shape != shape:
        raise InputRejected(f"controller plug-in {kind}: update returned {key} of shape {a.shape}, expected {shape}")
    if not np.isfinite(a).all():
        raise InputRejected(f"controller plug-in {kind}: update returned {key} that is not finite (NaN/inf)")
    if positive and not (a > 0.0).all():
        raise InputRejected(f"controller plug-in {kind}: update returned {key} that is not > 0")
    return a


def _required(res: Mapping, key: str, shape: tuple, kind: str) -> np.ndarray:
    a = _value(res, key, shape, kind)
    if a is None:
        raise InputRejected(f"controller plug-in {kind}: update returned no {key!r} (keys: {sorted(map(str, res))})")
    return a


def _call(kind: str, fn, *args) -> Mapping:
    try:
        res = fn(*args)
    except Exception as exc:
        raise InputRejected(f"controller plug-in {kind}: update raised {_one_line(exc)}") from None
    return _result(res, kind)


class _Plugin(KernelController):
    """What both adapters share: the class, a probed instance, the outputs records."""

    constants = None       # (a plug-in's memory is its own: the kernel contract's records are unused)
    memory = None
    kind: str
    where: str

    #: the forms of ``update`` the stage accepts: {number of positional arguments: their names}
    FORMS: dict[int, str]

    def _load(self, params: Mapping, probe) -> None:
        """Load ``self.kind``, check its ``update``'s arguments against :attr:`FORMS`, probe it
        (``probe()``: one step of the adapter on a fresh instance; an InputRejected there is a
        ConfigError), then keep a fresh instance."""
        if not isinstance(params, Mapping):
            raise ConfigError(f"{self.where} = {self.kind!r}: a plug-in needs the nested parameters (a dict)")
        self._params = params
        self.cls = load_class(self.kind, self.where)
        self.reset()
        #: the number of positional arguments the plug-in's update takes (a key of FORMS)
        self.arity = update_arity(self.plugin, self.FORMS, self.kind, self.where)
        try:
            probe()
        except InputRejected as exc:
            raise ConfigError(f"{self.where} = {self.kind!r}: the first update at the reference's start (a "
                              f"probe on a throw-away instance) failed: {exc}") from None
        self.reset()
        self.__dict__.pop("_fresh", None)       # (the probe's outputs are no last valid output)

    def warm_up(self) -> None:
        """Nothing left to do: loading probed the plug-in (and compiled the adapter's kernels)."""

    def reset(self) -> None:
        """A fresh instance of the plug-in (its state is its own), given fresh parameters."""
        self.plugin = instantiate(self.cls, self.kind, self._params, self.where)
        self.steps = 0


def _start(params: Mapping, n: int) -> tuple[float, dict, dict]:
    """(dt [s], state, reference) of the probe: t = 0, the payload on its reference at rest,
    the cables vertical (q_i = -e3), cable rates zero."""
    from sanm_common.reference import Reference
    from sanm_common.sim import SimClock
    try:
        dt = SimClock.from_params(params).dt
    except (ConfigError, KeyError, TypeError):
        dt = 0.0025
    ref = Reference.from_dict(params["reference"]).evaluate(0.0)
    state = {"x0": np.array(ref["x"], float), "v0": np.zeros(3), "R0": np.array(ref["R"], float),
             "W0": np.zeros(3), "q": np.tile([0.0, 0.0, -1.0], (n, 1)), "w": np.zeros((n, 3))}
    return dt, state, ref


# ============================================================================ payload adapter
class PluginPayloadController(_Plugin):
    """A :class:`PayloadStage` plug-in where :class:`~.payload_control.PayloadController`
    stands: ``update(t, dt, state, ref, cable_errors) -> dict`` with the same outputs
    (outputs_dtype(n, l), ``l`` the SANM section's neurons, so the messages keep their
    layout) and ``step`` / ``packed`` / ``packed_index`` / ``outputs`` / ``cases``.

    Per period: the inputs are checked as the built-in's are (InputRejected naming the input);
    e_x [m], e_v [m/s] (inertial), e_R [-], e_W [rad/s] (body) come from the existing error
    code (Eqs. (16)-(19), payload_control.plugin_prelude); the plug-in's F_d, M_d and its
    optional outputs (:class:`PayloadStage`) are written, with their defaults: U_x = F_d,
    U_R = M_d, m0_hat = m0', J0_hat = J0' (the nominal model), delta_xi = 0; every SANM
    output is 0 (delta_x0, delta_R0, phi_x, phi_R, W_x, W_R and their norms, h_x, h_R,
    y_x, s_R) and the switching cases 0 (as for the baseline). ``params.sanm.enabled`` is
    false; ``estimates`` reports the nominal model.
    """

    where = "controller.kind"
    FORMS = {3: "t, state, reference", 5: "t, dt, state, reference, cable_errors"}

    def __init__(self, params: Mapping, kind: str | None = None) -> None:
        p = as_params(params)
        self.params = p
        self.kind = kind or p.kind
        c = p.controller
        self.n, self.l = c.n, p.sanm.l
        self._out_dtype = _pc.outputs_dtype(self.n, self.l)
        self._zeros_n3 = np.zeros((self.n, 3))
        self._m0, self._J0 = float(c.m0_ref), np.array(c.J0_ref, dtype=float)

        def probe():
            dt, state, ref = _start(params, self.n)
            self.step(0.0, dt, state, ref, None)
        self._load(params, probe)

    @property
    def estimates(self) -> dict:
        """The nominal model (a plug-in's estimates are its own): m0_bar = m0', J0_bar = J0',
        Delta_bar = 0 (the keys of PayloadController.estimates but the RBF weights)."""
        return {"m0_bar": np.full(3, self._m0), "J0_bar": self._J0.copy(), "delta_x0": np.zeros(3),
                "delta_R0": np.zeros(3), "delta_xi": np.zeros((self.n, 3))}

    #: one control period: :meth:`step`, then the output dict (PayloadController's, the same code)
    update = _pc.PayloadController.update
    #: (6,) int64: the switching cases of the last update (zeros: a plug-in has none)
    cases = _pc.PayloadController.cases

    def step(self, t: float, dt: float, state: Any, ref: Any, cable_errors: tuple | None = None) -> None:
        """:meth:`update` without building the output dict (as PayloadController.step)."""
        dt, i = _pc.payload_inputs(self.n, t, dt, state, ref, cable_errors, self._zeros_n3)
        self._run(self._kernel, (float(t), dt, i), _pc.INPUT_NAMES)

    def _kernel(self, t, dt, i, _constants, _memory, outputs) -> int:
        st = _pc.plugin_prelude(i, self._m0, self._J0, outputs)
        if st:
            return st
        state = {"x0": i.x0.copy(), "v0": i.v0.copy(), "R0": i.R0.copy(), "W0": i.W0.copy(), "q": i.q.copy()}
        ref = {"x": i.xd.copy(), "v": i.vd.copy(), "a": i.ad.copy(), "R": i.Rd.copy(), "W": i.Wd.copy(),
               "W_dot": i.Wd_dot.copy()}
        errors = (i.e_q_prev.copy(), i.e_w_prev.copy()) if i.has_cable else None
        args = (t, dt, state, ref, errors) if self.arity == 5 else (t, state, ref)
        res = _call(self.kind, self.plugin.update, *args)
        k, n = self.kind, self.n
        F = _required(res, "F_d", (3,), k)
        M = _required(res, "M_d", (3,), k)
        opt = {key: _value(res, key, shape, k, positive=key in ("m0_hat", "J0_hat"))
               for key, shape in (("U_x", (3,)), ("U_R", (3,)), ("m0_hat", (3,)), ("J0_hat", (3,)),
                                  ("delta_xi", (n, 3)))}
        o = outputs[0]
        o["F_d"], o["M_d"] = F, M
        o["U_x"] = F if opt["U_x"] is None else opt["U_x"]
        o["U_R"] = M if opt["U_R"] is None else opt["U_R"]
        for key in ("m0_hat", "J0_hat", "delta_xi"):       # (the prelude wrote the defaults)
            if opt[key] is not None:
                o[key] = opt[key]
        return 0


# ============================================================================ cable adapter
class PluginCableController(_Plugin):
    """A :class:`CableStage` plug-in where :class:`~.cable_control.CableController` stands:
    ``update(t, dt, state, F_d, M_d, delta_xi=None, payload=None) -> dict`` with the same
    outputs (cable_control.outputs_dtype(n)) and ``step`` / ``packed`` / ``packed_index`` /
    ``outputs``. The inputs are checked as the built-in's are; ``payload`` is required
    (the payload stage's output dict, or the /payload/wrench_command fields). The outputs the
    plug-in does not give are derived as :class:`CableStage` says; q_d_hold is 1 where
    q_d was held at q_i (||mu_d|| < controller.mu_min), floored 0.
    """

    where = "controller.cable_kind"
    FORMS = {4: "t, state, F_d, M_d", 6: "t, dt, state, F_d, M_d, payload"}
    PACKED = _cc.PACKED

    def __init__(self, params: Mapping, kind: str | None = None) -> None:
        c = as_controller_params(params)
        self.params = c
        self.kind = kind or c.cable_kind
        self.n = n = c.n
        self.pinv = tension_pinv(c.rho)
        self._mu_min = float(c.mu_min)
        self._out_dtype = _cc.outputs_dtype(n)
        self._zeros = np.zeros((n, 3))
        self._ones3 = np.ones(3)

        def probe():
            dt, state, _ref = _start(params, n)
            F = np.array([0.0, 0.0, c.m0_ref * c.g])
            payload = {"F_d": F, "M_d": np.zeros(3), "delta_xi": np.zeros((n, 3)), "U_x": F, "U_R": np.zeros(3),
                       "m0_hat": np.full(3, c.m0_ref), "J0_hat": np.array(c.J0_ref, dtype=float)}
            self.step(0.0, dt, state, F, np.zeros(3), None, payload)
        self._load(params, probe)

    #: one control period: :meth:`step`, then the output dict (CableController's, the same code)
    update = _cc.CableController.update
    #: ||mu_id|| (n,) [N] and q_id held (n,) bool of the last update (CableController's)
    mu_norm = _cc.CableController.mu_norm
    hold = _cc.CableController.hold

    def step(self, t: float, dt: float, state: Any, F_d, M_d, delta_xi=None, payload: Any = None) -> None:
        """:meth:`update` without building the output dict (as CableController.step)."""
        dt, i = _cc.cable_inputs(self.n, t, dt, state, (F_d, M_d, delta_xi), payload, True, self._zeros,
                                 self._ones3)
        self._run(self._kernel, (float(t), dt, i), _cc.INPUT_NAMES)

    def _kernel(self, t, dt, i, _constants, _memory, outputs) -> int:
        st = _cc.check_cable_inputs(i, True)
        if st:
            return st
        n, k = self.n, self.kind
        state = {"v0": i.v0.copy(), "R0": i.R0.copy(), "W0": i.W0.copy(), "q": i.q.copy(), "w": i.w.copy()}
        payload = {"F_d": i.F_d.copy(), "M_d": i.M_d.copy(), "delta_xi": i.d_xi.copy(), "U_x": i.U_x.copy(),
                   "U_R": i.U_R.copy(), "m0_hat": i.m_hat.copy(), "J0_hat": i.J_hat.copy()}
        F, M = i.F_d.copy(), i.M_d.copy()
        res = _call(k, self.plugin.update, *((t, dt, state, F, M, payload) if self.arity == 6 else (t, state, F, M)))
        u = _required(res, "u", (n, 3), k)
        mu_d, q_d, w_d, w_d_dot = (_value(res, key, (n, 3), k) for key in ("mu_d", "q_d", "w_d", "w_d_dot"))
        o = outputs[0]
        q = i.q
        if mu_d is None:
            mu_d = np.empty((n, 3))
            plan_tensions_to(self.pinv, i.R0, i.F_d, i.M_d, mu_d)
        nm = np.linalg.norm(mu_d, axis=1)
        hold = nm < self._mu_min
        if q_d is None:
            q_d = np.where(hold[:, None], q, -mu_d / np.where(hold, 1.0, nm)[:, None])
        else:
            hold = np.zeros(n, dtype=bool)
            if not np.allclose(np.linalg.norm(q_d, axis=1), 1.0, atol=1e-5):
                raise InputRejected(f"controller plug-in {k}: update returned q_d that is not unit")
        w_d = self._zeros if w_d is None else w_d
        w_perp = i.w - np.einsum("ij,ij->i", i.w, q)[:, None] * q
        e_q, e_w = np.empty((n, 3)), np.empty((n, 3))
        _cc.cable_errors_to(q, q_d, w_perp, w_d, e_q, e_w)
        u_par = np.einsum("ij,ij->i", u, q)[:, None] * q
        o["mu_d"], o["mu"], o["q_d"], o["w_d"] = mu_d, np.einsum("ij,ij->i", mu_d, q)[:, None] * q, q_d, w_d
        o["w_d_dot"] = self._zeros if w_d_dot is None else w_d_dot
        o["u_par"], o["u_perp"], o["u"], o["e_q"], o["e_w"] = u_par, u - u_par, u, e_q, e_w
        o["a"], o["x0_ddot_hat"], o["W0_dot_hat"] = 0.0, 0.0, 0.0
        o["mu_d_norm"], o["q_d_hold"], o["floored"] = nm, hold, 0.0
        return 0


# ============================================================================ the choice
def payload_controller(params: Mapping):
    """The payload wrench stage ``params`` choose: a :class:`PluginPayloadController` for a
    plug-in ``controller.kind``, else the built-in :class:`~.payload_control.PayloadController`
    (SANM or the baseline). ConfigError (one line) for a plug-in that cannot be loaded."""
    p = as_params(params)
    if is_plugin(p.kind):
        return PluginPayloadController(params, p.kind)
    return _pc.PayloadController(p)


def cable_controller(params: Mapping):
    """The cable stage ``params`` choose: a :class:`PluginCableController` for a
    ``controller.cable_kind``, else the built-in :class:`~.cable_control.CableController`."""
    c = as_controller_params(params)
    if c.cable_kind:
        return PluginCableController(params, c.cable_kind)
    return _cc.CableController(c)


__all__ = ["PayloadStage", "CableStage", "PluginPayloadController", "PluginCableController", "load_class",
           "update_arity", "source_digest", "plugin_params", "payload_controller", "cable_controller", "HIDDEN_SECTIONS"]
