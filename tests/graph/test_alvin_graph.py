"""The ALVIN autopilot through the real graph: up the first ramp of ``alvin_ramps``.

simulator + link + thruster_interpreter + alvin_autopilot over DDS in sync pacing, as fast as
the graph goes (docs/sync.md: the world waits for every participant, so the speed changes
nothing the test sees). The
scenario is ``alvin_ramps`` cut to 75 s from x = 135 m (15 m before the +10 deg ramp, at the
wanted clearance), written to ``tmp_path``: the first fits see the level bottom, then the
ramp. What only the graph can get wrong, and is checked here:

* the sonar angles go down the link and come back in the pings: every sweep ping after t = 0
  is at a MOTOR7 angle (-20 .. -90 deg), most consecutive pings one MOTOR7 step apart (measured
  77-85 % in the realtime pacing this test once ran in; the rest are repeats and skips, two
  pings handed over in one sample), and the track's pings carry TANG's aim, which moves from -45 deg
  to about 10 - 45 = -35 deg on the ramp;
* TANG's slope estimate on AutopilotStatus reaches the ramp's 10 deg within 5 deg;
* the vertical servo climbs the ramp: no contact (hull box against the terrain, from the true
  state on /sim/state), the track range in the whole-run band of the batch criteria, and the
  climb within 1.5 m of the batch run's at the end (the relay's switchings may fall a ping
  apart: 0.5 s at up to ~0.3 m/s of heave);
* a NaN set point on /surface/alvin_autopilot/setpoint is refused with its reason, the last
  good one kept; the set-point service refuses a range beyond the trusted 40 ft.
"""

from __future__ import annotations

import itertools
import math
import os
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from std_msgs.msg import Float64MultiArray

from tests.graph.harness import QOS, ROOT, Graph, executable, next_domain
from tests.uv_control_nodes.core.alvin_cases import hull_clearance
from uv_control_nodes.core.closed_loop import run_closed_loop
from uv_msgs.msg import AutopilotStatus, SonarPing, VehicleState
from uv_msgs.srv import SetSetpoint
from uv_sim_node.core.scenario import load_scenario
from uv_sim_node.core.sonar import sweep_angle
from uv_sim_node.core.terrain import load_terrain

pytestmark = [pytest.mark.ros]
SHIPPED = ROOT / "uv_sim_node" / "uv_sim_node" / "data" / "scenarios" / "alvin_ramps.yaml"
DURATION = 75.0  # s of sim time
RTF = 0.0  # as fast as the graph goes: sync pacing makes the answer the same
SLOWEST = 1.0  # x real time the graph keeps at least, loaded (for the time-outs only)
NAN_AT = 50.0  # s of sim time
WANTED = 10.5  # m


def _t(stamp: Any) -> float:
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def _scenario(tmp_path: Path) -> Path:
    data = yaml.safe_load(SHIPPED.read_text())
    data["name"] = "alvin_ramp_short"
    data["duration"] = DURATION
    data["initial"]["position"] = [135.0, 0.0, 51.8]
    path = tmp_path / "alvin_ramp_short.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_alvin_climbs_the_first_ramp_through_the_graph(graph: Graph, tmp_path: Path) -> None:
    """Sonar steering over the link, TANG's slope, the relay's climb, a refused set point."""
    scenario = _scenario(tmp_path)
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    status: list[AutopilotStatus] = graph.collect(
        AutopilotStatus, "/surface/alvin_autopilot/status"
    )
    sweep: list[SonarPing] = graph.collect(SonarPing, "/vehicle/sonar_ping/sweep")
    track: list[SonarPing] = graph.collect(SonarPing, "/vehicle/sonar_ping/track")
    setpoint = graph.observer().create_publisher(
        Float64MultiArray, "/surface/alvin_autopilot/setpoint", QOS
    )
    graph.start_closed_loop(scenario, "alvin_autopilot", rtf=RTF, duration=DURATION)
    sim = graph.procs["simulator"]
    now = lambda: _t(states[-1].header.stamp) if states else 0.0  # noqa: E731
    assert graph.spin_until(lambda: now() >= NAN_AT, NAN_AT / SLOWEST + 25.0), "no run"
    before = len(status)
    setpoint.publish(Float64MultiArray(data=[math.nan, 0.536]))
    refused = lambda: any(s.reason for s in status[before:])  # noqa: E731
    assert graph.spin_until(refused, 5.0), "no status with a reason after the NaN set point"
    client = graph.observer().create_client(SetSetpoint, "/surface/alvin_autopilot/set_setpoint")
    assert client.wait_for_service(timeout_sec=5.0), "no set-point service"
    future = client.call_async(
        SetSetpoint.Request(mode="alvin_autopilot", values=[13.0, 0.536], requester="test")
    )
    assert graph.spin_until(future.done, 5.0), "no answer from the set-point service"
    answer = future.result()
    graph.spin_until(
        lambda: sim.poll() is not None, (DURATION - NAN_AT) / SLOWEST + 20.0, ("simulator",)
    )
    graph.spin_for(0.5, ("simulator",))
    assert sim.returncode == 0, graph.log("simulator")

    assert answer is not None
    assert not answer.accepted
    assert "12.192" in answer.reason, answer.reason  # beyond the trusted 40 ft
    reason = next(s for s in status[before:] if s.reason)
    assert "finite" in reason.reason, reason.reason
    assert reason.wanted_range == WANTED
    assert not any(s.trouble for s in status), [s.reason for s in status if s.trouble][:1]

    # The MOTOR7 sweep came back in the pings; the track followed TANG's aim onto the ramp.
    motor7 = [sweep_angle(n, 12, math.radians(70.0), math.radians(55.0)) for n in range(12)]
    moving = [p for p in sweep if _t(p.header.stamp) > 0.0]  # at t = 0: the mounting angle
    assert all(min(abs(a - p.angle) for a in motor7) < 1e-9 for p in moving), (
        "a sweep ping at an angle MOTOR7 never commands"
    )
    # One MOTOR7 step per ping: consecutive pings at neighbouring angles of the sequence
    # (the cosine is symmetric, so compare angle pairs; a repeat is a command a ping late).
    neighbours = {
        frozenset((round(motor7[n], 9), round(motor7[(n + 1) % 12], 9))) for n in range(12)
    }
    pairs = [
        frozenset((round(a.angle, 9), round(b.angle, 9))) for a, b in itertools.pairwise(moving)
    ]
    in_order = sum(1 for q in pairs if q in neighbours) / len(pairs)
    repeats = sum(1 for q in pairs if len(q) == 1) / len(pairs)
    last_track = math.degrees(track[-1].angle)
    assert -40.0 <= last_track <= -30.0, last_track
    slopes = [math.degrees(s.slope) for s in status if math.isfinite(s.slope)]
    assert abs(slopes[-1] - 10.0) <= 5.0, slopes[-10:]

    t = np.array([_t(s.header.stamp) for s in states])
    x = np.array([[*s.position, *s.euler] for s in states])
    full = np.zeros((len(x), 12))
    full[:, 0:3], full[:, 3:6] = x[:, 0:3], x[:, 3:6]
    clearance = hull_clearance(full, load_terrain("alvin_ramps"), every=5)
    trusted = [p.range - WANTED for p in track if p.trusted]
    batch = run_closed_loop(load_scenario(str(scenario)))
    climb, batch_climb = x[0, 2] - x[-1, 2], batch.states[0, 2] - batch.states[-1, 2]
    report = (
        f"end t={t[-1]:.1f} s x={x[-1, 0]:.2f} m, climbed {climb:.2f} m (batch {batch_climb:.2f}); "
        f"hull clearance min {clearance.min():.2f} m; range - wanted [{min(trusted):.2f}, "
        f"{max(trusted):.2f}] m; slope {slopes[-1]:.2f} deg; track {last_track:.1f} deg; "
        f"switchings {status[-1].switchings}; sweep pings one MOTOR7 step apart {in_order:.0%}"
    )
    print(report)
    assert t[-1] >= DURATION - 0.05, report
    assert in_order >= 0.7, f"{report}; repeats {repeats:.0%}"
    assert clearance.min() > 0.5, report
    low = -(WANTED * (1.0 - math.sin(math.pi / 4) / math.sin(math.pi / 4 + math.radians(10))) + 1.5)
    assert min(trusted) >= low, report
    assert climb > 3.0, report  # the ramp rises 0.536 * 60 s * tan 10 = 5.7 m under the run
    assert abs(climb - batch_climb) <= 1.5, report


@pytest.mark.parametrize(
    ("param", "named"),
    [
        ("sample_time:=0.01", "sample time"),
        ("scenario:=orientation_step", "control.mode: must be alvin_autopilot"),
        ("scenario:=default", "control: is required"),
    ],
)
def test_bad_parameter_exits_2_with_one_line(param: str, named: str) -> None:
    """A bad parameter (or a scenario without the autopilot): exit 2, one error line."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(next_domain())
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    exe = executable("uv_control_nodes", "alvin_autopilot")
    proc = subprocess.run(
        [str(exe), "--ros-args", "-p", "scenario:=alvin_flat", "-p", param],
        capture_output=True, text=True, env=env, timeout=30.0, check=False,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert named.lower() in lines[0].lower(), lines[0]
