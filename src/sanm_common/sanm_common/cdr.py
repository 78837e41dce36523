"""Fixed-layout CDR: read and write the hot messages' fields at precomputed offsets.

A specialisation of the rosbags typestore's CDR (de)serializer
(:mod:`rosbags.serde.cdr`) for messages whose *shape* does not change from
one step to the next. A :class:`Layout` is the byte layout of one shape of
one message type: every string length and every sequence count is fixed,
taken from a prototype message. Given the shape, every primitive ("leaf")
sits at a fixed byte offset, so

* decoding is one ``np.frombuffer`` + one fancy-index gather for the float64
  leaves (:meth:`Layout.floats` -> :class:`Floats`) and one precompiled
  ``struct.Struct`` for the other leaves (:meth:`Layout.scalars` ->
  :class:`Scalars`), instead of building one Python object per nested field;
* encoding is a copy of the prototype's bytes (:meth:`Layout.new_buffer`)
  into which those accessors scatter the new values.

Layouts are derived at run time from the typestore's parsed field
definitions (``typestore().fielddefs[type_name]``), never from hand-typed
offsets, and every layout is checked against rosbags' own serialization of
the prototype (:attr:`Layout.template` *is* those bytes).

CDR as rosbags writes it (little-endian, what rclpy/Fast DDS send):

* a 4-byte encapsulation header ``00 01 00 00`` (representation CDR_LE,
  options 0), then the data; all alignment is relative to the start of the
  data, i.e. to byte 4 of the message;
* every primitive is aligned to its own size (1, 2, 4 or 8); nested structs
  have no alignment of their own (their first primitive has);
* a string is a uint32 length (bytes incl. the terminating NUL, aligned to
  4), the UTF-8 bytes and a NUL; a sequence is a uint32 count (aligned to 4)
  and its elements; a fixed array has no count. rosbags aligns the payload
  of a primitive sequence only when it is not empty.

Consequences used here: every float64 is at byte 4 + 8m, so
``np.frombuffer(raw, '<f8', count=(size - 4) // 8, offset=4)`` exposes every
float64 leaf as element m; and the elements of a sequence of structs need not
share their internal padding (QuadrotorState = uint32 then float64s), so the
offsets are computed by walking the prototype element by element.

Shape changes are detected, never misread: :meth:`Layout.matches` compares
the length and every length prefix (string lengths, sequence counts) with
the layout's in one ``struct`` call, and :meth:`Layout.for_bytes` returns (or
derives, from rosbags' decode) the layout of any valid message.

Padding (measured with rmw_fastrtps_cpp, Jazzy):

* ``rclpy.serialization.serialize_message`` returns exactly :attr:`Layout.size`
  bytes (no trailing padding), equal to rosbags' bytes everywhere except in
  the *alignment* padding, which Fast CDR leaves uninitialized (stale heap
  bytes); rosbags writes zeros there. :attr:`Layout.data_mask` marks the
  bytes that must agree. Nothing here reads padding.
* Bytes received over DDS from another process are zero-padded to a multiple
  of 4 (the encapsulation options stay 00 00); within one process they
  arrive unpadded. So received bytes may be up to 3 bytes longer than
  ``size``; :meth:`Layout.matches` accepts that, and ignores the options.
* Known incompatibility: Fast CDR aligns the payload of an *empty* sequence of
  8-byte elements (float64[], int64[], uint64[]) to 8 bytes and rosbags does
  not; a layout containing one is refused with ``ValueError``.
"""
from __future__ import annotations

import re
import struct
from functools import cached_property
from typing import Any, Iterable, Mapping, NamedTuple

import numpy as np
from rosbags.interfaces import Nodetype

from .typestore import typestore

__all__ = ["Leaf", "Layout", "Floats", "Scalars"]

_F8 = np.dtype("<f8")
_frombuffer = np.frombuffer   # positional arguments: keyword parsing costs ~0.3 us
CDR_LE = b"\x00\x01"          # encapsulation: representation id of little-endian CDR
MAX_SHAPES_PER_TYPE = 32      # Layout.for_bytes keeps this many shapes per type (newest first)
MAX_SHAPES = 512              # Layout.of shares derived shapes; the oldest are dropped beyond this

# kind -> (size, struct code, numpy dtype), as rosbags.serde.primitives packs them
_PRIM: dict[str, tuple[int, str, str]] = {
    "bool": (1, "?", "?"), "byte": (1, "b", "i1"), "char": (1, "B", "u1"),
    "int8": (1, "b", "i1"), "uint8": (1, "B", "u1"),
    "int16": (2, "h", "<i2"), "uint16": (2, "H", "<u2"),
    "int32": (4, "i", "<i4"), "uint32": (4, "I", "<u4"),
    "int64": (8, "q", "<i8"), "uint64": (8, "Q", "<u8"),
    "float32": (4, "f", "<f4"), "float64": (8, "d", "<f8"),
}


class Leaf(NamedTuple):
    """One primitive field (or one primitive array/sequence field) of a layout.

    ``offset`` is absolute in the message bytes (the 4-byte header included).
    For a primitive: ``count`` = 1, ``array`` = False. For a fixed array or a
    sequence of primitives: ``count`` elements from ``offset``, ``array`` =
    True. For a string (``kind`` = 'string'): its UTF-8 bytes start at
    ``offset`` (after the uint32 length prefix), ``count`` bytes without the
    NUL."""
    path: str
    kind: str
    offset: int
    count: int
    array: bool = False


class _Seq(list):
    """Tree node of a sequence/array of structs or strings (element nodes)."""
    elem: tuple        # the element's field description (Nodetype, args)


def _align(pos: int, a: int) -> int:
    return (pos + a - 1) & -a


class _Walker:
    """Walks a message object along the typestore's fielddefs, computing every
    leaf's offset exactly as rosbags' generated serializer places it."""

    def __init__(self, ts):
        self.ts = ts
        self.leaves: list[Leaf] = []
        self.prefixes: list[tuple[str, int, int]] = []   # (path, absolute offset, value)

    def struct(self, type_name: str, obj, path: str, pos: int) -> tuple[dict, int]:
        node: dict[str, Any] = {}
        for name, desc in self.ts.fielddefs[type_name][1]:
            sub = f"{path}.{name}" if path else name
            node[name], pos = self.field(desc, getattr(obj, name), sub, pos)
        return node, pos

    def field(self, desc, val, path: str, pos: int):
        nt, args = desc
        if nt == Nodetype.NAME:
            return self.struct(args, val, path, pos)
        if nt == Nodetype.BASE:
            return self.base(args[0], val, path, pos)
        sub, length = args
        if nt == Nodetype.ARRAY:
            if len(val) != length:
                raise ValueError(f"{path}: fixed array of {length} has {len(val)} elements")
        else:
            assert nt == Nodetype.SEQUENCE, desc
            length = len(val)
            pos = _align(pos, 4)
            self.prefixes.append((path, 4 + pos, length))
            pos += 4
        if sub[0] == Nodetype.BASE and sub[1][0] != "string":
            kind = sub[1][0]
            size = self._prim(kind, path)[0]
            if length:
                pos = _align(pos, size)
            elif size == 8:
                raise ValueError(
                    f"{path}: empty sequence of {kind}: rclpy (Fast CDR) aligns the payload of "
                    f"an empty sequence of 8-byte elements to 8 bytes and rosbags does not, so "
                    f"their bytes differ; give the prototype at least one element")
            leaf = Leaf(path, kind, 4 + pos, length, True)
            self.leaves.append(leaf)
            return leaf, pos + size * length
        node = _Seq()
        node.elem = sub
        for i in range(length):
            child, pos = self.field(sub, val[i], f"{path}[{i}]", pos)
            node.append(child)
        return node, pos

    def base(self, kind: str, val, path: str, pos: int):
        if kind == "string":
            n = len(val.encode())
            pos = _align(pos, 4)
            self.prefixes.append((path, 4 + pos, n + 1))
            leaf = Leaf(path, kind, 4 + pos + 4, n)
            self.leaves.append(leaf)
            return leaf, pos + 4 + n + 1
        size = self._prim(kind, path)[0]
        pos = _align(pos, size)
        leaf = Leaf(path, kind, 4 + pos, 1)
        self.leaves.append(leaf)
        return leaf, pos + size

    @staticmethod
    def _prim(kind: str, path: str):
        try:
            return _PRIM[kind]
        except KeyError:
            raise ValueError(f"{path}: primitive type {kind!r} is not supported") from None


def _default_message(ts, type_name: str):
    """A rosbags message of ``type_name`` with zeros, empty strings and empty
    sequences (used for the element shape of an empty sequence)."""
    def value(desc):
        nt, args = desc
        if nt == Nodetype.NAME:
            return _default_message(ts, args)
        if nt == Nodetype.BASE:
            return "" if args[0] == "string" else (False if args[0] == "bool" else 0)
        sub, length = args
        if nt == Nodetype.SEQUENCE:
            length = 0
        if sub[0] == Nodetype.BASE and sub[1][0] != "string":
            return np.zeros(length, dtype=_PRIM[sub[1][0]][2])
        return [value(sub) for _ in range(length)]
    fields = ts.fielddefs[type_name][1]
    return ts.types[type_name](**{name: value(desc) for name, desc in fields})


_TOKEN = re.compile(r"([A-Za-z_]\w*)|\[(\*|\d+)\]|(\.)")


def _tokens(path: str) -> list:
    """'cables[*].q' -> ['cables', ..., 'q']; 'w_x[2]' -> ['w_x', 2]."""
    out: list = []
    pos = 0
    expect_name = True
    while pos < len(path):
        m = _TOKEN.match(path, pos)
        if m is None or (m.group(1) is not None) != expect_name:
            raise ValueError(f"malformed path {path!r}")
        name, index, _dot = m.groups()
        if name is not None:
            out.append(name)
            expect_name = False
        elif index is not None:
            out.append(... if index == "*" else int(index))
        else:
            expect_name = True
        pos = m.end()
    if expect_name:
        raise ValueError(f"malformed path {path!r}")
    return out


class _Shape:
    """Everything of a layout that depends only on the type and its shape."""

    def __init__(self, type_name: str, walker: _Walker, tree: dict, size: int):
        self.type_name = type_name
        self.leaves = tuple(walker.leaves)
        self.prefixes = tuple(walker.prefixes)
        self.tree = tree
        self.size = size
        self.by_path = {leaf.path: leaf for leaf in self.leaves}
        fmt, cur = ["<2s2x"], 4
        for _path, off, _value in self.prefixes:
            fmt.append(f"{off - cur}xI")
            cur = off + 4
        self.prefix_struct = struct.Struct("".join(fmt))
        self.expect = (CDR_LE,) + tuple(v for _p, _o, v in self.prefixes)
        self.n_float = (size - 4) // 8
        self.cache: dict = {}

    @cached_property
    def occupied(self) -> bytearray:
        """1 for every byte that carries data (leaf, length prefix, NUL), 0 for padding."""
        occ = bytearray(self.size)
        occ[:4] = b"\x01" * 4
        for leaf in self.leaves:
            n = leaf.count + 1 if leaf.kind == "string" else _PRIM[leaf.kind][0] * leaf.count
            occ[leaf.offset:leaf.offset + n] = b"\x01" * n
        for _path, off, _value in self.prefixes:
            occ[off:off + 4] = b"\x01" * 4
        return occ


class Layout:
    """The CDR byte layout of one shape of one message type.

    Attributes: ``type_name``, ``size`` (bytes incl. the 4-byte header,
    unpadded), ``template`` (the prototype's CDR bytes, identical to rosbags'),
    ``leaves`` (every primitive leaf in byte order, see :class:`Leaf`),
    ``prefixes`` ((path, offset, value) of every string length / sequence
    count)."""

    _shapes: dict[tuple, _Shape] = {}
    _by_type: dict[str, list["Layout"]] = {}

    def __init__(self, shape: _Shape, template: bytes):
        self._shape = shape
        self.type_name = shape.type_name
        self.size = shape.size
        self.template = template
        self.leaves = shape.leaves
        self.prefixes = shape.prefixes
        self._expect = shape.expect
        self._unpack_prefixes = shape.prefix_struct.unpack_from

    def __repr__(self) -> str:
        return (f"Layout({self.type_name!r}, size={self.size}, leaves={len(self.leaves)}, "
                f"prefixes={[v for _p, _o, v in self.prefixes]})")

    # ------------------------------------------------------------ construction
    @classmethod
    def of(cls, type_name: str, prototype) -> "Layout":
        """The layout of ``prototype``'s shape (a rosbags message object of
        ``type_name``; an rclpy message is converted through its CDR bytes).
        Raises ValueError for a shape rclpy and rosbags serialize differently
        (an empty sequence of 8-byte elements)."""
        ts = typestore()
        if hasattr(prototype, "get_fields_and_field_types"):      # an rclpy message
            from rclpy.serialization import serialize_message
            prototype = ts.deserialize_cdr(serialize_message(prototype), type_name)
        walker = _Walker(ts)
        tree, pos = walker.struct(type_name, prototype, "", 0)
        template = bytes(ts.serialize_cdr(prototype, type_name, little_endian=True))
        key = (type_name, tuple(v for _p, _o, v in walker.prefixes))
        shape = cls._shapes.get(key)
        if shape is None:
            shape = _Shape(type_name, walker, tree, 4 + pos)
        layout = cls(shape, template)
        if len(template) != layout.size or not layout.matches(template):
            raise RuntimeError(f"{type_name}: derived layout disagrees with rosbags' "
                               f"serialization ({len(template)} bytes, layout {layout.size})")
        if key not in cls._shapes:
            if len(cls._shapes) >= MAX_SHAPES:
                del cls._shapes[next(iter(cls._shapes))]      # the oldest
            cls._shapes[key] = shape
        return layout

    @classmethod
    def for_bytes(cls, type_name: str, raw) -> "Layout":
        """The layout that :meth:`matches` ``raw``: a cached one (per type, the
        shapes seen last), else one derived from rosbags' decode of ``raw``.
        Invalid bytes raise rosbags' SerdeError; bytes rosbags can decode but
        this module cannot read (big-endian CDR) raise ValueError."""
        seen = cls._by_type.setdefault(type_name, [])
        for layout in seen:
            if layout.matches(raw):
                return layout
        layout = cls.of(type_name, typestore().deserialize_cdr(raw, type_name))
        if not layout.matches(raw):
            raise ValueError(f"{type_name}: {len(raw)} bytes with encapsulation "
                             f"{bytes(raw[:4]).hex()} are not little-endian CDR of size "
                             f"{layout.size} (+ up to 3 bytes of padding)")
        seen.insert(0, layout)
        del seen[MAX_SHAPES_PER_TYPE:]
        return layout

    # ---------------------------------------------------------------- checking
    def matches(self, raw) -> bool:
        """True when ``raw`` has this layout: ``size`` bytes plus up to 3 bytes
        of padding, a little-endian CDR header, and every string length and
        sequence count equal to the template's. (String NUL terminators are
        not checked.)"""
        return (self.size <= len(raw) <= self.size + 3
                and self._unpack_prefixes(raw) == self._expect)

    # ------------------------------------------------------------------ access
    def new_buffer(self) -> bytearray:
        """A writable copy of the template, to fill and publish as ``bytes(buf)``."""
        return bytearray(self.template)

    def leaf(self, path: str) -> Leaf:
        """The :class:`Leaf` at ``path`` (e.g. ``"cables[1].q.x"``, ``"w_x"``)."""
        try:
            return self._shape.by_path[path]
        except KeyError:
            raise ValueError(f"{self.type_name} has no leaf {path!r}") from None

    def string(self, raw, path: str) -> str:
        """The string leaf ``path`` of ``raw`` (bytes of this layout)."""
        leaf = self.leaf(path)
        if leaf.kind != "string":
            raise ValueError(f"{self.type_name}.{path} is {leaf.kind}, not a string")
        return bytes(raw[leaf.offset:leaf.offset + leaf.count]).decode()

    def set_string(self, buf: bytearray, path: str, value: str) -> None:
        """Write string leaf ``path``; ``value`` must have the layout's byte length."""
        leaf = self.leaf(path)
        data = value.encode()
        if leaf.kind != "string" or len(data) != leaf.count:
            raise ValueError(f"{self.type_name}.{path}: layout has a {leaf.count}-byte "
                             f"{leaf.kind}, got {len(data)} bytes")
        buf[leaf.offset:leaf.offset + leaf.count] = data

    def floats(self, **named: str) -> "Floats":
        """A :class:`Floats` accessor for float64 fields named by path patterns
        (``x0="payload_pose.position"``, ``q="cables[*].q"``); cached."""
        key = ("floats",) + tuple(named.items())
        acc = self._shape.cache.get(key)
        if acc is None:
            acc = self._shape.cache[key] = Floats(self, named)
        return acc

    def scalars(self, *paths: str) -> "Scalars":
        """A :class:`Scalars` accessor for primitive leaves; cached."""
        key = ("scalars",) + paths
        acc = self._shape.cache.get(key)
        if acc is None:
            acc = self._shape.cache[key] = Scalars(self, paths)
        return acc

    @cached_property
    def data_mask(self) -> np.ndarray:
        """Bool per byte of the message: True where it carries data (header,
        length prefixes, leaves, string NULs), False for alignment padding.
        rclpy's serializer leaves padding bytes uninitialized, so rclpy's bytes
        equal rosbags' only where this is True."""
        mask = np.frombuffer(bytes(self._shape.occupied), dtype=bool).copy()
        mask.setflags(write=False)
        return mask

    @cached_property
    def dtype(self) -> np.dtype:
        """A numpy structured dtype with one field per leaf (named by its path,
        at its offset; strings as ``S<n+1>``, i.e. their bytes), itemsize =
        ``size``: ``np.frombuffer(raw, layout.dtype, count=1)[0]``."""
        names, formats, offsets = [], [], []
        for leaf in self.leaves:
            if leaf.kind == "string":
                fmt: Any = f"S{leaf.count + 1}"
            elif leaf.array:
                fmt = (_PRIM[leaf.kind][2], (leaf.count,))
            else:
                fmt = _PRIM[leaf.kind][2]
            names.append(leaf.path)
            formats.append(fmt)
            offsets.append(leaf.offset)
        return np.dtype({"names": names, "formats": formats, "offsets": offsets,
                         "itemsize": self.size})

    # ------------------------------------------------------- path resolution
    def _float_index(self, node, toks: list, path: str) -> np.ndarray:
        """Float64 element indices (into the float64 view at byte 4) of pattern
        ``toks`` under tree ``node``, shaped like the field."""
        if not toks:
            return self._all_floats(node, path)
        tok, rest = toks[0], toks[1:]
        if isinstance(tok, str):
            if not isinstance(node, dict) or tok not in node:
                raise ValueError(f"{self.type_name}: no field {tok!r} in {path!r}")
            return self._float_index(node[tok], rest, path)
        if isinstance(node, _Seq):
            if tok is ...:
                if not node:
                    elem_shape = self._empty_elem_shape(node, rest, path)
                    return np.empty((0,) + elem_shape, dtype=np.intp)
                parts = [self._float_index(e, rest, path) for e in node]
                if any(p.shape != parts[0].shape for p in parts):
                    raise ValueError(f"{self.type_name}: {path!r}: elements of different shapes")
                return np.stack(parts)
            if tok >= len(node):
                raise ValueError(f"{self.type_name}: {path!r}: index {tok} >= {len(node)}")
            return self._float_index(node[tok], rest, path)
        if isinstance(node, Leaf) and node.array and not rest:
            idx = self._all_floats(node, path)
            if tok is ...:
                return idx
            if tok >= node.count:
                raise ValueError(f"{self.type_name}: {path!r}: index {tok} >= {node.count}")
            return idx[tok]
        raise ValueError(f"{self.type_name}: {path!r}: cannot index here")

    def _all_floats(self, node, path: str) -> np.ndarray:
        if isinstance(node, Leaf):
            if node.kind != "float64":
                raise ValueError(f"{self.type_name}: {path!r} includes {node.path} "
                                 f"({node.kind}), not float64")
            first = (node.offset - 4) >> 3
            return np.arange(first, first + node.count) if node.array else np.array(first)
        if isinstance(node, dict):
            parts = [self._all_floats(c, path).reshape(-1) for c in node.values()]
            return np.concatenate(parts) if parts else np.empty(0, dtype=np.intp)
        raise ValueError(f"{self.type_name}: {path!r} names a sequence: use [*] or [i]")

    def _empty_elem_shape(self, node: _Seq, rest: list, path: str) -> tuple:
        """Per-element shape of a pattern over an empty sequence (from a default element)."""
        nt, args = node.elem
        if nt != Nodetype.NAME:
            raise ValueError(f"{self.type_name}: {path!r}: sequence of {args}, not of structs")
        walker = _Walker(typestore())
        tree, _pos = walker.struct(args, _default_message(typestore(), args), "", 0)
        return self._float_index(tree, rest, path).shape

    def _scalar_leaves(self, path: str) -> list[tuple[int, str]]:
        """(offset, kind) of every primitive element named by ``path`` (a
        primitive leaf; an array leaf gives all its elements; ``path[i]`` one)."""
        toks = _tokens(path)
        node: Any = self._shape.tree
        for j, tok in enumerate(toks):
            if isinstance(tok, str) and isinstance(node, dict) and tok in node:
                node = node[tok]
            elif isinstance(tok, int) and isinstance(node, _Seq) and tok < len(node):
                node = node[tok]
            elif (isinstance(tok, int) and isinstance(node, Leaf) and node.array
                  and tok < node.count and j == len(toks) - 1):
                return [(node.offset + tok * _PRIM[node.kind][0], node.kind)]
            else:
                raise ValueError(f"{self.type_name}: no primitive leaf {path!r}")
        if not isinstance(node, Leaf) or node.kind == "string":
            raise ValueError(f"{self.type_name}: {path!r} is not a primitive leaf")
        size = _PRIM[node.kind][0]
        return [(node.offset + i * size, node.kind) for i in range(node.count)]


class Floats:
    """Gather/scatter of named float64 fields of one layout.

    ``index`` is the flat array of float64 element indices (into
    ``np.frombuffer(raw, '<f8', count=n_float, offset=4)``, see :meth:`view`)
    of all fields in the order of ``names``; field ``name`` is
    ``index[slices[name]]`` reshaped to ``shapes[name]``. :meth:`read_flat` /
    :meth:`write_flat` gather/scatter that whole vector in one go (the
    fastest path).

    The accessors do not check the bytes: check :meth:`Layout.matches` (or use
    :meth:`Layout.for_bytes`) first. They work on any bytes of the shape
    (accessors are cached per shape: ``layout`` is the first layout of the
    shape they were made for)."""

    def __init__(self, layout: Layout, named: Mapping[str, str]):
        self.layout = layout
        self.names = tuple(named)
        self.shapes: dict[str, tuple[int, ...]] = {}
        self.slices: dict[str, slice] = {}
        self._dest: dict[str, tuple[np.ndarray, tuple[int, ...]]] = {}
        parts, start = [], 0
        for name, pattern in named.items():
            idx = layout._float_index(layout._shape.tree, _tokens(pattern), pattern)
            idx = idx.astype(np.intp)
            self.shapes[name] = idx.shape
            self.slices[name] = slice(start, start + idx.size)
            self._dest[name] = (idx, idx.shape)      # scatter with the field-shaped index
            start += idx.size
            parts.append(idx.reshape(-1))
        self.index: np.ndarray = np.concatenate(parts) if parts else np.empty(0, np.intp)
        self.index.setflags(write=False)
        self.n_float = layout._shape.n_float
        # read: 1-D fields are plain slices of the gather, others are reshaped
        self._fields = [(name, self.slices[name], self.shapes[name]) for name in self.names]
        self._flat1d = all(len(shape) == 1 for shape in self.shapes.values())

    def view(self, raw) -> np.ndarray:
        """The float64 view of ``raw`` (writable if ``raw`` is a bytearray)."""
        return _frombuffer(raw, _F8, self.n_float, 4)

    def read_flat(self, raw) -> np.ndarray:
        """All fields' values as one new flat array (in ``index`` order)."""
        return _frombuffer(raw, _F8, self.n_float, 4)[self.index]

    def read(self, raw) -> dict[str, np.ndarray]:
        """{name: values shaped like the field}: copies, not views of ``raw``
        (slices of one gathered array)."""
        g = _frombuffer(raw, _F8, self.n_float, 4)[self.index]
        if self._flat1d:
            return {name: g[sl] for name, sl, _shape in self._fields}
        return {name: g[sl].reshape(shape) for name, sl, shape in self._fields}

    def write_flat(self, buf: bytearray, values) -> None:
        """Scatter a flat vector (in ``index`` order) into ``buf``."""
        _frombuffer(buf, _F8, self.n_float, 4)[self.index] = values

    def write(self, buf: bytearray, **values) -> None:
        """Scatter the given fields (arrays, or nested lists, of exactly the
        field's shape) into ``buf``."""
        v = _frombuffer(buf, _F8, self.n_float, 4)
        dest = self._dest
        for name, value in values.items():
            try:
                ix, shape = dest[name]
            except KeyError:
                raise ValueError(f"no field {name!r} (fields: {self.names})") from None
            a = value if type(value) is np.ndarray else np.asarray(value, _F8)
            if a.shape != shape:
                raise ValueError(f"{name}: shape {a.shape}, layout has {shape}")
            v[ix] = a

    def write_all(self, buf: bytearray, values: Mapping[str, Any]) -> None:
        """Scatter every field (a mapping name -> value; all names required)."""
        if len(values) != len(self.names):
            missing = set(self.names) - set(values)
            raise ValueError(f"write_all: missing {sorted(missing)} / extra "
                             f"{sorted(set(values) - set(self.names))}")
        self.write(buf, **values)


class Scalars:
    """Read/write primitive leaves of one layout with precompiled ``struct``\\ s.

    ``read(raw)`` returns the values in the order of ``paths`` (an array leaf
    such as ``m_case`` contributes all its elements, ``m_case[1]`` one) with
    one ``unpack_from``. ``write(buf, *values)`` packs them with one
    ``pack_into`` per run of leaves separated by padding only (``pack_into``
    zeroes pad bytes, so other data in between must not be covered).
    No check of the bytes: see :meth:`Layout.matches`."""

    def __init__(self, layout: Layout, paths: Iterable[str]):
        self.layout = layout
        self.paths = tuple(paths)
        items = [item for p in self.paths for item in layout._scalar_leaves(p)]
        if not items:
            raise ValueError("no leaves")
        order = sorted(range(len(items)), key=lambda i: items[i][0])
        srt = [items[i] for i in order]
        for (o1, k1), (o2, _k2) in zip(srt, srt[1:]):
            if o2 < o1 + _PRIM[k1][0]:
                raise ValueError(f"{layout.type_name}: leaves {self.paths} overlap")
        self.count = len(items)
        occ = layout._shape.occupied
        fmt, runs, cur, run_start, run_fmt, run_n = ["<"], [], None, None, [], 0
        for off, kind in srt:
            size, code, _np = _PRIM[kind]
            if cur is not None:
                fmt.append(f"{off - cur}x" if off > cur else "")
                if any(occ[cur:off]):          # other data in between: close the run
                    runs.append((run_start, struct.Struct("<" + "".join(run_fmt)), run_n))
                    run_start, run_fmt, run_n = off, [], 0
                else:
                    run_fmt.append(f"{off - cur}x" if off > cur else "")
            else:
                run_start = off
            fmt.append(code)
            run_fmt.append(code)
            run_n += 1
            cur = off + size
        runs.append((run_start, struct.Struct("<" + "".join(run_fmt)), run_n))
        self._start = srt[0][0]
        self._unpack = struct.Struct("".join(fmt)).unpack_from
        identity = order == list(range(len(items)))
        self._order = None if identity else tuple(order)        # sorted pos -> caller pos
        self._runs = tuple(runs)
        self.struct_format = "".join(fmt)
        #: for compiled writers: (byte offset, size) of each leaf in the order of ``paths``,
        #: (count, 2) int64, when every leaf is an integer or bool (little-endian two's
        #: complement, as ``struct`` packs them), else None
        self.int_plan: np.ndarray | None = None
        if all(kind not in ("float32", "float64") for _off, kind in items):
            self.int_plan = np.array([(off, _PRIM[kind][0]) for off, kind in items], dtype=np.int64)
            self.int_plan.setflags(write=False)

    def read(self, raw) -> tuple:
        """The values, in the order of ``paths``."""
        vals = self._unpack(raw, self._start)
        if self._order is None:
            return vals
        out = [None] * self.count
        for s, c in enumerate(self._order):
            out[c] = vals[s]
        return tuple(out)

    def write(self, buf: bytearray, *values) -> None:
        """Write the values (in the order of ``paths``) into ``buf``."""
        if len(values) != self.count:
            raise ValueError(f"{self.count} values expected, got {len(values)}")
        if self._order is not None:
            values = tuple(values[c] for c in self._order)
        if len(self._runs) == 1:
            self._runs[0][1].pack_into(buf, self._start, *values)
            return
        i = 0
        for start, st, n in self._runs:
            st.pack_into(buf, start, *values[i:i + n])
            i += n
