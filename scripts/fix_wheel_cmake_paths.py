"""Rewrite build-machine paths baked into the ROS 2 wheels' CMake exports.

The ros-jazzy-* wheels were built under /opt/python/cp3XX-cp3XX; their
exported CMake files (share/*/cmake/*Export.cmake of message packages such as
geometry_msgs) name that interpreter's include dir and numpy's include dir.
CMake refuses non-existent INTERFACE_INCLUDE_DIRECTORIES, so
``rosidl_generate_interfaces`` fails until they point at this interpreter
(see ../shared/notes/ros2-jazzy-from-pypi.md). Idempotent: files already
fixed are left untouched.

Usage: python scripts/fix_wheel_cmake_paths.py <prefix>
"""
from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path

import numpy

# The build machine's interpreter prefix, e.g. /opt/python/cp311-cp311
_BUILD_PY = re.compile(r"/opt/python/cp3\d+-cp3\d+")


def fix(prefix: Path) -> int:
    py_include = sysconfig.get_paths()["include"]
    np_include = numpy.get_include()
    changed = 0
    for f in prefix.glob("share/**/*.cmake"):
        try:
            text = f.read_text()
        except (UnicodeDecodeError, OSError):
            continue
        if "/opt/python/" not in text:
            continue
        new = re.sub(_BUILD_PY.pattern + r"/lib/python3\.\d+/site-packages/numpy/_core/include",
                     np_include, text)
        new = re.sub(_BUILD_PY.pattern + r"/include/python3\.\d+", py_include, new)
        if new != text:
            f.write_text(new)
            changed += 1
    return changed


def main() -> int:
    if len(sys.argv) != 2:
        print("usage: fix_wheel_cmake_paths.py <prefix>", file=sys.stderr)
        return 2
    prefix = Path(sys.argv[1])
    if not (prefix / "share").is_dir():
        print(f"fix_wheel_cmake_paths: {prefix} has no share/ directory", file=sys.stderr)
        return 1
    n = fix(prefix)
    print(f"fix_wheel_cmake_paths: {n} file(s) rewritten under {prefix}/share")
    return 0


if __name__ == "__main__":
    sys.exit(main())
