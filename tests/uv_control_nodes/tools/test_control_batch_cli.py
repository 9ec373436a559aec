"""The two installed ``batch`` executables and closed-loop scenarios."""

from __future__ import annotations

import csv
import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from uv_sim_node.core.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[3]
INSTALL = ROOT / "ros_ws" / "install"
CONTROL_BATCH = INSTALL / "uv_control_nodes" / "lib" / "uv_control_nodes" / "batch"
SIM_BATCH = INSTALL / "uv_sim_node" / "lib" / "uv_sim_node" / "batch"

pytestmark = pytest.mark.slow  # each case starts an executable (~1 s of imports)


def _run(exe: Path, *args: str) -> subprocess.CompletedProcess[str]:
    assert exe.is_file(), f"{exe} is missing: build the workspace (scripts/setup.sh)"
    return subprocess.run(
        [str(exe), *args], capture_output=True, text=True, timeout=120, check=False
    )


def test_closed_loop_scenario_runs_closed_loop(tmp_path: Path) -> None:
    """orientation_step through scripts' batch ends at its set point (an open loop would not)."""
    out = tmp_path / "os.csv"
    done = _run(CONTROL_BATCH, "orientation_step", "--csv", str(out))
    assert done.returncode == 0, done.stderr
    with out.open() as stream:
        rows = list(csv.DictReader(stream))
    scenario = load_scenario("orientation_step")
    assert len(rows) == scenario.steps + 1
    final = np.array([float(rows[-1][k]) for k in ("phi", "theta", "psi")])
    target = np.radians(scenario.control["setpoints"][-1][1:4])
    # The criteria of the issue are in tests/uv_control_nodes/core; here: it is the closed loop.
    np.testing.assert_allclose(final, target, atol=0.02 * float(np.max(np.abs(target))))
    assert math.isclose(float(rows[0]["t"]), 0.0)


def test_open_loop_batch_refuses_a_closed_loop_scenario() -> None:
    """uv_sim_node's batch will not run a control scenario open loop: exit 2, one line."""
    done = _run(SIM_BATCH, "orientation_step")
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "control" in lines[0]
    assert "'orientation'" in lines[0]
    assert "Traceback" not in done.stderr


def test_the_run_summary_is_printed_and_kept_beside_the_csv(tmp_path: Path) -> None:
    """orientation_step: the summary's effort is the CSV's thrust integrated by hand, its final
    errors the set point minus the CSV's last attitude, and batch prints both (issue 12)."""
    out = tmp_path / "os.csv"
    done = _run(CONTROL_BATCH, "orientation_step", "--csv", str(out))
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "os.summary.json").read_text())
    with out.open() as stream:
        rows = list(csv.DictReader(stream))
    t = np.array([float(r["t"]) for r in rows])
    for e in summary["effort"]:
        thrust = np.array([float(r[f"thrust_{e['name']}"]) for r in rows])
        assert e["abs_integral"] == pytest.approx(np.trapezoid(np.abs(thrust), t), rel=1e-6)
        assert e["square_integral"] == pytest.approx(np.trapezoid(thrust**2, t), rel=1e-6)
        assert f"batch: effort {e['name']}: " in done.stderr
    scenario = load_scenario("orientation_step")
    target = np.radians(scenario.control["setpoints"][-1][1:4])
    # The last controller sample is within one sample of the end; the attitude has settled.
    final = np.array([float(rows[-1][k]) for k in ("phi", "theta", "psi")])
    for name, want, got in zip(("roll", "pitch", "yaw"), target, final, strict=True):
        assert summary["errors"][name]["final"] == pytest.approx(math.degrees(want - got), abs=0.05)
    assert "batch: errors: roll final" in done.stderr


def test_an_open_loop_run_keeps_its_effort(tmp_path: Path) -> None:
    """surge_open_loop through uv_sim_node's batch: a summary with the effort and no errors."""
    out = tmp_path / "s.csv"
    done = _run(SIM_BATCH, "surge_open_loop", "--csv", str(out))
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "s.summary.json").read_text())
    assert summary["mode"] == "open_loop"
    assert summary["errors"] == {}
    assert sum(e["abs_integral"] for e in summary["effort"]) > 0.0
