"""The supervisor's modes and the sources of demands: their names, on the wire and in files.

One home for the mode table (the supervisor's core, the console, teleop, the graph's plan and
the batch runs read it here); which controller node runs each mode is the graph plan's
(``core/graph_plan.py``).

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 1 (manual and the automatic modes), ch. 4-7.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["AUTOMATIC", "SOURCES", "TELEOP", "Mode", "parse_mode"]


class Mode(StrEnum):
    """The supervisor's modes; the value is the name on the wire and the source's topic."""

    MANUAL = "manual"
    ORIENTATION = "orientation"
    POSITION = "position"
    BOTTOM_FOLLOW = "bottom_follow"
    ALVIN_AUTOPILOT = "alvin_autopilot"


AUTOMATIC = (Mode.ORIENTATION, Mode.POSITION, Mode.BOTTOM_FOLLOW, Mode.ALVIN_AUTOPILOT)
TELEOP = "teleop"
"""The manual mode's source (its topic is ``/surface/teleop/body_command``)."""
SOURCES = (TELEOP, *(m.value for m in AUTOMATIC))
"""Every source of demands, by topic name."""


def parse_mode(name: str) -> Mode | None:
    """The mode called ``name`` (``bottom-follow`` is read as ``bottom_follow``), else None."""
    try:
        return Mode(name.strip().lower().replace("-", "_"))
    except ValueError:
        return None
