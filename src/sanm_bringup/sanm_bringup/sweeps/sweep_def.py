"""Sweep definitions (config/sweeps/<name>.yaml): what a robustness map varies.

A definition names a base scenario, the controllers to compare, the run
length, a divergence bound, the metrics to keep and the axes. An axis is a
parameter by its dotted name in the scenario's parameter tree (e.g.
``plant.m0``, ``disturbances.payload_force.scale``) with one of

* ``grid: [v0, v1, ...]``       the values (grid sweeps: every combination);
* ``uniform: [low, high]``      random draws (``draws`` points, seeded by ``seed``);
* ``normal: [mean, std]``       random draws;

and optionally ``scale: true``: the value multiplies the base scenario's value
(a vector parameter such as ``plant.J0`` is scaled as a whole). Two names are
not parameters but the team's geometry (sanm_bringup.common.team_scenarios):
``team.radius`` [m] (attachment points on a regular n-gon of that radius, plant
and controller alike) and ``team.cable_length`` [m].

``fixed`` (a mapping of dotted name -> value) changes the base scenario at
every point (e.g. a disturbance the base lacks, whose ``scale`` an axis varies).
``controllers`` may name controller plug-ins (docs/plugins.md); an axis or a ``fixed``
name ``plugins.<name>.<key>`` is a plug-in's own parameter, which the base need not have.

Everything here is ROS- and Dask-free: :func:`load`, :func:`points` and
:func:`overrides` are what the runner (:mod:`sanm_bringup.sweeps.sweep`) and the
tests use.
"""
from __future__ import annotations

import copy
import hashlib
import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping

import numpy as np
import yaml

from sanm_common.config import _deep_merge, at, nest
from sanm_common.errors import ConfigError

ROOT = Path(__file__).resolve().parents[4]
SWEEPS = ROOT / "config" / "sweeps"
#: every metric a run reports (sanm_bringup.sweeps.sweep.run_one); a definition keeps a subset
METRICS = ("rms_pos_err_m", "max_pos_err_m", "rms_att_err", "max_att_err", "rms_cable_dir_err",
           "min_tension_n", "final_m0_hat", "final_j0_hat", "sim_s")
CONTROLLERS = ("baseline", "sanm")
GEOMETRY = ("team.radius", "team.cable_length")
_KINDS = ("grid", "uniform", "normal")


@dataclass(frozen=True)
class Axis:
    name: str            # dotted parameter name (or a GEOMETRY name)
    kind: str            # grid | uniform | normal
    args: tuple          # the grid's values, or the distribution's two parameters
    scale: bool = False  # the value multiplies the base scenario's value


@dataclass(frozen=True)
class Sweep:
    """A sweep definition (config/sweeps/<name>.yaml) as :func:`parse` reads it."""

    name: str
    description: str
    base: str
    controllers: tuple[str, ...]
    duration: float      # [s] simulated per run
    stop_err: float      # [m] position error that marks a run diverged
    axes: tuple[Axis, ...]
    draws: int           # random sweeps: the number of points
    seed: int
    metrics: tuple[str, ...]
    text: str            # the definition's YAML, as read (its hash identifies the sweep)
    fixed: tuple = ()    # (dotted name, value): changes to the base scenario at every point

    @property
    def random(self) -> bool:
        return any(a.kind != "grid" for a in self.axes)

    @property
    def digest(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()[:16]


def path_of(name_or_path: str) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    return SWEEPS / f"{name_or_path}.yaml"


def load(name_or_path: str) -> Sweep:
    """The definition of ``config/sweeps/<name>.yaml`` or of a path; ConfigError
    naming the key for anything wrong."""
    path = path_of(name_or_path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"sweep definition {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"sweep definition {path}: not a text file (YAML expected)") from None
    try:
        d = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"sweep definition {path}: not YAML ({str(exc).splitlines()[0]})") from None
    return parse(d, text, where=str(path))


def parse(d: Any, text: str = "", where: str = "sweep") -> Sweep:
    if not isinstance(d, Mapping):
        raise ConfigError(f"{where}: a sweep definition is a mapping")
    known = {"name", "description", "base", "controllers", "duration", "stop_err", "axes", "draws", "seed",
             "metrics", "fixed"}
    extra = sorted(set(d) - known)
    if extra:
        raise ConfigError(f"{where}: unknown key '{extra[0]}' (keys: {', '.join(sorted(known))})")
    for key in ("name", "base", "axes"):
        if key not in d:
            raise ConfigError(f"{where}: missing '{key}'")
    controllers = tuple(str(c) for c in d.get("controllers", CONTROLLERS))
    if not controllers or len(set(controllers)) != len(controllers):
        raise ConfigError(f"{where}.controllers: {list(controllers)!r} (expected distinct names: baseline, sanm, "
                          "sanm:<overlay>[+<overlay>...] or a plug-in package.module:Class)")
    from ..common.scenarios import controller_config
    for c in controllers:
        try:
            controller_config(c)
        except ConfigError as exc:
            raise ConfigError(f"{where}.controllers: {exc}") from None
    duration = _positive(d.get("duration", 30.0), f"{where}.duration")
    stop_err = _positive(d.get("stop_err", 3.0), f"{where}.stop_err")
    if not isinstance(d["axes"], Mapping) or not d["axes"]:
        raise ConfigError(f"{where}.axes: a mapping of parameter name -> values")
    axes = tuple(_axis(name, spec, f"{where}.axes.{name}") for name, spec in d["axes"].items())
    random = any(a.kind != "grid" for a in axes)
    if random and any(a.kind == "grid" for a in axes):
        raise ConfigError(f"{where}.axes: give every axis a grid, or every axis a distribution")
    draws = d.get("draws", 0)
    if random and (isinstance(draws, bool) or not isinstance(draws, int) or draws < 1):
        raise ConfigError(f"{where}.draws: a positive integer (random axes), got {draws!r}")
    seed = d.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"{where}.seed: a non-negative integer, got {seed!r}")
    fixed = d.get("fixed", {}) or {}
    if not isinstance(fixed, Mapping) or not all(isinstance(k, str) for k in fixed):
        raise ConfigError(f"{where}.fixed: a mapping of dotted parameter name -> value")
    metrics = tuple(d.get("metrics", METRICS))
    unknown = [m for m in metrics if m not in METRICS]
    if unknown:
        raise ConfigError(f"{where}.metrics: unknown '{unknown[0]}' (metrics: {', '.join(METRICS)})")
    return Sweep(str(d["name"]), str(d.get("description", "")), str(d["base"]), controllers, duration,
                 stop_err, axes, int(draws) if random else 0, seed, metrics, text,
                 tuple((k, copy.deepcopy(v)) for k, v in fixed.items()))


def _positive(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
        raise ConfigError(f"{where}: a positive number, got {v!r}")
    return float(v)


def _axis(name: str, spec: Any, where: str) -> Axis:
    if not isinstance(spec, Mapping):
        raise ConfigError(f"{where}: a mapping with one of {', '.join(_KINDS)}")
    kinds = [k for k in _KINDS if k in spec]
    extra = sorted(set(spec) - set(_KINDS) - {"scale"})
    if len(kinds) != 1 or extra:
        raise ConfigError(f"{where}: exactly one of {', '.join(_KINDS)} (and optionally scale), got {sorted(spec)}")
    kind = kinds[0]
    args = spec[kind]
    if not isinstance(args, (list, tuple)) or not args or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in args):
        raise ConfigError(f"{where}.{kind}: a list of finite numbers, got {args!r}")
    if kind != "grid" and len(args) != 2:
        raise ConfigError(f"{where}.{kind}: two numbers ({'low, high' if kind == 'uniform' else 'mean, std'})")
    if kind == "uniform" and not args[0] < args[1]:
        raise ConfigError(f"{where}.uniform: low < high, got {list(args)}")
    if kind == "normal" and not args[1] > 0:
        raise ConfigError(f"{where}.normal: std > 0, got {args[1]}")
    scale = spec.get("scale", False)
    if not isinstance(scale, bool):
        raise ConfigError(f"{where}.scale: true or false, got {scale!r}")
    if name in GEOMETRY and scale:
        raise ConfigError(f"{where}: {name} is set, not scaled")
    return Axis(name, kind, tuple(float(v) for v in args), scale)


def count(sw: Sweep) -> int:
    """How many points the sweep has (without making them: a 2000 x 2000 grid is 4 M)."""
    if sw.random:
        return sw.draws
    return int(np.prod([len(a.args) for a in sw.axes], dtype=object))


def iter_points(sw: Sweep) -> Iterator[dict[str, float]]:
    """The sweep's points in a fixed order, one at a time: {axis name: value}."""
    names = [a.name for a in sw.axes]
    if not sw.random:
        for combo in itertools.product(*(a.args for a in sw.axes)):
            yield dict(zip(names, combo))
        return
    rng = np.random.default_rng(sw.seed)
    cols = []
    for a in sw.axes:        # one axis after the other: adding an axis leaves the others' draws
        cols.append(rng.uniform(*a.args, size=sw.draws) if a.kind == "uniform"
                    else rng.normal(*a.args, size=sw.draws))
    for i in range(sw.draws):
        yield {n: float(c[i]) for n, c in zip(names, cols)}


def points(sw: Sweep) -> list[dict[str, float]]:
    """Every point of the sweep (:func:`iter_points` as a list)."""
    return list(iter_points(sw))


def overrides(sw: Sweep, point: Mapping[str, float], base_params: Mapping) -> dict:
    """The nested parameter overrides of one point for the base scenario's parameters
    ``base_params`` (scaled axes multiply the base value; the geometry names set the
    attachment circle and cable lengths of plant and controller)."""
    from ..common.team_scenarios import attachments
    flat: dict = dict(sw.fixed)
    n = int(base_params["plant"]["n"])
    for a in sw.axes:
        v = float(point[a.name])
        if a.name == "team.radius":
            flat["plant.rho"] = flat["controller.rho"] = attachments(n, v).ravel().tolist()
        elif a.name == "team.cable_length":
            flat["plant.l"] = flat["controller.l"] = [v] * n
        elif a.scale:
            base = at(base_params, a.name)
            flat[a.name] = ((np.asarray(base, dtype=float) * v).tolist() if isinstance(base, (list, tuple))
                            else (1.0 if base is None else float(base)) * v)
        else:
            flat[a.name] = v
    return copy.deepcopy(nest(flat))


def check_names(sw: Sweep, base_params: Mapping) -> None:
    """Every axis and ``fixed`` name is a parameter of the base scenario (or the
    geometry, or a disturbance channel's ``scale``/``type``); ConfigError naming the
    first that is not (a misspelt name would otherwise vary nothing). A name under
    ``plugins.<name>.`` is a controller plug-in's own parameter (docs/plugins.md): the
    plug-in reads it, so it passes whether the base has it or not."""
    tree = copy.deepcopy(dict(base_params))
    for name, value in sw.fixed:
        parent = name.rsplit(".", 1)[0]
        if "." not in name or (at(tree, parent) is None and not name.startswith(("disturbances.", "plugins."))):
            raise ConfigError(f"{sw.name}: fixed.{name}: no such parameter in scenario '{sw.base}'")
        _deep_merge(tree, nest({name: value}))
    for a in sw.axes:
        if a.name in GEOMETRY or (a.name.startswith("plugins.") and a.name.count(".") >= 2 and not a.scale):
            continue
        parts = a.name.split(".")
        ch = at(tree, ".".join(parts[:2])) if parts[0] == "disturbances" else None
        live = isinstance(ch, Mapping) and ("components" in ch or ch.get("type", "none") != "none")
        if len(parts) == 3 and parts[2] == "scale" and ch is not None:
            if not live:
                raise ConfigError(f"{sw.name}: axes.{a.name}: the channel has no signal in scenario "
                                  f"'{sw.base}' (a disturbance's scale needs the channel in the base or in fixed)")
            continue
        if at(tree, a.name) is None:
            raise ConfigError(f"{sw.name}: axes.{a.name}: no such parameter in scenario '{sw.base}'"
                              + (" (a disturbance's scale needs the channel in the base or in fixed)"
                                 if parts[0] == "disturbances" else ""))


