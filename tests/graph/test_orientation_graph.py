"""The orientation step of Fig. 4.6 through the real graph, against the batch run.

simulator + link + thruster_interpreter + orientation_controller over DDS at 1x real time,
recording the true state on /sim/state. The graph differs from the batch run (same cores, no
transport) only in when the controller's demand takes effect: its samples are the attitude at
exactly k * 50 ms (interpolated between the 50 Hz IMU messages either side), but a demand goes
out when the IMU message after k * 50 ms arrives (up to 20 ms of sim time later) and reaches
the simulator after the transport latency, surface -> link -> interpreter -> simulator, ~1-10 ms
wall at 1x (tens of ms when the 2-core VM starves a process). That is under one 50 ms sample in
a loop whose closed-loop poles are at 0.7 rad/s and 1 1/s: ~0.7 rad/s * 0.03 s = 1.2 deg of
phase, a few tenths of a percentage point of overshoot. The 2 % settling time is the more
fragile number: the response crosses the band on a slow tail (~2 % of the step per second at
9.5 s, batch), so a level difference of 0.2 % of the step moves it by 0.1 s. Allowed: overshoot
within 0.01 (absolute, ~15 % of the batch's ~6.5 %) and settling time within 0.5 s (~5 %) of
the batch run. Measured (2026-12-12): within 0.0003 and 0.02 s on every axis. Sampling on the
IMU's stamps without the interpolation (60/40 ms intervals) had cost 0.65 s of yaw settling: a
graph that samples irregularly, loses commands or runs the world away from its commands fails.
"""

from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import Vector3Stamped

from tests.graph.harness import QOS, ROOT, Graph, executable, next_domain
from uv_control_nodes.core.closed_loop import run_closed_loop
from uv_control_nodes.core.step_response import step_metrics
from uv_msgs.msg import ControllerStatus, VehicleState
from uv_sim_node.core.scenario import load_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SCENARIO = "orientation_step"
STEP = np.radians([18.0, 30.0, 10.0])  # rad: phi, theta, psi of the scenario's set point
DURATION = 14.0  # s of sim time: settles by ~9.7 s (batch), the NaN comes at 11 s
NAN_AT = 11.0  # s of sim time
BAND = 0.02  # the 2 % settling band of the issue
OVERSHOOT_TOL = 0.01  # absolute, see the module docstring
SETTLING_TOL = 0.5  # s, see the module docstring
AXES = ("roll", "pitch", "yaw")


def _t(stamp: Any) -> float:
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def _batch_metrics() -> list[Any]:
    result = run_closed_loop(load_scenario(SCENARIO))
    keep = result.t <= DURATION + 1e-9
    return [
        step_metrics(result.t[keep], result.states[keep, 3 + i], STEP[i], BAND) for i in range(3)
    ]


def test_orientation_step_through_the_graph(graph: Graph) -> None:
    """Fig. 4.6 over DDS settles like the batch run; a NaN set point is refused and ignored."""
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    status: list[ControllerStatus] = graph.collect(ControllerStatus, "/surface/orientation/status")
    setpoint = graph.observer().create_publisher(
        Vector3Stamped, "/surface/orientation/setpoint", QOS
    )
    graph.start_closed_loop(SCENARIO, "orientation_controller", rtf=3.0, duration=DURATION)
    sim = graph.procs["simulator"]
    now = lambda: _t(states[-1].header.stamp) if states else 0.0  # noqa: E731
    assert graph.spin_until(lambda: now() >= NAN_AT, NAN_AT + 25.0), "the run did not get going"
    before = len(status)
    bad = Vector3Stamped()
    bad.vector.x, bad.vector.y, bad.vector.z = math.nan, float(STEP[1]), float(STEP[2])
    setpoint.publish(bad)
    refused = lambda: any(s.reason for s in status[before:])  # noqa: E731
    assert graph.spin_until(refused, 5.0), "no status with a reason after the NaN set point"
    graph.spin_until(lambda: sim.poll() is not None, DURATION - NAN_AT + 20.0, ("simulator",))
    graph.spin_for(0.5, ("simulator",))
    assert sim.returncode == 0, graph.log("simulator")

    reason = next(s for s in status[before:] if s.reason)
    assert "roll must be finite" in reason.reason, reason.reason
    np.testing.assert_allclose(reason.setpoint, STEP, atol=1e-12, err_msg="set point changed")
    last = status[-1]
    assert list(last.active_axes) == list(AXES)
    np.testing.assert_allclose(last.setpoint, STEP, atol=1e-12, err_msg="last good set point lost")
    assert len(last.poles) == 18, "3 (re, im) poles per axis"
    assert len(last.gains) == 9, "3 gains per axis"
    assert len(last.model) == 15, "5 model parameters per axis"
    periodic = [s for s in status if _t(s.header.stamp) > 0.0]
    assert len(periodic) >= 4 * DURATION, f"only {len(periodic)} statuses in {DURATION} s"

    t = np.array([_t(s.header.stamp) for s in states])
    euler = np.array([list(s.euler) for s in states])
    assert t[-1] >= DURATION - 0.05, f"the run ended at t={t[-1]}"
    batch = _batch_metrics()
    lines, failures = [], []
    for i, name in enumerate(AXES):
        m = step_metrics(t, euler[:, i], STEP[i], BAND)
        b = batch[i]
        final = abs(euler[-1, i] - STEP[i]) / STEP[i]
        after_nan = np.max(np.abs(euler[t >= NAN_AT, i] - STEP[i])) / STEP[i]
        lines.append(
            f"{name}: overshoot {m.overshoot:.4f} (batch {b.overshoot:.4f}), 2 % settling "
            f"{m.settling_time:.2f} s (batch {b.settling_time:.2f} s), final error "
            f"{100 * final:.3f} %, largest error after the NaN {100 * after_nan:.3f} %"
        )
        if not (
            final < BAND
            and after_nan < BAND
            and abs(m.overshoot - b.overshoot) <= OVERSHOOT_TOL
            and abs(m.settling_time - b.settling_time) <= SETTLING_TOL
        ):
            failures.append(name)
    report = "\n".join(lines) + f"\nredesigns {last.redesigns}, overruns {last.overruns}"
    print(report)
    assert not failures, f"{failures} outside the criteria:\n{report}"


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(next_domain())
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def test_run_sh_closes_the_loop_for_mode_orientation(tmp_path: Path) -> None:
    """run.sh starts orientation_controller (no command_player); its t = 0 answer starts the run."""
    out = tmp_path / "out"
    proc = subprocess.run(
        ["bash", str(ROOT / "scripts" / "run.sh"), SCENARIO, "--duration", "2", "--out", str(out)],
        capture_output=True, text=True, env=_env(), timeout=60.0, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    logs = out / "logs"
    assert not (logs / "command_player.log").exists(), "the open-loop player ran too"
    assert "orientation control of mdl6" in (logs / "orientation_controller.log").read_text()
    sim_log = (logs / "simulator.log").read_text()
    assert "scenario finished at t=2.000 s" in sim_log, sim_log
    assert "starting without the graph" not in sim_log, "the start handshake timed out"


@pytest.mark.parametrize(
    ("param", "named"),
    [
        ("sample_time:=0.01", "sample time"),
        ("sample_time:=nan", "sample_time: must be finite"),
        ("redesign:=1", "redesign"),
        ("scenario:=default", "control: is required"),
    ],
)
def test_bad_parameter_exits_2_with_one_line(param: str, named: str) -> None:
    """A bad parameter (or a scenario without orientation control): exit 2, one error line."""
    exe = executable("uv_control_nodes", "orientation_controller")
    proc = subprocess.run(
        [str(exe), "--ros-args", "-p", f"scenario:={SCENARIO}", "-p", param],
        capture_output=True, text=True, env=_env(), timeout=30.0, check=False,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert named.lower() in lines[0].lower(), lines[0]
