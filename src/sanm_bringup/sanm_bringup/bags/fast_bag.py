"""A rosbags bag writer with a faster per-message ``write`` and byte-identical output.

Why this exists: the recorder writes about 16 messages per 2.5 ms control step.
In rosbags 0.11.9 each ``Writer.write`` takes several microseconds of pure Python.
``connection not in self.connections`` compares NamedTuples field by field, once
per connection added before this one. Then ``McapWriter.write`` builds a BytesIO
for every record and makes five small writes into it.

:class:`BagWriter` wraps an ordinary ``rosbags.rosbag2.Writer`` (version 9,
MCAP storage). ``open``, ``add_connection``, ``set_custom_data``, ``close``,
``abort`` and the context manager call rosbags unchanged. So metadata.yaml,
schemas, channels, chunk closing, the summary and the statistics are all written
by rosbags' own code. Only ``write`` is specialised. It appends the MCAP Message
record to rosbags' pending chunk (``McapWriter.chunk.bio``) with one precompiled
``struct`` pack plus the write of the payload. It then does the same bookkeeping
as ``Writer.write`` and ``McapWriter.write``, and closes the chunk with rosbags'
own ``close_chunk()`` when the chunk passes the same size threshold. The bytes
on disk are identical to what plain rosbags writes
(tests/sanm_bringup/test_fast_bag.py checks this).

Compression: by default (``compress=True``) the bag's MCAP chunks are zstd
compressed, MCAP's own chunk compression (rosbag2's MCAP storage writes the same
with its zstd presets): rosbags' ``CompressionMode.STORAGE``, whose
``close_chunk`` compresses each chunk as it closes (zstd's default level, 3),
so the per-message path is the same either way, and the file is still
byte-identical to rosbags' writer in the same mode. metadata.yaml says
``compression_mode: ''`` (no rosbag2 file or message compression; the .mcap's
chunk records name ``zstd``); every MCAP reader (rosbags' AnyReader, the
``mcap`` library, Foxglove, ``ros2 bag``) decompresses chunks itself. The
message index records after each chunk stay uncompressed (16 bytes a message).
``compress=False``: uncompressed chunks.

What it relies on: the internals of rosbags 0.11.9 (``DERIVED_FROM``), listed
in ``_supported()`` and ``open()``. If the installed rosbags has another
version, or lacks one of those attributes, the fast path is turned off and
every call goes to plain ``Writer.write``. That is correct, only slower, and
nothing is logged. ``BagWriter.fast`` says which path is in use.

Unusual input is always passed to rosbags' ``Writer.write``. This is safe
because both paths update the same state. It covers a connection object not
returned by this writer's ``add_connection``, a payload that is not ``bytes``,
a timestamp that is not an ``int`` or is outside uint64, and a bag that is not
open. So the errors are rosbags' own: ``WriterError`` for an unknown
connection, or for a bag that is not open or already closed.
"""
from __future__ import annotations

import struct
from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _dist_version

import rosbags
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.rosbag2.storage_mcap import McapWriter, PendingChunk

__all__ = ["BagWriter", "WriterError", "DERIVED_FROM"]

#: The rosbags version whose McapWriter.write/Writer.write this was derived from.
DERIVED_FROM = "0.11.9"

# rosbags 0.11.9 McapWriter.write builds ``rec`` = uint16 connection.id,
# uint32 0 (sequence), uint64 timestamp (log_time), uint64 timestamp (publish_time),
# data. Then ``write_record(chunk.bio, 0x05, rec)`` writes the opcode byte,
# uint64 len(rec), rec. All of these are little endian, with no padding.
_MSG_HEADER = struct.Struct("<BQHIQQ")
_OP_MESSAGE = 0x05
_REC_FIXED = _MSG_HEADER.size - 9  # bytes of rec before the data: 2 + 4 + 8 + 8 = 22
# rosbags 0.11.9 McapWriter.write ends with ``if self.chunk.bio.tell() > 2**20: self.close_chunk()``.
_CHUNK_THRESHOLD = 2**20


def _installed_version() -> str | None:
    try:
        return getattr(rosbags, "__version__", None) or _dist_version("rosbags")
    except PackageNotFoundError:  # no metadata: unknown, so not the derived version
        return None


def _supported(writer: Writer) -> bool:
    """True if this rosbags looks like the one the fast path was derived from."""
    if _installed_version() != DERIVED_FROM:
        return False
    fields = getattr(PendingChunk, "__dataclass_fields__", {})
    return (
        writer.storage_plugin == StoragePlugin.MCAP
        and Writer.STORAGE_PLUGINS.get(StoragePlugin.MCAP) is McapWriter
        and all(hasattr(writer, a) for a in ("storage", "connections", "counts", "compression_mode",
                                             "min_timestamp", "max_timestamp"))
        and callable(getattr(McapWriter, "close_chunk", None))
        and {"message_start_time", "message_end_time", "bio", "msgs"} <= set(fields)
    )


class BagWriter:
    """Write a rosbag2 bag (version 9, MCAP) like ``rosbags.rosbag2.Writer``, with a faster ``write``.

    ``writer`` is the wrapped rosbags Writer. ``fast`` is False when the
    rosbags version guard turned the specialisation off (see the module
    docstring). ``compress``: zstd chunk compression (the module docstring).
    """

    def __init__(self, path, compress: bool = True) -> None:
        self.writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.compress = bool(compress)
        if self.compress:
            self.writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self.fast = _supported(self.writer)
        self._storage: McapWriter | None = None  # set while open and on the fast path
        self._cids: dict[int, int] = {}  # id(Connection) -> connection id, for this writer's connections
        self._metadata = 0  # Metadata records written by write_metadata

    # -- delegated unchanged -------------------------------------------------
    def set_custom_data(self, key: str, value: str) -> None:
        self.writer.set_custom_data(key, value)

    def open(self) -> None:
        self.writer.open()
        st = self.writer.storage
        self.fast = (self.fast and type(st) is McapWriter
                     and self.writer.compression_mode in (CompressionMode.NONE, CompressionMode.STORAGE)
                     and all(hasattr(st, a) for a in ("chunk", "channel_stats", "message_start_time",
                                                      "message_end_time")))
        if self.fast:
            self._storage = st

    def add_connection(self, topic: str, msgtype: str, *, typestore=None, msgdef=None, rihs01=None,
                       serialization_format: str = "cdr", offered_qos_profiles=()):
        """``rosbags.rosbag2.Writer.add_connection``, unchanged; returns its Connection."""
        conn = self.writer.add_connection(
            topic, msgtype, typestore=typestore, msgdef=msgdef, rihs01=rihs01,
            serialization_format=serialization_format, offered_qos_profiles=offered_qos_profiles)
        # The Connection stays alive in writer.connections, so its id() is never reused while we run.
        self._cids[id(conn)] = conn.id
        return conn

    def flush(self) -> None:
        """Put what was written so far on disk: close the pending chunk with rosbags'
        own ``close_chunk`` (a bag can have any number of chunks) and flush the file,
        so that a killed process loses nothing written before (``bag reindex``
        rebuilds such a bag). Not part of rosbags' API: a no-op off the fast path."""
        st = self._storage
        if st is None or st is not self.writer.storage:
            return
        if st.chunk.bio.tell():
            st.close_chunk()
        st.bio.flush()

    def write_metadata(self, name: str, data: dict[str, str]) -> None:
        """An MCAP Metadata record ``name`` with ``data`` (str -> str) into the open file,
        now, between chunks (``bag reindex`` reads it back from a file whose recorder was
        killed before the close wrote metadata.yaml). rosbags' close counts one Metadata
        record, its own: :meth:`close` corrects the summary's count."""
        st = self.writer.storage
        if st is None or not hasattr(st, "bio"):
            raise WriterError("write_metadata needs an open MCAP bag")
        if st.chunk.bio.tell():
            st.close_chunk()

        def s(text: str) -> bytes:
            raw = text.encode()
            return struct.pack("<I", len(raw)) + raw
        entries = b"".join(s(k) + s(v) for k, v in data.items())
        rec = s(name) + struct.pack("<I", len(entries)) + entries
        st.bio.write(struct.pack("<BQ", 0x0C, len(rec)) + rec)
        self._metadata += 1

    def close(self) -> None:
        self._storage = None
        path = getattr(self.writer.storage, "path", None)
        self.writer.close()
        if self._metadata and path is not None:
            _count_metadata(path, self._metadata)

    def abort(self) -> None:
        self._storage = None
        self.writer.abort()

    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(self, exc_type, exc_val, exc_tb):
        self._storage = None
        return self.writer.__exit__(exc_type, exc_val, exc_tb)

    # -- the specialised path -------------------------------------------------
    def write(self, connection, timestamp: int, data: bytes) -> None:
        """Write one serialized message. This has the same effect and bytes as ``Writer.write``."""
        w = self.writer
        st = self._storage
        cid = self._cids.get(id(connection))
        if (st is None or st is not w.storage or cid is None
                or type(data) is not bytes or type(timestamp) is not int):
            w.write(connection, timestamp, data)  # rosbags' own checks and errors
            return
        try:
            header = _MSG_HEADER.pack(_OP_MESSAGE, _REC_FIXED + len(data), cid, 0, timestamp, timestamp)
        except struct.error:  # timestamp outside uint64: fail exactly like rosbags does
            w.write(connection, timestamp, data)
            return
        chunk = st.chunk
        bio = chunk.bio
        chunk.msgs[cid].append((timestamp, bio.tell()))
        bio.write(header)
        bio.write(data)
        if timestamp < chunk.message_start_time:
            chunk.message_start_time = timestamp
        if timestamp > chunk.message_end_time:
            chunk.message_end_time = timestamp
        if timestamp < st.message_start_time:
            st.message_start_time = timestamp
        if timestamp > st.message_end_time:
            st.message_end_time = timestamp
        st.channel_stats[cid] += 1
        w.counts[cid] += 1
        if timestamp < w.min_timestamp:
            w.min_timestamp = timestamp
        if timestamp > w.max_timestamp:
            w.max_timestamp = timestamp
        if bio.tell() > _CHUNK_THRESHOLD:
            st.close_chunk()


def _count_metadata(path, extra: int) -> None:
    """Add ``extra`` to the metadata count of the Statistics record of the closed MCAP
    file ``path`` (rosbags writes 1, for its own record; the footer carries no CRC)."""
    with open(path, "r+b") as f:
        f.seek(-8 - 29, 2)                        # footer: opcode, length, 8 + 8 + 4
        op, _length, summary_start, offsets_start, _crc = struct.unpack("<BQQQI", f.read(29))
        if op != 0x02 or not summary_start:
            return
        f.seek(summary_start)
        while f.tell() < offsets_start:
            at = f.tell()
            op, length = struct.unpack("<BQ", f.read(9))
            if op == 0x0B:                         # Statistics: u64 messages, u16 schemas, u32 channels,
                f.seek(at + 9 + 8 + 2 + 4 + 4)    # u32 attachments, u32 metadata, ...
                (count,) = struct.unpack("<I", f.read(4))
                f.seek(-4, 1)
                f.write(struct.pack("<I", count + extra))
                return
            f.seek(at + 9 + length)
