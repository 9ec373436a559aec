"""The readings a controller refuses at the door (core/measurement.py)."""

from __future__ import annotations

import math

import pytest

from uv_control_nodes.core.measurement import DEPTH_RANGE, implausible_depth, implausible_fix


@pytest.mark.parametrize("depth", [0.0, 10.0, -0.5, DEPTH_RANGE[0], DEPTH_RANGE[1], 4500.0])
def test_depths_a_sea_has_pass(depth: float) -> None:
    assert implausible_depth(depth) == ""


@pytest.mark.parametrize("depth", [1e30, -1e30, 11_000.001, -100.5])
def test_depths_no_sea_has_are_refused_with_the_value(depth: float) -> None:
    assert implausible_depth(depth) == f"depth {depth:g} m is outside -100..11000 m"


@pytest.mark.parametrize("depth", [math.nan, math.inf, -math.inf])
def test_a_non_finite_depth_is_the_sensors_silence_not_a_reading(depth: float) -> None:
    assert implausible_depth(depth) == ""


def test_a_fix_no_map_has_is_refused_and_a_near_one_passes() -> None:
    assert implausible_fix(120.0, -40.0, 10.0) == ""
    assert implausible_fix(math.nan, 0.0, 0.0) == "", "not finite: the sensor's silence"
    assert implausible_fix(1e30, 0.0, 10.0) == (
        "position fix (1e+30, 0) m is beyond 1e+06 m of the origin"
    )
    assert implausible_fix(0.0, 0.0, 1e30) == (
        "position fix depth 1e+30 m is outside -100..11000 m"
    )
