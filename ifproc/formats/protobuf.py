"""The protobuf wire format, as much of it as the sample channels use, and their embedded schema.

A message type is a tuple of :class:`Field` (name, number, type); :func:`file_descriptor_set`
turns it into the serialized ``google.protobuf.FileDescriptorSet`` that an MCAP schema record of
encoding ``protobuf`` holds, so that any protobuf decoder (Foxglove, Lichtblick,
``google.protobuf``) decodes the messages from the file alone.  :func:`encode` writes a message in
the canonical proto3 form (fields in number order, zero scalars left out, repeated ``sfixed32``
packed), :func:`decode` reads one back.  Standard library only: no protobuf runtime is needed to
write or read the files.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

VARINT, I64, LEN, I32 = 0, 1, 2, 5  # wire types

# FieldDescriptorProto.Type codes of the kinds used here; 'repeated sfixed32' (packed little-endian
# int32s) is the sample payload.
TYPES = {"int32": 5, "uint32": 13, "uint64": 4, "bool": 8, "string": 9, "repeated sfixed32": 15}
LABEL_OPTIONAL, LABEL_REPEATED = 1, 3


@dataclass(frozen=True)
class Field:
    """One field of a message type: ``kind`` is a key of :data:`TYPES` or ``'repeated sfixed32'``."""

    name: str
    number: int
    kind: str
    doc: str = ""


def varint(v: int) -> bytes:
    """The base-128 varint of `v`; a negative int32 as its 64-bit two's complement (10 bytes)."""
    v &= (1 << 64) - 1
    out = bytearray()
    while v > 0x7F:
        out.append(v & 0x7F | 0x80)
        v >>= 7
    out.append(v)
    return bytes(out)


def _key(number: int, wire: int) -> bytes:
    return varint(number << 3 | wire)


def _len_field(number: int, payload: bytes) -> bytes:
    return _key(number, LEN) + varint(len(payload)) + payload


def encode(fields: tuple[Field, ...], values: dict) -> bytes:
    """A message in canonical proto3 form.  A repeated sfixed32 value is bytes holding the
    little-endian int32s already (the payload is copied, never iterated)."""
    parts = []
    for f in fields:
        v = values.get(f.name)
        if f.kind == "repeated sfixed32":
            if v:
                parts.append(_len_field(f.number, bytes(v)))
        elif v:  # proto3: a zero, False or empty scalar is not written
            parts.append(_len_field(f.number, v.encode()) if f.kind == "string" else _key(f.number, VARINT) + varint(v))
    return b"".join(parts)


def _read_varint(data: memoryview, pos: int, where: str) -> tuple[int, int]:
    v = shift = 0
    while True:
        if pos >= len(data) or shift > 63:
            raise ValueError(f"{where}: a varint runs past the message end")
        b = data[pos]
        pos += 1
        v |= (b & 0x7F) << shift
        shift += 7
        if not b & 0x80:
            return v, pos


def _wire_fields(data: memoryview, where: str) -> Iterator[tuple[int, int, int | memoryview]]:
    pos = 0
    while pos < len(data):
        key, pos = _read_varint(data, pos, where)
        number, wire = key >> 3, key & 7
        if wire == VARINT:
            v, pos = _read_varint(data, pos, where)
            yield number, wire, v
        elif wire == LEN:
            n, pos = _read_varint(data, pos, where)
            if pos + n > len(data):
                raise ValueError(f"{where}: field {number} of {n} bytes runs past the message end")
            yield number, wire, data[pos : pos + n]
            pos += n
        else:
            raise ValueError(f"{where}: field {number} has wire type {wire}, which this message never uses")


def decode(fields: tuple[Field, ...], data: bytes | memoryview, where: str) -> dict:
    """A message back as {name: value}: every field present (zero where absent); a repeated
    sfixed32 field as bytes of little-endian int32s.  ValueError names `where` for anything the
    message type does not allow (an unknown field, a wrong wire type, a cut message)."""
    by_number = {f.number: f for f in fields}
    out = {f.name: b"" if f.kind == "repeated sfixed32" else "" if f.kind == "string" else 0 for f in fields}
    for number, wire, v in _wire_fields(memoryview(data).cast("B"), where):
        f = by_number.get(number)
        if f is None:
            raise ValueError(f"{where}: unknown field number {number}")
        want = LEN if f.kind in ("string", "repeated sfixed32") else VARINT
        if wire != want:
            raise ValueError(f"{where}: field {f.name} has wire type {wire}, expected {want}")
        if f.kind == "repeated sfixed32":
            if len(v) % 4:
                raise ValueError(f"{where}: field {f.name} holds {len(v)} bytes, not whole int32s")
            out[f.name] += bytes(v)  # a packed field may come in several pieces
        elif f.kind == "string":
            out[f.name] = bytes(v).decode()
        elif f.kind == "int32":
            out[f.name] = v - (1 << 64) if v >> 63 else v
        else:
            out[f.name] = bool(v) if f.kind == "bool" else v
    return out


def file_descriptor_set(file_name: str, package: str, messages: dict[str, tuple[Field, ...]]) -> bytes:
    """The serialized FileDescriptorSet of one proto3 file holding `messages` (name -> fields)."""
    types = []
    for name, fields in messages.items():
        body = []
        for f in fields:
            label = LABEL_REPEATED if f.kind.startswith("repeated") else LABEL_OPTIONAL
            fd = (
                _len_field(1, f.name.encode())  # name
                + _key(3, VARINT)
                + varint(f.number)  # number
                + _key(4, VARINT)
                + varint(label)
                + _key(5, VARINT)
                + varint(TYPES[f.kind])  # type
                + _len_field(10, f.name.encode())  # json_name
            )
            body.append(_len_field(2, fd))
        types.append(_len_field(4, _len_field(1, name.encode()) + b"".join(body)))
    fdp = _len_field(1, file_name.encode()) + _len_field(2, package.encode()) + b"".join(types)
    fdp += _len_field(12, b"proto3")  # syntax
    return _len_field(1, fdp)


def proto_source(package: str, messages: dict[str, tuple[Field, ...]]) -> str:
    """The .proto text of `messages`, with each field's doc as a comment (docs/mcap.md shows it)."""
    lines = ['syntax = "proto3";', f"package {package};", ""]
    for name, fields in messages.items():
        lines.append(f"message {name} {{")
        for f in fields:
            lines.append(f"  {f.kind} {f.name} = {f.number};" + (f"  // {f.doc}" if f.doc else ""))
        lines.append("}")
    return "\n".join(lines) + "\n"
