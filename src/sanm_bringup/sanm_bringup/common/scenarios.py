"""Where scenario files live and how a run's parameter files are layered.

A run = config/base_sim.yaml + config/base_controller.yaml +
config/scenarios/<name>.yaml + config/overlays/<overlay>.yaml for each
overlay (default: ``stable``, the documented stable configuration of the
comparison, docs/closed_loop.md; ``paper_printed`` restores the paper's
printed SANM rates) + per-run overrides such as controller.kind.

A controller is named ``baseline``, ``sanm`` (the default overlays),
``sanm:<overlay>[+<overlay>...]`` (SANM with those overlays instead of the
default, e.g. ``sanm:stable_v1``, ``sanm:stable+no_remedy``) or a plug-in of the
payload wrench stage, ``package.module:Class`` / ``path/to/file.py:Class`` (the default
overlays; sanm_payload_controller.plugins); any of them may end in
``+cable=<package.module:Class>``, a plug-in of the cable stage (the run's controller
label, sanm_common.run_params.label_of): :func:`controller_config` is what such a name
means, for every tool that takes one (long_runs, sweeps).
"""
from __future__ import annotations

import os
from pathlib import Path

from sanm_common.config import load_params
from sanm_common.errors import ConfigError

BASE_FILES = ("base_sim.yaml", "base_controller.yaml")
GROUPS = ("group_a", "group_b", "group_c", "group_d", "group_e", "group_f")
#: what ``make demo`` runs: the paper's groups and slack_recovery (cables going slack and taut again)
DEMO_SCENARIOS = GROUPS + ("slack_recovery",)
DEFAULT_OVERLAYS = ("stable",)


def controller_config(controller: str) -> tuple[dict, tuple]:
    """(overrides, overlays) of a controller name (module doc); ConfigError names a bad one
    (an unknown overlay included; a plug-in's form only: loading it is the loop's)."""
    from sanm_common.run_params import check_cable_kind, is_plugin, split_label
    name, cable = split_label(str(controller))
    over: dict = {"controller": {"cable_kind": check_cable_kind(cable, f"'{controller}': the cable plug-in")}} \
        if cable else {}
    if name == "baseline":
        return {**over, "sanm": {"enabled": False}}, DEFAULT_OVERLAYS
    if name == "sanm":
        return {**over, "sanm": {"enabled": True}}, DEFAULT_OVERLAYS
    if name.startswith("sanm:") and len(name) > 5:
        overlays = tuple(name[5:].split("+"))
        overlay_files(overlays)
        return {**over, "sanm": {"enabled": True}}, overlays
    if is_plugin(name):
        return {"controller": {**over.get("controller", {}), "kind": name}}, DEFAULT_OVERLAYS
    raise ConfigError(f"unknown controller '{controller}' (baseline, sanm, sanm:<overlay>[+<overlay>...] or a "
                      "plug-in package.module:Class, each optionally +cable=package.module:Class)")


def repo_root() -> Path:
    env = os.environ.get("SANM_ROOT")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    for p in here.parents:
        if (p / "config" / "base_sim.yaml").is_file():
            return p
    raise ConfigError("cannot find the project's config/ directory (set SANM_ROOT)")


def config_dir() -> Path:
    return repo_root() / "config"


def available() -> list[str]:
    return sorted(p.stem for p in (config_dir() / "scenarios").glob("*.yaml"))


def overlay_files(overlays) -> list[Path]:
    out = []
    for o in overlays:
        f = config_dir() / "overlays" / f"{o}.yaml"
        if not f.is_file():
            have = sorted(p.stem for p in (config_dir() / "overlays").glob("*.yaml"))
            raise ConfigError(f"unknown overlay '{o}' (available: {', '.join(have)})")
        out.append(f)
    return out


def scenario_files(name: str, overlays=DEFAULT_OVERLAYS) -> list[Path]:
    """The parameter files of scenario ``name`` (a name or a path to a yaml),
    in layering order."""
    p = Path(name)
    if p.suffix in (".yaml", ".yml"):
        if not p.is_file():
            raise ConfigError(f"scenario file not found: {p}")
        scen = p
    else:
        scen = config_dir() / "scenarios" / f"{name}.yaml"
        if not scen.is_file():
            raise ConfigError(f"unknown scenario '{name}' (available: {', '.join(available())})")
    return [config_dir() / f for f in BASE_FILES] + [scen] + overlay_files(overlays)


def scenario_params(name: str, overrides: dict | None = None, overlays=DEFAULT_OVERLAYS) -> dict:
    from sanm_common.config import _deep_merge
    params = load_params(scenario_files(name, overlays))
    if overrides:
        _deep_merge(params, overrides)
    return params
