"""A small protobuf reader for the tests: Foxglove's messages decoded from their own schemas.

The Foxglove SDK's message classes cannot be read back (they only encode), and the protobuf
package is not a dependency. A client of the Foxglove WebSocket protocol gets each channel's
schema as a ``FileDescriptorSet`` (protobuf's own self-description); this module reads that
set and then decodes messages with it, field names and all, from the wire format alone
(https://protobuf.dev/programming-guides/encoding/). It is the test's independent reading of
what the app would see, written against the protobuf spec and not against the SDK.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

_DOUBLE, _FLOAT, _INT64, _UINT64, _INT32, _FIXED64, _FIXED32, _BOOL = 1, 2, 3, 4, 5, 6, 7, 8
_STRING, _MESSAGE, _BYTES, _UINT32, _ENUM, _SFIXED32, _SFIXED64 = 9, 11, 12, 13, 14, 15, 16
_SINT32, _SINT64 = 17, 18
_REPEATED = 3


def _varint(buf: bytes, i: int) -> tuple[int, int]:
    out = shift = 0
    while True:
        b = buf[i]
        i += 1
        out |= (b & 0x7F) << shift
        shift += 7
        if b < 0x80:
            return out, i


def wire_fields(buf: bytes) -> Iterator[tuple[int, int, Any]]:
    """(field number, wire type, raw value) of every field of one message, in order."""
    i = 0
    value: Any
    while i < len(buf):
        key, i = _varint(buf, i)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(buf, i)
        elif wire == 1:
            value, i = buf[i : i + 8], i + 8
        elif wire == 2:
            n, i = _varint(buf, i)
            value, i = buf[i : i + n], i + n
        elif wire == 5:
            value, i = buf[i : i + 4], i + 4
        else:
            raise ValueError(f"wire type {wire} not supported")
        yield number, wire, value


@dataclass(frozen=True)
class Field:
    """One field of a message type, from its descriptor."""

    name: str
    type: int
    repeated: bool
    type_name: str


def read_descriptor_set(data: bytes) -> dict[str, dict[int, Field]]:
    """``{".pkg.Message": {number: Field}}`` of every message type in a FileDescriptorSet."""
    types: dict[str, dict[int, Field]] = {}

    def message(buf: bytes, scope: str) -> None:
        name, fields, nested = "", {}, []
        for number, _wire, value in wire_fields(buf):
            if number == 1:
                name = value.decode()
            elif number == 2:
                f = {n: v for n, _w, v in wire_fields(value)}
                fields[f[3]] = Field(f[1].decode(), f[5], f.get(4) == _REPEATED,
                                     f.get(6, b"").decode())  # fmt: skip
            elif number == 3:
                nested.append(value)
        full = f"{scope}.{name}"
        types[full] = fields
        for inner in nested:
            message(inner, full)

    for number, _wire, file in wire_fields(data):
        if number != 1:
            continue
        package, messages = "", []
        for n, _w, value in wire_fields(file):
            if n == 2:
                package = value.decode()
            elif n == 4:
                messages.append(value)
        for m in messages:
            message(m, f".{package}" if package else "")
    return types


def _scalar(kind: int, wire: int, value: Any) -> Any:
    if kind == _DOUBLE:
        return struct.unpack("<d", value)[0]
    if kind == _FLOAT:
        return struct.unpack("<f", value)[0]
    if kind in (_FIXED64, _SFIXED64):
        return struct.unpack("<Q" if kind == _FIXED64 else "<q", value)[0]
    if kind in (_FIXED32, _SFIXED32):
        return struct.unpack("<I" if kind == _FIXED32 else "<i", value)[0]
    if kind == _BOOL:
        return bool(value)
    if kind in (_SINT32, _SINT64):
        return (value >> 1) ^ -(value & 1)
    if kind in (_INT32, _INT64) and value >= 1 << 63:
        return value - (1 << 64)
    return value


def _packed(kind: int, buf: bytes) -> list[Any]:
    if kind in (_DOUBLE, _FIXED64, _SFIXED64):
        return [_scalar(kind, 1, buf[i : i + 8]) for i in range(0, len(buf), 8)]
    if kind in (_FLOAT, _FIXED32, _SFIXED32):
        return [_scalar(kind, 5, buf[i : i + 4]) for i in range(0, len(buf), 4)]
    out, i = [], 0
    while i < len(buf):
        v, i = _varint(buf, i)
        out.append(_scalar(kind, 0, v))
    return out


def decode(types: dict[str, dict[int, Field]], type_name: str, buf: bytes) -> dict[str, Any]:
    """One message as a dict (absent fields absent: proto3's defaults are 0, "" and [])."""
    fields = types[type_name if type_name.startswith(".") else f".{type_name}"]
    out: dict[str, Any] = {}
    for number, wire, value in wire_fields(buf):
        f = fields.get(number)
        if f is None:
            continue
        if f.type == _MESSAGE:
            item: Any = decode(types, f.type_name, value)
        elif f.type == _STRING:
            item = value.decode()
        elif f.type == _BYTES:
            item = bytes(value)
        elif wire == 2:  # packed repeated scalars
            out.setdefault(f.name, []).extend(_packed(f.type, value))
            continue
        else:
            item = _scalar(f.type, wire, value)
        if f.repeated:
            out.setdefault(f.name, []).append(item)
        else:
            out[f.name] = item
    return out


def stamp_ns(msg: dict[str, Any], key: str = "timestamp") -> int:
    """ns of a decoded google.protobuf.Timestamp field."""
    t = msg.get(key, {})
    return int(t.get("seconds", 0)) * 1_000_000_000 + int(t.get("nanos", 0))
