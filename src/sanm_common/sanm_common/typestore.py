"""A rosbags typestore that knows the Jazzy standard types and sanm_msgs.

The project's .msg files are read from the installed share/sanm_msgs/msg
(ament index), so bags carry exactly the definitions the nodes were built
with."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path


def sanm_msg_dir() -> Path:
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory("sanm_msgs")) / "msg"


@lru_cache(maxsize=1)
def typestore():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for f in sorted(sanm_msg_dir().glob("*.msg")):
        types.update(get_types_from_msg(f.read_text(), f"sanm_msgs/msg/{f.stem}"))
    ts.register(types)
    return ts
