"""Bottom following (report ch. 6, Fig. 6.4) through the real graph, with the batch criteria.

simulator + link + thruster_interpreter + bottom_follower over DDS in sync pacing, as fast as
the graph goes (docs/sync.md: the world waits for every participant): the
``bottom_follow_step_up`` scenario cut to the last 12 m of its 20 deg ramp (type 2), the 10 m
vertical step (type 1) and the crest (60 s of sim time, 0.4 m/s), written to ``tmp_path``.
The sonars A-D come up the link as sensor_msgs/Range, the fix from the simulator, the demand
goes down as BodyCommand. (In realtime pacing this ran at 4x at most: the interpreter's 1 s
watchdog was 125 ms of wall time at 8x, which a loaded machine exceeded; in sync pacing the
watchdog is a deadline in sim time the world stops at, so the speed is free.)

Criteria, from the TRUE state on /sim/state and the terrain (hull_clearance.py), as in batch:
clearance never below 50 % of the 3 m set distance, RMS error within 15 % of it, no contact,
no stall longer than 10 s, over the crest at the end; and the mode's own status
(uv_msgs/BottomFollowStatus on /surface/bottom_follow/status) saw type 2 then type 1, named
the sonars, and refused a NaN distance with the reason while the last good set point stayed.
The batch run of the same file: min 2.36 m, RMS 9.3 %; the graph, measured: min 2.20 m, RMS
9.0 %, ~27 s of wall time in all.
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
from geometry_msgs.msg import Vector3Stamped

from tests.graph.harness import QOS, ROOT, Graph, executable, next_domain
from tests.uv_control_nodes.core.hull_clearance import hull_clearance, longest_stall
from uv_msgs.msg import BottomFollowStatus, VehicleState
from uv_sim_node.core.terrain import load_terrain

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SCENARIOS = ROOT / "uv_sim_node" / "uv_sim_node" / "data" / "scenarios"
SHIPPED = SCENARIOS / "bottom_follow_step_up.yaml"
DURATION = 64.0  # s of sim time
RTF = 0.0  # as fast as the graph goes: sync pacing makes the answer the same
SLOWEST = 1.0  # x real time the graph keeps at least, loaded (for the time-outs only)
DISTANCE = 3.0  # m
NAN_AT = 35.0  # s of sim time: on the step


def _t(stamp: Any) -> float:
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def _scenario(tmp_path: Path) -> Path:
    data = yaml.safe_load(SHIPPED.read_text())
    data["name"] = "bottom_follow_step_short"
    data["duration"] = DURATION
    data["initial"]["position"] = [78.0, 0.0, 20.8]  # 3 m off the ramp
    path = tmp_path / "bottom_follow_step_short.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_step_up_through_the_graph(graph: Graph, tmp_path: Path) -> None:
    """Fig. 6.4's transition over DDS meets the batch criteria; a NaN distance is refused."""
    scenario = _scenario(tmp_path)
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    status: list[BottomFollowStatus] = graph.collect(
        BottomFollowStatus, "/surface/bottom_follow/status"
    )
    setpoint = graph.observer().create_publisher(
        Vector3Stamped, "/surface/bottom_follow/setpoint", QOS
    )
    graph.start_closed_loop(scenario, "bottom_follower", rtf=RTF, duration=DURATION)
    sim = graph.procs["simulator"]
    now = lambda: _t(states[-1].header.stamp) if states else 0.0  # noqa: E731
    assert graph.spin_until(lambda: now() >= NAN_AT, NAN_AT / SLOWEST + 30.0), "no run"
    before = len(status)
    bad = Vector3Stamped()
    bad.vector.x, bad.vector.y = math.nan, 0.4
    setpoint.publish(bad)
    refused = lambda: any(s.reason for s in status[before:])  # noqa: E731
    assert graph.spin_until(refused, 5.0), "no status with a reason after the NaN set point"
    remaining = (DURATION - NAN_AT) / SLOWEST + 20.0
    graph.spin_until(lambda: sim.poll() is not None, remaining, ("simulator",))
    graph.spin_for(0.5, ("simulator",))
    assert sim.returncode == 0, graph.log("simulator")

    reason = next(s for s in status[before:] if s.reason)
    assert "distance nan m refused" in reason.reason, reason.reason
    assert reason.distance_setpoint == DISTANCE
    types = [s.terrain_type for s in status]
    assert 2 in types, types
    assert 1 in types[types.index(2) :], "no type 2 -> type 1 transition"
    assert list(status[-1].sonar_names) == ["A", "B", "C", "D"]
    assert not any(s.trouble for s in status), [s.reason for s in status if s.trouble]

    t = np.array([_t(s.header.stamp) for s in states])
    pos = np.array([list(s.position) for s in states])
    pitch = np.array([s.euler[1] for s in states])
    assert t[-1] >= DURATION - 0.05, f"the run ended at t={t[-1]}"
    terrain = load_terrain("step_up")
    keep = np.arange(0, len(t), 5)  # 10 Hz of the 50 Hz state
    clearance = np.array([hull_clearance(terrain, pos[i, 0], pos[i, 2], pitch[i]) for i in keep])
    rms = float(np.sqrt(np.mean((clearance - DISTANCE) ** 2)))
    stall = longest_stall(t[keep], pos[keep][:, [0, 2]], 0.5)
    report = (
        f"graph: clearance min {clearance.min():.2f} m, RMS error {rms:.3f} m "
        f"({100 * rms / DISTANCE:.1f} %), longest stall {stall:.1f} s, end x {pos[-1, 0]:.1f} m"
    )
    print(report)
    assert clearance.min() >= 0.5 * DISTANCE, report
    assert rms <= 0.15 * DISTANCE, report
    assert stall <= 10.0, report
    assert pos[-1, 0] >= 87.0, report
    assert pos[-1, 2] + 0.565 < 10.441 - 1.5, report  # the hull well above the step's top


@pytest.mark.parametrize(
    ("param", "named"),
    [
        ("sample_time:=0.01", "sample"),
        ("scenario:=position_step", "control.mode: must be bottom_follow"),
        ("scenario:={alvin}", "lacks the bottom-following sonar"),
    ],
)
def test_bad_parameter_exits_2_with_one_line(param: str, named: str, tmp_path: Path) -> None:
    """A bad parameter, another mode's scenario, a vehicle without sonars A-D: exit 2, one line."""
    alvin = tmp_path / "bf_alvin.yaml"
    alvin.write_text(
        "name: bf_alvin\nvehicle: alvin\nterrain: alvin_flat\nduration: 1.0\ndt: 0.01\n"
        "initial: {position: [10, 0, 50]}\ncontrol: {mode: bottom_follow}\n"
    )
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(next_domain())
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    exe = executable("uv_control_nodes", "bottom_follower")
    args = ["-p", "scenario:=bottom_follow_wall", "-p", param.format(alvin=alvin)]
    proc = subprocess.run(
        [str(exe), "--ros-args", *args],
        capture_output=True, text=True, env=env, timeout=30.0, check=False,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert named.lower() in lines[0].lower(), lines[0]
