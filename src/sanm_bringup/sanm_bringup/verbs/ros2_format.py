"""What the ``ros2`` verbs of the shim print, without ROS (:mod:`sanm_bringup.verbs.ros2_verbs`
does the ROS part): messages as ``ros2 topic echo`` prints them (YAML, or one CSV line
with ``--csv``), ``ros2 topic hz``'s statistics, and ``ros2 bag info``'s layout of a
bag's metadata.yaml. The layouts are ros2cli's and rosbag2's (Jazzy), so what a ROS
user reads, or a script of theirs parses, looks the same here.
"""
from __future__ import annotations

import array
import math
import sys
import time
from collections import OrderedDict
from pathlib import Path
from typing import Iterable

import yaml

TRUNCATE = 128      # ros2 topic echo's default --truncate-length


# -- ros2 topic echo ---------------------------------------------------------
def _is_message(value) -> bool:
    return hasattr(value, "get_fields_and_field_types")


def _sequence(value) -> bool:
    return isinstance(value, (list, tuple, array.array)) or type(value).__name__ == "ndarray"


def _plain(value):
    """A numpy scalar as the Python number it holds; anything else as it is."""
    return value.item() if hasattr(value, "item") and not isinstance(value, (bytes, str)) else value


def to_ordereddict(msg, truncate: int | None = TRUNCATE) -> OrderedDict:
    """An rclpy message as nested OrderedDicts in field order: sequences as lists (longer
    than ``truncate``: cut, with a last element ``'...'``), strings longer than
    ``truncate`` cut and ended with ``...``."""
    def value_of(v):
        if _is_message(v):
            return to_ordereddict(v, truncate)
        if _sequence(v):
            items = [value_of(x) for x in (v[:truncate] if truncate is not None else v)]
            if truncate is not None and len(v) > truncate:
                items.append("...")
            return items
        if isinstance(v, (str, bytes)) and truncate is not None and len(v) > truncate:
            return v[:truncate] + ("..." if isinstance(v, str) else b"...")
        return _plain(v)
    return OrderedDict((name, value_of(getattr(msg, name))) for name in msg.get_fields_and_field_types())


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(OrderedDict, lambda d, data: d.represent_mapping("tag:yaml.org,2002:map", data.items()))


def to_yaml(msg, truncate: int | None = TRUNCATE) -> str:
    """The message as ``ros2 topic echo`` prints it (block YAML, field order, no line wrap)."""
    return yaml.dump(to_ordereddict(msg, truncate), Dumper=_Dumper, allow_unicode=True, width=sys.maxsize,
                     default_flow_style=False)


def to_csv(msg, truncate: int | None = TRUNCATE) -> str:
    """The message as ``ros2 topic echo --csv`` prints it: every leaf value in field
    order, comma separated (nested messages and sequences flattened)."""
    def flat(v) -> Iterable[str]:
        if _is_message(v):
            for name in v.get_fields_and_field_types():
                yield from flat(getattr(v, name))
        elif _sequence(v):
            for i, x in enumerate(v):
                if truncate is not None and i >= truncate:
                    yield "..."
                    break
                yield from flat(x)
        else:
            if isinstance(v, (str, bytes)) and truncate is not None and len(v) > truncate:
                v = v[:truncate] + ("..." if isinstance(v, str) else b"...")
            yield str(_plain(v))
    return ",".join(flat(msg))


# -- ros2 topic hz -----------------------------------------------------------
class Rate:
    """``ros2 topic hz``'s statistics over the last ``window`` arrival times [s]."""

    def __init__(self, window: int = 10000) -> None:
        self.window = window
        self.times: list[float] = []

    def add(self, t: float) -> None:
        self.times.append(t)
        if len(self.times) > self.window + 1:
            del self.times[0]

    def line(self) -> str | None:
        """The two lines ros2 topic hz prints, or None before two messages arrived."""
        if len(self.times) < 2:
            return None
        gaps = [b - a for a, b in zip(self.times, self.times[1:])]
        mean = sum(gaps) / len(gaps)
        if mean <= 0:
            return None
        std = math.sqrt(sum((g - mean) ** 2 for g in gaps) / len(gaps))
        return (f"average rate: {1.0 / mean:.3f}\n"
                f"\tmin: {min(gaps):.3f}s max: {max(gaps):.3f}s std dev: {std:.5f}s window: {len(gaps) + 1}")


# -- ros2 bag info -----------------------------------------------------------
def file_size(n: int) -> str:
    """rosbag2's bag size: 1024-based units, no decimal for bytes, one otherwise."""
    size, units, i = float(n), ("B", "KiB", "MiB", "GiB", "TiB"), 0
    while size >= 1024 and i < 4:
        size /= 1024
        i += 1
    return f"{size:.{0 if i == 0 else 1}f} {units[i]}"


def _seconds(ns: int) -> str:
    return f"{ns // 1_000_000_000}.{ns % 1_000_000_000:09d}"


def time_point(ns: int) -> str:
    """rosbag2's time point: local date and time with nanoseconds, and the seconds."""
    tm = time.localtime(ns // 1_000_000_000)
    date = f"{time.strftime('%b', tm)} {tm.tm_mday:2d} {tm.tm_year}"
    return f"{date} {time.strftime('%H:%M:%S', tm)}.{ns % 1_000_000_000:09d} ({_seconds(ns)})"


class BagInfoError(ValueError):
    """A bag directory rosbag2 could not read either (one line)."""


def bag_info(bag: Path) -> str:
    """``ros2 bag info``'s text for the rosbag2 directory ``bag`` (from its metadata.yaml,
    as rosbag2 reads it; the bag size is that of its files)."""
    bag = Path(bag)
    meta_file = bag / "metadata.yaml"
    if not bag.is_dir():
        raise BagInfoError(f"{bag} is not a bag directory")
    if not meta_file.is_file():
        raise BagInfoError(f"{bag} has no metadata.yaml (a recorder that was killed? "
                           f"`ros2 run sanm_bringup bag reindex {bag}` rebuilds it)")
    try:
        m = yaml.safe_load(meta_file.read_text())["rosbag2_bagfile_information"]
        files = [str(f) for f in m.get("relative_file_paths") or []]
        start = int(m["starting_time"]["nanoseconds_since_epoch"])
        duration = int(m["duration"]["nanoseconds"])
        topics = [(t["topic_metadata"]["name"], t["topic_metadata"]["type"], int(t["message_count"]),
                   t["topic_metadata"]["serialization_format"]) for t in m.get("topics_with_message_count") or []]
        count = int(m["message_count"])
        storage = m["storage_identifier"]
    except (yaml.YAMLError, KeyError, TypeError, ValueError) as exc:
        raise BagInfoError(f"{meta_file} is not rosbag2 metadata ({type(exc).__name__}: {exc})") from None
    size = sum((bag / f).stat().st_size for f in files if (bag / f).is_file())
    pad = " " * 19
    lines = ["", "Files:             " + (f"\n{pad}".join(files) if files else ""),
             f"Bag size:          {file_size(size)}",
             f"Storage id:        {storage}",
             f"ROS Distro:        {m.get('ros_distro') or 'unknown'}",
             f"Duration:          {_seconds(duration)}s",
             f"Start:             {time_point(start)}",
             f"End:               {time_point(start + duration)}",
             f"Messages:          {count}",
             "Topic information: " + f"\n{pad}".join(
                 f"Topic: {name} | Type: {type_} | Count: {n} | Serialization Format: {fmt}"
                 for name, type_, n, fmt in sorted(topics)),
             "Service:           0",
             "Service information: "]
    return "\n".join(lines) + "\n"

