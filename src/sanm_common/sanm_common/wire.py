"""The nodes' message path: raw CDR on the wire, rosbags message objects in Python.

Why: rclpy converts every message between its Python class and a C struct
on each publish and take, and builds one Python object per nested field
(a SystemState with n = 3 is ~50 objects). That conversion, not the math,
was the cost of a lockstep step (docs/performance.md). Here the nodes

* take **raw subscriptions** (``raw=True``: the serialized CDR bytes) and
  decode them with the rosbags typestore's CDR deserializer
  (:meth:`Codec.decode`), and
* publish **CDR bytes** (rclpy's ``publish(bytes)`` path, no conversion)
  that rosbags serializes from message objects each node builds once and
  refills every step (:meth:`Codec.new`, :meth:`Codec.encode`).

The bytes are the CDR that rclpy itself sends and reads: any rclpy node,
``ros2 topic echo``, the recorder and Foxglove see ordinary messages
(tests/sanm_common/test_wire.py round-trips every type against rclpy).
The rosbags objects carry the same field names as the rclpy classes, so
:mod:`sanm_common.conversions` reads and fills either kind.
"""
from __future__ import annotations

from typing import Any, Callable

from .typestore import typestore


def type_name(cls) -> str:
    """rclpy message class -> ``pkg/msg/Name``."""
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


class Codec:
    """CDR bytes <-> rosbags message objects of one ROS message type."""

    _cache: dict[type, "Codec"] = {}

    def __init__(self, cls):
        self.cls = cls
        self.name = type_name(cls)
        ts = typestore()
        self._ts = ts
        self.type = ts.types[self.name]

    @classmethod
    def of(cls, msg_cls) -> "Codec":
        codec = cls._cache.get(msg_cls)
        if codec is None:
            codec = cls._cache[msg_cls] = cls(msg_cls)
        return codec

    def decode(self, raw: bytes):
        return self._ts.deserialize_cdr(raw, self.name)

    def encode(self, msg) -> bytes:
        return bytes(self._ts.serialize_cdr(msg, self.name))

    def new(self, prototype=None):
        """A fresh rosbags message with rclpy's default values (constants,
        zeros, w = 1 quaternions...), or those of ``prototype`` (an rclpy
        message, e.g. one with n sub-messages in a sequence). Called once per
        publisher; the node then refills the object every step.

        Give every sequence of 8-byte elements (float64[]) at least one
        element in the prototype: rclpy's serializer (Fast CDR) aligns the
        payload of an *empty* such sequence to 8 bytes and rosbags does not,
        so rosbags cannot read rclpy's bytes of, e.g., a default
        SanmDiagnostics (the nodes never publish empty ones)."""
        from rclpy.serialization import serialize_message
        obj = self.decode(serialize_message(prototype if prototype is not None else self.cls()))
        self.encode(obj)       # rosbags generates its (de)serializers on first use: not in step 1
        return obj


class RawPublisher:
    """``publish(msg)`` for a rosbags message object (serialized by rosbags),
    CDR ``bytes``, or an ordinary rclpy message of the type."""

    def __init__(self, node, cls, topic: str, qos):
        self.codec = Codec.of(cls)
        self.pub = node.create_publisher(cls, topic, qos)
        self._cls = cls

    def publish(self, msg) -> None:
        if isinstance(msg, (bytes, self._cls)):
            self.pub.publish(msg)
        else:
            self.pub.publish(self.codec.encode(msg))

    def get_subscription_count(self) -> int:
        return self.pub.get_subscription_count()


def subscribe(node, cls, topic: str, callback: Callable[[Any], None], qos):
    """A raw subscription whose ``callback`` gets the decoded rosbags message.

    Bytes that do not decode (a publisher sending raw bytes of another layout:
    DDS matches on the type name, it does not check the payload) are dropped
    with one logged line, never raised out of the executor."""
    from rosbags.serde import SerdeError

    codec = Codec.of(cls)
    codec.new()              # generate the decoder now, not on the first (timed) message
    decode = codec.decode

    def on_raw(raw: bytes) -> None:
        try:
            msg = decode(raw)
        except (SerdeError, ValueError, IndexError) as exc:
            node.get_logger().warning(f"dropped an undecodable {codec.name} on {topic} "
                                      f"({len(raw)} bytes): {exc}")
            return
        callback(msg)

    return node.create_subscription(cls, topic, on_raw, qos, raw=True)
