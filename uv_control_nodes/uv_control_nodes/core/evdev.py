"""Linux evdev for a gamepad, without python-evdev: ``struct input_event`` and the ioctls.

A device node ``/dev/input/eventN`` delivers ``struct input_event`` records (linux/input.h)::

    struct input_event { struct timeval time; __u16 type; __u16 code; __s32 value; };

24 bytes on a 64-bit machine (``timeval`` is two ``long``). ``EV_ABS`` records carry an axis'
raw position, ``EV_KEY`` a button (1 pressed, 0 released, 2 autorepeat), and ``EV_SYN /
SYN_REPORT`` closes a frame: the state is consistent only there. ``SYN_DROPPED`` says the
kernel's buffer overflowed and events were lost; the state is then unknown until the next
report (we keep the last values, which the next frame corrects).

Which axes and buttons a device has comes from ``EVIOCGBIT``, each axis' range from
``EVIOCGABS`` (``struct input_absinfo``: value, minimum, maximum, fuzz, flat, resolution).
:class:`JoyState` orders them as the kernel's joydev (``/dev/input/jsN``) and hence the ROS
``joy`` package do: axes by ascending code; buttons from ``BTN_JOYSTICK`` up, then
``BTN_MISC`` to ``BTN_JOYSTICK - 1``. Axes are scaled to [-1, 1] over the device's range and
negated, as ``joy_node`` does (stick left or up is +1; a trigger released is +1).

References:
    linux/include/uapi/linux/input.h, input-event-codes.h (the structs, codes, ioctls);
    linux/drivers/input/joydev.c (the axis and button order); ROS joy's joy_node (the sign).
"""

from __future__ import annotations

import fcntl
import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

__all__ = [
    "ABSINFO",
    "BTN_JOYSTICK",
    "BTN_MISC",
    "EVENT",
    "EV_ABS",
    "EV_KEY",
    "EV_SYN",
    "AbsInfo",
    "InputEvent",
    "JoyState",
    "bits",
    "button_order",
    "device_name",
    "eviocgabs",
    "eviocgbit",
    "eviocgname",
    "fixed_layout",
    "is_gamepad",
    "parse_events",
    "read_layout",
]

EVENT = struct.Struct("@llHHi")
"""struct input_event: tv_sec, tv_usec (long), type, code (u16), value (s32)."""
ABSINFO = struct.Struct("@6i")
"""struct input_absinfo: value, minimum, maximum, fuzz, flat, resolution (s32)."""
EV_SYN, EV_KEY, EV_ABS = 0x00, 0x01, 0x03
SYN_REPORT, SYN_DROPPED = 0, 3
BTN_MISC, BTN_JOYSTICK = 0x100, 0x120
KEY_MAX, ABS_MAX = 0x2FF, 0x3F
ABS_X, BTN_GAMEPAD = 0x00, 0x130

_IOC_READ = 2


def _ioc(direction: int, kind: int, number: int, size: int) -> int:
    # linux/include/uapi/asm-generic/ioctl.h: dir(2) size(14) type(8) nr(8).
    return (direction << 30) | (size << 16) | (kind << 8) | number


def eviocgbit(ev: int, length: int) -> int:
    """The ioctl that reads the bitmask of event type ``ev``'s codes (``length`` bytes)."""
    return _ioc(_IOC_READ, ord("E"), 0x20 + ev, length)


def eviocgabs(code: int) -> int:
    """The ioctl that reads axis ``code``'s struct input_absinfo."""
    return _ioc(_IOC_READ, ord("E"), 0x40 + code, ABSINFO.size)


def eviocgname(length: int = 256) -> int:
    """The ioctl that reads the device's name."""
    return _ioc(_IOC_READ, ord("E"), 0x06, length)


def bits(mask: bytes) -> list[int]:
    """The codes set in an ``EVIOCGBIT`` bitmask (little-endian bytes of longs)."""
    return [8 * i + b for i, byte in enumerate(mask) for b in range(8) if byte >> b & 1]


@dataclass(frozen=True)
class InputEvent:
    """One ``struct input_event``; ``time`` s (the kernel's timestamp)."""

    time: float
    type: int
    code: int
    value: int


def parse_events(data: bytes) -> tuple[list[InputEvent], bytes]:
    """Split a byte stream into events; the incomplete tail is returned to prepend next time."""
    n = len(data) // EVENT.size * EVENT.size
    events = [
        InputEvent(sec + usec * 1e-6, kind, code, value)
        for sec, usec, kind, code, value in EVENT.iter_unpack(data[:n])
    ]
    return events, data[n:]


@dataclass(frozen=True)
class AbsInfo:
    """An axis' range (struct input_absinfo)."""

    value: int
    minimum: int
    maximum: int
    fuzz: int = 0
    flat: int = 0
    resolution: int = 0

    @classmethod
    def unpack(cls, raw: bytes) -> AbsInfo:
        """From the ioctl's 24 bytes."""
        return cls(*ABSINFO.unpack(raw))

    def normalise(self, value: int) -> float:
        """``value`` in [-1, 1] over [minimum, maximum], negated as ROS joy does (0 if empty)."""
        span = self.maximum - self.minimum
        if span <= 0:
            return 0.0
        x = 2.0 * (value - self.minimum) / span - 1.0
        return -max(-1.0, min(1.0, x))


def button_order(codes: Iterable[int]) -> list[int]:
    """Buttons in joydev's order: ``BTN_JOYSTICK..KEY_MAX``, then ``BTN_MISC..BTN_JOYSTICK-1``.

    Keyboard keys (below ``BTN_MISC``) are not buttons of a joystick.
    """
    c = sorted(set(codes))
    return [k for k in c if BTN_JOYSTICK <= k <= KEY_MAX] + [
        k for k in c if BTN_MISC <= k < BTN_JOYSTICK
    ]


@dataclass
class JoyState:
    """The Joy a device's events describe, frame by frame.

    Args:
        axes: EV_ABS codes, ascending (the Joy's axes order).
        buttons: EV_KEY codes in :func:`button_order`.
        absinfo: the range of each axis code.
    """

    axes: Sequence[int]
    buttons: Sequence[int]
    absinfo: dict[int, AbsInfo]
    _axis_values: dict[int, float] = field(default_factory=dict)
    _button_values: dict[int, int] = field(default_factory=dict)
    dropped: int = 0

    def __post_init__(self) -> None:
        for code in self.axes:
            info = self.absinfo.get(code)
            self._axis_values[code] = 0.0 if info is None else info.normalise(info.value)
        for code in self.buttons:
            self._button_values[code] = 0

    def apply(self, event: InputEvent) -> bool:
        """Take one event; True when it closes a frame (publish then)."""
        if event.type == EV_ABS and event.code in self._axis_values:
            info = self.absinfo.get(event.code)
            if info is not None:
                self._axis_values[event.code] = info.normalise(event.value)
        elif event.type == EV_KEY and event.code in self._button_values:
            self._button_values[event.code] = 1 if event.value else 0
        elif event.type == EV_SYN:
            if event.code == SYN_DROPPED:
                self.dropped += 1
                return False
            return event.code == SYN_REPORT
        return False

    def joy(self) -> tuple[list[float], list[int]]:
        """(axes in [-1, 1], buttons 0/1) in the Joy's order."""
        return (
            [self._axis_values[c] for c in self.axes],
            [self._button_values[c] for c in self.buttons],
        )


def read_layout(fd: int) -> JoyState:
    """The axes, buttons and ranges of the device open on ``fd`` (EVIOCGBIT, EVIOCGABS).

    Raises:
        OSError: not an evdev device (ENOTTY for a pipe or a file).
    """
    abs_mask = bytearray((ABS_MAX + 8) // 8)
    fcntl.ioctl(fd, eviocgbit(EV_ABS, len(abs_mask)), abs_mask)
    key_mask = bytearray((KEY_MAX + 8) // 8)
    fcntl.ioctl(fd, eviocgbit(EV_KEY, len(key_mask)), key_mask)
    axes = bits(bytes(abs_mask))
    info: dict[int, AbsInfo] = {}
    for code in axes:
        raw = bytearray(ABSINFO.size)
        fcntl.ioctl(fd, eviocgabs(code), raw)
        info[code] = AbsInfo.unpack(bytes(raw))
    return JoyState(axes, button_order(bits(bytes(key_mask))), info)


def device_name(fd: int) -> str:
    """The device's name (EVIOCGNAME), or "" when it has none."""
    buf = bytearray(256)
    try:
        fcntl.ioctl(fd, eviocgname(len(buf)), buf)
    except OSError:
        return ""
    return bytes(buf).split(b"\0", 1)[0].decode(errors="replace")


def is_gamepad(state: JoyState) -> bool:
    """A joystick or gamepad: an X axis and at least one joystick/gamepad button."""
    return ABS_X in state.axes and bool(state.buttons)


def fixed_layout(
    axes: Sequence[int], buttons: Sequence[int], minimum: int, maximum: int
) -> JoyState:
    """A layout given by hand (a pipe or a recording has no ioctls): one range for all axes."""
    centre = (minimum + maximum) // 2
    info = {c: AbsInfo(centre, minimum, maximum) for c in axes}
    return JoyState(sorted(set(axes)), button_order(buttons), info)
