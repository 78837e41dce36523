"""Where scenario files live and how a run's parameter files are layered.

A run = config/base_sim.yaml + config/base_controller.yaml +
config/scenarios/<name>.yaml (+ per-run overrides such as sanm.enabled).
"""
from __future__ import annotations

import os
from pathlib import Path

from sanm_common.config import load_params
from sanm_common.errors import ConfigError

BASE_FILES = ("base_sim.yaml", "base_controller.yaml")
GROUPS = ("group_a", "group_b", "group_c", "group_d", "group_e", "group_f")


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


def scenario_files(name: str) -> list[Path]:
    """The parameter files of scenario ``name`` (a name or a path to a yaml)."""
    p = Path(name)
    if p.suffix in (".yaml", ".yml"):
        if not p.is_file():
            raise ConfigError(f"scenario file not found: {p}")
        scen = p
    else:
        scen = config_dir() / "scenarios" / f"{name}.yaml"
        if not scen.is_file():
            raise ConfigError(f"unknown scenario '{name}' (available: {', '.join(available())})")
    return [config_dir() / f for f in BASE_FILES] + [scen]


def scenario_params(name: str, overrides: dict | None = None) -> dict:
    from sanm_common.config import _deep_merge
    params = load_params(scenario_files(name))
    if overrides:
        _deep_merge(params, overrides)
    return params
