"""What the operator's console computes from the graph's messages, without ROS.

The console node (``nodes/console_node.py``) turns messages into the plain values below and
fills a :class:`~uv_control_nodes.core.console_view.Snapshot`; the request verbs turn their
command-line words into a :class:`Request` here. Everything is testable in-process.

References:
    Report ch. 1-2 (the operator monitors and intervenes), ch. 8 (the RCV-150 console: depth,
    altitude, heading, pitch/roll, thruster power as bar graphs); docs/supervision.md (topics,
    services); docs/console.md (the tool).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from uv_control_nodes.core.modes import Mode
from uv_sim_node.core.errors import UvError
from uv_sim_node.core.vehicle import SonarSpec, ThrusterSpec

MODES = tuple(m.value for m in Mode)
# What an operator may type for a mode (the report's and the docs' names, with dashes).
MODE_ALIASES = {
    "bottom-follow": "bottom_follow",
    "bottom_follow": "bottom_follow",
    "bottom": "bottom_follow",
    "alvin": "alvin_autopilot",
    "alvin-autopilot": "alvin_autopilot",
    "alvin_autopilot": "alvin_autopilot",
    "autopilot": "alvin_autopilot",
    "manual": "manual",
    "orientation": "orientation",
    "position": "position",
}
SET_MODE_SERVICE = "/surface/supervisor/set_mode"
SET_SETPOINT_SERVICE = "/surface/supervisor/set_setpoint"

# Who speaks on which topic, (node name, topic): a node that goes quiet on its topic "stopped
# talking".
TALKERS: tuple[tuple[str, str], ...] = (
    ("simulator", "/clock"),
    ("link", "/link/status"),
    ("thruster_interpreter", "/surface/interpreter/status"),
    ("supervisor", "/surface/supervisor/status"),
    ("orientation_controller", "/surface/orientation/status"),
    ("position_controller", "/surface/position/status"),
    ("bottom_follower", "/surface/bottom_follow/status"),
    ("alvin_autopilot", "/surface/alvin_autopilot/status"),
)
# A downward beam is within this of straight down (rad): its range is the altitude.
_DOWN_TOLERANCE = math.radians(10.0)


class RequestError(UvError, ValueError):
    """A request verb's arguments are bad (the console exits with code 2)."""


@dataclass(frozen=True)
class Request:
    """One call to the supervisor.

    Args:
        service: the service name (``SET_MODE_SERVICE`` or ``SET_SETPOINT_SERVICE``).
        mode: the mode asked for, or the mode the set point is for.
        values: the set point in SI (rad, m, m/s); empty for a mode request.
    """

    service: str
    mode: str
    values: tuple[float, ...] = ()


def mode_name(word: str) -> str:
    """The supervisor's name of a mode an operator typed (``bottom-follow`` -> ``bottom_follow``).

    Raises:
        RequestError: not a mode.
    """
    name = MODE_ALIASES.get(word.strip().lower())
    if name is None:
        raise RequestError(f"mode: unknown mode {word!r}; modes: {', '.join(MODES)}")
    return name


def _numbers(words: Sequence[str], names: Sequence[str], what: str) -> list[float]:
    if len(words) != len(names):
        raise RequestError(
            f"{what}: needs {len(names)} numbers ({' '.join(names)}), got {len(words)}"
        )
    out = []
    for name, word in zip(names, words, strict=True):
        try:
            value = float(word)
        except ValueError:
            raise RequestError(f"{what}: {name} must be a number (got {word!r})") from None
        if not math.isfinite(value):
            raise RequestError(f"{what}: {name} must be finite (got {word!r})")
        out.append(value)
    return out


def mode_request(word: str) -> Request:
    """``mode NAME``."""
    return Request(SET_MODE_SERVICE, mode_name(word))


def setpoint_request(target: str, words: Sequence[str]) -> Request:
    """``set TARGET VALUES...`` in the operator's units, as the service's SI values.

    Targets: ``orientation PHI THETA PSI`` (deg), ``position X Y Z`` (m, NED),
    ``bottom-follow DISTANCE SPEED [DEPTH YAW]`` (m, m/s, m, deg),
    ``alvin RANGE SPEED`` (m, m/s).

    Raises:
        RequestError: an unknown target, a wrong count, a word that is not a finite number.
    """
    mode = mode_name(target)
    what = f"set {target}"
    if mode == "orientation":
        deg = _numbers(words, ("PHI", "THETA", "PSI"), what)
        return Request(SET_SETPOINT_SERVICE, mode, tuple(math.radians(v) for v in deg))
    if mode == "position":
        return Request(SET_SETPOINT_SERVICE, mode, tuple(_numbers(words, ("X", "Y", "Z"), what)))
    if mode == "bottom_follow":
        if len(words) == 4:
            d, s, depth, yaw = _numbers(words, ("DISTANCE", "SPEED", "DEPTH", "YAW"), what)
            return Request(SET_SETPOINT_SERVICE, mode, (d, s, depth, math.radians(yaw)))
        values = _numbers(words, ("DISTANCE", "SPEED"), what)
        return Request(SET_SETPOINT_SERVICE, mode, tuple(values))
    if mode == "alvin_autopilot":
        return Request(SET_SETPOINT_SERVICE, mode, tuple(_numbers(words, ("RANGE", "SPEED"), what)))
    raise RequestError(
        f"{what}: manual takes no set point (modes with one: {', '.join(MODES[1:])})"
    )


class RateWindow:
    """The slope of a value against wall time over the last ``window`` seconds.

    With the message count as the value it is a message rate (Hz); with sim time it is the
    measured real-time factor.

    Args:
        window: s of wall time the slope is taken over (at least two samples are kept).
    """

    def __init__(self, window: float = 2.0) -> None:
        self.window = window
        self._samples: deque[tuple[float, float]] = deque()

    def add(self, wall: float, value: float) -> None:
        """Record ``value`` at ``wall`` (s, monotonic); samples older than the window go."""
        self._samples.append((wall, value))
        while len(self._samples) > 2 and wall - self._samples[0][0] > self.window:
            self._samples.popleft()

    def rate(self) -> float | None:
        """d value / d wall over the window, or None with fewer than two samples."""
        if len(self._samples) < 2:
            return None
        (w0, v0), (w1, v1) = self._samples[0], self._samples[-1]
        if w1 - w0 <= 0.0:
            return None
        return (v1 - v0) / (w1 - w0)


def message_rate(stamps: Sequence[float]) -> float | None:
    """Hz from the arrival times (s) of messages: intervals counted, not messages.

    Counting n messages over the whole window would bias the rate by the wait for the first;
    (n - 1) / (last - first) does not. None with fewer than two messages.
    """
    if len(stamps) < 2 or stamps[-1] <= stamps[0]:
        return None
    return (len(stamps) - 1) / (stamps[-1] - stamps[0])


def thruster_fraction(thrust: float, spec: ThrusterSpec | None) -> float | None:
    """Thrust as a signed fraction of the thruster's limit in that direction (-1..1).

    None when the limit is unknown (no vehicle file) or the thrust is not finite.
    """
    if spec is None or not math.isfinite(thrust):
        return None
    limit = spec.max_forward if thrust >= 0.0 else spec.max_reverse
    if limit <= 0.0:
        return 0.0 if thrust == 0.0 else None
    return thrust / limit


def identify_vehicle(
    thruster_names: Sequence[str], vehicles: Iterable[tuple[str, Sequence[ThrusterSpec]]]
) -> str | None:
    """The name of the vehicle whose thrusters are ``thruster_names`` (in order), or None."""
    wanted = list(thruster_names)
    for name, thrusters in vehicles:
        if [t.name for t in thrusters] == wanted:
            return name
    return None


def altitude(ranges: Mapping[str, tuple[float, bool]], sonars: Sequence[SonarSpec]) -> float | None:
    """Height of the body origin above the bottom from the downward fixed beams, m.

    The shortest valid downward range plus the sonar's mounting depth below the origin
    (a level vehicle: the RCV-150's C and D sonars hang 0.55 m below it). None when no
    downward beam has an echo.

    Args:
        ranges: sonar name -> (range m, valid).
        sonars: the vehicle's sonars (pitch -pi/2 is straight down).
    """
    best: float | None = None
    for spec in sonars:
        if spec.steerable or abs(spec.pitch + math.pi / 2.0) > _DOWN_TOLERANCE:
            continue
        reading = ranges.get(spec.name)
        if reading is None or not reading[1] or not math.isfinite(reading[0]):
            continue
        value = reading[0] + spec.position[2]
        best = value if best is None else min(best, value)
    return best


def stale_threshold(stale_after: float, rtf: float | None) -> float:
    """Wall seconds of silence that mean "stopped talking" at a measured real-time factor.

    Statuses come at a rate of sim time (the link's at 2 Hz): below 1x real time they come
    less often by wall time, so the threshold grows by 1 / rtf (up to 20x, at 0.05x).
    """
    if rtf is None or not math.isfinite(rtf) or rtf >= 1.0:
        return stale_after
    return stale_after / max(rtf, 0.05)


CONSOLE_PREFIX = "console_"


def is_console(node_name: str) -> bool:
    """Whether a node is one of the consoles (``console_<pid>``): they are not the graph."""
    return node_name.startswith(CONSOLE_PREFIX)
