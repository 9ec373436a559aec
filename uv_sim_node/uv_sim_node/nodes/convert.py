"""Conversions between the graph's messages and plain numbers, in one place for every node.

Stamps: ``stamp_ns`` and ``stamp_s`` (``uv_sim_node.core.stamps``: a bag's reader uses them
too) and the way back, ``ns_to_stamp``. Body commands: every source builds its
``uv_msgs/BodyCommand`` with :func:`body_command`, and readers take the wrench back with
:func:`wrench_of`; sequence numbers wrap as uint32 (:func:`next_seq`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time

from uv_msgs.msg import BodyCommand
from uv_sim_node.core.stamps import NS, HasStamp, stamp_ns, stamp_s
from uv_sim_node.core.types import FloatArray

__all__ = [
    "HasStamp",
    "body_command",
    "next_seq",
    "ns_to_stamp",
    "stamp_ns",
    "stamp_s",
    "wrench_of",
]

BODY_FRAME = "base_link_frd"
SEQ_MASK = 0xFFFFFFFF  # BodyCommand.seq is a uint32


def ns_to_stamp(t_ns: int) -> Any:
    """Integer nanoseconds as a ``builtin_interfaces/Time``."""
    sec, nanosec = divmod(int(t_ns), NS)
    return Time(sec=sec, nanosec=nanosec)


def next_seq(seq: int) -> int:
    """The sequence number after ``seq`` (uint32, wrapping to 0)."""
    return (int(seq) + 1) & SEQ_MASK


def body_command(stamp: Any, seq: int, wrench: Sequence[float] | FloatArray, source: str) -> Any:
    """A ``uv_msgs/BodyCommand``: the body wrench [X, Y, Z, K, M, N] (N, N m, FRD) that
    ``source`` demands, stamped (a ``builtin_interfaces/Time``) and numbered."""
    cmd = BodyCommand()
    cmd.header.stamp = stamp
    cmd.header.frame_id = BODY_FRAME
    cmd.seq = int(seq)
    cmd.source = source
    f, m = cmd.wrench.force, cmd.wrench.torque
    f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in wrench)
    return cmd


def wrench_of(msg: Any) -> FloatArray:
    """The body wrench [X, Y, Z, K, M, N] of a ``BodyCommand`` (or a ``geometry_msgs/Wrench``
    holder)."""
    f, m = msg.wrench.force, msg.wrench.torque
    return np.array([f.x, f.y, f.z, m.x, m.y, m.z], dtype=np.float64)
