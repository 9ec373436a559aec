"""Terrain classification from the four bottom-following sonars, and the servo assignment.

Report ch. 6.2-6.3 (Figs. 6.1, 6.2): sonar A looks ahead, B astern, C and D straight down at bow
and stern. The terrain near the vehicle is of one of three types by its slope (positive when the
bottom rises ahead):

====  ================  ============================  ===========================================
type  slope             the sonar that reads least    servo assignment
====  ================  ============================  ===========================================
1     45 .. 90 deg      A (forward)                   horizontal thrusters hold AA' (distance),
                                                      vertical thrusters hold the speed (climb)
2     -45 .. 45 deg     C or D (down)                 vertical thrusters hold CC'/DD' (distance),
                                                      horizontal thrusters hold the speed
3     -90 .. -45 deg    B (rearward)                  horizontal thrusters hold BB' (distance),
                                                      vertical thrusters hold the speed (descent)
====  ================  ============================  ===========================================

Why "least reading" is the slope test: over a locally straight bottom at perpendicular
distance ``p`` and slope ``alpha``, the level beam A reads about ``p / sin(alpha)`` and the
down beam C about ``p / cos(alpha)``: A reads less exactly when ``alpha > 45 deg``.

**Validity.** A sonar without an echo within its window (``SonarEcho.valid`` False: nothing
within ``max_range``, or closer than ``min_range``) reads "far": it takes no part in the
minimum (RCV-150: 30 m of reach, so "no echo" means "far", not "blind"). An echo older than
``stale_after`` counts as no echo. With no valid echo at all the type is 0 (unknown).

**Hysteresis** (an addition: the report's rule chatters where two sonars read nearly the
same, e.g. C and A at the foot of a 45 deg slope, or C and B at the foot of a drop): the type
changes only when the candidate sonar reads less than the current type's least reading by
``margin_fraction`` of it plus ``margin`` metres, on ``confirm`` consecutive samples. The one
exception is safety: when no sonar of the current type has a valid echo, the type changes at
once to the best valid one.

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 6.2 (the three categories), 6.3 (the
    decision-making logic), Figs. 6.1-6.4; DESIGN §6.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import IntEnum

from uv_control_nodes.core.axis_model import DesignError, check_real

__all__ = [
    "ASSIGNMENTS",
    "Assignment",
    "ClassifierConfig",
    "SonarRoles",
    "TerrainClassifier",
    "TerrainType",
    "assignment_for",
    "least_reading_type",
]


class TerrainType(IntEnum):
    """The report's terrain categories (ch. 6.2); the value is the BottomFollowStatus code."""

    UNKNOWN = 0
    CLIMB = 1  # slope 45..90 deg: A reads least
    LEVEL = 2  # slope -45..45 deg: C or D reads least
    DROP = 3  # slope -90..-45 deg: B reads least


@dataclass(frozen=True)
class Assignment:
    """Which thrusters hold what in one terrain type (report ch. 6.3).

    Args:
        code: the terrain type's code (0 unknown, 1, 2, 3), also the log's assignment code.
        distance_axis: ``"z"`` (vertical thrusters) or ``"x"`` (horizontal, along the
            heading): the axis whose servo holds the distance to the bottom; ``""`` for none.
        speed_axis: the axis whose servo holds the speed along the path (``""``: none).
        sonars: the sonar role(s) whose echoes the distance servo holds (``forward``,
            ``rearward``, ``down``).
        text: the human-readable assignment for the status message.
    """

    code: int
    distance_axis: str
    speed_axis: str
    sonars: str
    text: str


ASSIGNMENTS: Mapping[TerrainType, Assignment] = {
    TerrainType.UNKNOWN: Assignment(
        0, "", "", "", "no bottom in sight: vertical: hold depth; horizontal: speed"
    ),
    TerrainType.CLIMB: Assignment(
        1, "x", "z", "forward", "horizontal: AA' clearance; vertical: speed up the wall"
    ),
    TerrainType.LEVEL: Assignment(
        2, "z", "x", "down", "vertical: CC'/DD' clearance; horizontal: speed"
    ),
    TerrainType.DROP: Assignment(
        3, "x", "z", "rearward", "horizontal: BB' clearance; vertical: speed down the drop"
    ),
}
"""The servo assignment per terrain type (report ch. 6.3; UNKNOWN: hold the depth set point)."""


def assignment_for(kind: TerrainType) -> Assignment:
    """The servo assignment of a terrain type (report ch. 6.3)."""
    return ASSIGNMENTS[TerrainType(kind)]


@dataclass(frozen=True)
class SonarRoles:
    """The names of the sonars in the roles of Fig. 6.1 (the vehicle file's ``sonars[].name``).

    Args:
        forward: sonar A, looking ahead.
        rearward: sonar B, looking astern.
        down: sonars C and D, looking down at bow and stern.
    """

    forward: str = "A"
    rearward: str = "B"
    down: tuple[str, ...] = ("C", "D")

    @property
    def names(self) -> tuple[str, ...]:
        """All four names, in the order A, B, C, D."""
        return (self.forward, self.rearward, *self.down)

    def type_of(self, name: str) -> TerrainType:
        """The terrain type a least reading of sonar ``name`` means."""
        if name == self.forward:
            return TerrainType.CLIMB
        if name == self.rearward:
            return TerrainType.DROP
        if name in self.down:
            return TerrainType.LEVEL
        raise DesignError(f"sonar {name!r} has no bottom-following role (roles {self.names})")

    def of_type(self, kind: TerrainType) -> tuple[str, ...]:
        """The sonar names whose least reading means ``kind``."""
        if kind is TerrainType.CLIMB:
            return (self.forward,)
        if kind is TerrainType.DROP:
            return (self.rearward,)
        if kind is TerrainType.LEVEL:
            return self.down
        return ()


def least_reading_type(
    ranges: Mapping[str, float | None], roles: SonarRoles | None = None
) -> TerrainType:
    """The report's rule without hysteresis: the type of the sonar that reads least.

    Args:
        ranges: m per sonar name; None (or a missing name, or a non-finite value) for no valid
            echo. Ties go to the down sonars (type 2), then A, then B.
        roles: the sonar names (default A, B, C, D).

    Returns:
        The terrain type; UNKNOWN when no sonar has a valid echo.

    References:
        MITSG 82-19, ch. 6.3 ("if the measured distance from sonar A is smaller than those
        from the other sonar sensors, then the environment is considered of type 1").
    """
    r = roles if roles is not None else SonarRoles()
    best: tuple[float, int, TerrainType] | None = None
    order = {TerrainType.LEVEL: 0, TerrainType.CLIMB: 1, TerrainType.DROP: 2}
    for name in r.names:
        value = ranges.get(name)
        if value is None or not math.isfinite(value):
            continue
        kind = r.type_of(name)
        key = (float(value), order[kind], kind)
        if best is None or key[:2] < best[:2]:
            best = key
    return TerrainType.UNKNOWN if best is None else best[2]


@dataclass(frozen=True)
class ClassifierConfig:
    """Hysteresis and validity of the classification.

    Args:
        margin_fraction: the candidate must read less than the current type's least reading
            times ``1 - margin_fraction`` ..., in [0, 1).
        margin: m, ... minus this, >= 0.
        confirm: on this many consecutive samples, >= 1.
        stale_after: s, > 0: an echo older than this counts as no echo (a sonar that stopped
            pinging is not believed forever).
    """

    margin_fraction: float = 0.1
    margin: float = 0.1
    confirm: int = 3
    stale_after: float = 0.5

    def __post_init__(self) -> None:
        frac = check_real("margin_fraction", self.margin_fraction, minimum=0.0)
        if frac >= 1.0:
            raise DesignError(f"margin_fraction must be < 1 (got {frac!r})")
        check_real("margin", self.margin, minimum=0.0)
        if isinstance(self.confirm, bool) or not isinstance(self.confirm, int) or self.confirm < 1:
            raise DesignError(f"confirm must be an integer >= 1 (got {self.confirm!r})")
        check_real("stale_after", self.stale_after, minimum=0.0, strict=True)


class TerrainClassifier:
    """The terrain type with hysteresis, from the newest echo of each sonar.

    Args:
        config: hysteresis and validity (:class:`ClassifierConfig`).
        roles: the sonar names in their roles (default A, B, C, D).

    References:
        MITSG 82-19, ch. 6.3; the hysteresis is this module's (see its docstring).
    """

    def __init__(
        self, config: ClassifierConfig | None = None, roles: SonarRoles | None = None
    ) -> None:
        self.config = config if config is not None else ClassifierConfig()
        self.roles = roles if roles is not None else SonarRoles()
        self._type = TerrainType.UNKNOWN
        self._candidate = TerrainType.UNKNOWN
        self._count = 0
        self._last: dict[str, tuple[float, float | None]] = {}

    @property
    def terrain_type(self) -> TerrainType:
        """The type in force."""
        return self._type

    def reset(self) -> None:
        """Forget the echoes and the type (a restart of the mode)."""
        self._type = TerrainType.UNKNOWN
        self._candidate = TerrainType.UNKNOWN
        self._count = 0
        self._last.clear()

    def observe(self, name: str, t: float, range_m: float | None) -> None:
        """Record an echo of sonar ``name`` at sim time ``t`` (s): ``range_m`` m or None."""
        ok = range_m is not None and math.isfinite(range_m)
        self._last[name] = (float(t), float(range_m) if ok and range_m is not None else None)

    def ranges(self, t: float) -> dict[str, float | None]:
        """m per sonar: the newest valid echo no older than ``stale_after``, else None."""
        out: dict[str, float | None] = {}
        for name in self.roles.names:
            seen = self._last.get(name)
            fresh = seen is not None and t - seen[0] <= self.config.stale_after + 1e-9
            out[name] = seen[1] if fresh and seen is not None else None
        return out

    def least(self, kind: TerrainType, ranges: Mapping[str, float | None]) -> float:
        """m, the least valid reading among the sonars of ``kind`` (inf when none)."""
        values = [ranges.get(n) for n in self.roles.of_type(kind)]
        valid = [v for v in values if v is not None]
        return min(valid) if valid else math.inf

    def update(self, t: float) -> TerrainType:
        """Classify at sim time ``t`` (s) from the echoes observed so far.

        Returns:
            The type in force after this sample.
        """
        ranges = self.ranges(t)
        raw = least_reading_type(ranges, self.roles)
        current = self._type
        if raw is current:
            self._count = 0
            return current
        if raw is TerrainType.UNKNOWN:
            # Nothing valid: keep the type until its own sonars have gone stale, then unknown.
            if math.isinf(self.least(current, ranges)):
                self._switch(TerrainType.UNKNOWN)
            return self._type
        held = self.least(current, ranges)
        if current is TerrainType.UNKNOWN or math.isinf(held):
            self._switch(raw)  # safety: the current type has lost its echo
            return self._type
        cfg = self.config
        beats = self.least(raw, ranges) < held * (1.0 - cfg.margin_fraction) - cfg.margin
        if not beats:
            self._count = 0
            return current
        if raw is self._candidate:
            self._count += 1
        else:
            self._candidate, self._count = raw, 1
        if self._count >= cfg.confirm:
            self._switch(raw)
        return self._type

    def _switch(self, kind: TerrainType) -> None:
        self._type = kind
        self._candidate = kind
        self._count = 0
