"""Bags: rosbag2 files in MCAP storage, written and read with ``rosbags`` (no rclpy).

A bag here is what ``ros2 bag record -s mcap`` writes: a directory with ``metadata.yaml``
(rosbag2 format version 9) and one ``<name>.mcap`` file whose channels carry the topic, the
type, the CDR serialization and the offered QoS profiles, and whose schemas carry the full
``ros2msg`` definition of each type (with its dependencies), so ``ros2 bag``, Foxglove and
rosbags read it without the uv_msgs package. Message times are sim time (ns since t = 0 of the
simulation), not the wall clock: see :class:`BagWriter`.

References: rosbag2 metadata format (rosbag2_storage, version 9); MCAP specification
(mcap.dev/spec, ros2 profile); rosbags' ``rosbag2.Writer`` and ``typesys``.
"""

from __future__ import annotations

import fnmatch
import os
import struct
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from types import MappingProxyType, TracebackType
from typing import BinaryIO, Self

from rosbags.interfaces import (
    Connection,
    ConnectionExtRosbag2,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer, WriterError
from rosbags.rosbag2.storage_mcap import McapWriter, get_qos
from rosbags.typesys import Stores, get_types_from_msg
from rosbags.typesys import get_typestore as _get_typestore
from rosbags.typesys.store import Typestore

from uv_sim_node.core.errors import ConfigError, UvError

#: The uv_msgs sources, used when the built package's share directory is not on the path.
_SOURCE_MSG_DIR = Path(__file__).resolve().parents[3] / "uv_msgs" / "msg"


class BagError(UvError):
    """A bag cannot be read or written (missing, corrupt, unknown type); the message says why."""


def _share_dirs() -> list[Path]:
    """``<prefix>/share`` of every prefix on AMENT_PREFIX_PATH (what ament_index searches)."""
    prefixes = os.environ.get("AMENT_PREFIX_PATH", "")
    return [Path(p) / "share" for p in prefixes.split(os.pathsep) if p]


def uv_msgs_dir() -> Path:
    """The directory of uv_msgs' ``.msg`` files: the built package's, else the sources'."""
    for share in _share_dirs():
        candidate = share / "uv_msgs" / "msg"
        if any(candidate.glob("*.msg")):
            return candidate
    return _SOURCE_MSG_DIR


def _register_msg_dir(store: Typestore, package: str, directory: Path) -> None:
    types = {}
    for path in sorted(directory.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"{package}/msg/{path.stem}"))
    store.register(types)


def typestore() -> Typestore:
    """A fresh rosbags typestore: the standard ROS 2 Jazzy types plus every uv_msgs message.

    The uv_msgs definitions are read from their ``.msg`` files, so their RIHS01 type hashes
    equal those of the built interfaces (checked in the tests) and a bag's schemas are the
    definitions the graph runs with.
    """
    store = _get_typestore(Stores.ROS2_JAZZY)
    _register_msg_dir(store, "uv_msgs", uv_msgs_dir())
    return store


def ensure_type(store: Typestore, msgtype: str) -> bool:
    """Make ``msgtype`` (``pkg/msg/Name``) known to ``store`` if it is not yet; True if known.

    Unknown types (a package outside Jazzy's standard set and uv_msgs) are looked up as
    ``share/<pkg>/msg/<Name>.msg`` on AMENT_PREFIX_PATH, with their dependencies.
    """
    seen: set[str] = set()

    def known(name: str) -> bool:
        return name in store.fielddefs

    def add(name: str) -> bool:
        if known(name):
            return True
        if name in seen:
            return False
        seen.add(name)
        parts = name.split("/")
        if len(parts) != 3 or parts[1] != "msg":
            return False
        package, _, leaf = parts
        for share in _share_dirs():
            path = share / package / "msg" / f"{leaf}.msg"
            if path.is_file():
                types = get_types_from_msg(path.read_text(), name)
                store.register(types)
                break
        else:
            return False
        return all(add(dep) for dep in _dependencies(store, name))

    try:
        return add(msgtype)
    except Exception:  # rosbags' parser errors have no common base class
        return False


def _dependencies(store: Typestore, msgtype: str) -> list[str]:
    """The message types ``msgtype``'s fields refer to (names, possibly still unknown)."""
    out: list[str] = []
    _consts, fields = store.fielddefs[msgtype]
    for _fname, desc in fields:
        # rosbags' field encoding: (NAME, type) or (ARRAY | SEQUENCE, ((kind, type), n))
        inner = desc[1][0] if int(desc[0]) in {3, 4} else desc
        if int(inner[0]) == 2:
            out.append(str(inner[1]))
    return out


# -- selection, QoS, clock ------------------------------------------------------------------


@dataclass(frozen=True)
class TopicFilter:
    """Which topics a recorder takes or a player plays.

    Patterns are exact names or shell globs (``/surface/*``); an empty ``include`` means every
    topic. ``exclude`` wins over ``include``.
    """

    include: tuple[str, ...] = ()
    exclude: tuple[str, ...] = ()

    def selects(self, topic: str) -> bool:
        """Whether ``topic`` is recorded or played: included (or no include) and not excluded."""

        def hit(patterns: tuple[str, ...]) -> bool:
            return any(fnmatch.fnmatchcase(topic, p) for p in patterns)

        return (not self.include or hit(self.include)) and not hit(self.exclude)


def make_qos(*, reliable: bool = True, transient_local: bool = False, depth: int = 1000) -> Qos:
    """A rosbags QoS profile (what the bag's ``offered_qos_profiles`` carry)."""
    zero = QosTime(0, 0)
    return Qos(
        QosHistory.KEEP_LAST,
        depth,
        QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
        zero,
        zero,
        QosLiveliness.AUTOMATIC,
        zero,
        False,
    )


@dataclass(frozen=True)
class RecordingQos:
    """The QoS a recorder subscribes with, matched to every publisher of a topic."""

    reliable: bool
    transient_local: bool


def recording_qos(offered: Sequence[Qos]) -> RecordingQos:
    """Subscribe reliable / transient-local only if *every* publisher offers it.

    A DDS reader that requests more than a writer offers (reliable from a best-effort writer,
    transient-local from a volatile one) is incompatible with it and receives nothing from it;
    a best-effort, volatile reader matches every writer. This is rosbag2's rule for
    ``ros2 bag record`` (rosbag2_transport's adapted QoS).
    """
    if not offered:
        return RecordingQos(reliable=True, transient_local=False)
    return RecordingQos(
        reliable=all(q.reliability == QosReliability.RELIABLE for q in offered),
        transient_local=all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered),
    )


def clock_ns(cdr: bytes) -> int:
    """The time (ns) in a serialized rosgraph_msgs/Clock: CDR header, then int32 sec, uint32 ns.

    Raises:
        BagError: not a CDR-encoded Clock.

    References: OMG DDS-XTypes 7.6 (CDR encapsulation header: 0x0000 big, 0x0001 little endian).
    """
    if len(cdr) < 12 or cdr[0] != 0 or cdr[1] not in {0, 1}:
        raise BagError(f"not a serialized rosgraph_msgs/Clock ({len(cdr)} bytes)")
    sec, nanosec = struct.unpack_from("<iI" if cdr[1] == 1 else ">iI", cdr, 4)
    return int(sec) * 1_000_000_000 + int(nanosec)


def parse_remaps(entries: Sequence[str]) -> dict[str, str]:
    """``["/from:=/to", ...]`` as a mapping (an empty entry is ignored).

    Raises:
        ConfigError: an entry without ``:=`` or with an empty side.
    """
    out: dict[str, str] = {}
    for entry in entries:
        if not entry:
            continue
        src, sep, dst = entry.partition(":=")
        if not sep or not src.strip() or not dst.strip():
            raise ConfigError("remap", "entries must look like /from:=/to", entry)
        out[src.strip()] = dst.strip()
    return out


def parse_counts(name: str, entries: Sequence[str]) -> dict[str, int]:
    """``["/topic=N", ...]`` (subscriber counts to wait for) as a mapping.

    Raises:
        ConfigError: an entry that is not ``/topic=N`` with a whole N >= 0.
    """
    out: dict[str, int] = {}
    for entry in entries:
        if not entry:
            continue
        topic, sep, count = entry.rpartition("=")
        if not sep or not topic or not count.isdigit():
            raise ConfigError(name, "entries must look like /topic=N", entry)
        out[topic] = int(count)
    return out


# -- writing -----------------------------------------------------------------------------------

#: Bytes of messages per MCAP chunk. A chunk is held in memory until it is full (or flushed),
#: so this and the flush period bound what an abrupt kill loses; rosbags' own limit is 1 MiB.
DEFAULT_CHUNK_SIZE = 256 * 1024
MAX_CHUNK_SIZE = 2**20


class _ChunkedMcap(McapWriter):
    """rosbags' MCAP storage with a chunk size of its own and a flush."""

    chunk_size = DEFAULT_CHUNK_SIZE

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        super().write(connection, timestamp, data)
        if self.chunk.bio.tell() >= self.chunk_size:
            self.close_chunk()

    def flush(self) -> None:
        if self.chunk.msgs:
            self.close_chunk()
        self.bio.flush()


def _chunked_writer(chunk_size: int) -> type[Writer]:
    """A rosbags Writer whose MCAP chunks close at ``chunk_size`` bytes and on ``flush``."""
    storage = type("_Storage", (_ChunkedMcap,), {"chunk_size": chunk_size})
    return type(
        "_Writer", (Writer,), {"STORAGE_PLUGINS": MappingProxyType({StoragePlugin.MCAP: storage})}
    )


class BagWriter:
    """A rosbag2 bag (MCAP, metadata version 9) of serialized messages, by topic name.

    Times are sim time: ``write`` takes the stamp (ns) of the newest ``/clock`` at reception
    (0 before the first one), which is also what ``ros2 bag record --use-sim-time`` stores.
    The wall-clock time of the recording goes into the metadata's ``custom_data``.

    Args:
        path: the bag directory to create (must not exist).
        store: the typestore giving each type's definition and RIHS01 hash
            (:func:`typestore`).
        chunk_size: bytes of messages per MCAP chunk (<= 1 MiB).
        custom_data: string pairs for metadata.yaml's ``custom_data``.

    Raises:
        BagError: the path exists or cannot be created, or a bad chunk size.
    """

    def __init__(
        self,
        path: Path | str,
        *,
        store: Typestore,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        custom_data: Mapping[str, str] | None = None,
    ) -> None:
        if not 0 < chunk_size <= MAX_CHUNK_SIZE:
            raise ConfigError("chunk_size", f"must be in 1..{MAX_CHUNK_SIZE} bytes", chunk_size)
        self.path = Path(path)
        self.store = store
        try:
            self._writer = _chunked_writer(chunk_size)(
                self.path, version=9, storage_plugin=StoragePlugin.MCAP
            )
        except WriterError:
            raise BagError(f"{self.path}: exists already; a bag is never overwritten") from None
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(key, value)
        try:
            self._writer.open()
        except (OSError, WriterError) as exc:
            raise BagError(f"{self.path}: cannot create the bag: {exc}") from None
        self._connections: dict[str, Connection] = {}
        self.counts: dict[str, int] = {}
        self.closed = False

    def has_topic(self, topic: str) -> bool:
        """Whether ``topic`` has been declared with :meth:`add_topic`."""
        return topic in self._connections

    def add_topic(self, topic: str, msgtype: str, offered_qos: Sequence[Qos] = ()) -> None:
        """Declare a topic (once) with its type and the QoS its publishers offer.

        Raises:
            BagError: the type is unknown to the typestore (and not found on the path).
        """
        if topic in self._connections:
            return
        if not ensure_type(self.store, msgtype):
            raise BagError(f"{topic}: type {msgtype} has no definition in the typestore")
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self.store, offered_qos_profiles=list(offered_qos)
        )
        self.counts[topic] = 0

    def set_custom_data(self, key: str, value: str) -> None:
        """Set one ``custom_data`` pair of metadata.yaml (written at :meth:`close`)."""
        self._writer.set_custom_data(key, value)

    def write(self, topic: str, data: bytes | memoryview, sim_ns: int) -> None:
        """Append one serialized (CDR) message of a declared topic at ``sim_ns``."""
        self._writer.write(self._connections[topic], max(0, int(sim_ns)), data)
        self.counts[topic] += 1

    def flush(self) -> None:
        """Close the pending chunk and hand the file to the OS: a kill loses nothing before."""
        storage = self._writer.storage
        if isinstance(storage, _ChunkedMcap):
            storage.flush()

    def close(self) -> None:
        """Write the MCAP summary and footer and metadata.yaml (idempotent)."""
        if self.closed:
            return
        self.closed = True
        self._writer.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


# -- reading -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class TopicSummary:
    """One topic of a bag."""

    name: str
    msgtype: str
    count: int
    offered_qos: tuple[Qos, ...] = ()


@dataclass(frozen=True)
class BagSummary:
    """What ``bag_info`` prints (times in s of sim time)."""

    path: Path
    storage: str
    files: tuple[str, ...]
    size_bytes: int
    message_count: int
    start: float
    end: float
    topics: tuple[TopicSummary, ...]
    custom_data: Mapping[str, str] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """s of sim time from the first message to the last (never negative)."""
        return max(0.0, self.end - self.start)


def _mcap_files(path: Path) -> list[Path]:
    return sorted(path.glob("*.mcap")) if path.is_dir() else [path]


def _open_reader(path: Path | str) -> Reader:
    """A rosbags Reader, opened; every failure becomes one BagError naming the bag."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag")
    if path.is_dir() and not (path / "metadata.yaml").exists():
        if any(path.glob("*.mcap")):
            raise BagError(
                f"{path}: no metadata.yaml: the recording was not closed (killed?); "
                f"bag_info {path} --recover OUT rebuilds a bag from its complete chunks"
            )
        raise BagError(f"{path}: not a bag (no metadata.yaml)")
    try:
        reader = Reader(path)
        reader.open()
    except (ReaderError, OSError, KeyError, ValueError, struct.error) as exc:
        why = " ".join(str(exc).split())[:300]  # one line: YAML errors span several
        hint = ""
        if any(_mcap_files(path)) and "end magic" in why:
            hint = f"; if its recorder was killed, bag_info {path} --recover OUT rebuilds it"
        raise BagError(f"{path}: not a readable bag: {why}{hint}") from None
    return reader


def summarize(path: Path | str) -> BagSummary:
    """Topics, types, counts, duration and sim-time span of a bag, from its index.

    Raises:
        BagError: missing, unfinished (no metadata.yaml) or corrupt bag.
    """
    path = Path(path)
    reader = _open_reader(path)
    try:
        topics = tuple(
            TopicSummary(
                name,
                info.msgtype or "?",
                info.msgcount,
                tuple(
                    q
                    for c in info.connections
                    if isinstance(c.ext, ConnectionExtRosbag2)
                    for q in c.ext.offered_qos_profiles
                ),
            )
            for name, info in sorted(reader.topics.items())
        )
        count = reader.message_count
        start = reader.start_time if count else 0
        end = reader.end_time if count else 0
        storage = "mcap" if all(f.suffix == ".mcap" for f in _mcap_files(path)) else "?"
        custom = dict(reader.storage.metadata.custom or {})
    except (ReaderError, KeyError, ValueError, struct.error) as exc:
        raise BagError(f"{path}: not a readable bag: {exc}") from None
    finally:
        reader.close()
    files = _mcap_files(path)
    # rosbags' end_time is one ns after the newest message
    return BagSummary(
        path=path,
        storage=storage,
        files=tuple(f.name for f in files),
        size_bytes=sum(f.stat().st_size for f in (path.iterdir() if path.is_dir() else [path])),
        message_count=count,
        start=start * 1e-9,
        end=max(start, end - 1) * 1e-9,
        topics=topics,
        custom_data=custom,
    )


def format_summary(summary: BagSummary) -> str:
    """The summary as ``ros2 bag info`` lays it out (times in s of sim time)."""
    width = max([len(t.name) for t in summary.topics] + [5])
    twidth = max([len(t.msgtype) for t in summary.topics] + [4])
    lines = [
        f"Bag:          {summary.path}",
        f"Files:        {', '.join(summary.files)}",
        f"Storage:      {summary.storage} (rosbag2, CDR)",
        f"Size:         {_size(summary.size_bytes)}",
        f"Duration:     {summary.duration:.3f} s (sim time)",
        f"Start:        {summary.start:.3f} s",
        f"End:          {summary.end:.3f} s",
        f"Messages:     {summary.message_count}",
        f"Topics:       {len(summary.topics)}",
    ]
    for t in summary.topics:
        rate = f"{t.count / summary.duration:8.1f} Hz" if summary.duration > 0 else ""
        lines.append(f"  {t.name:<{width}}  {t.msgtype:<{twidth}}  {t.count:>8}  {rate}".rstrip())
    return "\n".join(lines)


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB"):
        if n < 1024 or unit == "MiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n = n / 1024  # type: ignore[assignment]
    return f"{n} B"


class BagReader:
    """The topics and the time-ordered serialized messages of a bag (a context manager).

    Args:
        path: the bag directory (with its metadata.yaml).

    Raises:
        BagError: missing, unfinished or corrupt bag.
    """

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        self._reader = _open_reader(self.path)
        self.topics: dict[str, TopicSummary] = {}
        for name, info in self._reader.topics.items():
            qos = tuple(
                q
                for c in info.connections
                if isinstance(c.ext, ConnectionExtRosbag2)
                for q in c.ext.offered_qos_profiles
            )
            self.topics[name] = TopicSummary(name, info.msgtype or "?", info.msgcount, qos)

    @property
    def start_ns(self) -> int:
        """ns of sim time of the first message (0 for an empty bag)."""
        return int(self._reader.start_time) if self._reader.message_count else 0

    def messages(self, topics: Sequence[str] | None = None) -> Iterator[tuple[str, int, bytes]]:
        """(topic, sim time ns, CDR bytes) in time order, of ``topics`` (None: all)."""
        wanted = set(self.topics if topics is None else topics)
        conns = [c for c in self._reader.connections if c.topic in wanted]
        if not conns:
            return
        try:
            for conn, timestamp, data in self._reader.messages(connections=conns):
                yield conn.topic, int(timestamp), bytes(data)
        except (ReaderError, struct.error, ValueError) as exc:
            raise BagError(f"{self.path}: corrupt bag: {exc}") from None

    def close(self) -> None:
        """Close the bag's files."""
        self._reader.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


# -- recovery of an unfinished recording -------------------------------------------------------

_MAGIC = b"\x89MCAP0\r\n"
_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 0x03, 0x04, 0x05, 0x06


@dataclass
class _Scan:
    schemas: dict[int, tuple[str, str, str]] = field(default_factory=dict)  # name, enc, data
    channels: dict[int, tuple[str, int, bytes]] = field(default_factory=dict)  # topic, schema
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)  # channel, log, data
    complete_chunks: int = 0
    truncated_bytes: int = 0


def _read_str(bio: BinaryIO) -> str:
    (n,) = struct.unpack("<I", bio.read(4))
    return bio.read(n).decode()


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        from backports import zstd  # noqa: PLC0415  (only for compressed bags)

        return bytes(zstd.decompress(data))
    if compression == "lz4":
        from lz4.frame import decompress  # type: ignore[import-untyped]  # noqa: PLC0415

        return bytes(decompress(data))
    raise BagError(f"unsupported MCAP chunk compression {compression!r}")


def _scan_records(data: bytes, scan: _Scan, *, top: bool) -> None:
    """Collect schemas, channels and messages from a run of MCAP records (spec: Records)."""
    pos = 0
    while pos + 9 <= len(data):
        op = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        body = data[pos + 9 : pos + 9 + length]
        if len(body) < length:
            scan.truncated_bytes = len(data) - pos
            return
        pos += 9 + length
        bio = BytesIO(body)
        if op == _OP_SCHEMA:
            (sid,) = struct.unpack("<H", bio.read(2))
            name, enc = _read_str(bio), _read_str(bio)
            scan.schemas[sid] = (name, enc, _read_str(bio))
        elif op == _OP_CHANNEL:
            cid, sid = struct.unpack("<HH", bio.read(4))
            topic, _enc = _read_str(bio), _read_str(bio)
            (mlen,) = struct.unpack("<I", bio.read(4))
            scan.channels[cid] = (topic, sid, bio.read(mlen))
        elif op == _OP_MESSAGE:
            cid, _seq, log_time, _pub = struct.unpack_from("<HIQQ", body)
            scan.messages.append((cid, log_time, body[22:]))
        elif op == _OP_CHUNK and top:
            _start, _end, size, _crc = struct.unpack("<QQQI", bio.read(28))
            compression = _read_str(bio)
            (clen,) = struct.unpack("<Q", bio.read(8))
            _scan_records(_decompress(bio.read(clen), compression, size), scan, top=False)
            scan.complete_chunks += 1
    if top and pos < len(data):
        scan.truncated_bytes = len(data) - pos


@dataclass(frozen=True)
class Recovery:
    """What :func:`recover` found in an unfinished recording."""

    messages: int
    complete_chunks: int
    truncated_bytes: int
    counts: Mapping[str, int]


def recover(src: Path | str, dst: Path | str, *, store: Typestore | None = None) -> Recovery:
    """Rebuild a closed bag at ``dst`` from the complete chunks of an unfinished one.

    A recorder killed abruptly (SIGKILL, power loss) leaves an MCAP file without its summary
    and footer and no metadata.yaml. Every complete chunk record is intact (a chunk is written
    in one piece when it closes); the chunk being filled, and any partly written record at the
    end, are lost.

    Raises:
        BagError: ``src`` has no MCAP file, or it does not start with the MCAP magic.
    """
    src = Path(src)
    files = _mcap_files(src) if src.exists() else []
    if not files:
        raise BagError(f"{src}: no .mcap file to recover")
    data = files[0].read_bytes()
    if not data.startswith(_MAGIC):
        raise BagError(f"{files[0]}: not an MCAP file (bad magic)")
    scan = _Scan()
    _scan_records(data[len(_MAGIC) :], scan, top=True)
    store = store or typestore()
    counts: dict[str, int] = {}
    with BagWriter(dst, store=store, custom_data={"recovered_from": str(src)}) as out:
        for cid, log_time, payload in scan.messages:
            topic, sid, meta = scan.channels[cid]
            name, _enc, text = scan.schemas[sid]
            if not out.has_topic(topic):
                if name not in store.fielddefs:
                    store.register(get_types_from_msg(text, name))
                out.add_topic(topic, name, get_qos(meta))
            out.write(topic, payload, log_time)
            counts[topic] = counts.get(topic, 0) + 1
    return Recovery(len(scan.messages), scan.complete_chunks, scan.truncated_bytes, counts)
