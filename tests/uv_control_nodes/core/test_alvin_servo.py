"""The ALVIN servo: a relay with dead zone and hysteresis (report ch. 7, Fig. 7.7)."""

from __future__ import annotations

import math

import pytest

from uv_control_nodes.core.alvin_servo import BangBangServo, ServoError


def test_switching_with_dead_zone_and_hysteresis() -> None:
    """D = 1 m, H = 0.4 m: on at |e| >= 1, off at |e| <= 0.6, held in between (hand sequence)."""
    servo = BangBangServo(1.0, 0.4)
    sequence = [
        (0.0, 0),
        (0.9, 0),  # inside the dead zone, coming from off: stays off
        (1.0, 1),  # reaches D: down
        (0.7, 1),  # above D - H: held (the hysteresis)
        (0.61, 1),
        (0.6, 0),  # at D - H: off
        (0.9, 0),  # coming from off, 0.9 < D: stays off
        (-0.95, 0),
        (-1.2, -1),  # up
        (-0.7, -1),  # held
        (-0.5, 0),  # off
        (1.5, 1),
        (-1.0, -1),  # a direct reversal: one switching
    ]
    for error, expected in sequence:
        assert servo.update(error) == expected, error
    assert servo.state == -1
    assert servo.switchings == 6  # on, off, up, off, down, reversal


def test_hysteresis_halves_switchings_on_a_slow_oscillation_near_threshold() -> None:
    """A 0.3 m ripple at the on threshold: a plain dead zone toggles twice a cycle, H = 0.4 once."""
    plain = BangBangServo(1.0, 0.0)
    held = BangBangServo(1.0, 0.4)
    for k in range(400):
        e = 1.0 + 0.15 * math.sin(2.0 * math.pi * k / 20.0)
        plain.update(e)
        held.update(e)
    assert plain.switchings == 40  # 20 cycles, on and off in each
    assert held.switchings == 1  # on once, never below 0.6 again


def test_ideal_relay_and_plain_dead_zone() -> None:
    """D = H = 0: the sign of e; H = 0: off as soon as |e| < D."""
    relay = BangBangServo(0.0, 0.0)
    assert [relay.update(e) for e in (0.2, 0.0, -0.1, -0.1)] == [1, 0, -1, -1]
    assert relay.switchings == 3
    plain = BangBangServo(0.5, 0.0)
    assert [plain.update(e) for e in (0.5, 0.49, -0.6, -0.2)] == [1, 0, -1, 0]


def test_set_band_keeps_the_state() -> None:
    """A new band from TANG applies from the next error; the output does not jump."""
    servo = BangBangServo(1.0, 0.2)
    assert servo.update(1.1) == 1
    servo.set_band(2.0, 0.5)
    assert (servo.dead_zone, servo.hysteresis) == (2.0, 0.5)
    assert servo.update(1.6) == 1  # above the new off threshold 1.5: held
    assert servo.update(1.4) == 0
    assert servo.switchings == 2


@pytest.mark.parametrize(
    ("dead", "hyst", "match"),
    [(-1.0, 0.0, "dead_zone"), (1.0, 1.5, "hysteresis"), (math.nan, 0.0, "dead_zone"),
     (1.0, -0.1, "hysteresis")],
)  # fmt: skip
def test_bad_band_refused(dead: float, hyst: float, match: str) -> None:
    """A band outside 0 <= H <= D is refused with the field named."""
    with pytest.raises(ServoError, match=match):
        BangBangServo(dead, hyst)


def test_non_finite_error_refused() -> None:
    """NaN never reaches a thruster."""
    servo = BangBangServo(1.0, 0.2)
    with pytest.raises(ServoError, match="finite"):
        servo.update(math.nan)
