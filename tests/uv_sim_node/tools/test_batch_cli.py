"""Tests of the installed ``batch`` executable: describe, run to CSV, and one-line file errors."""

from __future__ import annotations

import copy
import csv
import json
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose

from uv_sim_node.core.batch import run_open_loop
from uv_sim_node.core.scenario import load_scenario
from uv_sim_node.core.vehicle import VEHICLE_DIR

ROOT = Path(__file__).resolve().parents[3]
BATCH = ROOT / "ros_ws" / "install" / "uv_sim_node" / "lib" / "uv_sim_node" / "batch"
TIMEOUT = 120.0  # s; a run takes about a second, most of it imports

pytestmark = pytest.mark.slow  # each case starts the executable (~1 s of imports)


@dataclass(frozen=True)
class Done:
    """A finished run of the executable."""

    code: int
    stdout: str
    stderr: str


def _run(*args: str) -> Done:
    assert BATCH.is_file(), f"{BATCH} is missing: build the workspace (scripts/setup.sh)"
    out = subprocess.run(
        [str(BATCH), *args], capture_output=True, text=True, timeout=TIMEOUT, check=False
    )
    return Done(out.returncode, out.stdout, out.stderr)


SCENARIO: dict[str, Any] = {
    "vehicle": "rcv150",
    "duration": 1.0,
    "dt": 0.01,
    "initial": {"position": [0, 0, 10], "euler_deg": [0, 0, 0], "velocity": [0, 0, 0, 0, 0, 0]},
    "current": {"velocity_ned": [0.1, 0.0, 0.0]},
    "inputs": {"body_wrench": [[0.0, 100, 0, 0, 0, 0, 0]]},
}


def _rcv150() -> dict[str, Any]:
    data: dict[str, Any] = yaml.safe_load((VEHICLE_DIR / "rcv150.yaml").read_text("utf-8"))
    return data


def _write(path: Path, data: Any) -> Path:
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def _case_files(folder: Path) -> dict[str, tuple[list[str], list[str]]]:
    """Each bad case: (arguments, texts stderr must contain: the field and the value)."""
    cases: dict[str, tuple[list[str], list[str]]] = {}

    def scenario(name: str, data: dict[str, Any]) -> str:
        return str(_write(folder / f"scenario_{name}.yaml", data))

    missing = copy.deepcopy(SCENARIO)
    del missing["duration"]
    cases["missing field"] = ([scenario("missing", missing)], ["duration", "is required"])

    wrong = {**copy.deepcopy(SCENARIO), "duration": "long"}
    cases["wrong type"] = ([scenario("wrong", wrong)], ["duration", "(got 'long')"])

    negative = _rcv150()
    negative["mass"] = -5.0
    neg_file = _write(folder / "negative_mass.yaml", negative)
    cases["negative mass via scenario"] = (
        [scenario("uses_negative", {**copy.deepcopy(SCENARIO), "vehicle": str(neg_file)})],
        ["mass", "(got -5.0)", "negative_mass.yaml"],
    )
    cases["negative mass described"] = (
        ["--describe-vehicle", str(neg_file)],
        ["mass", "(got -5.0)", "negative_mass.yaml"],
    )

    lag = _rcv150()
    lag["thrusters"][1]["time_constant"] = 0.0
    lag_file = _write(folder / "zero_lag.yaml", lag)
    cases["zero thruster time constant"] = (
        [scenario("uses_zero_lag", {**copy.deepcopy(SCENARIO), "vehicle": str(lag_file)})],
        ["thrusters[1].time_constant", "(got 0.0)"],
    )
    corr = copy.deepcopy(SCENARIO)
    corr["current"]["correlation_time"] = -2.0
    cases["negative correlation time"] = (
        [scenario("corr", corr)],
        ["current.correlation_time", "(got -2.0)"],
    )

    cases["unknown vehicle name"] = (
        [scenario("nautilus", {**copy.deepcopy(SCENARIO), "vehicle": "nautilus"})],
        ["vehicle", "(got 'nautilus')", "rcv150"],
    )

    absent = str(folder / "no_such_terrain.yaml")
    cases["terrain file missing"] = (
        [scenario("absent_terrain", {**copy.deepcopy(SCENARIO), "terrain": absent})],
        ["terrain", f"(got '{absent}')"],
    )
    broken = folder / "broken_terrain.yaml"
    broken.write_text("points: [[0, 30], [10, 30]\n", encoding="utf-8")
    cases["terrain file not YAML"] = (
        [scenario("broken_terrain", {**copy.deepcopy(SCENARIO), "terrain": str(broken)})],
        ["terrain file", str(broken), "not valid YAML"],
    )
    binary = folder / "binary_terrain.yaml"
    binary.write_bytes(b"\xff\xfe\x00points: []\n")
    cases["terrain file not text"] = (
        [scenario("binary_terrain", {**copy.deepcopy(SCENARIO), "terrain": str(binary)})],
        ["terrain file", str(binary), "not UTF-8"],
    )

    cases["unknown scenario name"] = (["no_such_scenario"], ["scenario", "'no_such_scenario'"])
    cases["unknown key"] = (
        [scenario("typo", {**copy.deepcopy(SCENARIO), "duraton": 3})],
        ["duraton", "unknown field"],
    )
    cases["csv into a directory"] = (
        ["surge_open_loop", "--csv", str(folder)],
        ["--csv", str(folder)],
    )
    return cases


@pytest.fixture(scope="module")
def bad_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Done, list[str]]]:
    """All bad cases, run concurrently (each run is mostly imports)."""
    folder = tmp_path_factory.mktemp("bad")
    cases = _case_files(folder)
    procs = {
        name: subprocess.Popen(
            [str(BATCH), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        for name, (args, _) in cases.items()
    }
    out: dict[str, tuple[Done, list[str]]] = {}
    for name, proc in procs.items():
        stdout, stderr = proc.communicate(timeout=TIMEOUT)
        out[name] = (Done(proc.returncode, stdout, stderr), cases[name][1])
    return out


CASE_NAMES = [
    "missing field",
    "wrong type",
    "negative mass via scenario",
    "negative mass described",
    "zero thruster time constant",
    "negative correlation time",
    "unknown vehicle name",
    "terrain file missing",
    "terrain file not YAML",
    "terrain file not text",
    "unknown scenario name",
    "unknown key",
    "csv into a directory",
]


@pytest.mark.parametrize("case", CASE_NAMES)
def test_bad_file_exits_2_with_one_line(
    bad_runs: dict[str, tuple[Done, list[str]]], case: str
) -> None:
    """Exit code 2, one stderr line naming the field and the value, no traceback."""
    done, wanted = bad_runs[case]
    assert done.code == 2, done.stderr
    assert "Traceback" not in done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("batch: error: ")
    for text in wanted:
        assert text in lines[0]
    assert done.stdout == ""


def test_every_bad_case_is_checked(bad_runs: dict[str, tuple[Done, list[str]]]) -> None:
    """The parametrized list covers every case the fixture runs."""
    assert sorted(bad_runs) == sorted(CASE_NAMES)


def test_describe_vehicle_prints_the_si_parameters() -> None:
    """--describe-vehicle rcv150 prints JSON with the resolved SI parameters."""
    done = _run("--describe-vehicle", "rcv150")
    assert done.code == 0, done.stderr
    info = json.loads(done.stdout)
    for key in ("mass", "weight", "buoyancy", "r_g", "r_b", "inertia", "drag_quadratic",
                "drag_linear", "added_mass", "thrusters"):  # fmt: skip
        assert key in info
    assert info["mass"] == pytest.approx(480.808, abs=1e-9)
    assert info["weight"] == pytest.approx(480.808 * 9.80665, rel=1e-9)
    assert np.shape(info["inertia"]) == (3, 3)
    assert np.shape(info["r_g"]) == (3,)
    assert np.shape(info["r_b"]) == (3,)
    assert np.shape(info["drag_quadratic"]) == (6,)
    assert np.shape(info["drag_linear"]) == (6,)
    assert np.shape(info["added_mass"]) == (6,)
    assert len(info["thrusters"]) == 4


def test_run_writes_the_csv_of_the_in_process_run(tmp_path: Path) -> None:
    """SCENARIO --csv OUT exits 0 and writes what run_open_loop computes."""
    out = tmp_path / "deep" / "surge.csv"
    done = _run("surge_open_loop", "--csv", str(out))
    assert done.code == 0, done.stderr
    with out.open(newline="", encoding="utf-8") as stream:
        rows = list(csv.reader(stream))
    assert rows[0][:13] == ["t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"]
    sc = load_scenario("surge_open_loop")
    result = run_open_loop(sc)
    assert rows[0][13:] == list(result.columns)
    table = np.array(rows[1:], dtype=np.float64)
    assert table.shape == (sc.steps + 1, 13 + len(result.columns))
    assert_allclose(table[:, 0], result.t, rtol=0, atol=1e-12)
    assert_allclose(table[:, 1:13], result.states, rtol=1e-8, atol=1e-12)
    assert_allclose(table[:, 13 : 13 + result.thrust.shape[1]], result.thrust, atol=1e-9)
    assert "wrote" in done.stderr


def test_check_prints_a_summary(tmp_path: Path) -> None:
    """--check validates a scenario file and prints its summary."""
    path = _write(tmp_path / "ok.yaml", SCENARIO)
    done = _run("--check", str(path))
    assert done.code == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["vehicle"] == "rcv150"
    assert summary["duration"] == 1.0
    assert summary["name"] == "ok"
