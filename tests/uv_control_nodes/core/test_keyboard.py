"""Tests of the keyboard's key -> Joy core, read back through the teleop's mapping."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from uv_control_nodes.core.keyboard import KeyboardJoy
from uv_control_nodes.core.modes import Mode
from uv_control_nodes.core.teleop import Teleop, TeleopConfig, load_mapping

GAINS = (100.0, 100.0, 100.0, 0.0, 0.0, 100.0)


def _through_teleop(kb: KeyboardJoy) -> tuple[np.ndarray, list[Mode]]:
    teleop = Teleop(kb.mapping, TeleopConfig(gains=GAINS, dead_zone=0.0))
    axes, buttons = kb.joy()
    modes = teleop.on_joy(0.0, axes, buttons)
    return teleop.demand(0.0), modes


def test_keys_step_levels_that_teleop_reads_as_the_demands() -> None:
    """w w d r: surge +0.5, yaw +0.25, heave -0.25 (up) as the Xbox pad would send them."""
    kb = KeyboardJoy(load_mapping("xbox"))
    for key in "wwdr":
        assert kb.press(key)
    demand, modes = _through_teleop(kb)
    assert_allclose(demand, [50.0, 0.0, -25.0, 0.0, 0.0, 25.0])
    assert modes == []


def test_levels_saturate_and_space_stops() -> None:
    """Six presses stop at full; space zeroes everything; unknown keys are ignored."""
    kb = KeyboardJoy(load_mapping("xbox"), step=0.25)
    for _ in range(6):
        kb.press("z")
    assert kb.levels["sway"] == -1.0
    assert not kb.press("?")
    kb.press(" ")
    demand, _ = _through_teleop(kb)
    assert_allclose(demand, np.zeros(6))


def test_mode_keys_pulse_their_button_once() -> None:
    """'3' presses the position button in one Joy, then releases it; the deadman stays held."""
    mapping = load_mapping("xbox")
    kb = KeyboardJoy(mapping)
    kb.press("3")
    _, modes = _through_teleop(kb)
    assert modes == [Mode.POSITION]
    _, buttons = kb.joy()
    assert mapping.deadman is not None
    assert buttons[mapping.deadman] == 1
    assert buttons[mapping.modes[Mode.POSITION]] == 0
