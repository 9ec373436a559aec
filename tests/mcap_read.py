"""A small MCAP reader for the tests, from the format's spec (https://mcap.dev/spec).

rosbags' reader takes only the ``ros2`` profile, and Foxglove's ``mcap`` package is not a
dependency. Reads the data section record by record (chunks decompressed with zstd or lz4,
or stored): schemas, channels and messages in file order.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

MAGIC = b"\x89MCAP0\r\n"
_SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _DATA_END = 0x03, 0x04, 0x05, 0x06, 0x0F


@dataclass
class Mcap:
    """What a file holds: ``schemas[id] = (name, encoding, data)``,
    ``channels[id] = (topic, message_encoding, schema_id)``, messages as
    ``(channel_id, log_time_ns, data)`` in file order."""

    profile: str = ""
    schemas: dict[int, tuple[str, str, bytes]] = field(default_factory=dict)
    channels: dict[int, tuple[str, str, int]] = field(default_factory=dict)
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)

    def topic_messages(self, topic: str) -> list[tuple[int, bytes]]:
        """(log time, data) of one topic."""
        ids = {i for i, ch in self.channels.items() if ch[0] == topic}
        return [(t, d) for c, t, d in self.messages if c in ids]

    def schema_of(self, topic: str) -> tuple[str, str, bytes]:
        """The topic's schema (name, encoding, data)."""
        ch = next(ch for ch in self.channels.values() if ch[0] == topic)
        return self.schemas[ch[2]]


def _string(buf: bytes, i: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, i)
    return buf[i + 4 : i + 4 + n].decode(), i + 4 + n


def _records(buf: bytes, out: Mcap) -> None:
    i = 0
    while i < len(buf):
        op = buf[i]
        (length,) = struct.unpack_from("<Q", buf, i + 1)
        body = buf[i + 9 : i + 9 + length]
        i += 9 + length
        if op == _SCHEMA:
            (sid,) = struct.unpack_from("<H", body, 0)
            name, j = _string(body, 2)
            encoding, j = _string(body, j)
            (n,) = struct.unpack_from("<I", body, j)
            out.schemas[sid] = (name, encoding, body[j + 4 : j + 4 + n])
        elif op == _CHANNEL:
            cid, sid = struct.unpack_from("<HH", body, 0)
            topic, j = _string(body, 4)
            encoding, j = _string(body, j)
            out.channels[cid] = (topic, encoding, sid)
        elif op == _MESSAGE:
            cid, _seq, log_time, _pub = struct.unpack_from("<HIQQ", body, 0)
            out.messages.append((cid, log_time, body[22:]))
        elif op == _CHUNK:
            _start, _end, size, _crc = struct.unpack_from("<QQQI", body, 0)
            compression, j = _string(body, 28)
            (n,) = struct.unpack_from("<Q", body, j)
            data = body[j + 8 : j + 8 + n]
            if compression == "zstd":
                from backports import zstd  # noqa: PLC0415

                data = zstd.decompress(data)
            elif compression == "lz4":
                from lz4.frame import decompress  # type: ignore[import-untyped]  # noqa: PLC0415

                data = decompress(data)
            assert len(data) == size, "chunk size"
            _records(data, out)
        elif op == _DATA_END:
            return


def read_mcap(path: Path) -> Mcap:
    """Every schema, channel and message of an MCAP file."""
    buf = path.read_bytes()
    assert buf[:8] == MAGIC, "not an MCAP file"
    assert buf[-8:] == MAGIC, "not a closed MCAP file"
    out = Mcap()
    (length,) = struct.unpack_from("<Q", buf, 9)
    out.profile, _ = _string(buf, 17)
    _records(buf[17 + length :], out)  # the header record: opcode, length, then its body
    return out
