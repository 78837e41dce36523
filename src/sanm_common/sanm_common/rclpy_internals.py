"""The one place that reaches into rclpy's private internals, behind a version check.

Three things the public rclpy API does not offer at the cost the hot path needs
(docs/performance.md), each verified on the rclpy of :data:`VERIFIED`:

* :func:`raw_publisher` - the pybind publisher's ``publish_raw`` behind
  ``Publisher._Publisher__publisher`` (rclpy's ``Publisher.publish(bytes)`` is
  ``with handle:``, isinstance checks, then the same call: ~1 us a message more);
* :func:`take` - ``Subscription.handle.take_message(msg_type, raw)``, one message
  off a subscription's reader or None (the drive loop's sweep, the live view's
  capped topics take without waiting for an executor announcement);
* :func:`deliver` - a taken message to the subscription's callback, by its
  private ``_callback_type`` (message only, or message and MessageInfo).

On another rclpy :func:`check_version` raises a ConfigError naming both versions
(one line, exit 2, from sanm_common.ros_spin.run) instead of letting a renamed
private attribute fail later, somewhere else: verify the three against the new rclpy
and add its version to :data:`VERIFIED` (tests/sanm_common/test_rclpy_internals.py
holds them), or set ``SANM_RCLPY_UNVERIFIED=1`` to run on it anyway.
"""
from __future__ import annotations

import os
import re
from functools import lru_cache

from .errors import ConfigError

#: rclpy versions (rclpy's package.xml) whose internals below were verified
VERIFIED = ("7.1.5",)


@lru_cache(maxsize=1)
def rclpy_version() -> str:
    """The version of the rclpy this process imports (its package.xml, as ROS tools
    report it; the same file with the PyPI wheels and with /opt/ros)."""
    from ament_index_python.packages import get_package_share_directory
    xml = open(os.path.join(get_package_share_directory("rclpy"), "package.xml")).read()
    m = re.search(r"<version>\s*([^<\s]+)\s*</version>", xml)
    return m.group(1) if m else "unknown"


def check_version(version: str | None = None) -> None:
    """ConfigError (one line) unless ``version`` (default: the imported rclpy's) is
    verified, or ``SANM_RCLPY_UNVERIFIED=1``."""
    v = rclpy_version() if version is None else version
    if v in VERIFIED or os.environ.get("SANM_RCLPY_UNVERIFIED") == "1":
        return
    raise ConfigError(f"rclpy {v} is not the verified {', '.join(VERIFIED)}: sanm_common.rclpy_internals uses "
                      f"its private internals (verify them and add {v} to VERIFIED, or set "
                      f"SANM_RCLPY_UNVERIFIED=1)")


def raw_publisher(pub):
    """``publish(bytes)`` of an rclpy Publisher without rclpy's wrapper (its pybind
    publisher's ``publish_raw``; the public ``pub.publish`` where that is absent)."""
    check_version()
    return getattr(getattr(pub, "_Publisher__publisher", None), "publish_raw", pub.publish)


def take(sub):
    """One message off the subscription's reader, as (message, MessageInfo), or None when
    it is empty (raw bytes for a raw subscription). Raises rclpy's InvalidHandle once the
    subscription is destroyed."""
    with sub.handle:
        return sub.handle.take_message(sub.msg_type, sub.raw)


def deliver(sub, info) -> None:
    """Hand a :func:`take` result to the subscription's callback as the executors do."""
    from rclpy.subscription import Subscription
    if sub._callback_type is Subscription.CallbackType.MessageOnly:
        sub.callback(info[0])
    else:
        sub.callback(*info)
