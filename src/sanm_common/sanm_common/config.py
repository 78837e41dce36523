"""Loading scenario parameters.

Scenario files are ROS 2 parameter files (``/**: ros__parameters: {...}``)
so that every node can be started with ``--ros-args --params-file``. Nested
dicts become dotted ROS parameter names (``plant.m0``). Several files may be
layered; later files override earlier ones, exactly as repeated
``--params-file`` arguments do in ROS 2.
"""
from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import yaml

from .errors import ConfigError


def _deep_merge(base: dict, over: Mapping) -> dict:
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(base.get(k), dict):
            _deep_merge(base[k], v)
        else:
            base[k] = copy.deepcopy(v)
    return base


#: yaml.safe_load's loader, libyaml's C build when PyYAML has it (the same documents, ~10x
#: faster: every sweep run reads the four parameter files, ~30 ms of a 10 s run's ~150 ms)
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def load_params_file(path: str | Path) -> dict:
    """Parameters of one ROS 2 params file, as a nested dict.

    Merges the ``/**`` wildcard section with any node-specific sections (a
    plain library user gets every parameter of the scenario)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"parameter file not found: {p}")
    try:
        doc = yaml.load(p.read_text(), Loader=_SAFE_LOADER)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(doc, dict):
        raise ConfigError(f"{p}: expected a ROS 2 parameter file (a mapping of node names)")
    out: dict = {}
    for node, body in doc.items():
        if not isinstance(body, dict) or "ros__parameters" not in body:
            raise ConfigError(f"{p}: section '{node}' has no 'ros__parameters'")
        params = body["ros__parameters"] or {}
        if not isinstance(params, dict):
            raise ConfigError(f"{p}: section '{node}': ros__parameters is not a mapping")
        check_sections(params, str(p))
        _deep_merge(out, params)
    return out


#: the top-level sections of the run's parameters (config/base_*.yaml; ``link``: the radio
#: link, sanm_common.link, absent = ideal; ``live``: the live view's, sanm_bringup.live.live_view;
#: ``ground_station``: its delay compensation, sanm_payload_controller.delay_prediction;
#: ``plugins``: the controller plug-ins' own parameters, sanm_payload_controller.plugins);
#: anything else in a scenario file is a misspelling that every node would ignore
SECTIONS = ("controller", "disturbances", "ground_station", "initial", "link", "live", "plant", "plugins",
            "recorder", "reference", "sanm", "scenario", "sim")
#: top-level parameters a node may also have: its own (vehicle_id) and ROS' own
NODE_PARAMETERS = ("vehicle_id", "use_sim_time", "start_type_description_service", "qos_overrides")


def check_sections(params: Mapping, where: str, also=()) -> None:
    """ConfigError naming a top-level key that is no section of the run's parameters."""
    unknown = sorted(k for k in params if k not in SECTIONS and k not in also)
    if unknown:
        raise ConfigError(f"{where}: unknown section '{unknown[0]}'"
                          + (f" (and {len(unknown) - 1} more)" if len(unknown) > 1 else "")
                          + f" (sections: {', '.join(SECTIONS)})")


def load_params(paths: Iterable[str | Path]) -> dict:
    """Layer several params files (later ones override earlier ones)."""
    out: dict = {}
    for path in paths:
        _deep_merge(out, load_params_file(path))
    return out


def layer_sources(layers: Iterable[tuple[str, Mapping]]) -> dict[str, list[tuple[str, Any]]]:
    """{dotted parameter name: [(source, value), ...]} of ``layers`` [(source, nested params)]
    in layering order: the last pair of a name is the value the run gets, the earlier ones
    what it overrides (``run --print-params`` prints them, so an override is never silent)."""
    out: dict[str, list[tuple[str, Any]]] = {}
    for source, params in layers:
        for name, value in flatten(params).items():
            out.setdefault(name, []).append((source, value))
    return out


def format_layers(sources: Mapping[str, list[tuple[str, Any]]]) -> list[str]:
    """One line per parameter, sorted: ``name = value  # source`` and, when a later layer
    overrode earlier ones, ``(overrides <value> from <source>, ...)`` - the last first."""
    lines = []
    for name in sorted(sources):
        chain = sources[name]
        source, value = chain[-1]
        line = f"{name} = {value!r}  # {source}"
        over = [f"{v!r} from {s}" for s, v in reversed(chain[:-1])]
        if over:
            line += f"  (overrides {', '.join(over)})"
        lines.append(line)
    return lines


def nest(flat: Mapping[str, Any]) -> dict:
    """``{'plant.m0': 1.0}`` -> ``{'plant': {'m0': 1.0}}`` (inverse of :func:`flatten`)."""
    out: dict = {}
    for key, val in flat.items():
        cur = out
        parts = key.split(".")
        for part in parts[:-1]:
            cur = cur.setdefault(part, {})
        cur[parts[-1]] = val
    return out


def at(tree: Mapping, dotted: str, missing: Any = None) -> Any:
    """The value of ``tree`` at the dotted name (``plant.cable.restitution``), or
    ``missing`` when a part of the name is not there."""
    node: Any = tree
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return missing
        node = node[part]
    return node


def flatten(nested: Mapping[str, Any], prefix: str = "") -> dict:
    """``{'plant': {'m0': 1.0}}`` -> ``{'plant.m0': 1.0}``."""
    out: dict = {}
    for k, v in nested.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, name + "."))
        else:
            out[name] = v
    return out


def section(params: Mapping, name: str) -> dict:
    """Sub-dict ``params[name]``; ConfigError naming it when absent."""
    sub = params.get(name)
    if not isinstance(sub, Mapping):
        raise ConfigError(f"missing parameter section '{name}'")
    return dict(sub)


def require(params: Mapping, key: str, where: str) -> Any:
    """``params[key]`` or a ConfigError naming ``where.key``."""
    if key not in params:
        raise ConfigError(f"missing parameter {where}.{key}")
    return params[key]


class Tracked(Mapping):
    """A parameter section that records which keys its parser reads, so that a key
    nobody reads (a typo such as ``controller.kww``) becomes a ConfigError naming it
    (:meth:`check_all_read`) instead of being silently ignored."""

    def __init__(self, d: Mapping):
        self._d, self._read = d, set()

    def __getitem__(self, key):
        self._read.add(key)
        return self._d[key]

    def __contains__(self, key) -> bool:
        self._read.add(key)
        return key in self._d

    def __iter__(self):
        return iter(self._d)

    def __len__(self) -> int:
        return len(self._d)

    def check_all_read(self, where: str) -> None:
        check_known(self._d, self._read, where)


def check_known(d: Mapping, known, where: str, hint: str = "") -> None:
    """ConfigError naming the first key of ``d`` not in ``known`` (``hint``: appended)."""
    unknown = sorted(set(d) - set(known))
    if unknown:
        raise ConfigError(f"unknown parameter {where}.{unknown[0]}"
                          + (f" (and {len(unknown) - 1} more)" if len(unknown) > 1 else "")
                          + (f" {hint}" if hint else ""))


def readonly(a) -> np.ndarray:
    """A contiguous float64 copy of ``a`` that cannot be written (parameter arrays
    of the frozen parameter dataclasses)."""
    out = np.ascontiguousarray(a, dtype=np.float64).copy()
    out.flags.writeable = False
    return out


def field_defaults(cls) -> dict:
    """{field: default} of a parameter dataclass, in field order: a section's defaults
    written once, in the dataclass, and read as a dict (the module's ``DEFAULTS``, e.g.
    cable_sim.limits, sanm_payload_controller.delay_prediction). TypeError for a field
    without a default."""
    out = {}
    for f in dataclasses.fields(cls):
        if f.default is dataclasses.MISSING:
            raise TypeError(f"{cls.__name__}.{f.name} has no default")
        out[f.name] = f.default
    return out


# ---------------------------------------------------------------------------- value parsers
# (one home for every package's parameter checks: the message names the parameter)

def floats(value: Any, name: str, sizes: tuple[int, ...], broadcast: int | None = None) -> np.ndarray:
    """Flat float64 array of ``value`` with one of ``sizes`` elements, all finite; a
    scalar is repeated ``broadcast`` times when given. Booleans and strings are refused
    (YAML ``true`` or ``"1"`` is not a number). ConfigError naming ``name`` otherwise."""
    if isinstance(value, (bool, str)) or (isinstance(value, (list, tuple))
                                          and any(isinstance(v, (bool, str)) for v in value)):
        raise ConfigError(f"{name} must be numeric, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be numeric, got {value!r}") from None
    if arr.size == 1 and broadcast is not None:
        arr = np.full(broadcast, arr[0])
    if arr.size not in sizes:
        want = " or ".join(str(s) for s in sizes)
        raise ConfigError(f"{name} must have {want} values, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def number(value: Any, name: str) -> float:
    """A finite number (not a bool); ConfigError naming ``name`` otherwise."""
    if isinstance(value, bool):
        raise ConfigError(f"{name} must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v):
        raise ConfigError(f"{name} must be finite, got {v}")
    return v


def count(value: Any, name: str) -> int:
    """A non-negative integer (a whole float counts, a bool does not), e.g. a
    decimation [steps]; ConfigError naming ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0 or int(value) != value:
        raise ConfigError(f"{name} must be a non-negative integer, got {value!r}")
    return int(value)


def positive(value: Any, name: str, strict: bool = True) -> None:
    """Every element of ``value`` > 0 (``strict``) or >= 0; ConfigError naming the
    parameter (and the first offending index of an array) otherwise."""
    a = np.atleast_1d(np.asarray(value, dtype=float))
    bad = np.flatnonzero(~(a > 0.0)) if strict else np.flatnonzero(~(a >= 0.0))
    if bad.size:
        idx = f"[{bad[0]}]" if a.size > 1 else ""
        op = ">" if strict else ">="
        raise ConfigError(f"{name}{idx} must be {op} 0, got {float(a[bad[0]])!r}")
