"""What the header of each command, set-point and sensor message must say, and why it is refused.

A message of the loop is judged by the first node that reads it, before its handler: its
``header.frame_id`` must be the topic's frame, its ``header.stamp`` neither too old nor ahead of
the reader's sim time. A refused message is never handled (so it never reaches a thruster); the
reader counts it and logs the reason (one line naming the topic, the field and the value).

What is not refused, on purpose:

* an empty ``frame_id``: the sender said nothing (a test's or a user's own tool); a wrong one is
  refused;
* a zero stamp: the sender knew no time yet (every node stamps with its newest ``/clock`` and
  sends zeros before the first: the world held at t = 0, the interpreter's output before its
  first tick);
* any stamp while the reader knows no time (its sim time 0, or no sim time: a node not on
  ``use_sim_time`` has only the wall clock, against which every stamp looks 56 years old).

The limits (:data:`TABLE`, s of sim time): a sensor or a command that came over the acoustic
link is legitimately old by the link's delay (range / c, a few s deep down) plus the queue at
the transmitter (``max_queue`` 100 messages of ~300 bytes at 30 kbit/s: ~9 s), hence 30 s; a
reader's clock lags its sender's by the pacing's skew (in realtime at a high factor a 50 ms
wall stall is 1 s of sim time at 20x; in sync a message may come before the round's open),
hence a lead of up to 1 s is accepted. The interpreter's body command has its own age limit,
its ``watchdog_timeout`` (a command that old is as good as none); the simulator's thruster
command 3 s (it comes straight from the interpreter: only the realtime skew makes it old).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

from uv_sim_node.core.stamps import NS

__all__ = [
    "BODY_FRAME",
    "MAP_FRAME",
    "TABLE",
    "Contract",
    "Kind",
    "Refusal",
    "RefusalLog",
    "contract_for",
    "judge",
    "thrust_problem",
    "wrench_problem",
]

BODY_FRAME = "base_link_frd"
"""The vehicle's body frame (FRD): the IMU, body and thruster commands, the steered pings."""
MAP_FRAME = "map_ned"
"""The world frame (NED): depth, the ship's position fix, position set points."""

SENSOR_MAX_AGE = 30.0  # s: the acoustic link's delay and queue (module docstring)
MAX_LEAD = 1.0  # s: the pacing's clock skew between a sender and a reader
THRUSTER_MAX_AGE = 3.0  # s: straight from the interpreter, only the realtime skew
LOG_PERIOD = 5.0  # s of wall time between two log lines of one topic and kind


@dataclass(frozen=True)
class Contract:
    """What one input's header must say.

    Args:
        frame_id: the expected ``header.frame_id`` (an empty one is accepted), None: any.
        max_age: s of sim time a stamp may be older than the reader's now; None: any.
        max_lead: s of sim time a stamp may be ahead of the reader's now; None: any.
        age_limit: what ``max_age`` is, for the reason (e.g. ``watchdog_timeout``).
    """

    frame_id: str | None
    max_age: float | None = SENSOR_MAX_AGE
    max_lead: float | None = MAX_LEAD
    age_limit: str = ""

    def __post_init__(self) -> None:
        for name in ("max_age", "max_lead"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ValueError(f"Contract.{name}: must be a finite number >= 0 (got {v!r})")


class Kind(Enum):
    """Why a message is refused (the log's throttle is per topic and kind)."""

    FRAME = "frame"
    STALE = "stale"
    AHEAD = "ahead"
    VALUE = "value"  # the header is good, a number of the body is not (non-finite, too big)


@dataclass(frozen=True)
class Refusal:
    """A refused message: the kind and the one-line reason."""

    kind: Kind
    reason: str


def _sec(t_ns: int) -> str:
    return f"{t_ns / NS:.3f}"


def _amount(s: float) -> str:
    # 10.0, 0.5, 2.3e+04: readable for the small ones, short for the absurd.
    return f"{s:.1f}" if abs(s) < 1e4 else f"{s:.3g}"


def _limit(s: float) -> str:
    return f"{s:g}"


def judge(
    topic: str, contract: Contract, frame_id: str, stamp_ns: int, now_ns: int | None
) -> Refusal | None:
    """Why a message of ``topic`` is refused, or None if it is not.

    Args:
        topic: the topic, for the reason.
        contract: the topic's contract.
        frame_id: the message's ``header.frame_id``.
        stamp_ns: its ``header.stamp`` in ns.
        now_ns: the reader's sim time in ns; None or 0: it knows none (no age is judged).
    """
    expected = contract.frame_id
    if expected is not None and frame_id and frame_id != expected:
        return Refusal(
            Kind.FRAME,
            f"refused {topic}: header.frame_id {frame_id!r} (expected {expected!r})",
        )
    if not now_ns or stamp_ns == 0:
        return None
    age = (now_ns - stamp_ns) / NS
    if contract.max_age is not None and age > contract.max_age:
        why = f", the {contract.age_limit}" if contract.age_limit else ""
        return Refusal(
            Kind.STALE,
            f"refused {topic}: header.stamp {_sec(stamp_ns)} s is stale: {_amount(age)} s older "
            f"than now {_sec(now_ns)} s (max {_limit(contract.max_age)} s{why})",
        )
    if contract.max_lead is not None and -age > contract.max_lead:
        return Refusal(
            Kind.AHEAD,
            f"refused {topic}: header.stamp {_sec(stamp_ns)} s is {_amount(-age)} s ahead of "
            f"now {_sec(now_ns)} s (max {_limit(contract.max_lead)} s)",
        )
    return None


SENSOR_TOPICS: dict[str, Contract] = {
    "imu": Contract(BODY_FRAME),
    "depth": Contract(MAP_FRAME),
    "position_fix": Contract(MAP_FRAME),
}
TABLE: dict[str, Contract] = {
    **SENSOR_TOPICS,
    # Every body command (a source's, the supervisor's, the link's): the body wrench.
    "body_command": Contract(BODY_FRAME),
    "thruster_command": Contract(BODY_FRAME, max_age=THRUSTER_MAX_AGE),
    "position/setpoint": Contract(MAP_FRAME),
    # Euler angles and a clearance: no frame of their own to say (teleop sets none).
    "orientation/setpoint": Contract(None),
    "bottom_follow/setpoint": Contract(None),
}
"""Contracts by the topic's name after its namespace (``/surface/imu`` -> ``imu``); the
sonars' (``sonar/<name>``: ``sonar_<name>``, ``sonar_ping/<name>``: the body frame) are made by
:func:`contract_for`."""


def contract_for(topic: str) -> Contract | None:
    """The contract of a topic of the graph, or None for a topic without one.

    ``/surface/imu``, ``/vehicle/sonar/down``, ``/surface/position/body_command`` have one; a
    status, an angle, anything else has none.
    """
    parts = [p for p in topic.split("/") if p]
    if len(parts) >= 3 and parts[-2] == "sonar":
        return Contract(f"sonar_{parts[-1]}")
    if len(parts) >= 3 and parts[-2] == "sonar_ping":
        return Contract(BODY_FRAME)
    for n in (2, 1):
        if len(parts) > n and "/".join(parts[-n:]) in TABLE:
            return TABLE["/".join(parts[-n:])]
    return None


def wrench_problem(topic: str, wrench: Sequence[float]) -> Refusal | None:
    """A body command's wrench that is not six finite numbers, as a refusal (None: it is)."""
    for i, w in enumerate(wrench):
        if not math.isfinite(w):
            axis = "XYZKMN"[i] if i < 6 else str(i)
            return Refusal(Kind.VALUE, f"refused {topic}: wrench {axis} = {w!r} is not finite")
    return None


def thrust_problem(
    topic: str, thrust: Sequence[float], limits: Sequence[tuple[float, float]]
) -> Refusal | None:
    """A thruster command beyond what the drives can do (None: it is within).

    Non-finite thrusts, and thrusts beyond a thruster's limits by more than 1 % (the interpreter
    never sends those: it saturates keeping the direction), as a refusal naming the first.
    """
    for i, f in enumerate(thrust):
        low, high = limits[i] if i < len(limits) else (math.inf, math.inf)
        if not math.isfinite(f):
            return Refusal(Kind.VALUE, f"refused {topic}: thrust[{i}] = {f!r} is not finite")
        if not -1.01 * low <= f <= 1.01 * high:
            return Refusal(
                Kind.VALUE,
                f"refused {topic}: thrust[{i}] = {f:g} N is beyond the drive's "
                f"-{low:g}..{high:g} N",
            )
    return None


class RefusalLog:
    """Counts refusals per topic and says when one is worth a log line.

    The first of each topic and kind, then at most once per ``period`` s of wall time (the
    caller passes the wall time: the core keeps no clock).
    """

    def __init__(self, period: float = LOG_PERIOD) -> None:
        self.period = period
        self.counts: dict[str, int] = {}
        self._last: dict[tuple[str, Kind], float] = {}
        self._suppressed: dict[tuple[str, Kind], int] = {}

    @property
    def total(self) -> int:
        """Refusals so far, over every topic."""
        return sum(self.counts.values())

    def refused(self, topic: str, refusal: Refusal, wall: float) -> str | None:
        """Count a refusal; the line to log now, or None (throttled).

        The line says how many like it were not logged since the last.
        """
        self.counts[topic] = self.counts.get(topic, 0) + 1
        key = (topic, refusal.kind)
        last = self._last.get(key)
        if last is not None and wall - last < self.period:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return None
        self._last[key] = wall
        skipped = self._suppressed.pop(key, 0)
        tail = f" ({skipped} more like it not logged)" if skipped else ""
        return f"{refusal.reason}; {self.counts[topic]} refused on {topic}{tail}"
