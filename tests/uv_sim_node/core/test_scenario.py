"""Tests of the scenario files: the example form, the shipped ones, and every kind of bad field."""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose

from uv_sim_node.core.config import get_int
from uv_sim_node.core.disturbance import WrenchFrame
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.link_model import LinkMode
from uv_sim_node.core.scenario import (
    MAX_DT,
    load_scenario,
    scenario_from_mapping,
    shipped_scenarios,
)
from uv_sim_node.core.simulation import simulation_from_scenario
from uv_sim_node.core.terrain import TERRAIN_DIR
from uv_sim_node.core.vehicle import VEHICLE_DIR

# The example form: vehicle, duration, dt, initial{position, euler_deg, velocity},
# current{velocity_ned}, inputs.body_wrench rows.
EXAMPLE: dict[str, Any] = {
    "vehicle": "rcv150",
    "duration": 20.0,
    "dt": 0.01,
    "initial": {
        "position": [1.0, 2.0, 10.0],
        "euler_deg": [5.0, -10.0, 90.0],
        "velocity": [0.1, 0.0, 0.0, 0.0, 0.0, 0.02],
    },
    "current": {"velocity_ned": [0.2, -0.1, 0.0]},
    "inputs": {
        "body_wrench": [
            [0.0, 100, 0, 0, 0, 0, 0],
            [5.0, 0, 0, 0, 0, 0, 0],
        ]
    },
}


def _with(path: str, value: Any) -> dict[str, Any]:
    """EXAMPLE with the dotted ``path`` set to ``value`` (created if absent)."""
    data = copy.deepcopy(EXAMPLE)
    keys = path.split(".")
    node = data
    for key in keys[:-1]:
        node = node.setdefault(key, {})
    node[keys[-1]] = value
    return data


def _without(path: str) -> dict[str, Any]:
    """EXAMPLE with the dotted ``path`` removed."""
    data = copy.deepcopy(EXAMPLE)
    keys = path.split(".")
    node = data
    for key in keys[:-1]:
        node = node[key]
    del node[keys[-1]]
    return data


def test_example_form_loads_with_its_values() -> None:
    """The example form gives exactly its numbers, angles in rad, in SI."""
    sc = scenario_from_mapping(EXAMPLE, source="example.yaml", default_name="example")
    assert sc.name == "example"
    assert sc.vehicle == "rcv150"
    assert sc.terrain == ""
    assert sc.duration == 20.0
    assert sc.dt == 0.01
    assert sc.steps == 2000
    assert_allclose(sc.initial.position, [1.0, 2.0, 10.0], rtol=0, atol=0)
    assert_allclose(
        sc.initial.euler, [math.radians(5.0), math.radians(-10.0), math.pi / 2], rtol=1e-15
    )
    assert_allclose(sc.initial.velocity, [0.1, 0, 0, 0, 0, 0.02], rtol=0, atol=0)
    assert sc.initial.state_vector().shape == (12,)
    assert sc.current.velocity_ned == (0.2, -0.1, 0.0)
    assert sc.link.mode is LinkMode.TETHER
    assert_allclose(sc.body_wrench.at(4.99), [100, 0, 0, 0, 0, 0], rtol=0, atol=0)
    assert_allclose(sc.body_wrench.at(5.0), np.zeros(6), rtol=0, atol=0)
    assert sc.disturbance.is_zero


def test_example_form_loads_from_a_file(tmp_path: Path) -> None:
    """A file in the example form loads by path, named by its stem."""
    path = tmp_path / "my_run.yaml"
    path.write_text(yaml.safe_dump(EXAMPLE), encoding="utf-8")
    sc = load_scenario(path)
    assert sc.name == "my_run"
    assert sc.source == str(path)
    assert sc.steps == 2000


@pytest.mark.parametrize("name", shipped_scenarios())
def test_shipped_scenarios_load_and_build(name: str) -> None:
    """Every shipped scenario loads by name and its vehicle and terrain files read."""
    sc = load_scenario(name)
    assert sc.duration > 0.0
    assert 0.0 < sc.dt <= MAX_DT
    sim = simulation_from_scenario(sc)
    assert_allclose(sim.state, sc.initial.state_vector(), rtol=0, atol=0)


def test_shipped_scenarios_exist() -> None:
    """The two open-loop scenarios the docs name ship with the package."""
    assert {"default", "surge_open_loop"} <= set(shipped_scenarios())


def test_scenario_seed_reaches_current_and_link_without_their_own() -> None:
    """The scenario seed seeds the current and the link unless they name their own."""
    sc = scenario_from_mapping(_with("seed", 7))
    assert sc.current.seed == 7
    assert sc.link.seed == 7
    own = _with("seed", 7)
    own["current"]["seed"] = 3
    own["link"] = {"seed": 4}
    sc = scenario_from_mapping(own)
    assert (sc.current.seed, sc.link.seed) == (3, 4)


def test_ned_disturbance_form_loads() -> None:
    """The mapping form with frame ned is kept as a NED schedule."""
    sc = scenario_from_mapping(
        _with("inputs.disturbance", {"frame": "ned", "rows": [[1.0, 10, 0, 0, 0, 0, 0]]})
    )
    assert sc.disturbance.frame is WrenchFrame.NED


# (data, field named in the message, value shown in the message)
BAD: list[tuple[str, dict[str, Any], str, str]] = [
    ("missing vehicle", _without("vehicle"), "vehicle", "is required"),
    ("vehicle not a string", _with("vehicle", 5), "vehicle", "(got 5)"),
    ("empty vehicle", _with("vehicle", " "), "vehicle", "(got ' ')"),
    ("unknown vehicle", _with("vehicle", "nautilus"), "vehicle", "(got 'nautilus')"),
    (
        "vehicle file missing",
        _with("vehicle", "/nonexistent/sub.yaml"),
        "vehicle",
        "(got '/nonexistent/sub.yaml')",
    ),
    ("unknown terrain", _with("terrain", "moon"), "terrain", "(got 'moon')"),
    (
        "terrain file missing",
        _with("terrain", "/nonexistent/bottom.yaml"),
        "terrain",
        "(got '/nonexistent/bottom.yaml')",
    ),
    ("terrain not a string", _with("terrain", 3), "terrain", "(got 3)"),
    ("missing duration", _without("duration"), "duration", "is required"),
    ("duration a string", _with("duration", "long"), "duration", "(got 'long')"),
    ("duration a bool", _with("duration", True), "duration", "(got True)"),
    ("negative duration", _with("duration", -1.0), "duration", "(got -1.0)"),
    ("zero duration", _with("duration", 0), "duration", "(got 0)"),
    ("infinite duration", _with("duration", math.inf), "duration", "(got inf)"),
    ("too many steps", _with("duration", 1e6), "duration", "(got 1000000.0)"),
    ("zero dt", _with("dt", 0.0), "dt", "(got 0.0)"),
    ("dt above 0.1", _with("dt", 0.2), "dt", "(got 0.2)"),
    ("dt above duration", {**_with("duration", 0.05), "dt": 0.08}, "dt", "(got 0.08)"),
    ("seed a float", _with("seed", 1.0), "seed", "(got 1.0)"),
    ("negative seed", _with("seed", -1), "seed", "(got -1)"),
    ("pitch +90", _with("initial.euler_deg", [0, 90, 0]), r"initial.euler_deg\[1\]", "(got 90.0)"),
    (
        "pitch -90",
        _with("initial.euler_deg", [0, -90, 0]),
        r"initial.euler_deg\[1\]",
        "(got -90.0)",
    ),
    ("short position", _with("initial.position", [0, 0]), "initial.position", r"(got \[0, 0\])"),
    (
        "velocity not numbers",
        _with("initial.velocity", [0, 0, "x", 0, 0, 0]),
        r"initial.velocity\[2\]",
        "(got 'x')",
    ),
    ("initial not a mapping", _with("initial", [0, 0, 10]), "initial", r"(got \[0, 0, 10\])"),
    ("unknown top-level key", _with("duraton", 5), "duraton", "unknown field"),
    ("unknown initial key", _with("initial.pos", [0, 0, 0]), "initial.pos", "unknown field"),
    ("unknown inputs key", _with("inputs.wrench", []), "inputs.wrench", "unknown field"),
    (
        "row too short",
        _with("inputs.body_wrench", [[0.0, 1, 2]]),
        r"inputs.body_wrench\[0\]",
        r"(got \[0.0, 1, 2\])",
    ),
    (
        "row with a string",
        _with("inputs.body_wrench", [[0.0, 1, 0, 0, 0, "a", 0]]),
        r"inputs.body_wrench\[0\]\[5\]",
        "(got 'a')",
    ),
    (
        "rows not increasing",
        _with("inputs.body_wrench", [[1.0, 0, 0, 0, 0, 0, 0], [1.0, 0, 0, 0, 0, 0, 0]]),
        r"inputs.body_wrench\[1\]\[0\]",
        "(got 1.0)",
    ),
    (
        "negative first time",
        _with("inputs.disturbance", [[-1.0, 0, 0, 0, 0, 0, 0]]),
        r"inputs.disturbance\[0\]\[0\]",
        "(got -1.0)",
    ),
    ("rows not a list", _with("inputs.body_wrench", "push"), "inputs.body_wrench", "(got 'push')"),
    (
        "body_wrench in ned",
        _with("inputs.body_wrench", {"frame": "ned", "rows": []}),
        "inputs.body_wrench.frame",
        "(got 'ned')",
    ),
    (
        "unknown disturbance frame",
        _with("inputs.disturbance", {"frame": "world", "rows": []}),
        "inputs.disturbance.frame",
        "(got 'world')",
    ),
    (
        "short current",
        _with("current.velocity_ned", [0.1, 0.2]),
        "current.velocity_ned",
        r"(got \[0.1, 0.2\])",
    ),
    (
        "negative turbulence",
        _with("current.turbulence_std", -0.1),
        "current.turbulence_std",
        "-0.1",
    ),
    (
        "zero correlation time",
        _with("current.correlation_time", 0.0),
        "current.correlation_time",
        "(got 0.0)",
    ),
    ("current seed a string", _with("current.seed", "a"), "current.seed", "(got 'a')"),
    ("unknown current key", _with("current.speed", 1.0), "current.speed", "unknown field"),
    ("unknown link mode", _with("link.mode", "laser"), "link.mode", "(got 'laser')"),
    ("zero sound speed", _with("link.sound_speed", 0.0), "link.sound_speed", "(got 0.0)"),
    ("loss above 1", _with("link.loss_probability", 1.5), "link.loss_probability", "(got 1.5)"),
    ("zero queue", _with("link.max_queue", 0), "link.max_queue", "(got 0)"),
    ("link seed a float", _with("link.seed", 2.5), "link.seed", "(got 2.5)"),
    ("unknown link key", _with("link.delay", 1.0), "link.delay", "unknown field"),
    ("zero command rate", _with("graph.command_rate", 0.0), "graph.command_rate", "(got 0.0)"),
    ("unknown graph key", _with("graph.speed", 2.0), "graph.speed", "unknown field"),
    ("name not a string", _with("name", 3), "name", "(got 3)"),
]


@pytest.mark.parametrize(("data", "field", "value"), [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_field_is_named_with_its_value(data: dict[str, Any], field: str, value: str) -> None:
    """Each kind of bad field raises ConfigError naming the field and the value."""
    with pytest.raises(ConfigError, match=rf"^bad\.yaml: {field}: .*{_escape(value)}") as info:
        scenario_from_mapping(data, source="bad.yaml")
    assert "\n" not in str(info.value)


def _escape(text: str) -> str:
    """Parentheses of the value hint are literal; the rest is already a regex."""
    return text.replace("(", r"\(").replace(")", r"\)")


def test_unknown_scenario_name_lists_the_shipped_ones() -> None:
    """A name that is neither a file nor shipped is named, with the shipped names."""
    with pytest.raises(ConfigError, match=r"^scenario: .*default.*\(got 'no_such_run'\)"):
        load_scenario("no_such_run")


def test_unreadable_terrain_file_is_named(tmp_path: Path) -> None:
    """A terrain path that is a directory passes resolution but fails, naming it, on reading."""
    folder = tmp_path / "bottom.yaml"
    folder.mkdir()
    with pytest.raises(
        ConfigError, match=r"^terrain: not an existing file \(got '.*bottom\.yaml'\)"
    ):
        scenario_from_mapping(_with("terrain", str(folder)))
    bad = tmp_path / "broken.yaml"
    bad.write_text("points: [[0, 30], [10, 30]\n", encoding="utf-8")
    sc = scenario_from_mapping(_with("terrain", str(bad)))
    with pytest.raises(ConfigError, match=r"terrain file: .*broken\.yaml is not valid YAML"):
        simulation_from_scenario(sc)


def test_non_utf8_scenario_file_is_a_config_error(tmp_path: Path) -> None:
    """A binary file is refused with the file named, not a UnicodeDecodeError."""
    path = tmp_path / "binary.yaml"
    path.write_bytes(b"\xff\xfe\x00duration: 1\n")
    with pytest.raises(ConfigError, match=r"binary\.yaml is not UTF-8 text"):
        load_scenario(path)


def test_scenario_that_is_not_a_mapping(tmp_path: Path) -> None:
    """A YAML list at the top level is refused, naming its type."""
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"must hold a mapping of fields \(got 'list'\)"):
        load_scenario(path)


@pytest.mark.parametrize(
    ("value", "minimum", "message"),
    [
        (True, None, r"^s\.yaml: a\.n: must be an integer \(got True\)$"),
        (2.0, None, r"^s\.yaml: a\.n: must be an integer \(got 2\.0\)$"),
        ("3", None, r"^s\.yaml: a\.n: must be an integer \(got '3'\)$"),
        (0, 1, r"^s\.yaml: a\.n: must be >= 1 \(got 0\)$"),
    ],
)
def test_get_int_refuses(value: Any, minimum: int | None, message: str) -> None:
    """get_int refuses bools, floats, strings and values below the minimum, naming them."""
    with pytest.raises(ConfigError, match=message):
        get_int({"n": value}, "n", "a", "s.yaml", minimum=minimum)


def test_get_int_reads_and_defaults() -> None:
    """get_int returns Python ints, numpy ints included, and the default when absent."""
    assert get_int({"n": np.int64(4)}, "n", "", "", minimum=0) == 4
    assert type(get_int({"n": np.int64(4)}, "n", "", "")) is int
    assert get_int({}, "n", "", "", default=9) == 9
    with pytest.raises(ConfigError, match=r"^n: is required$"):
        get_int({}, "n", "", "")


def test_relative_files_are_read_beside_the_scenario(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A scenario's relative vehicle and terrain paths resolve against its own folder."""
    folder = tmp_path / "mission"
    folder.mkdir()
    (folder / "rov.yaml").write_text(VEHICLE_DIR.joinpath("rcv150.yaml").read_text())
    (folder / "bottom.yaml").write_text(TERRAIN_DIR.joinpath("flat.yaml").read_text())
    (folder / "run.yaml").write_text(
        "vehicle: ./rov.yaml\nterrain: bottom.yaml\nduration: 1.0\n", encoding="utf-8"
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    sc = load_scenario(folder / "run.yaml")
    assert Path(sc.vehicle) == folder / "rov.yaml"
    assert Path(sc.terrain) == folder / "bottom.yaml"
    assert simulation_from_scenario(sc).vehicle.name == "rcv150"
    # Missing beside the scenario and here: named, with the path as written.
    (folder / "bad.yaml").write_text("vehicle: ./none.yaml\nduration: 1.0\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="not an existing file"):
        load_scenario(folder / "bad.yaml")
