"""The per-tick record's binary encoding: protobuf with a layout fixed for the whole run.

Every field of a :class:`~fistool.records.RecordLayout` is written, every tick, as a 4-byte
protobuf value (``float`` or ``sfixed32``; arrays packed), so a run's messages all have the same
length and their values sit at the same byte offsets. Encoding a tick is then one copy of a
template and one scatter of ``4 x size`` bytes, and decoding a whole log is one gather
(:func:`decode_payloads`), with no per-message parsing. The bytes are ordinary protobuf: the
schema is a ``FileDescriptorSet`` generated from the layout (:func:`file_descriptor_set`), which
Foxglove, ``mcap-protobuf-support`` and any protobuf library decode without fistool.

Why protobuf and 32-bit values: a 500 Hz go1 log is 14-15 MB per simulated minute against 42 as
JSON (``benchmarks/bench_log.py``); float32 keeps 7 significant digits (a position 100 m out to
8 micrometres), beyond what the simulator's contact model resolves.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from fistool.records import Field, RecordLayout, identifier

PACKAGE = "fistool"
_WIRE_I32 = 5
_WIRE_LEN = 2


def _varint(n: int) -> bytes:
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def _tag(number: int, wire: int) -> bytes:
    return _varint((number << 3) | wire)


def _type_name(part: str) -> str:
    ident = identifier(part)
    return ident[0].upper() + ident[1:] + "Msg"


class _Node:
    """One message of the schema: its fields in order (leaves and child messages)."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.children: dict[str, _Node | Field] = {}


def _tree(layout: RecordLayout) -> _Node:
    root = _Node("")
    for f in layout.fields:
        node = root
        *parents, leaf = f.name.split(".")
        for p in parents:
            nxt = node.children.setdefault(p, _Node(p))
            assert isinstance(nxt, _Node)
            node = nxt
        node.children[leaf] = f
    return root


def _encode_node(node: _Node, slots: dict[str, list[int]]) -> bytearray:
    """The node's bytes (zeros in value slots); ``slots[field]`` gets their offsets in them."""
    out = bytearray()
    for number, child in enumerate(node.children.values(), start=1):
        if isinstance(child, Field):
            if child.count:
                out += _tag(number, _WIRE_LEN) + _varint(4 * child.count)
                slots[child.name] = [len(out) + 4 * i for i in range(child.count)]
                out += bytes(4 * child.count)
            else:
                out += _tag(number, _WIRE_I32)
                slots[child.name] = [len(out)]
                out += bytes(4)
        else:
            inner: dict[str, list[int]] = {}
            body = _encode_node(child, inner)
            out += _tag(number, _WIRE_LEN) + _varint(len(body))
            base = len(out)
            for name, offs in inner.items():
                slots[name] = [base + o for o in offs]
            out += body
    return out


class TickEncoder:
    """Encodes records of ``layout`` (each a ``(size,)`` float array in layout order)."""

    def __init__(self, layout: RecordLayout) -> None:
        self.layout = layout
        slots: dict[str, list[int]] = {}
        self.template = np.frombuffer(bytes(_encode_node(_tree(layout), slots)), np.uint8).copy()
        starts = [o for f in layout.fields for o in slots[f.name]]  # layout (column) order
        self.value_bytes = (np.array(starts)[:, None] + np.arange(4)).ravel()
        self.ints = layout.int_columns
        self._vals = np.zeros(layout.size, dtype="<f4")
        self._starts = np.array(starts, dtype=np.intp)  # each value's first byte
        self._is_int = np.zeros(layout.size, dtype=bool)
        self._is_int[self.ints] = True
        # Compiled, and imported here: the reader decodes with numpy alone, and importing
        # numba would add half a second to every `fistool analyze`.
        from fistool.log._scatter import scatter_rows

        self._scatter_rows = scatter_rows
        self._block = np.zeros((0, self.length), dtype=np.uint8)

    @property
    def length(self) -> int:
        """Bytes per message."""
        return len(self.template)

    def encode(self, values: NDArray[np.float64]) -> bytes:
        """One record's message."""
        return self.encode_rows(values[None])[0].tobytes()

    def encode_rows(self, rows: NDArray[np.float64]) -> NDArray[np.uint8]:
        """``(N, length)`` messages of ``(N, size)`` records (rows valid until the next call)."""
        n = rows.shape[0]
        if self._block.shape[0] < n:
            self._block = np.tile(self.template, (n, 1))
        block = self._block[:n]
        self._scatter_rows(rows, self._is_int, self._starts, self._vals, block)
        return block


def decode_payloads(layout: RecordLayout, payloads: list[bytes]) -> NDArray[np.float64]:
    """``(N, size)`` values of ``N`` messages written by :class:`TickEncoder` for ``layout``.

    Raises:
        ValueError: a message is not of this layout (length or framing bytes differ).
    """
    enc = TickEncoder(layout)
    n, L = len(payloads), enc.length
    if not n:
        return np.zeros((0, layout.size))
    raw = b"".join(payloads)
    if len(raw) != n * L or any(len(p) != L for p in payloads):
        raise ValueError("a message's length differs from its layout's")
    arr = np.frombuffer(raw, np.uint8).reshape(n, L)
    frame = np.ones(L, bool)
    frame[enc.value_bytes] = False
    if not (arr[:, frame] == enc.template[frame]).all():
        raise ValueError("a message's framing bytes differ from its layout's")
    raw4 = np.ascontiguousarray(arr[:, enc.value_bytes])
    with np.errstate(invalid="ignore"):  # an int's bits may read as a NaN float: replaced below
        vals = raw4.view("<f4").astype(np.float64)
    if len(enc.ints):
        vals[:, enc.ints] = raw4.view("<i4")[:, enc.ints]
    return vals


def file_descriptor_set(layout: RecordLayout, message: str) -> bytes:
    """The protobuf schema of ``layout`` as a serialized ``FileDescriptorSet``; the top message
    is ``{PACKAGE}.{message}``. Units and meanings travel with the layout itself (the channel's
    metadata), since descriptors hold no per-field documentation without source files."""
    from google.protobuf import descriptor_pb2

    fdp = descriptor_pb2.FileDescriptorProto(
        name=f"{PACKAGE}/{message}.proto", package=PACKAGE, syntax="proto3"
    )
    F = descriptor_pb2.FieldDescriptorProto

    def build(node: _Node, msg: Any, full: str) -> None:
        for number, (key, child) in enumerate(node.children.items(), start=1):
            name = identifier(key)
            if isinstance(child, Field):
                f = msg.field.add(
                    name=name,
                    number=number,
                    type=F.TYPE_SFIXED32 if child.kind == "int" else F.TYPE_FLOAT,
                    label=F.LABEL_REPEATED if child.count else F.LABEL_OPTIONAL,
                    json_name=key,
                )
                if child.count:
                    f.options.packed = True
            else:
                tname = _type_name(key)
                sub = msg.nested_type.add(name=tname)
                build(child, sub, f"{full}.{tname}")
                msg.field.add(
                    name=name,
                    number=number,
                    type=F.TYPE_MESSAGE,
                    type_name=f"{full}.{tname}",
                    label=F.LABEL_OPTIONAL,
                    json_name=key,
                )

    top = fdp.message_type.add(name=message)
    build(_tree(layout), top, f".{PACKAGE}.{message}")
    return descriptor_pb2.FileDescriptorSet(file=[fdp]).SerializeToString()
