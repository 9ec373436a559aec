"""The two installed ``batch`` executables and closed-loop scenarios."""

from __future__ import annotations

import csv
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
