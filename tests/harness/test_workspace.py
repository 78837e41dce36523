"""The colcon workspace is part of the tree (issue 26): ``ros2_ws/src`` links to the
packages, ``ros2_ws/colcon_defaults.yaml`` gives a by-hand ``colcon build`` the
bootstrap's arguments, and what a build makes (build/, install/, log/) is not versioned."""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.conftest import REPO

WS = REPO / "ros2_ws"
PACKAGES = {"cable_sim", "sanm_bringup", "sanm_common", "sanm_msgs", "sanm_payload_controller", "tf2_msgs"}


def _git(*args) -> str:
    return subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True, check=True).stdout


def test_workspace_is_versioned_and_its_outputs_are_not():
    tracked = set(_git("ls-files", "ros2_ws").split())
    assert tracked == {"ros2_ws/src", "ros2_ws/colcon_defaults.yaml"}
    assert (WS / "src").is_symlink() and os.readlink(WS / "src") == "../src"
    assert (WS / "src").resolve() == (REPO / "src").resolve()
    for out in ("build", "install", "log"):
        assert _git("check-ignore", f"ros2_ws/{out}/x").strip() == f"ros2_ws/{out}/x"


def test_src_link_is_not_ignored():
    for path in ("ros2_ws/src", "ros2_ws/colcon_defaults.yaml"):
        r = subprocess.run(["git", "-C", str(REPO), "check-ignore", "-q", path])
        assert r.returncode == 1, path          # 1: not ignored


def test_colcon_finds_the_packages_from_the_workspace():
    colcon = shutil.which("colcon")
    if colcon is None:
        pytest.skip("colcon not installed (SANM_ROS=system without python3-colcon-common-extensions)")
    r = subprocess.run([colcon, "list"], cwd=WS, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    found = {}
    for line in r.stdout.splitlines():
        name, path, kind = line.split("\t")
        found[name] = (path, kind)
    assert set(found) == PACKAGES
    assert all(path == f"src/{name}" for name, (path, _) in found.items())
    assert found["sanm_msgs"][1] == "(ros.ament_cmake)"


def test_by_hand_build_takes_the_workspace_defaults(tmp_path):
    """``cd ros2_ws && colcon build --symlink-install`` as a user types it, into a scratch
    build/install base: the workspace defaults file is read (its cmake-args reach CMake)."""
    colcon = shutil.which("colcon")
    if colcon is None:
        pytest.skip("colcon not installed")
    base = ["--build-base", str(tmp_path / "build"), "--install-base", str(tmp_path / "install")]
    r = subprocess.run([colcon, "--log-base", str(tmp_path / "log"), "build", "--symlink-install", *base,
                        "--packages-select", "sanm_common", "sanm_msgs", "--cmake-target", "help"],
                       cwd=WS, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    cache = (tmp_path / "build" / "sanm_msgs" / "CMakeCache.txt").read_text()
    assert "BUILD_TESTING:BOOL=OFF" in cache
    link = tmp_path / "build" / "sanm_common" / "sanm_common"
    assert link.is_symlink() and link.resolve() == (REPO / "src" / "sanm_common" / "sanm_common").resolve()
