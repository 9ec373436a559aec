"""Sim time as the graph's messages carry it, without ROS: stamps to numbers.

A ``builtin_interfaces/Time`` (rclpy's, or the one rosbags reads back from a bag) is whole
seconds and nanoseconds; the cores work in integer ns (rounds, samples: exact) or float
seconds. Every node and every reader of a bag converts here (the nodes through
``uv_sim_node.nodes.convert``, which adds the way back).
"""

from __future__ import annotations

from typing import Protocol

__all__ = ["NS", "HasStamp", "stamp_ns", "stamp_s"]

NS = 1_000_000_000
"""Nanoseconds per second."""


class HasStamp(Protocol):
    """A ``builtin_interfaces/Time``: whole seconds and nanoseconds."""

    @property
    def sec(self) -> int:
        """Whole seconds."""

    @property
    def nanosec(self) -> int:
        """Nanoseconds, in [0, 1e9)."""


def stamp_ns(stamp: HasStamp) -> int:
    """A stamp in integer nanoseconds."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def stamp_s(stamp: HasStamp) -> float:
    """A stamp in seconds."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9
