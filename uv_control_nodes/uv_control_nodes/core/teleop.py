"""Teleop: a gamepad's sticks and buttons (sensor_msgs/Joy) to surface demands and requests.

The operator's hand on the vehicle (report ch. 1). In ``manual`` the sticks command the body
wrench directly; in ``orientation`` or ``position`` they either move the controller's set point
(the *set-point mode*, the report's "local model" the operator turns to assign the attitude,
Fig. 4.8) or, moved past ``intervention_threshold``, take control back: an intervention, the
supervisor's fallback reason ``operator``. Buttons ask the supervisor for modes.

* **Mapping** (:class:`JoyMapping`, from a file in ``uv_control_nodes/data/joy/``): which Joy
  axis, with which sign, is each demand (surge, sway, heave, roll, pitch, yaw), and which
  buttons are the deadman, the set-point toggle and the mode requests.
* **Dead zone**: ``|a| <= dead_zone`` is zero; beyond it the stick is rescaled so that the
  demand starts from zero at the edge of the zone and reaches full at full deflection.
* **Deadman**: with a deadman button in the mapping, no demand unless it is held.
* **Stale**: no Joy for ``joy_timeout`` s of sim time is no demand (zero): a joystick that
  unplugs or a node that dies does not leave the thrusters running.

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 1 (the operator monitors and intervenes),
    Fig. 4.8 (the local model for assigning the orientation).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uv_control_nodes.core.modes import AUTOMATIC, Mode, parse_mode
from uv_sim_node.core.config import (
    get_float,
    get_int,
    get_mapping,
    load_yaml_mapping,
    reject_unknown,
)
from uv_sim_node.core.errors import MISSING, ConfigError
from uv_sim_node.core.types import FloatArray

__all__ = [
    "DEMANDS",
    "JOY_DIR",
    "AxisMap",
    "JoyMapping",
    "SetpointDriver",
    "Teleop",
    "TeleopConfig",
    "apply_dead_zone",
    "load_mapping",
    "mapping_from_dict",
]

JOY_DIR = Path(__file__).resolve().parent.parent / "data" / "joy"
"""The shipped mapping files (``xbox.yaml``...)."""
AXIS_SLACK = 0.01
"""How far past +-1 a Joy axis may be and still be a stick (drivers round their scaling)."""

DEMANDS = ("surge", "sway", "heave", "roll", "pitch", "yaw")
"""The demands in wrench order X, Y, Z, K, M, N (body FRD)."""


@dataclass(frozen=True)
class AxisMap:
    """Demand = ``scale * joy.axes[axis]`` (``scale`` -1 flips a stick's sign)."""

    axis: int
    scale: float = 1.0


@dataclass(frozen=True)
class JoyMapping:
    """Which Joy axes and buttons do what.

    Args:
        name: the mapping's name.
        axes: demand name (of :data:`DEMANDS`) -> its axis; a demand not listed stays zero.
        deadman: button index that must be held for any demand (None: no deadman).
        setpoint_mode: button index that toggles the set-point mode (None: no toggle).
        modes: mode -> button index that asks the supervisor for it.
        description: free text.
    """

    name: str
    axes: dict[str, AxisMap]
    deadman: int | None = None
    setpoint_mode: int | None = None
    modes: dict[Mode, int] = field(default_factory=dict)
    description: str = ""


def mapping_from_dict(data: dict[str, Any], source: str = "") -> JoyMapping:
    """Validate a mapping file's contents (see docs/teleop.md).

    Raises:
        ConfigError: the first bad field, named (``axes.surge.axis``), with its value.
    """
    reject_unknown(data, ("name", "description", "axes", "buttons"), "", source)
    name = data.get("name", Path(source).stem if source else "mapping")
    if not isinstance(name, str) or not name:
        raise ConfigError("name", "must be a non-empty string", name, source=source)
    axes_data = get_mapping(data, "axes", "", source)
    reject_unknown(axes_data, DEMANDS, "axes", source)
    axes: dict[str, AxisMap] = {}
    for demand, entry in axes_data.items():
        f = f"axes.{demand}"
        if not isinstance(entry, dict):
            raise ConfigError(f, "must be a mapping {axis: N, scale: S}", entry, source=source)
        reject_unknown(entry, ("axis", "scale"), f, source)
        index = get_int(entry, "axis", f, source, minimum=0)
        scale = get_float(entry, "scale", f, source, default=1.0, minimum=-1.0, maximum=1.0)
        if scale == 0.0:
            raise ConfigError(
                f"{f}.scale", "must not be 0 (leave the demand out)", scale, source=source
            )
        axes[demand] = AxisMap(index, scale)
    if not axes:
        raise ConfigError("axes", "must map at least one demand", axes_data, source=source)
    buttons = get_mapping(data, "buttons", "", source, default={})
    reject_unknown(buttons, ("deadman", "setpoint_mode", "modes"), "buttons", source)
    deadman = (
        get_int(buttons, "deadman", "buttons", source, minimum=0) if "deadman" in buttons else None
    )
    toggle = (
        get_int(buttons, "setpoint_mode", "buttons", source, minimum=0)
        if "setpoint_mode" in buttons
        else None
    )
    modes_data = get_mapping(buttons, "modes", "buttons", source, default={})
    modes: dict[Mode, int] = {}
    for key in modes_data:
        mode = parse_mode(str(key))
        if mode is None:
            allowed = ", ".join(m.value for m in Mode)
            raise ConfigError(
                f"buttons.modes.{key}", f"unknown mode; allowed: {allowed}", MISSING, source=source
            )
        modes[mode] = get_int(modes_data, key, "buttons.modes", source, minimum=0)
    used = [b for b in (deadman, toggle, *modes.values()) if b is not None]
    dup = sorted({b for b in used if used.count(b) > 1})
    if dup:
        raise ConfigError("buttons", "each button may do one thing only", dup, source=source)
    description = data.get("description", "")
    return JoyMapping(name, axes, deadman, toggle, modes, str(description))


def load_mapping(name: str) -> JoyMapping:
    """A shipped mapping (``xbox``) or a mapping file's path.

    Raises:
        ConfigError: no such mapping, or a bad field (named, with the file).
    """
    path = Path(name)
    if path.suffix not in (".yaml", ".yml"):
        path = JOY_DIR / f"{name}.yaml"
        if not path.exists():
            shipped = ", ".join(sorted(p.stem for p in JOY_DIR.glob("*.yaml")))
            raise ConfigError("mapping", f"no shipped joy mapping of that name ({shipped})", name)
    data = load_yaml_mapping(path, what="joy mapping")
    return mapping_from_dict(data, str(path))


def apply_dead_zone(value: float, dead_zone: float) -> float:
    """Zero within ``dead_zone``; beyond it rescaled to reach +-1 at full deflection."""
    a = abs(value)
    if not math.isfinite(value) or a <= dead_zone:
        return 0.0
    return math.copysign(min(1.0, (a - dead_zone) / (1.0 - dead_zone)), value)


@dataclass(frozen=True)
class TeleopConfig:
    """The teleop's tuning.

    Args:
        gains: N (surge, sway, heave) and N m (roll, pitch, yaw) at full stick; keep them within
            the vehicle's reach (the interpreter rejects a demand beyond it).
        dead_zone: fraction of full deflection read as zero, in [0, 1).
        joy_timeout: s of sim time without Joy after which the demand is zero.
        intervention_threshold: stick deflection (after the dead zone, in (0, 1]) that is an
            intervention in an automatic mode.
        attitude_rate: rad/s, how fast a full stick moves the attitude set point.
        speed: m/s, how fast a full stick moves the position set point.
        attitude_limit: rad, the largest roll and pitch set point the sticks give.
        max_depth: m, the deepest position set point the sticks give (>= 0 at the surface).
        max_horizontal: m, the largest |x|, |y| position set point.
    """

    gains: tuple[float, ...]
    dead_zone: float = 0.1
    joy_timeout: float = 1.0
    intervention_threshold: float = 0.5
    attitude_rate: float = math.radians(10.0)
    speed: float = 0.3
    attitude_limit: float = math.radians(30.0)
    max_depth: float = 6000.0
    max_horizontal: float = 10000.0

    def __post_init__(self) -> None:
        if len(self.gains) != 6:
            raise ConfigError("gains", "must be 6 numbers (N, N, N, N m, N m, N m)", self.gains)
        for i, g in enumerate(self.gains):
            if not (math.isfinite(g) and g >= 0.0):
                raise ConfigError(f"gains[{i}]", f"({DEMANDS[i]}) must be finite and >= 0", g)
        if not 0.0 <= self.dead_zone < 1.0:
            raise ConfigError("dead_zone", "must be in [0, 1)", self.dead_zone)
        if not 0.0 < self.intervention_threshold <= 1.0:
            raise ConfigError(
                "intervention_threshold", "must be in (0, 1]", self.intervention_threshold
            )
        for name in (
            "joy_timeout",
            "attitude_rate",
            "speed",
            "attitude_limit",
            "max_depth",
            "max_horizontal",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(name, "must be a number > 0", value)


@dataclass
class SetpointDriver:
    """Integrates the sticks into a set point (the set-point mode), with limits and a rate.

    ``base`` is where the set point starts (the controller's own, read from its status); the
    sticks then move it at ``rate`` per s at full deflection. Orientation: [phi, theta, psi]
    rad, roll and pitch clamped to +-``attitude_limit``, yaw wrapped to (-pi, pi]. Position:
    [x, y, z] m NED, surge and sway along the current heading (a stick forward moves the set
    point ahead of the vehicle), heave down; z clamped to [0, max_depth].
    """

    mode: Mode
    config: TeleopConfig
    base: FloatArray | None = None

    def step(self, sticks: FloatArray, dt: float, heading: float) -> FloatArray | None:
        """Move the set point by ``dt`` s of stick ``sticks`` (the 6 demands in [-1, 1]).

        Returns the new set point, or None when there is no base yet or no stick moved.
        """
        if self.base is None or dt <= 0.0 or not np.any(sticks):
            return None
        c = self.config
        sp = self.base.copy()
        if self.mode is Mode.ORIENTATION:
            sp += c.attitude_rate * dt * sticks[3:6]
            sp[:2] = np.clip(sp[:2], -c.attitude_limit, c.attitude_limit)
            sp[2] = math.remainder(float(sp[2]), 2.0 * math.pi)
        else:
            ch, sh = math.cos(heading), math.sin(heading)
            surge, sway, heave = (float(v) for v in sticks[:3])
            # Body forward/starboard rotated by the heading into north/east (zyx, yaw only).
            sp[0] += c.speed * dt * (ch * surge - sh * sway)
            sp[1] += c.speed * dt * (sh * surge + ch * sway)
            sp[2] += c.speed * dt * heave
            sp[:2] = np.clip(sp[:2], -c.max_horizontal, c.max_horizontal)
            sp[2] = min(max(float(sp[2]), 0.0), c.max_depth)
        self.base = sp
        return sp.copy()


@dataclass(frozen=True)
class JoyInput:
    """The newest Joy message: sim time of arrival, axes and buttons."""

    t: float
    axes: tuple[float, ...]
    buttons: tuple[int, ...]


class Teleop:
    """The teleop's state: the sticks, the mode in force, the set-point mode, interventions.

    Args:
        mapping: the gamepad's mapping.
        config: gains, dead zone, timeouts, set-point rates and limits.
        setpoint_mode: start with the sticks on the set point (toggled by its button).
    """

    def __init__(
        self, mapping: JoyMapping, config: TeleopConfig, *, setpoint_mode: bool = False
    ) -> None:
        self.mapping = mapping
        self.config = config
        self.setpoint_mode = setpoint_mode
        self.mode = Mode.MANUAL
        self._joy: JoyInput | None = None
        self._intervened = False
        self.drivers: dict[Mode, SetpointDriver] = {}

    def sticks(self, t: float) -> FloatArray:
        """The 6 demands in [-1, 1] after the dead zone; zero when stale or deadman released."""
        out = np.zeros(6)
        joy = self._joy
        if joy is None or t - joy.t > self.config.joy_timeout:
            return out
        dm = self.mapping.deadman
        if dm is not None and not (dm < len(joy.buttons) and joy.buttons[dm]):
            return out
        for i, name in enumerate(DEMANDS):
            m = self.mapping.axes.get(name)
            if m is None or m.axis >= len(joy.axes):
                continue
            out[i] = apply_dead_zone(m.scale * float(joy.axes[m.axis]), self.config.dead_zone)
        return out

    def joy_problem(self, axes: Sequence[float]) -> str:
        """Why a Joy message's axes cannot be a gamepad's ("" when they can).

        sensor_msgs/Joy axes are in [-1, 1] (with :data:`AXIS_SLACK` for a driver's rounding),
        and the mapping's axes must be there: a NaN, an Inf or a 1e30 stick, or a pad with fewer
        axes than its mapping, is refused at the door with the field and the value named (the
        fault campaign had seen them dropped without a word).
        """
        for i, a in enumerate(axes):
            if not (math.isfinite(a) and abs(a) <= 1.0 + AXIS_SLACK):
                return f"axes[{i}] = {a!r} is not in -1..1"
        need = max((m.axis for m in self.mapping.axes.values()), default=-1)
        if need >= len(axes):
            return f"{len(axes)} axes, the mapping {self.mapping.name!r} reads axes[{need}]"
        return ""

    def on_joy(self, t: float, axes: Sequence[float], buttons: Sequence[int]) -> list[Mode]:
        """A Joy message at sim time ``t``: the modes whose button was just pressed.

        The set-point toggle's press flips :attr:`setpoint_mode` (and restarts the drivers).
        """
        before = self._joy.buttons if self._joy is not None else ()
        self._joy = JoyInput(t, tuple(float(a) for a in axes), tuple(int(b) for b in buttons))

        def pressed(index: int | None) -> bool:
            if index is None or index >= len(buttons):
                return False
            return bool(buttons[index]) and not (index < len(before) and before[index])

        if pressed(self.mapping.setpoint_mode):
            self.setpoint_mode = not self.setpoint_mode
            self.drivers = {}
        return [mode for mode, b in self.mapping.modes.items() if pressed(b)]

    def set_mode(self, mode: Mode) -> None:
        """The supervisor's mode in force (from its status)."""
        if mode is not self.mode:
            self.mode = mode
            self._intervened = False
            self.drivers = {}

    def demand(self, t: float) -> FloatArray:
        """The body wrench demand (N, N m): the sticks times the gains, in manual only."""
        if self.mode is not Mode.MANUAL:
            return np.zeros(6)
        out: FloatArray = self.sticks(t) * np.asarray(self.config.gains, dtype=float)
        return out

    def intervention(self, t: float) -> bool:
        """True once per automatic episode when the sticks pass the threshold at sim time ``t`` (s).

        Not in the set-point mode of orientation and position, where the sticks move the set point.
        """
        if self.mode not in AUTOMATIC or self._intervened:
            return False
        if self.setpoint_mode and self.mode in (Mode.ORIENTATION, Mode.POSITION):
            return False
        if float(np.max(np.abs(self.sticks(t)))) > self.config.intervention_threshold:
            self._intervened = True
            return True
        return False

    def driver(self, mode: Mode) -> SetpointDriver:
        """The set-point driver of ``mode`` (orientation or position), made on first use."""
        if mode not in self.drivers:
            self.drivers[mode] = SetpointDriver(mode, self.config)
        return self.drivers[mode]

    def setpoints(self, t: float, dt: float, heading: float) -> dict[Mode, FloatArray]:
        """In the set-point mode: the set points the sticks moved over ``dt`` s (by mode).

        In ``orientation`` the attitude set point moves; in ``position`` the position set
        point, and the yaw stick moves the orientation controller's yaw hold.
        """
        if not self.setpoint_mode or self.mode not in (Mode.ORIENTATION, Mode.POSITION):
            return {}
        sticks = self.sticks(t)
        out: dict[Mode, FloatArray] = {}
        if self.mode is Mode.POSITION:
            translation = sticks.copy()
            translation[3:] = 0.0
            moved = self.driver(Mode.POSITION).step(translation, dt, heading)
            if moved is not None:
                out[Mode.POSITION] = moved
            yaw_only = np.zeros(6)
            yaw_only[5] = sticks[5]
            moved = self.driver(Mode.ORIENTATION).step(yaw_only, dt, heading)
        else:
            moved = self.driver(Mode.ORIENTATION).step(sticks, dt, heading)
        if moved is not None:
            out[Mode.ORIENTATION] = moved
        return out
