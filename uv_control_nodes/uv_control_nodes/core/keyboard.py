"""Keys to a Joy for people without a joystick (the ``keyboard_teleop`` node's core).

A terminal gives key presses but no releases, so the keys set *levels* that stay until
changed (a throttle, not a spring stick): each press steps a demand by ``step`` towards +-1;
space stops everything. The Joy is laid out as the mapping's gamepad would send it (each demand
on its axis, divided by the axis' scale), with the deadman held, so ``teleop`` treats it as
the same gamepad.

Keys::

    w / s   surge forward / back         a / d   yaw left / right
    z / c   sway left / right            r / f   heave up / down
    space   all demands to zero          t       toggle the set-point mode
    1 manual   2 orientation   3 position   4 bottom_follow   5 alvin_autopilot
"""

from __future__ import annotations

from dataclasses import dataclass, field

from uv_control_nodes.core.modes import Mode
from uv_control_nodes.core.teleop import DEMANDS, JoyMapping

__all__ = ["KEYS", "MODE_KEYS", "KeyboardJoy"]

KEYS: dict[str, tuple[str, float]] = {
    "w": ("surge", 1.0),
    "s": ("surge", -1.0),
    "c": ("sway", 1.0),
    "z": ("sway", -1.0),
    "f": ("heave", 1.0),
    "r": ("heave", -1.0),
    "d": ("yaw", 1.0),
    "a": ("yaw", -1.0),
}
"""Key -> (demand, direction of its step)."""
MODE_KEYS: dict[str, Mode] = {
    "1": Mode.MANUAL,
    "2": Mode.ORIENTATION,
    "3": Mode.POSITION,
    "4": Mode.BOTTOM_FOLLOW,
    "5": Mode.ALVIN_AUTOPILOT,
}


@dataclass
class KeyboardJoy:
    """The levels the keys set, as a Joy of ``mapping``'s gamepad.

    Args:
        mapping: the gamepad layout to imitate (its axes, deadman and buttons).
        step: how far one press moves a demand, in (0, 1].
    """

    mapping: JoyMapping
    step: float = 0.25
    levels: dict[str, float] = field(default_factory=lambda: dict.fromkeys(DEMANDS, 0.0))
    _pulse: set[int] = field(default_factory=set)

    def press(self, key: str) -> bool:
        """Take one key; True if it meant something."""
        if key == " ":
            self.levels = dict.fromkeys(DEMANDS, 0.0)
            return True
        if key in KEYS:
            demand, sign = KEYS[key]
            level = self.levels[demand] + sign * self.step
            self.levels[demand] = max(-1.0, min(1.0, round(level, 9)))
            return True
        button: int | None = None
        if key in MODE_KEYS:
            button = self.mapping.modes.get(MODE_KEYS[key])
        elif key == "t":
            button = self.mapping.setpoint_mode
        if button is None:
            return False
        self._pulse.add(button)
        return True

    def joy(self) -> tuple[list[float], list[int]]:
        """The Joy now: axes and buttons (a mode key's button is pressed in one Joy only)."""
        n_axes = 1 + max(m.axis for m in self.mapping.axes.values())
        axes = [0.0] * n_axes
        for demand, m in self.mapping.axes.items():
            axes[m.axis] = self.levels.get(demand, 0.0) / m.scale
        used = [b for b in (self.mapping.deadman, self.mapping.setpoint_mode) if b is not None]
        n_buttons = 1 + max([*used, *self.mapping.modes.values(), 0])
        buttons = [0] * n_buttons
        if self.mapping.deadman is not None:
            buttons[self.mapping.deadman] = 1
        for b in self._pulse:
            buttons[b] = 1
        self._pulse = set()
        return [max(-1.0, min(1.0, a)) for a in axes], buttons
