"""Conversions between the graph's messages and plain numbers, in one place for every node.

Sim time travels as ``builtin_interfaces/Time`` stamps; the cores work in integer ns (rounds,
samples: exact) or float seconds. Every node converts through these functions.
"""

from __future__ import annotations

from typing import Any, Protocol

from builtin_interfaces.msg import Time

__all__ = ["HasStamp", "ns_to_stamp", "stamp_ns", "stamp_s"]

NS = 1_000_000_000


class HasStamp(Protocol):
    """A ``builtin_interfaces/Time``: whole seconds and nanoseconds."""

    sec: int
    nanosec: int


def stamp_ns(stamp: HasStamp) -> int:
    """A stamp in integer nanoseconds."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def stamp_s(stamp: HasStamp) -> float:
    """A stamp in seconds."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def ns_to_stamp(t_ns: int) -> Any:
    """Integer nanoseconds as a ``builtin_interfaces/Time``."""
    sec, nanosec = divmod(int(t_ns), NS)
    return Time(sec=sec, nanosec=nanosec)
