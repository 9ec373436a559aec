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

import os
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg
from rosbags.typesys import get_typestore as _get_typestore
from rosbags.typesys.store import Typestore

from uv_sim_node.core.errors import UvError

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
