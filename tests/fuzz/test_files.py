"""Fuzzing the files (issue 14.3): vehicle, terrain, scenario (and its control section), study
and joystick-mapping files, mutated from the shipped ones, must load (into finite numbers) or
raise the project's error naming the field; the command-line checks exit 2 with one line."""

from __future__ import annotations

import contextlib
import io
import math
import shutil
import signal
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import example, given
from hypothesis import strategies as st

from tests.fuzz.strategies import (
    assert_finite,
    budget,
    check_error,
    corrupted_bytes,
    deep_text,
    dump,
    load_or_error,
    mutated,
    not_a_mapping,
)
from uv_control_nodes.core.closed_loop import control_from_mapping
from uv_control_nodes.core.study import STUDY_DIR, load_study
from uv_control_nodes.core.teleop import JOY_DIR, Teleop, TeleopConfig, load_mapping
from uv_control_nodes.tools import ensemble as ensemble_tool
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.errors import ConfigError, UvError
from uv_sim_node.core.scenario import SCENARIO_DIR, load_scenario
from uv_sim_node.core.terrain import TERRAIN_DIR, load_terrain
from uv_sim_node.core.vehicle import VEHICLE_DIR, describe_vehicle, load_vehicle
from uv_sim_node.tools import batch

SMALL_TERRAINS = sorted(p.stem for p in TERRAIN_DIR.glob("*.yaml") if p.stat().st_size < 2000)


def _trees(folder: Path, names: list[str] | None = None) -> dict[str, Any]:
    paths = sorted(folder.glob("*.yaml"))
    return {
        p.stem: yaml.safe_load(p.read_text()) for p in paths if names is None or p.stem in names
    }


def _texts(folder: Path, names: list[str] | None = None) -> dict[str, str]:
    paths = sorted(folder.glob("*.yaml"))
    return {p.stem: p.read_text() for p in paths if names is None or p.stem in names}


VEHICLES = _trees(VEHICLE_DIR)
TERRAINS = _trees(TERRAIN_DIR, SMALL_TERRAINS)
SCENARIOS = _trees(SCENARIO_DIR)
CONTROLS = {name: tree["control"] for name, tree in SCENARIOS.items() if tree.get("control")}
STUDIES = _trees(STUDY_DIR)
MAPPINGS = _trees(JOY_DIR)


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder for the generated files (a copy of the studies' own files beside them)."""
    folder = tmp_path_factory.mktemp("fuzz")
    shutil.copytree(STUDY_DIR / "files", folder / "files")
    return folder


def _write(folder: Path, name: str, content: str | bytes) -> Path:
    path = folder / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


def _cli(main: Any, argv: list[str]) -> tuple[int, str]:
    """Run a command-line entry; its exit code and stderr (stdout is dropped)."""
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, err.getvalue()


def _check_cli(code: int, stderr: str, prog: str) -> None:
    """0, or 2 with exactly one line on stderr naming the problem; never a traceback."""
    if code == 0:
        return
    assert code == 2, f"exit code {code}: {stderr}"
    lines = stderr.splitlines()
    assert len(lines) == 1, f"not one line: {stderr!r}"
    assert lines[0].startswith(f"{prog}: error: "), lines[0]


# -- vehicles ----------------------------------------------------------------------------------


def _check_vehicle(path: Path) -> None:
    params = load_or_error(lambda: load_vehicle(path))
    if params is None:
        return
    assert_finite(params)
    assert_finite(describe_vehicle(params))
    allocator = load_or_error(lambda: Allocator(params))
    if allocator is not None:
        assert np.isfinite(allocator.max_wrench).all()


@budget(150)
@given(tree=mutated(VEHICLES))
@example(tree={**VEHICLES["rcv150"], "mass": 10**400}).via("OverflowError in to_float")
@example(tree={**VEHICLES["rcv150"], "r_g": [0.0, 0.0, 1e200]}).via("LinAlgError in inertia")
@example(tree={**VEHICLES["rcv150"], "mass": 1e300, "gravity": 1e10}).via("weight inf")
@example(tree={**VEHICLES["rcv150"], "": 1}).via("unknown field named ''")
@example(
    tree={
        **VEHICLES["mdl6"],
        "thrusters": [{**VEHICLES["mdl6"]["thrusters"][0], "unit_wrench": [0, 0, 0, 1e-320, 0, 0]}],
    }
).via("norm 0")
@example(
    tree={
        **VEHICLES["rcv150"],
        "thrusters": [{**VEHICLES["rcv150"]["thrusters"][0], "direction": [1e308, 0.0, 0.0]}],
    }
).via("norm overflow")
def test_vehicle_file(work: Path, tree: Any) -> None:
    _check_vehicle(_write(work, "vehicle.yaml", dump(tree)))


@budget(80)
@given(raw=corrupted_bytes(_texts(VEHICLE_DIR)))
@example(raw=b"name: x\nmass: " + b"1" * 5000 + b"\n").via("int beyond 4300 digits: ValueError")
@example(raw=b"name: x\nmass: 2001-13-45\n").via("bad timestamp: ValueError")
@example(raw=b"name: x\nmass: 1" + b"0" * 400 + b"\n").via("OverflowError in to_float")
def test_vehicle_bytes(work: Path, raw: bytes) -> None:
    _check_vehicle(_write(work, "vehicle.yaml", raw))


@budget(50)
@given(tree=mutated(VEHICLES))
def test_describe_vehicle_cli(work: Path, tree: Any) -> None:
    path = _write(work, "vehicle.yaml", dump(tree))
    _check_cli(*_cli(batch.main, ["--describe-vehicle", str(path)]), "batch")


# -- terrains ----------------------------------------------------------------------------------


def _check_terrain(path: Path) -> None:
    terrain = load_or_error(lambda: load_terrain(path))
    if terrain is None:
        return
    assert np.isfinite(terrain.points).all()
    x0, x1 = terrain.x_range
    for x in (x0, 0.5 * x0 + 0.5 * x1, x1):
        depth = terrain.depth_below(x)
        assert depth is not None, x
        assert math.isfinite(depth), (x, depth)
        slope = terrain.slope_at(x)
        assert slope is not None, x
        assert math.isfinite(slope), (x, slope)
        above = np.array([x, 0.0, -1.0])
        assert math.isfinite(terrain.clearance(above))
        hit = terrain.ray_range(above, np.array([0.0, 0.0, 1.0]), 1e4)
        assert hit is None or math.isfinite(hit)


@budget(120)
@given(tree=mutated(TERRAINS))
@example(tree={"points": [[-1e308, 1.0], [1e308, 1.0]]}).via("segment length overflows")
@example(tree={"points": [[0.0, 0.0], [1e200, 1e200]]}).via("clearance overflows")
def test_terrain_file(work: Path, tree: Any) -> None:
    _check_terrain(_write(work, "terrain.yaml", dump(tree)))


@budget(80)
@given(raw=corrupted_bytes(_texts(TERRAIN_DIR, SMALL_TERRAINS)))
def test_terrain_bytes(work: Path, raw: bytes) -> None:
    _check_terrain(_write(work, "terrain.yaml", raw))


# -- scenarios and their control sections -----------------------------------------------------


def _check_scenario(path: Path) -> None:
    scenario = load_or_error(lambda: load_scenario(path))
    if scenario is None:
        return
    assert np.isfinite(scenario.initial.state_vector()).all()
    assert math.isfinite(scenario.duration)
    assert scenario.duration > 0.0
    assert math.isfinite(scenario.dt)
    assert scenario.dt > 0.0
    assert scenario.steps >= 1


@budget(150)
@given(tree=mutated(SCENARIOS))
def test_scenario_file(work: Path, tree: Any) -> None:
    _check_scenario(_write(work, "scenario.yaml", dump(tree)))


@budget(80)
@given(raw=corrupted_bytes(_texts(SCENARIO_DIR)))
def test_scenario_bytes(work: Path, raw: bytes) -> None:
    _check_scenario(_write(work, "scenario.yaml", raw))


@budget(60)
@given(tree=mutated(SCENARIOS))
def test_scenario_check_cli(work: Path, tree: Any) -> None:
    path = _write(work, "scenario.yaml", dump(tree))
    _check_cli(*_cli(batch.main, ["--check", str(path)]), "batch")


@budget(50)
@given(
    vehicle=mutated(VEHICLES, max_mutations=2),
    terrain=st.one_of(st.none(), mutated(TERRAINS, max_mutations=2)),
)
def test_check_cli_with_own_files(work: Path, vehicle: Any, terrain: Any) -> None:
    """A scenario naming a generated vehicle and terrain beside it: ``batch --check`` reads
    them and builds the simulation (allocation, sonars, thrusters) from them."""
    _write(work, "own_vehicle.yaml", dump(vehicle))
    scenario: dict[str, Any] = {"vehicle": "./own_vehicle.yaml", "duration": 1.0}
    if terrain is not None:
        _write(work, "own_terrain.yaml", dump(terrain))
        scenario["terrain"] = "./own_terrain.yaml"
    path = _write(work, "own_scenario.yaml", dump(scenario))
    _check_cli(*_cli(batch.main, ["--check", str(path)]), "batch")


@budget(200)
@given(tree=mutated(CONTROLS))
def test_control_section(tree: Any) -> None:
    if not isinstance(tree, dict):
        with pytest.raises(UvError) as info:
            control_from_mapping(tree, "scenario.yaml")
        check_error(info.value)
        return
    spec = load_or_error(lambda: control_from_mapping(tree, "scenario.yaml"))
    # NaN is a value of these sections (a distance "as found", a set point's "keep"): only
    # the sample time is always a number.
    if spec is not None:
        assert math.isfinite(spec.sample_time)
        assert spec.sample_time > 0.0


# -- studies ----------------------------------------------------------------------------------


@budget(80)
@given(tree=mutated(STUDIES))
@example(tree={**STUDIES["alvin_slope"], "vary": {"name\n": math.inf}}).via("two-line message")
def test_study_file(work: Path, tree: Any) -> None:
    path = _write(work, "study.yaml", dump(tree))
    study = load_or_error(lambda: load_study(path))
    if study is not None:
        assert study.rows >= 1
        assert_finite(study.variables)


@contextlib.contextmanager
def _signals_kept() -> Iterator[None]:
    """The ensemble's entry point takes SIGINT and SIGTERM: give them back to pytest."""
    kept = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in kept.items():
            signal.signal(s, handler)


@budget(25)
@given(tree=mutated(STUDIES))
def test_study_cli(work: Path, tree: Any) -> None:
    """``ensemble STUDY --export-sample 0``: the study's checks, then one row's files."""
    path = _write(work, "study.yaml", dump(tree))
    out = work / "export"
    with _signals_kept():
        code, err = _cli(ensemble_tool.main, [str(path), "--export-sample", "0", "--out", str(out)])
    if code == 0:
        err = ""  # the row's files, named on stderr
    _check_cli(code, err, "ensemble")


# -- joystick mappings ------------------------------------------------------------------------


@budget(120)
@given(
    tree=mutated(MAPPINGS),
    axes=st.lists(st.floats(width=32), max_size=12),
    buttons=st.lists(st.integers(-(2**31), 2**31 - 1), max_size=16),
)
def test_joy_mapping_file(work: Path, tree: Any, axes: list[float], buttons: list[int]) -> None:
    """A mapping that loads drives the teleop: sticks in [-1, 1], demands within the gains."""
    path = _write(work, "pad.yaml", dump(tree))
    mapping = load_or_error(lambda: load_mapping(str(path)))
    if mapping is None:
        return
    gains = (100.0, 100.0, 100.0, 10.0, 10.0, 10.0)
    teleop = Teleop(mapping, TeleopConfig(gains=gains))
    modes = teleop.on_joy(0.0, axes, buttons)
    assert set(modes) <= set(mapping.modes)
    sticks = teleop.sticks(0.0)
    assert np.isfinite(sticks).all()
    assert (np.abs(sticks) <= 1.0).all()
    assert (np.abs(teleop.demand(0.0)) <= np.array(gains)).all()


# -- any file that is not a mapping, for every loader -----------------------------------------

LOADERS: dict[str, Any] = {
    "vehicle": load_vehicle,
    "terrain": load_terrain,
    "scenario": load_scenario,
    "study": load_study,
    "joy": lambda p: load_mapping(str(p)),
}


@pytest.mark.parametrize("kind", sorted(LOADERS))
@budget(15)
@given(text=deep_text())
def test_deep_nesting(work: Path, kind: str, text: str) -> None:
    """Nested beyond anything hypothesis can print: libyaml refuses more than 1000 levels, and
    whatever loads must be refused or taken without a RecursionError."""
    path = _write(work, f"{kind}_deep.yaml", text)
    load_or_error(lambda: LOADERS[kind](path))


@pytest.mark.parametrize("kind", sorted(LOADERS))
@budget(40)
@given(text=not_a_mapping())
def test_not_a_mapping(work: Path, kind: str, text: str) -> None:
    path = _write(work, f"{kind}_junk.yaml", text)
    with pytest.raises(ConfigError) as info:
        LOADERS[kind](path)
    check_error(info.value)
