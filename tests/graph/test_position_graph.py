"""A shortened position step (Fig. 5.3's set-up) through the real graph, against the batch run.

simulator + link + thruster_interpreter + position_controller over DDS in sync pacing, as
fast as the graph goes (docs/sync.md), recording the true state on /sim/state. The scenario is
``position_step`` (RCV-150 at 10 m in a 0.14 m/s current, 0.05 m fix at 1 Hz) cut to 60 s with
a step of (3, -2, 2) m, written to ``tmp_path``. The fix noise is one model for the graph and
batch (core/position_fix.py) and the batch run models the graph's pipeline, so in sync the two
agree to the bit (tests/graph/test_sync_batch.py asserts that for the shipped scenario).

Allowed here, as when this test ran in realtime pacing: the graph's trajectory within 0.3 m
(x, y) and 0.15 m (z) of the batch run at every recorded time, and its end within 0.25 m (x, y)
and 0.05 m (z). A graph that loses the fix (the x and y estimates then only predict), starts x
and y a fix late, or loses commands leaves these bands by metres.
"""

from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PointStamped

from tests.graph.harness import QOS, ROOT, Graph, executable, next_domain
from uv_control_nodes.core.closed_loop import run_closed_loop
from uv_msgs.msg import ControllerStatus, VehicleState
from uv_sim_node.core.scenario import load_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SHIPPED = ROOT / "uv_sim_node" / "uv_sim_node" / "data" / "scenarios" / "position_step.yaml"
TARGET = (3.0, -2.0, 12.0)  # m NED: a (3, -2, 2) m step from (0, 0, 10)
DURATION = 60.0  # s of sim time
RTF = 0.0  # as fast as the graph goes: sync pacing makes the answer the same
SLOWEST = 1.0  # x real time the graph keeps at least, loaded (for the time-outs only)
NAN_AT = 40.0  # s of sim time
TRAJ_TOL = np.array([0.3, 0.3, 0.15])  # m, x y z, see the module docstring
FINAL_TOL = np.array([0.25, 0.25, 0.05])  # m, x y z, see the module docstring


def _t(stamp: Any) -> float:
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def _scenario(tmp_path: Path) -> Path:
    data = yaml.safe_load(SHIPPED.read_text())
    data["name"] = "position_short"
    data["duration"] = DURATION
    data["control"]["setpoints"] = [[0.0, *TARGET]]
    path = tmp_path / "position_short.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_position_step_through_the_graph(graph: Graph, tmp_path: Path) -> None:
    """A 3 m position step over DDS follows the batch run; a NaN set point is refused."""
    scenario = _scenario(tmp_path)
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    status: list[ControllerStatus] = graph.collect(ControllerStatus, "/surface/position/status")
    setpoint = graph.observer().create_publisher(PointStamped, "/surface/position/setpoint", QOS)
    graph.start_closed_loop(scenario, "position_controller", rtf=RTF, duration=DURATION)
    sim = graph.procs["simulator"]
    now = lambda: _t(states[-1].header.stamp) if states else 0.0  # noqa: E731
    assert graph.spin_until(lambda: now() >= NAN_AT, NAN_AT / SLOWEST + 25.0), "no run"
    before = len(status)
    bad = PointStamped()
    bad.point.x, bad.point.y, bad.point.z = math.nan, TARGET[1], TARGET[2]
    setpoint.publish(bad)
    refused = lambda: any(s.reason for s in status[before:])  # noqa: E731
    assert graph.spin_until(refused, 5.0), "no status with a reason after the NaN set point"
    remaining = (DURATION - NAN_AT) / SLOWEST + 20.0
    graph.spin_until(lambda: sim.poll() is not None, remaining, ("simulator",))
    graph.spin_for(0.5, ("simulator",))
    assert sim.returncode == 0, graph.log("simulator")

    reason = next(s for s in status[before:] if s.reason)
    assert "setpoint x = nan m refused: must be finite" in reason.reason, reason.reason
    np.testing.assert_allclose(reason.setpoint, TARGET, atol=1e-12, err_msg="set point changed")
    last = status[-1]
    assert last.name == "position"
    assert list(last.active_axes) == ["x", "y", "z"]
    np.testing.assert_allclose(last.setpoint, TARGET, atol=1e-12, err_msg="last good set point")

    t = np.array([_t(s.header.stamp) for s in states])
    pos = np.array([list(s.position) for s in states])
    assert t[-1] >= DURATION - 0.05, f"the run ended at t={t[-1]}"
    batch = run_closed_loop(load_scenario(str(scenario)))
    ref = np.column_stack([np.interp(t, batch.t, batch.states[:, i]) for i in range(3)])
    dev = np.abs(pos - ref).max(axis=0)
    final = np.abs(pos[-1] - batch.states[-1, :3])
    report = (
        f"graph end {np.round(pos[-1], 3)} m, batch end {np.round(batch.states[-1, :3], 3)} m; "
        f"largest deviation x y z {np.round(dev, 3)} m, at the end {np.round(final, 3)} m; "
        f"redesigns {last.redesigns}, overruns {last.overruns}"
    )
    print(report)
    assert np.all(dev <= TRAJ_TOL), report
    assert np.all(final <= FINAL_TOL), report


@pytest.mark.parametrize(
    ("param", "named"),
    [
        ("sample_time:=0.01", "sample time"),
        ("sample_time:=nan", "sample_time: must be finite"),
        ("redesign:=1", "redesign"),
        ("scenario:=orientation_step", "control.mode: must be position"),
        ("scenario:=default", "control: is required"),
    ],
)
def test_bad_parameter_exits_2_with_one_line(param: str, named: str) -> None:
    """A bad parameter (or a scenario without position control): exit 2, one error line."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(next_domain())
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    exe = executable("uv_control_nodes", "position_controller")
    proc = subprocess.run(
        [str(exe), "--ros-args", "-p", "scenario:=position_step", "-p", param],
        capture_output=True, text=True, env=env, timeout=30.0, check=False,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert named.lower() in lines[0].lower(), lines[0]
