"""Tests of the evdev parsing: struct input_event from a byte stream, ranges, joydev order."""

from __future__ import annotations

import errno
import os
import struct
from pathlib import Path

import pytest

from uv_control_nodes.core.evdev import (
    EV_ABS,
    EV_KEY,
    EV_SYN,
    AbsInfo,
    InputEvent,
    JoyState,
    bits,
    button_order,
    eviocgabs,
    eviocgbit,
    fixed_layout,
    parse_events,
    read_layout,
)

BTN_A, BTN_B, BTN_TL, BTN_TRIGGER, BTN_0 = 0x130, 0x131, 0x136, 0x120, 0x100


def _event(kind: int, code: int, value: int, sec: int = 12, usec: int = 500_000) -> bytes:
    # Written independently of the module: the kernel's layout on a 64-bit machine.
    return struct.pack("qqHHi", sec, usec, kind, code, value)


def test_event_is_24_bytes_as_the_kernel_writes_it() -> None:
    """Two longs, two u16 and an s32 on x86-64/aarch64."""
    assert len(_event(EV_KEY, BTN_A, 1)) == 24


def test_ioctl_numbers_match_linux_input_h() -> None:
    """EVIOCGABS(ABS_X) = 0x80184540; EVIOCGBIT(EV_KEY, 96) = 0x80604521 (from the headers)."""
    assert eviocgabs(0) == 0x80184540
    assert eviocgbit(EV_KEY, 96) == 0x80604521


def test_parse_splits_a_stream_and_keeps_the_tail() -> None:
    """Events from any chunking: an incomplete record waits for the rest."""
    stream = _event(EV_ABS, 1, -32768) + _event(EV_KEY, BTN_A, 1) + _event(EV_SYN, 0, 0)
    events, rest = parse_events(stream[:30])
    assert len(events) == 1
    assert events[0] == InputEvent(12.5, EV_ABS, 1, -32768)
    events, rest = parse_events(rest + stream[30:])
    assert rest == b""
    assert [(e.type, e.code, e.value) for e in events] == [(EV_KEY, BTN_A, 1), (EV_SYN, 0, 0)]


def test_normalise_over_the_range_negated_as_ros_joy() -> None:
    """Stick: min -> +1 (left/up), max -> -1, centre 0; trigger 0..255 released -> +1."""
    stick = AbsInfo(0, -32768, 32767)
    assert stick.normalise(-32768) == 1.0
    assert stick.normalise(32767) == -1.0
    assert stick.normalise(0) == pytest.approx(-1.0 / 65535, abs=1e-12)
    trigger = AbsInfo(0, 0, 255)
    assert trigger.normalise(0) == 1.0
    assert trigger.normalise(255) == -1.0
    assert AbsInfo(5, 5, 5).normalise(5) == 0.0
    assert stick.normalise(99999) == -1.0  # clamped


def test_frames_close_on_syn_report_only() -> None:
    """The state changes with each event; a Joy is due at SYN_REPORT, not at SYN_DROPPED."""
    state = JoyState([0, 1], [BTN_A], {0: AbsInfo(0, -100, 100), 1: AbsInfo(0, -100, 100)})
    assert not state.apply(InputEvent(0.0, EV_ABS, 1, -100))
    assert not state.apply(InputEvent(0.0, EV_KEY, BTN_A, 1))
    assert not state.apply(InputEvent(0.0, EV_SYN, 3, 0))  # SYN_DROPPED
    assert state.dropped == 1
    assert state.apply(InputEvent(0.0, EV_SYN, 0, 0))
    assert state.joy() == ([0.0, 1.0], [1])
    state.apply(InputEvent(0.0, EV_KEY, BTN_A, 2))  # autorepeat: still pressed
    state.apply(InputEvent(0.0, EV_KEY, 0x999, 1))  # a code the device does not have
    assert state.joy()[1] == [1]


def test_button_order_is_joydevs() -> None:
    """BTN_JOYSTICK and up first, then BTN_MISC..; keyboard keys are not buttons."""
    assert button_order([BTN_0, BTN_B, 30, BTN_A, BTN_TRIGGER]) == [
        BTN_TRIGGER,
        BTN_A,
        BTN_B,
        BTN_0,
    ]


def test_bits_of_a_mask() -> None:
    """EVIOCGBIT's little-endian bitmask to codes."""
    mask = bytearray(48)
    for code in (0, 1, 0x130, 0x13E):
        mask[code // 8] |= 1 << (code % 8)
    assert bits(bytes(mask)) == [0, 1, 0x130, 0x13E]


def test_a_file_of_events_through_a_fixed_layout(tmp_path: Path) -> None:
    """A recording read back from a file: no ioctls (ENOTTY), the layout from the caller."""
    path = tmp_path / "events.bin"
    path.write_bytes(_event(EV_ABS, 0, 32767) + _event(EV_KEY, BTN_TL, 1) + _event(EV_SYN, 0, 0))
    fd = os.open(path, os.O_RDONLY)
    try:
        with pytest.raises(OSError) as info:  # noqa: PT011  (the errno is checked)
            read_layout(fd)
        assert info.value.errno == errno.ENOTTY
        state = fixed_layout([1, 0], [BTN_TL, BTN_A], -32768, 32767)
        events, rest = parse_events(os.read(fd, 4096))
    finally:
        os.close(fd)
    assert rest == b""
    frames = [state.apply(e) for e in events]
    assert frames == [False, False, True]
    axes, buttons = state.joy()
    assert axes[0] == -1.0  # ABS_X at max: right = -1
    assert state.buttons == [BTN_A, BTN_TL]  # ascending, as joydev
    assert buttons == [0, 1]
