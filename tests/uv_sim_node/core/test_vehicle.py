"""Tests of the vehicle files: the shipped vehicles, their derived numbers, and every bad field."""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose

from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.vehicle import (
    describe_vehicle,
    load_vehicle,
    parse_vehicle,
    shipped_vehicles,
)

KNOT = 1852.0 / 3600.0  # m/s

MINIMAL: dict[str, Any] = {
    "name": "box",
    "mass": 10.0,
    "buoyancy": 98.0665,
    "r_g": [0.0, 0.0, 0.05],
    "inertia": [1.0, 2.0, 2.0],
    "drag_quadratic": [5.0, 6.0, 7.0, 1.0, 1.0, 1.0],
    "thrusters": [
        {
            "name": "main",
            "position": [-0.5, 0.0, 0.0],
            "direction": [1.0, 0.0, 0.0],
            "max_forward": 20.0,
            "max_reverse": 10.0,
            "time_constant": 0.2,
            "steering": {
                "axis": [0.0, 0.0, 1.0],
                "max_angle": 0.4,
                "max_rate": 0.2,
                "time_constant": 0.2,
            },
        },
        {
            "name": "yaw",
            "unit_wrench": [0, 0, 0, 0, 0, 1],
            "max_forward": 5.0,
            "time_constant": 1.0,
        },
    ],
    "sonars": [
        {
            "name": "A",
            "position": [0.5, 0.0, 0.0],
            "pitch": 0.0,
            "max_range": 30.0,
            "rate": 2.0,
            "trusted_range": 12.0,
        },
    ],
}


def _write(tmp_path: Path, data: Any) -> Path:
    """Write a vehicle mapping to a YAML file."""
    path = tmp_path / "vehicle.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def _set(path: str, value: Any) -> Callable[[dict[str, Any]], None]:
    """A mutation that sets a dotted/indexed field (``thrusters.0.time_constant``)."""

    def mutate(data: dict[str, Any]) -> None:
        keys = path.split(".")
        target: Any = data
        for key in keys[:-1]:
            target = target[int(key)] if isinstance(target, list) else target[key]
        last = keys[-1]
        if isinstance(target, list):
            target[int(last)] = value
        else:
            target[last] = value

    return mutate


def _delete(path: str) -> Callable[[dict[str, Any]], None]:
    """A mutation that removes a field."""

    def mutate(data: dict[str, Any]) -> None:
        keys = path.split(".")
        target: Any = data
        for key in keys[:-1]:
            target = target[int(key)] if isinstance(target, list) else target[key]
        del target[keys[-1]]

    return mutate


def _duplicate_thruster_name(data: dict[str, Any]) -> None:
    data["thrusters"][1]["name"] = "main"


def _both_direction_and_wrench(data: dict[str, Any]) -> None:
    data["thrusters"][0]["unit_wrench"] = [1, 0, 0, 0, 0, 0]


BAD_FIELDS = [
    # (id, mutation, field named in the message, value shown in the message)
    ("missing-mass", _delete("mass"), "mass", "is required"),
    ("mass-string", _set("mass", "heavy"), "mass", "'heavy'"),
    ("mass-negative", _set("mass", -5.0), "mass", "-5.0"),
    ("mass-zero", _set("mass", 0), "mass", "got 0"),
    ("mass-nan", _set("mass", math.nan), "mass", "nan"),
    ("mass-bool", _set("mass", True), "mass", "True"),
    ("buoyancy-negative", _set("buoyancy", -1.0), "buoyancy", "-1.0"),
    ("gravity-zero", _set("gravity", 0.0), "gravity", "got 0.0"),
    ("r_g-short", _set("r_g", [0.0, 0.1]), "r_g", "[0.0, 0.1]"),
    ("r_g-text", _set("r_g.2", "low"), "r_g[2]", "'low'"),
    ("inertia-not-pd", _set("inertia", [1.0, -1.0, 1.0]), "inertia", "[1.0, -1.0, 1.0]"),
    (
        "inertia-asymmetric",
        _set("inertia", [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]),
        "inertia",
        "[[1, 0.5, 0]",
    ),
    ("inertia-about", _set("inertia_about", "centre"), "inertia_about", "'centre'"),
    ("drag-negative", _set("drag_quadratic.1", -6.0), "drag_quadratic[1]", "-6.0"),
    ("drag-length", _set("drag_quadratic", [1.0, 2.0]), "drag_quadratic", "[1.0, 2.0]"),
    ("drag-missing", _delete("drag_quadratic"), "drag_quadratic", "is required"),
    ("added-mass-negative", _set("added_mass", [0, 0, -1, 0, 0, 0]), "added_mass[2]", "-1.0"),
    ("coupled-not-bool", _set("drag_speed_coupled", "maybe"), "drag_speed_coupled", "'maybe'"),
    ("unknown-field", _set("colour", "yellow"), "colour", "unknown field"),
    ("thrusters-missing", _delete("thrusters"), "thrusters", "is required"),
    ("thrusters-not-list", _set("thrusters", {"a": 1}), "thrusters", "{'a': 1}"),
    ("tau-zero", _set("thrusters.0.time_constant", 0.0), "thrusters[0].time_constant", "got 0.0"),
    ("tau-negative", _set("thrusters.1.time_constant", -1.0), "thrusters[1].time_constant", "-1.0"),
    (
        "tau-missing",
        _delete("thrusters.0.time_constant"),
        "thrusters[0].time_constant",
        "is required",
    ),
    (
        "direction-not-unit",
        _set("thrusters.0.direction", [1.0, 1.0, 0.0]),
        "thrusters[0].direction",
        "[1.0, 1.0, 0.0]",
    ),
    ("direction-and-wrench", _both_direction_and_wrench, "thrusters[0].direction", "exactly one"),
    (
        "max-forward-text",
        _set("thrusters.0.max_forward", "lots"),
        "thrusters[0].max_forward",
        "'lots'",
    ),
    (
        "max-forward-zero",
        _set("thrusters.0.max_forward", 0.0),
        "thrusters[0].max_forward",
        "got 0.0",
    ),
    (
        "max-reverse-negative",
        _set("thrusters.0.max_reverse", -2.0),
        "thrusters[0].max_reverse",
        "-2.0",
    ),
    ("thruster-unknown", _set("thrusters.0.colour", "red"), "thrusters[0].colour", "unknown field"),
    ("thruster-name-missing", _delete("thrusters.0.name"), "thrusters[0].name", "is required"),
    ("thruster-duplicate", _duplicate_thruster_name, "thrusters[1].name", "'main'"),
    (
        "wrench-zero",
        _set("thrusters.1.unit_wrench", [0, 0, 0, 0, 0, 0]),
        "thrusters[1].unit_wrench",
        "[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
    ),
    (
        "steering-rate-zero",
        _set("thrusters.0.steering.max_rate", 0.0),
        "thrusters[0].steering.max_rate",
        "got 0.0",
    ),
    (
        "steering-tau-negative",
        _set("thrusters.0.steering.time_constant", -0.1),
        "thrusters[0].steering.time_constant",
        "-0.1",
    ),
    (
        "steering-axis-not-unit",
        _set("thrusters.0.steering.axis", [0.0, 0.0, 2.0]),
        "thrusters[0].steering.axis",
        "[0.0, 0.0, 2.0]",
    ),
    (
        "steering-angle-too-big",
        _set("thrusters.0.steering.max_angle", 4.0),
        "thrusters[0].steering.max_angle",
        "4.0",
    ),
    (
        "steering-on-ideal",
        _set("thrusters.1.steering", {"axis": [0, 0, 1]}),
        "thrusters[1].steering",
        "{'axis': [0, 0, 1]}",
    ),
    ("sonar-rate-missing", _delete("sonars.0.rate"), "sonars[0].rate", "is required"),
    ("sonar-range-negative", _set("sonars.0.max_range", -3.0), "sonars[0].max_range", "-3.0"),
    ("sonar-min-over-max", _set("sonars.0.min_range", 40.0), "sonars[0].min_range", "40.0"),
    (
        "sonar-trusted-over-max",
        _set("sonars.0.trusted_range", 31.0),
        "sonars[0].trusted_range",
        "31.0",
    ),
    ("sonar-steerable-text", _set("sonars.0.steerable", "yes"), "sonars[0].steerable", "'yes'"),
    ("sonar-unknown", _set("sonars.0.range", 3.0), "sonars[0].range", "unknown field"),
    ("sonar-position-short", _set("sonars.0.position", [1.0]), "sonars[0].position", "[1.0]"),
    ("dimensions-zero", _set("dimensions", [1.0, 0.0, 1.0]), "dimensions[1]", "0.0"),
    ("dimensions-short", _set("dimensions", [1.0, 1.0]), "dimensions", "[1.0, 1.0]"),
]


def test_minimal_vehicle_is_valid(tmp_path: Path) -> None:
    """The base of the bad-field cases loads (so each case fails for its own field only)."""
    params = load_vehicle(_write(tmp_path, MINIMAL))
    assert params.name == "box"
    assert params.thrusters[1].ideal
    assert params.thrusters[1].max_reverse == 5.0  # defaults to max_forward
    assert_allclose(params.thrusters[0].unit_wrench, [1, 0, 0, 0, 0, 0], atol=0.0)
    assert_allclose(params.drag_linear, 0.0, atol=0.0)
    assert params.dimensions is None  # optional


def test_shipped_dimensions_are_the_reports() -> None:
    """RCV-150 58.5 x 51.5 x 44.5 in; ALVIN 23 ft long, 8.5 ft beam (ch. 8)."""
    assert load_vehicle("rcv150").dimensions == pytest.approx((1.486, 1.308, 1.130), abs=1e-3)
    assert load_vehicle("alvin").dimensions == pytest.approx(
        (23 * 0.3048, 8.5 * 0.3048, 8.5 * 0.3048)
    )
    assert load_vehicle("mdl6").dimensions is None


@pytest.mark.parametrize(
    ("mutate", "field", "shown"),
    [case[1:] for case in BAD_FIELDS],
    ids=[case[0] for case in BAD_FIELDS],
)
def test_bad_field_is_named_with_its_value(
    tmp_path: Path, mutate: Callable[[dict[str, Any]], None], field: str, shown: str
) -> None:
    """Every kind of bad field raises ConfigError whose message names the field and value."""
    data = copy.deepcopy(MINIMAL)
    mutate(data)
    path = _write(tmp_path, data)
    with pytest.raises(ConfigError) as info:
        load_vehicle(path)
    message = str(info.value)
    assert info.value.field == field
    assert f"{field}:" in message
    assert shown in message
    assert str(path) in message


def test_unknown_vehicle_name_lists_shipped_names() -> None:
    """An unknown name raises ConfigError listing mdl6, rcv150 and alvin."""
    with pytest.raises(ConfigError, match=r"unknown vehicle name.*alvin, mdl6, rcv150.*'rcv151'"):
        load_vehicle("rcv151")


@pytest.mark.parametrize(
    "text", ["name: [unclosed", "- just\n- a list\n"], ids=["bad-yaml", "not-a-mapping"]
)
def test_bad_file_content_is_refused(tmp_path: Path, text: str) -> None:
    """Invalid YAML or a non-mapping is a ConfigError naming the file."""
    path = tmp_path / "bad.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError, match="vehicle file"):
        load_vehicle(path)


def test_unreadable_file_is_refused(tmp_path: Path) -> None:
    """A missing file (or a directory) is a ConfigError naming it, not an OSError."""
    with pytest.raises(ConfigError, match=r"cannot read .*missing\.yaml"):
        load_vehicle(str(tmp_path / "missing.yaml"))
    with pytest.raises(ConfigError, match="cannot read"):
        load_vehicle(tmp_path)


def test_shipped_vehicles_load_and_describe_as_json() -> None:
    """All shipped files load; describe_vehicle is JSON-able with the documented keys."""
    assert shipped_vehicles() == ["alvin", "mdl6", "rcv150"]
    for name in shipped_vehicles():
        params = load_vehicle(name)
        info = json.loads(json.dumps(describe_vehicle(params)))
        for key in (
            "mass",
            "weight",
            "buoyancy",
            "r_g",
            "r_b",
            "inertia",
            "drag_quadratic",
            "drag_linear",
            "added_mass",
            "thrusters",
            "sonars",
        ):
            assert key in info
        assert len(info["drag_quadratic"]) == 6
        assert np.array(info["inertia"]).shape == (3, 3)
        assert info["weight"] == pytest.approx(params.mass * 9.80665, rel=1e-12)


def test_shipped_arrays_are_read_only() -> None:
    """Arrays of a loaded (frozen) vehicle cannot be changed in place."""
    params = load_vehicle("rcv150")
    with pytest.raises(ValueError, match="read-only"):
        params.r_g[2] = 1.0


def test_rcv150_thrust_reaches_the_reported_speeds() -> None:
    """The derived thrusts give 2 kn fwd, 1.5 kn rev, 1 kn down and 90 deg/s yaw (rtol 1e-4)."""
    p = load_vehicle("rcv150")
    c, c_yaw = p.drag_quadratic[0], p.drag_quadratic[5]
    port, stbd, v_port, _v_stbd = p.thrusters
    assert 2 * port.max_forward == pytest.approx(c * (2 * KNOT) ** 2, rel=1e-4)
    assert 2 * port.max_reverse == pytest.approx(c * (1.5 * KNOT) ** 2, rel=1e-4)
    dive = 2 * v_port.max_forward * v_port.direction[2]
    assert dive == pytest.approx(c * KNOT**2 + (p.buoyancy - p.weight), rel=1e-4)
    yaw = port.max_reverse * (port.unit_wrench[5] - stbd.unit_wrench[5])
    assert yaw == pytest.approx(c_yaw * (math.pi / 2) ** 2, rel=1e-4)
    # Sum = heave, difference = sway; yaw from the aft pair; pitch and roll not actuated.
    b = p.allocation_matrix()
    assert_allclose(b @ [0, 0, 1, 1], [0, 0, 2 * v_port.direction[2], 0, 0, 0], atol=1e-6)
    assert np.linalg.matrix_rank(b) == 4
    assert p.mass == pytest.approx(1060 * 0.45359237, rel=1e-6)
    assert p.buoyancy - p.weight == pytest.approx(15 * 4.4482216, rel=1e-3)


def test_rcv150_sonars_look_ahead_astern_and_down() -> None:
    """Sonars A, B, C, D: ahead, astern, down at the bow and down at the stern."""
    sonars = {s.name: s for s in load_vehicle("rcv150").sonars}
    assert sonars["A"].pitch == pytest.approx(0.0)
    assert sonars["A"].position[0] > 0
    assert abs(sonars["B"].pitch) == pytest.approx(math.pi, abs=1e-6)
    assert sonars["B"].position[0] < 0
    for name, sign in (("C", 1.0), ("D", -1.0)):
        assert sonars[name].pitch == pytest.approx(-math.pi / 2, abs=1e-6)
        assert math.copysign(1.0, sonars[name].position[0]) == sign


def test_alvin_figures() -> None:
    """ALVIN: neutral, I_o = m (k^2 + z_g^2) on x/y, steered stern, two 2 Hz sonars (40 ft)."""
    p = load_vehicle("alvin")
    assert p.buoyancy == pytest.approx(p.weight, rel=1e-12)
    k, z_g = 2.0 * 0.3048, 22 * 0.0254
    assert_allclose(
        np.diag(p.inertia), p.mass * np.array([k**2 + z_g**2, k**2 + z_g**2, k**2]), rtol=1e-6
    )
    stern = p.thrusters[0]
    assert stern.steering is not None
    assert stern.steering.max_rate == pytest.approx(math.radians(10.0), rel=1e-6)
    assert stern.steering.max_angle == pytest.approx(math.radians(25.0), rel=1e-6)
    assert p.drag_quadratic_negative[2] > p.drag_quadratic[2]  # up (0.33) > down (0.26)
    assert len(p.sonars) == 2
    for s in p.sonars:
        assert s.steerable
        assert s.rate == 2.0
        assert s.resolution == 0.1
        assert s.trusted_range == pytest.approx(40 * 0.3048, rel=1e-9)


def test_mdl6_is_fully_actuated_with_the_fortran_lag() -> None:
    """mdl6: three moment actuators with 2 s lag (rank 3 in rotation), plus three forces."""
    p = load_vehicle("mdl6")
    b = p.allocation_matrix()
    moments = [t for t in p.thrusters if t.time_constant == 2.0]
    assert len(moments) == 3
    assert np.linalg.matrix_rank(b[3:, :]) == 3
    assert np.linalg.matrix_rank(b) == 6
    assert p.mass == 6.0
    assert p.drag_speed_coupled
    assert_allclose(np.diag(p.inertia), 4.0, atol=0.0)
    assert_allclose(p.drag_linear[3:], 24.0, atol=0.0)


def test_parse_vehicle_accepts_inertia_about_cg() -> None:
    """inertia_about: cg adds m (|r_g|^2 I - r_g r_g^T) (parallel axes, 1e-12)."""
    data = copy.deepcopy(MINIMAL)
    data["inertia_about"] = "cg"
    data["r_g"] = [0.1, -0.2, 0.3]
    params = parse_vehicle(data)
    r = np.array(data["r_g"])
    expected = np.diag([1.0, 2.0, 2.0]) + 10.0 * (r @ r * np.eye(3) - np.outer(r, r))
    assert_allclose(params.inertia, expected, atol=1e-12)
