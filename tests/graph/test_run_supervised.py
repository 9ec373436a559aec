"""scripts/run.sh with the supervisor in the graph: the open-loop schedule goes through it
unchanged, and a closed-loop run starts teleop and the mode's controller on its own topic."""

from __future__ import annotations

import dataclasses
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader

from tests.graph.harness import ROOT, Graph
from uv_msgs.msg import BodyCommand, SupervisorStatus
from uv_sim_node.core.bags import typestore
from uv_sim_node.core.batch import run_open_loop
from uv_sim_node.core.scenario import load_scenario

pytestmark = [pytest.mark.ros]
RUN = ROOT / "scripts" / "run.sh"


def _key(msg: BodyCommand) -> tuple[int, int]:
    return (int(msg.header.stamp.sec), int(msg.header.stamp.nanosec))


def _wrench(msg: BodyCommand) -> list[float]:
    f, m = msg.wrench.force, msg.wrench.torque
    return [f.x, f.y, f.z, m.x, m.y, m.z]


def _run(graph: Graph, tmp_path: Path, *args: str) -> tuple[subprocess.Popen[str], Path]:
    out = tmp_path / "out"
    env = graph.env()
    proc = subprocess.Popen(
        ["bash", str(RUN), *args, "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    return proc, out


def _wait(graph: Graph, proc: subprocess.Popen[str], timeout: float) -> str:
    end = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < end:
        graph.spin_for(0.1)
    if proc.poll() is None:
        proc.kill()
    _, err = proc.communicate()
    assert proc.returncode == 0, err
    return err


def test_open_loop_schedule_goes_through_the_supervisor_unchanged(
    graph: Graph, tmp_path: Path
) -> None:
    """default, 3 s: every command_player command is forwarded once, same stamp and wrench,
    in manual (no teleop in an open-loop run), and nothing else is sent after t = 0; the
    vehicle ends where the batch run does (so the vehicle got every command from t = 0).

    The test's own subscription to /surface/body_command may be matched a few hundred ms after
    the run starts on a loaded machine (the simulator waits for the graph's listeners, not for
    the test's): forwarded commands are checked from the first one the test heard (by 2 s),
    and the end position against the batch run covers the start."""
    played: list[BodyCommand] = graph.collect(BodyCommand, "/surface/teleop/body_command")
    sent: list[BodyCommand] = graph.collect(BodyCommand, "/surface/body_command")
    proc, out = _run(graph, tmp_path, "default", "--duration", "3")
    _wait(graph, proc, 60.0)
    graph.spin_for(0.5)
    logs = out / "logs"
    assert (logs / "supervisor.log").is_file()
    assert not (logs / "teleop.log").exists()
    assert "initial manual" in (logs / "supervisor.log").read_text()
    running = [m for m in played if _key(m) > (0, 0)]
    assert len(running) >= 50, len(running)  # 20 Hz for ~3 s
    forwarded = {_key(m): m for m in sent}
    heard = min((k for k in forwarded if k > (0, 0)), default=(99, 0))
    # By 2 s of the 3 s run (1.15 s was seen in a fresh-clone CI run), so that a second of
    # forwarded commands is still checked one by one.
    assert heard <= (2, 0), f"the test heard the first forwarded command only at {heard}"
    for m in (m for m in running if _key(m) >= heard):
        assert _key(m) in forwarded, f"command at {_key(m)} not forwarded"
        assert _wrench(forwarded[_key(m)]) == _wrench(m)
        assert forwarded[_key(m)].source == "manual"
    extra = [m for m in sent if _key(m) > (0, 0) and _key(m) not in {_key(p) for p in played}]
    assert not extra, f"{len(extra)} commands the player did not send (keep-alive zeros?)"
    scenario = dataclasses.replace(load_scenario("default"), duration=3.0)
    end = run_open_loop(scenario).states[-1, :3]
    line = next(
        ln for ln in (logs / "simulator.log").read_text().splitlines() if "finished at" in ln
    )
    graph_end = [float(v) for v in line.split("position NED [")[1].split("]")[0].split(",")]
    # The log's 3 decimals. The schedule holds 1000 N from t = 0: what can move the end is
    # the start, i.e. whether the player's first command (not a zero of the supervisor's,
    # wait_for_source) started the world; one 0.05 s command period late is ~5 cm of x.
    np.testing.assert_allclose(graph_end, end, atol=1.5e-3)


def test_closed_loop_run_has_teleop_and_the_controller_on_its_topic(
    graph: Graph, tmp_path: Path
) -> None:
    """yaw_step, 2 s: the supervisor starts in orientation (owner scenario) and forwards the
    controller's demands from /surface/orientation/body_command; teleop runs."""
    status: list[SupervisorStatus] = []
    latched = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )  # fmt: skip
    graph.observer().create_subscription(
        SupervisorStatus, "/surface/supervisor/status", status.append, latched
    )
    # The controller's own topic from the run's bag: the recorder is matched before t = 0 (a
    # live subscription of the test's was matched too late in a fresh-clone CI run, 2 s runs).
    proc, out = _run(graph, tmp_path, "yaw_step", "--duration", "2", "--record")
    _wait(graph, proc, 60.0)
    store = typestore()
    with Reader(out / "bag") as reader:
        wanted = [c for c in reader.connections if c.topic == "/surface/orientation/body_command"]
        own: list[Any] = [
            store.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages(wanted)
        ]
    logs = out / "logs"
    assert "orientation control of rcv150" in (logs / "orientation_controller.log").read_text()
    assert "teleop with mapping xbox" in (logs / "teleop.log").read_text()
    assert not (logs / "command_player.log").exists()
    assert status, "no supervisor status"
    assert status[-1].mode == "orientation"
    assert status[-1].owner == "scenario"
    assert list(status[-1].sources) == ["orientation"]
    assert own, "the controller's output is not on its own topic (in the bag)"
    assert any(m.wrench.torque.z != 0.0 for m in own)  # the 45 deg step is being made
    sim_log = (logs / "simulator.log").read_text()
    assert "scenario finished at t=2.000 s" in sim_log, sim_log
