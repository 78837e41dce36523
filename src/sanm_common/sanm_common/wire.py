"""The nodes' message path: CDR bytes on the wire, numpy arrays in the node.

Why: rclpy converts every message between its Python class and a C struct
on each publish and take, building one Python object per nested field (a
SystemState with n = 3 is ~50 objects), and the rosbags serializer that
replaced it in session 2 still cost ~20 us a message. The per-step messages
of this graph keep their *shape* (sequence lengths, frame ids) for a whole
run, so the nodes read and write their fields at fixed offsets
(:mod:`sanm_common.cdr`, layouts derived from the rosbags typestore):

* :class:`Outgoing` - one outgoing message: a buffer made once from a
  prototype, into which the node scatters each step's values
  (:meth:`Outgoing.floats` / :meth:`Outgoing.scalars` accessors), published
  as bytes (rclpy's ``publish(bytes)``, no conversion), and at most
  ``sim.live_tap_rate`` times a wall second on its live tap for the live view
  (:mod:`sanm_common.live_tap`);
* :func:`subscribe` - a raw subscription whose callback gets a dict of the
  named fields (numpy arrays for float64 fields, Python numbers for the
  scalar ones) from an :class:`Incoming` reader. Bytes of another shape are
  read with the layout of *their* shape (derived once and cached); bytes
  that are not a valid message are dropped with one logged line, never
  raised out of the executor.

The bytes are ordinary CDR: any rclpy node, ``ros2 topic echo``, the
recorder and Foxglove see ordinary messages (tests/sanm_common/test_cdr.py
holds the layouts to rosbags and rclpy, tests/sanm_msgs/test_roundtrip.py
the round trip through DDS).
"""
from __future__ import annotations

from time import monotonic
from typing import Any, Callable, Mapping

import numpy as np

from . import live_tap
from .cdr import Layout
from .rclpy_internals import raw_publisher


def type_name(cls) -> str:
    """rclpy message class -> ``pkg/msg/Name``."""
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


class Outgoing:
    """One message of fixed shape, refilled in place every step and published as CDR.

    ``prototype``: an rclpy (or rosbags) message of the shape to publish, e.g.
    with n elements in its sequences and its constant fields set (frame ids,
    vehicle ids...); default ``cls()``. Give every float64[] sequence at least
    one element (an empty one has no portable layout: :mod:`sanm_common.cdr`)."""

    def __init__(self, node, cls, topic: str, qos, prototype=None):
        self.layout = Layout.of(type_name(cls), cls() if prototype is None else prototype)
        self.buf = self.layout.new_buffer()
        self.pub = node.create_publisher(cls, topic, qos)
        self.topic = topic
        # rclpy's Publisher.publish(bytes) without ~1 us of wrapper per message
        # (sanm_common.rclpy_internals: the version it was verified on)
        self._raw = raw_publisher(self.pub)
        # the live view's copy at display rate (sanm_common.live_tap; period 0: none)
        self.tap_period = live_tap.period_of(node) if hasattr(node, "has_parameter") else 0.0
        self._tap = None
        self._tap_next = 0.0
        if self.tap_period > 0:
            # (the resolved name: a vehicle's "command" is /quad<i>/command)
            self.tap_pub = node.create_publisher(cls, live_tap.tap_topic(self.pub.topic_name), live_tap.qos())
            self._tap = raw_publisher(self.tap_pub)

    def floats(self, **named: str):
        """A :class:`sanm_common.cdr.Floats` accessor of this message (``write_flat(self.buf, v)``)."""
        return self.layout.floats(**named)

    def scalars(self, *paths: str):
        """A :class:`sanm_common.cdr.Scalars` accessor of this message (``write(self.buf, ...)``)."""
        return self.layout.scalars(*paths)

    def publish(self) -> None:
        """Publish the buffer as it is now (publish_raw copies it before it returns), and
        on the topic's live tap when a tap period has passed since its last copy."""
        buf = self.buf if self._raw is not self.pub.publish else bytes(self.buf)
        self._raw(buf)
        if self._tap is not None:
            now = monotonic()
            if now >= self._tap_next:
                self._tap_next = now + self.tap_period
                self._tap(buf)

    def get_subscription_count(self) -> int:
        return self.pub.get_subscription_count()


class Incoming:
    """Reads named fields of one message type from CDR bytes.

    ``floats``: {name: field path} of float64 fields (``cdr.Layout.floats``
    patterns, e.g. ``"cables[*].q"``); ``scalars``: {name: leaf path} of
    other primitive leaves (``"step"``, ``"header.stamp.sec"``). ``read(raw)``
    returns {name: value}; raises ValueError (or rosbags' SerdeError) for
    bytes that are not a message of the type or lack a field."""

    def __init__(self, cls, floats: Mapping[str, str] | None = None,
                 scalars: Mapping[str, str] | None = None):
        self.name = type_name(cls)
        self.float_spec = dict(floats or {})
        self.scalar_names = tuple((scalars or {}).keys())
        self.scalar_paths = tuple((scalars or {}).values())
        self._layout: Layout | None = None
        self._acc: tuple = (None, None)

    def _accessors(self, layout: Layout) -> tuple:
        return (layout.floats(**self.float_spec) if self.float_spec else None,
                layout.scalars(*self.scalar_paths) if self.scalar_paths else None)

    def _for(self, raw) -> tuple:
        lay = self._layout
        if lay is None or not lay.matches(raw):
            lay = Layout.for_bytes(self.name, raw)
            self._acc = self._accessors(lay)
            self._layout = lay
        return self._acc

    def read(self, raw) -> dict[str, Any]:
        fl, sc = self._for(raw)
        out = fl.read(raw) if fl is not None else {}
        if sc is not None:
            out.update(zip(self.scalar_names, sc.read(raw)))
        return out

    def view(self, raw) -> tuple[np.ndarray, np.ndarray, tuple]:
        """``(values, index, scalars)`` of ``raw``, for compiled code that gathers the
        fields itself: every float64 of ``raw`` as one read-only array (element m is the
        float64 at byte 4 + 8m), the elements of the ``floats`` fields' leaves in it (the
        fields in their given order, each in C order: :attr:`sanm_common.cdr.Floats.index`)
        and the ``scalars`` values in their given order. ``raw``'s own layout, as
        :meth:`read`; the same errors."""
        fl, sc = self._for(raw)
        return fl.view(raw), fl.index, (sc.read(raw) if sc is not None else ())


def subscribe(node, cls, topic: str, callback: Callable[[Any], None], qos,
              floats: Mapping[str, str] | None = None, scalars: Mapping[str, str] | None = None,
              view: bool = False):
    """A raw subscription whose ``callback`` gets the :class:`Incoming` dict of each message
    (with ``view``: its :meth:`Incoming.view` tuple instead).

    Bytes that do not read (a publisher of another layout: DDS matches on the
    type name, it does not check payloads) are dropped with one logged line."""
    from rosbags.serde import SerdeError

    if view and not floats:
        raise ValueError(f"subscribe({topic}): view=True needs float fields to view")
    reader = Incoming(cls, floats, scalars)
    log = node.get_logger()

    read = reader.view if view else reader.read

    def on_raw(raw: bytes) -> None:
        try:
            msg = read(raw)
        except (SerdeError, ValueError, IndexError, KeyError, RuntimeError) as exc:
            log.warning(f"dropped an unreadable {reader.name} on {topic} ({len(raw)} bytes): {exc}")
            return
        callback(msg)

    return node.create_subscription(cls, topic, on_raw, qos, raw=True)


def seconds(sec: int, nsec: int) -> float:
    """[s] of a header stamp's ``sec``, ``nanosec``."""
    return sec + nsec * 1e-9


def stamp_of(msg: Mapping) -> float:
    """[s] of the ``sec``/``nsec`` scalars of an :class:`Incoming` dict."""
    return seconds(msg["sec"], msg["nsec"])


#: the scalar fields every stamped input reads (header stamp; copied to the outputs)
STAMP = {"sec": "header.stamp.sec", "nsec": "header.stamp.nanosec"}


def finite(*arrays: np.ndarray) -> bool:
    return all(bool(np.isfinite(a).all()) for a in arrays)
