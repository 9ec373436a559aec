"""Faults of the world's sonars, on sim time: a sonar blinded (no echo) or stuck (one range).

The simulator's parameter ``sensor_faults`` is a list of ``kind:sonar:start:duration``
(``blind:down:20:10``: the sonar ``down`` hears no echo from t = 20 s for 10 s of sim time):

* ``blind``: no echo, what the sonar reports with nothing in range (``SonarReading`` with
  ``valid`` false and the range at ``max_range``; a fixed beam's ``sensor_msgs/Range`` then
  carries +Inf, REP 117, a steered ping ``valid`` false at ``max_range``);
* ``stuck``: the reading it had at the fault's start (its first ping in the window) repeated:
  range, valid and trusted; a steered ping's angle is still the beam's.

A fault covers [start, start + duration). Entries that are ``""`` are ignored (a ROS string
array parameter cannot be empty); a bad one is a :class:`ConfigError` naming the parameter and
the entry. Pure logic, without ROS: the simulator applies it to every ping it publishes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.sonar import SonarReading
from uv_sim_node.core.stamps import NS

__all__ = ["FaultKind", "SensorFault", "SensorFaults", "parse_sensor_faults"]

PARAMETER = "sensor_faults"


class FaultKind(Enum):
    """What the sonar does during the fault."""

    BLIND = "blind"
    STUCK = "stuck"


@dataclass(frozen=True)
class SensorFault:
    """One fault: ``kind`` of ``sonar`` over [start_ns, start_ns + duration_ns)."""

    kind: FaultKind
    sonar: str
    start_ns: int
    duration_ns: int

    @property
    def end_ns(self) -> int:
        """ns: the first time the fault is over."""
        return self.start_ns + self.duration_ns

    def active(self, t_ns: int) -> bool:
        """Whether it acts at ``t_ns``."""
        return self.start_ns <= t_ns < self.end_ns

    def describe(self) -> str:
        """``blind down from 20.000 s for 10 s``."""
        return (
            f"{self.kind.value} {self.sonar} from {self.start_ns / NS:.3f} s for "
            f"{self.duration_ns / NS:g} s"
        )


def _seconds(entry: str, what: str, text: str, *, strict: bool) -> int:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value < 0.0 or (strict and value == 0.0):
        bound = "> 0" if strict else ">= 0"
        raise ConfigError(PARAMETER, f"{what} must be a number of s {bound}", entry)
    return round(value * NS)


def parse_sensor_faults(entries: Sequence[str], sonars: Sequence[str]) -> tuple[SensorFault, ...]:
    """The faults of ``entries`` (``kind:sonar:start:duration``) on the vehicle's ``sonars``.

    Raises:
        ConfigError: an entry not of that form, an unknown kind or sonar, a start < 0 or a
            duration <= 0 (naming ``sensor_faults`` and the entry).
    """
    out: list[SensorFault] = []
    kinds = [k.value for k in FaultKind]
    for raw in entries:
        entry = str(raw)
        if not entry.strip():
            continue
        parts = [p.strip() for p in entry.split(":")]
        if len(parts) != 4:
            raise ConfigError(
                PARAMETER, "entries must look like kind:sonar:start_s:duration_s", entry
            )
        kind, sonar, start, duration = parts
        if kind not in kinds:
            raise ConfigError(PARAMETER, f"the kind must be one of {kinds}", entry)
        if sonar not in sonars:
            raise ConfigError(
                PARAMETER, f"no sonar {sonar!r} on this vehicle (sonars: {list(sonars)})", entry
            )
        out.append(
            SensorFault(
                FaultKind(kind),
                sonar,
                _seconds(entry, "the start", start, strict=False),
                _seconds(entry, "the duration", duration, strict=True),
            )
        )
    return tuple(out)


class SensorFaults:
    """Applies the faults to the pings, and says when each starts and ends."""

    def __init__(self, faults: Sequence[SensorFault]) -> None:
        self.faults = tuple(faults)
        self._stuck: dict[int, SonarReading] = {}  # fault index -> the reading it repeats
        self._started: set[int] = set()
        self._ended: set[int] = set()

    def __bool__(self) -> bool:
        return bool(self.faults)

    def apply(self, sonar: str, t_ns: int, reading: SonarReading, max_range: float) -> SonarReading:
        """The reading ``sonar`` reports at ``t_ns`` (the first active fault of it decides)."""
        for i, fault in enumerate(self.faults):
            if fault.sonar != sonar or not fault.active(t_ns):
                continue
            if fault.kind is FaultKind.BLIND:
                return dataclasses.replace(reading, range=max_range, valid=False, trusted=False)
            held = self._stuck.setdefault(i, reading)
            return dataclasses.replace(
                reading, range=held.range, valid=held.valid, trusted=held.trusted
            )
        return reading

    def events(self, t_ns: int) -> list[str]:
        """The log lines of the faults that started or ended by ``t_ns``, not said yet.

        Once each: call it at every step.
        """
        lines = []
        for i, fault in enumerate(self.faults):
            if i not in self._started and t_ns >= fault.start_ns:
                self._started.add(i)
                lines.append(
                    f"sensor fault: sonar {fault.sonar} {fault.kind.value} from "
                    f"t={t_ns / NS:.3f} s for {fault.duration_ns / NS:g} s"
                    + (" (no echo)" if fault.kind is FaultKind.BLIND else " (range held)")
                )
            if i not in self._ended and t_ns >= fault.end_ns:
                self._ended.add(i)
                lines.append(
                    f"sensor fault over: sonar {fault.sonar} {fault.kind.value} ended at "
                    f"t={t_ns / NS:.3f} s"
                )
        return lines
