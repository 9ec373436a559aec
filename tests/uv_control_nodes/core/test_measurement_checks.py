"""The readings a controller refuses at the door (core/measurement.py)."""

from __future__ import annotations

import math

import pytest

from uv_control_nodes.core.measurement import (
    DEPTH_RANGE,
    depth_problem,
    fix_problem,
    implausible_depth,
    implausible_fix,
    ping_problem,
    rotation_problem,
)
from uv_sim_node.core.vehicle import load_vehicle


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


@pytest.mark.parametrize(
    ("depth", "why"),
    [
        (10.0, ""),
        (math.nan, "depth nan is not finite"),
        (-math.inf, "depth -inf is not finite"),
        (1e30, "depth 1e+30 m is outside -100..11000 m"),
    ],
)
def test_the_supervisor_takes_a_depth_as_a_reading_only_if_it_is_one(
    depth: float, why: str
) -> None:
    assert depth_problem(depth) == why


def test_a_fix_names_its_first_non_finite_coordinate() -> None:
    assert fix_problem(1.0, 2.0, 3.0) == ""
    assert fix_problem(1.0, math.inf, math.nan) == "position fix y = inf is not finite"
    assert fix_problem(1e30, 0.0, 10.0) == implausible_fix(1e30, 0.0, 10.0) != ""


@pytest.mark.parametrize(
    "q",
    [(0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.7071, 0.7071), (0.0, 0.0, 0.0, 1.3), (0.6, 0.0, 0.0, 0.0)],
)
def test_unit_quaternions_and_near_ones_are_rotations(q: tuple[float, ...]) -> None:
    assert rotation_problem(q) == ""


@pytest.mark.parametrize(
    ("q", "norm"),
    [
        ((0.0, 0.0, 0.0, 0.0), "0"),
        ((math.nan, 0.0, 0.0, 1.0), "nan"),
        ((0.0, 0.0, 0.0, 1e30), "1e+30"),
        ((0.0, math.inf, 0.0, 1.0), "inf"),
        ((0.0, 0.0, 0.3, 0.3), "0.424264"),
    ],
)
def test_no_rotation_is_refused_with_the_quaternion_and_its_norm(
    q: tuple[float, ...], norm: str
) -> None:
    assert rotation_problem(q) == f"orientation {list(q)} is not a rotation (norm {norm})"


def test_a_ping_is_a_range_within_the_sonar_or_no_echo() -> None:
    spec = load_vehicle("rcv150").sonars[0]
    top = spec.max_range
    for ok in (0.0, 0.5 * top, top, top * 1.005, math.inf):
        assert ping_problem(spec, ok) == "", ok
    assert ping_problem(spec, math.nan) == "range nan is not a reading"
    assert ping_problem(spec, -math.inf) == "range -inf is not a reading"
    assert ping_problem(spec, 1e30) == f"range 1e+30 m is outside the sonar's 0..{top:g} m"
    assert ping_problem(spec, -1.0) == f"range -1 m is outside the sonar's 0..{top:g} m"
    assert ping_problem(spec, 5.0, math.nan) == "angle nan is not finite"
