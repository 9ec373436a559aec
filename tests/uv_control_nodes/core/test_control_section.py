"""The shared readers of the ``control`` section (core/control_section.py)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose

from uv_control_nodes.core import control_section as section
from uv_control_nodes.core.design import PoleSpec
from uv_sim_node.core.config import to_float
from uv_sim_node.core.errors import ConfigError

SMALL = "must be >= 0.03 s (SMALL SAMPLE TIME, the report's rule)"


def _message(call: Any, *args: Any, **kwargs: Any) -> str:
    """The one-line message of the ConfigError ``call`` raises."""
    with pytest.raises(ConfigError) as info:
        call(*args, **kwargs)
    text = str(info.value)
    assert "\n" not in text, text
    return text


# -- sample_time ----------------------------------------------------------------------------


def test_sample_time_default_and_value() -> None:
    """Absent: the mode's default; present: the number; 30 ms itself is allowed."""
    assert section.sample_time({}, 0.1) == 0.1
    assert section.sample_time({"sample_time": 0.05}, 0.1) == 0.05
    assert section.sample_time({"sample_time": 0.03}, 0.1) == 0.03
    assert section.sample_time({"sample_time": 1}, 0.1, positive=True) == 1.0
    assert section.check_sample_time(0.2) == 0.2


@pytest.mark.parametrize("value", [0.02, 0.0, -1.0])
def test_sample_time_below_30_ms_is_small_sample_time(value: float) -> None:
    """Without ``positive`` every value below 30 ms, zero and negative too, gets the rule."""
    text = _message(section.sample_time, {"sample_time": value}, 0.1, "s.yaml")
    assert text == f"s.yaml: control.sample_time: {SMALL} (got {value!r})"


def test_sample_time_positive_refuses_zero_as_not_positive() -> None:
    """With ``positive`` (the bottom follower) zero is ``must be > 0``; 20 ms is the rule."""
    text = _message(section.sample_time, {"sample_time": 0.0}, 0.1, "", positive=True)
    assert text == "control.sample_time: must be > 0 (got 0.0)"
    text = _message(section.sample_time, {"sample_time": 0.02}, 0.1, "", positive=True)
    assert text == f"control.sample_time: {SMALL} (got 0.02)"


def test_sample_time_not_a_number() -> None:
    """A string is refused by the number reader, naming the field."""
    text = _message(section.sample_time, {"sample_time": "fast"}, 0.1)
    assert text == "control.sample_time: must be a number (got 'fast')"


# -- poles ----------------------------------------------------------------------------------


def test_pole_spec_defaults_and_overrides() -> None:
    """Fields absent take the group's default; a missing group is all defaults."""
    default = PoleSpec(0.6, 0.9, 0.8, 4.0)
    assert section.pole_spec({}, "x", default) == default
    got = section.pole_spec({"x": {"wn": 2.0, "observer_speedup": 3}}, "x", default)
    assert got == PoleSpec(2.0, 0.9, 0.8, 3.0)


@pytest.mark.parametrize(
    ("poles", "message"),
    [
        ({"z": {"wn": 0.0}}, "control.poles.z.wn: must be > 0 (got 0.0)"),
        ({"z": {"zeta": -0.5}}, "control.poles.z.zeta: must be > 0 (got -0.5)"),
        ({"z": {"p3": math.nan}}, "control.poles.z.p3: must be finite (got nan)"),
        ({"z": {"w": 1.0}}, "control.poles.z.w: unknown field; allowed: "
                            "wn, zeta, p3, observer_speedup"),
        ({"z": 3}, "control.poles.z: must be a mapping (got 3)"),
    ],
)  # fmt: skip
def test_pole_spec_refusals(poles: dict[str, Any], message: str) -> None:
    """Each bad pole field is named, with its value."""
    assert _message(section.pole_spec, poles, "z", PoleSpec(1.0, 0.7, 2.0)) == message


def test_pole_values_of_a_flat_group() -> None:
    """The orientation mode's flat ``control.poles``: values by name, errors under its name."""
    default = PoleSpec(1.0, 0.7, 2.0, 5.0)
    values = section.pole_values({"zeta": 1.2}, default, "control.poles")
    assert values == {"wn": 1.0, "zeta": 1.2, "p3": 2.0, "observer_speedup": 5.0}
    text = _message(section.pole_values, {"wn": -1.0}, default, "control.poles", "o.yaml")
    assert text == "o.yaml: control.poles.wn: must be > 0 (got -1.0)"


# -- flag -----------------------------------------------------------------------------------


def test_flag_default_and_value() -> None:
    """Absent: the default; a YAML boolean is taken as it is."""
    assert section.flag({}, "redesign", True) is True
    assert section.flag({}, "redesign", False) is False
    assert section.flag({"redesign": False}, "redesign", True) is False


@pytest.mark.parametrize("value", ["yes", 1, 0, None])
def test_flag_refuses_anything_but_a_boolean(value: Any) -> None:
    """``1``, ``"yes"`` and an explicit null are not booleans."""
    text = _message(section.flag, {"predict_stop": value}, "predict_stop", True)
    assert text == f"control.predict_stop: must be true or false (got {value!r})"


# -- noise ----------------------------------------------------------------------------------


def test_sensor_noise_in_radians() -> None:
    """Degrees in, radians out; absent is zero."""
    assert section.sensor_noise({}) == (0.0, 0.0)
    euler, rates = section.sensor_noise({"noise": {"euler_deg": 1.0, "rates_deg_s": 2.0}})
    assert euler == pytest.approx(math.radians(1.0))
    assert rates == pytest.approx(math.radians(2.0))


@pytest.mark.parametrize(
    ("noise", "message"),
    [
        ({"euler_deg": -1.0}, "control.noise.euler_deg: must be >= 0 (got -1.0)"),
        ({"rates_deg_s": "x"}, "control.noise.rates_deg_s: must be a number (got 'x')"),
        ({"euler": 1.0}, "control.noise.euler: unknown field; allowed: euler_deg, rates_deg_s"),
        ("loud", "control.noise: must be a mapping (got 'loud')"),
    ],
)
def test_sensor_noise_refusals(noise: Any, message: str) -> None:
    """Each bad noise field is named, with its value."""
    assert _message(section.sensor_noise, {"noise": noise}) == message


# -- setpoints ------------------------------------------------------------------------------


def _pair(row: Sequence[Any], name: str) -> list[float]:
    return [to_float(row[1], f"{name}[1]", "s.yaml", minimum=0.0), 10.0 * len(row)]


def _rows(rows: Any) -> tuple[np.ndarray, np.ndarray]:
    return section.setpoint_rows(
        rows, (2, 3), 2, _pair, "s.yaml", list_words="t, a", row_words="[t, a] or [t, a, b]"
    )


def test_setpoint_rows_accepted() -> None:
    """Times and the reader's values, row by row; no rows (or null) is an empty table."""
    times, values = _rows([[0, 1.0], [2.5, 3.0, "ignored"]])
    assert_allclose(times, [0.0, 2.5])
    assert_allclose(values, [[1.0, 20.0], [3.0, 30.0]])
    assert values.shape == (2, 2)
    for empty in (None, [], ()):
        times, values = _rows(empty)
        assert times.shape == (0,)
        assert values.shape == (0, 2)


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        ("0 1", "control.setpoints: must be a list of [t, a] rows (got '0 1')"),
        ({"t": 0}, "control.setpoints: must be a list of [t, a] rows (got {'t': 0})"),
        ([[0.0]], "control.setpoints[0]: must be [t, a] or [t, a, b] (got [0.0])"),
        ([[0.0, 1, 2, 3]], "control.setpoints[0]: must be [t, a] or [t, a, b] "
                           "(got [0.0, 1, 2, 3])"),
        ([[0.0, 1], "ab"], "control.setpoints[1]: must be [t, a] or [t, a, b] (got 'ab')"),
        ([[-1.0, 1]], "control.setpoints[0][0]: must be >= 0 (got -1.0)"),
        ([[2, 1], [1.0, 1]], "control.setpoints[1][0]: times must increase strictly "
                             "(previous 2 s) (got 1.0)"),
        ([[2, 1], [2, 1]], "control.setpoints[1][0]: times must increase strictly "
                           "(previous 2 s) (got 2)"),
        ([[0, -1.0]], "control.setpoints[0][1]: must be >= 0 (got -1.0)"),
    ],
)  # fmt: skip
def test_setpoint_rows_refusals(rows: Any, message: str) -> None:
    """The list, a row's shape, its time and (through the reader) its values are named."""
    assert _message(_rows, rows) == f"s.yaml: {message}"


def test_setpoint_rows_name_the_first_bad_field_in_row_order() -> None:
    """A row is read whole before the next: row 0's bad value beats row 1's bad time."""
    text = _message(_rows, [[1.0, -1.0], [0.5, 1.0]])
    assert text == "s.yaml: control.setpoints[0][1]: must be >= 0 (got -1.0)"
