"""Tests of the teleop core: mapping files, dead zone, deadman, stale Joy, intervention,
mode buttons and the set-point mode."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from uv_control_nodes.core.modes import Mode
from uv_control_nodes.core.teleop import (
    JOY_DIR,
    SetpointDriver,
    Teleop,
    TeleopConfig,
    apply_dead_zone,
    load_mapping,
    mapping_from_dict,
)
from uv_sim_node.core.errors import ConfigError

GAINS = (100.0, 50.0, 80.0, 0.0, 0.0, 40.0)
LB, RB, A, B, X, Y = 4, 5, 0, 1, 2, 3  # the Xbox layout's buttons


def _axes(**values: float) -> list[float]:
    """Xbox axes: lx, ly, lt, rx, ry, rt, dx, dy."""
    names = ("lx", "ly", "lt", "rx", "ry", "rt", "dx", "dy")
    return [values.get(n, 0.0) for n in names]


def _buttons(*pressed: int) -> list[int]:
    return [1 if i in pressed else 0 for i in range(11)]


@pytest.fixture
def teleop() -> Teleop:
    return Teleop(load_mapping("xbox"), TeleopConfig(gains=GAINS))


def test_every_shipped_mapping_loads() -> None:
    """The files in data/joy validate; the Xbox one has a deadman and the five mode buttons."""
    files = sorted(JOY_DIR.glob("*.yaml"))
    assert files
    for f in files:
        load_mapping(str(f))
    m = load_mapping("xbox")
    assert m.deadman == LB
    assert set(m.modes) == set(Mode)


def test_dead_zone_is_zero_inside_and_continuous_at_its_edge() -> None:
    """Zero within the zone; 0 at its edge, 1 at full; linear between; sign kept."""
    assert apply_dead_zone(0.1, 0.1) == 0.0
    assert apply_dead_zone(-0.05, 0.1) == 0.0
    assert apply_dead_zone(0.1 + 1e-9, 0.1) == pytest.approx(0.0, abs=1e-8)
    assert apply_dead_zone(1.0, 0.1) == 1.0
    assert apply_dead_zone(-0.55, 0.1) == pytest.approx(-0.5)
    assert apply_dead_zone(math.nan, 0.1) == 0.0


def test_sticks_map_to_the_body_wrench_with_the_deadman(teleop: Teleop) -> None:
    """Left stick up = surge +, right = sway +, right stick up = heave -, right = yaw +."""
    axes = _axes(ly=1.0, lx=-1.0, ry=1.0, rx=-0.55)
    teleop.on_joy(0.0, axes, _buttons())
    assert_array_equal(teleop.demand(0.0), np.zeros(6))  # deadman released
    teleop.on_joy(0.1, axes, _buttons(LB))
    assert_allclose(teleop.demand(0.1), [100.0, 50.0, -80.0, 0.0, 0.0, 20.0])


def test_stale_joy_is_zero_demand(teleop: Teleop) -> None:
    """No Joy for more than joy_timeout (1 s of sim time): zero."""
    teleop.on_joy(2.0, _axes(ly=1.0), _buttons(LB))
    assert teleop.demand(3.0)[0] == 100.0
    assert_array_equal(teleop.demand(3.001), np.zeros(6))


def test_no_demand_outside_manual(teleop: Teleop) -> None:
    """Joystick input is honoured only in manual."""
    teleop.on_joy(0.0, _axes(ly=1.0), _buttons(LB))
    teleop.set_mode(Mode.POSITION)
    assert_array_equal(teleop.demand(0.0), np.zeros(6))


def test_intervention_once_past_the_threshold(teleop: Teleop) -> None:
    """In an automatic mode: a stick past 0.5 (after the dead zone) intervenes, once."""
    teleop.set_mode(Mode.ORIENTATION)
    teleop.on_joy(0.0, _axes(ly=0.5), _buttons(LB))  # 0.44 after the dead zone
    assert not teleop.intervention(0.0)
    teleop.on_joy(0.1, _axes(ly=0.6), _buttons(LB))  # 0.56
    assert teleop.intervention(0.1)
    assert not teleop.intervention(0.2)  # once per episode
    teleop.set_mode(Mode.MANUAL)
    assert not teleop.intervention(0.2)  # never in manual
    teleop.set_mode(Mode.POSITION)
    assert teleop.intervention(0.3)
    teleop.set_mode(Mode.MANUAL)
    teleop.set_mode(Mode.POSITION)
    teleop.on_joy(0.4, _axes(ly=1.0), _buttons())  # deadman released: no intervention
    assert not teleop.intervention(0.4)


def test_no_intervention_in_the_set_point_mode(teleop: Teleop) -> None:
    """With RB toggled on, the sticks move the set point in orientation/position instead."""
    teleop.set_mode(Mode.ORIENTATION)
    teleop.on_joy(0.0, _axes(), _buttons(RB))
    assert teleop.setpoint_mode
    teleop.on_joy(0.1, _axes(rx=-1.0), _buttons(LB))
    assert not teleop.intervention(0.1)
    teleop.set_mode(Mode.BOTTOM_FOLLOW)  # no set-point mode there
    assert teleop.intervention(0.1)


def test_mode_buttons_on_the_press_only(teleop: Teleop) -> None:
    """A button asks for its mode when pressed, not while held."""
    assert teleop.on_joy(0.0, _axes(), _buttons(Y)) == [Mode.POSITION]
    assert teleop.on_joy(0.1, _axes(), _buttons(Y)) == []
    assert teleop.on_joy(0.2, _axes(), _buttons()) == []
    assert teleop.on_joy(0.3, _axes(), _buttons(B, X)) == [Mode.MANUAL, Mode.ORIENTATION]


def test_set_point_mode_moves_yaw_at_the_rate_and_wraps(teleop: Teleop) -> None:
    """Full right stick for 1 s moves psi by attitude_rate (10 deg/s), wrapping at pi."""
    teleop.setpoint_mode = True
    teleop.set_mode(Mode.ORIENTATION)
    teleop.driver(Mode.ORIENTATION).base = np.array([0.0, 0.0, math.pi - 0.1])
    teleop.on_joy(0.0, _axes(rx=-1.0), _buttons(LB))
    out = {}
    for k in range(10):
        out = teleop.setpoints(0.1 * k, 0.1, 0.0)
    psi = out[Mode.ORIENTATION][2]
    assert psi == pytest.approx(math.remainder(math.pi - 0.1 + math.radians(10.0), 2 * math.pi))
    assert psi < 0.0  # wrapped


def test_set_point_mode_moves_position_along_the_heading() -> None:
    """Surge stick at heading 90 deg moves the set point east at `speed`; depth >= 0."""
    cfg = TeleopConfig(gains=GAINS, speed=0.5)
    d = SetpointDriver(Mode.POSITION, cfg, np.array([1.0, 2.0, 0.1]))
    sp = d.step(np.array([1.0, 0.0, -1.0, 0.0, 0.0, 0.0]), 2.0, math.pi / 2)
    assert sp is not None
    assert_allclose(sp, [1.0, 3.0, 0.0], atol=1e-12)  # clamped at the surface
    assert d.step(np.zeros(6), 1.0, 0.0) is None
    assert SetpointDriver(Mode.POSITION, cfg).step(np.ones(6), 1.0, 0.0) is None  # no base


def test_set_point_mode_roll_pitch_clamped() -> None:
    """Roll and pitch set points stop at attitude_limit."""
    cfg = TeleopConfig(gains=GAINS, attitude_limit=0.2, attitude_rate=1.0)
    d = SetpointDriver(Mode.ORIENTATION, cfg, np.zeros(3))
    sp = d.step(np.array([0.0, 0.0, 0.0, 1.0, -1.0, 0.0]), 1.0, 0.0)
    assert sp is not None
    assert_allclose(sp, [0.2, -0.2, 0.0])


def test_position_mode_yaw_stick_moves_the_yaw_hold(teleop: Teleop) -> None:
    """In position's set-point mode the yaw stick moves the orientation yaw hold."""
    teleop.setpoint_mode = True
    teleop.set_mode(Mode.POSITION)
    teleop.driver(Mode.POSITION).base = np.array([0.0, 0.0, 5.0])
    teleop.driver(Mode.ORIENTATION).base = np.zeros(3)
    teleop.on_joy(0.0, _axes(rx=-1.0), _buttons(LB))
    out = teleop.setpoints(0.0, 0.5, 0.0)
    assert set(out) == {Mode.ORIENTATION}
    assert out[Mode.ORIENTATION][2] == pytest.approx(math.radians(5.0))


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"axes": {"surge": {"axis": -1}}}, "axes.surge.axis"),
        ({"axes": {"surge": {"axis": 1.5}}}, "axes.surge.axis"),
        ({"axes": {"surge": {"axis": 1, "scale": 2.0}}}, "axes.surge.scale"),
        ({"axes": {"surge": {"axis": 1, "scale": 0.0}}}, "axes.surge.scale"),
        ({"axes": {"throttle": {"axis": 1}}}, "axes.throttle"),
        ({"axes": {}}, "axes"),
        (
            {"axes": {"surge": {"axis": 1}}, "buttons": {"modes": {"hover": 1}}},
            "buttons.modes.hover",
        ),
        (
            {"axes": {"surge": {"axis": 1}}, "buttons": {"deadman": 1, "modes": {"manual": 1}}},
            "buttons",
        ),
        ({"axes": {"surge": {"axis": 1}}, "colour": "red"}, "colour"),
    ],
)
def test_bad_mapping_names_the_field(data: dict[str, object], field: str) -> None:
    """Each bad field: ConfigError naming it and the file."""
    with pytest.raises(ConfigError) as info:
        mapping_from_dict(data, "pad.yaml")
    assert info.value.field == field
    assert "pad.yaml" in str(info.value)


def test_unknown_mapping_and_bad_file(tmp_path: Path) -> None:
    """An unknown name lists the shipped ones; bad YAML names the file."""
    with pytest.raises(ConfigError, match="xbox"):
        load_mapping("no_such_pad")
    bad = tmp_path / "pad.yaml"
    bad.write_text("axes: [1,\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_mapping(str(bad))


def test_bad_config_names_the_field() -> None:
    """Gains, dead zone, threshold: refused with the field."""
    with pytest.raises(ConfigError, match=r"gains\[5\]"):
        TeleopConfig(gains=(1.0, 1.0, 1.0, 1.0, 1.0, -1.0))
    with pytest.raises(ConfigError, match="dead_zone"):
        TeleopConfig(gains=GAINS, dead_zone=1.0)
    with pytest.raises(ConfigError, match="intervention_threshold"):
        TeleopConfig(gains=GAINS, intervention_threshold=0.0)


def test_a_joy_no_gamepad_can_send_is_refused_naming_the_axis_and_value() -> None:
    """Axes are in -1..1 (a driver's rounding allowed) and the mapping's axes must be there."""
    core = Teleop(load_mapping("xbox"), TeleopConfig(gains=GAINS))
    need = max(m.axis for m in core.mapping.axes.values())
    good = [0.0] * (need + 1)
    assert core.joy_problem(good) == ""
    assert core.joy_problem([1.005, *good[1:]]) == ""
    for bad in (math.nan, math.inf, -math.inf, 1e30, -1.5):
        axes = list(good)
        axes[need] = bad
        assert core.joy_problem(axes) == f"axes[{need}] = {bad!r} is not in -1..1"
    short = core.joy_problem(good[:need])
    assert f"{need} axes" in short
    assert f"axes[{need}]" in short
