"""``scripts/run.sh --record``'s bag of a closed-loop run, read back by rosbags, and replayed.

One run (orientation_step, Fig. 4.6, 3 s of sim time at 3x) through the whole supervised graph
of run.sh, recorded with ``--record``:

1. The bag is read with rosbags' rosbag2 ``Reader`` and deserialized with the typestore of the
   Jazzy types plus uv_msgs' .msg files (not the recorder's code path): every topic of the
   graph is there with its type, and the simulator's topics have, after t = 0, exactly the
   messages the duration, dt and rates give, also after the link (tether: no loss).
2. ``/clock``, ``/surface/imu`` and ``/surface/depth`` are replayed from the bag
   (``bag_play``, at 3x) into a fresh orientation_controller: its body command equals the one
   the controller of the recorded run sent, at every sample.
"""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path
from typing import Any

import pytest
from rosbags.rosbag2 import Reader

from tests.graph.harness import ROOT, Graph, next_domain
from uv_msgs.msg import BodyCommand, VehicleState
from uv_sim_node.core.bags import typestore
from uv_sim_node.core.scenario import load_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]
RUN = ROOT / "scripts" / "run.sh"
BAG_SH = ROOT / "scripts" / "bag.sh"
SCENARIO = "orientation_step"
DURATION = 3.0  # s of sim time: 60 samples of 50 ms, the step's fast part
RTF = 3.0
SAMPLE = 0.05  # s, the scenario's controller sample time
# The controller's own output: run.sh remaps it to its mode's topic, which the supervisor
# forwards to /surface/body_command; a graph without the supervisor has it there directly.
CONTROLLER_TOPICS = ("/surface/orientation/body_command", "/surface/body_command")


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(next_domain())
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


@pytest.fixture(scope="module")
def recorded(
    tmp_path_factory: pytest.TempPathFactory,
) -> tuple[subprocess.CompletedProcess[str], Path]:
    """run.sh orientation_step --record, once for the module: (its result, the bag)."""
    out = tmp_path_factory.mktemp("run") / "out"
    proc = subprocess.run(
        ["bash", str(RUN), SCENARIO, "--record", "--duration", str(DURATION),
         "--realtime-factor", str(RTF), "--out", str(out)],
        capture_output=True, text=True, env=_env(), timeout=180, check=False,
    )  # fmt: skip
    return proc, out / "bag"


def _messages(bag: Path) -> tuple[dict[str, str], dict[str, list[Any]]]:
    """Topic types and the deserialized messages per topic, by rosbags' own Reader."""
    store = typestore()
    out: dict[str, list[Any]] = {}
    with Reader(bag) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, _t, raw in reader.messages():
            out.setdefault(conn.topic, []).append(store.deserialize_cdr(raw, conn.msgtype))
    return types, out


def test_run_records_every_topic_with_the_expected_counts(
    recorded: tuple[subprocess.CompletedProcess[str], Path],
) -> None:
    """run.sh --record: exit 0, the summary printed, all topics, counts from the rates."""
    proc, bag = recorded
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert f"bag: {bag}" in proc.stderr
    assert "Messages:" in proc.stderr
    types, messages = _messages(bag)
    expected_types = {
        "/clock": "rosgraph_msgs/msg/Clock",
        "/sim/state": "uv_msgs/msg/VehicleState",
        "/vehicle/imu": "sensor_msgs/msg/Imu",
        "/surface/imu": "sensor_msgs/msg/Imu",
        "/vehicle/depth": "uv_msgs/msg/Depth",
        "/surface/depth": "uv_msgs/msg/Depth",
        "/surface/position_fix": "geometry_msgs/msg/PointStamped",
        "/surface/body_command": "uv_msgs/msg/BodyCommand",
        "/vehicle/body_command": "uv_msgs/msg/BodyCommand",
        "/vehicle/thruster_command": "uv_msgs/msg/ThrusterCommand",
        "/vehicle/interpreter/status": "uv_msgs/msg/InterpreterStatus",
        "/surface/orientation/status": "uv_msgs/msg/ControllerStatus",
        "/link/status": "uv_msgs/msg/LinkStatus",
        "/rosout": "rcl_interfaces/msg/Log",
    }
    for topic, msgtype in expected_types.items():
        assert types.get(topic) == msgtype, topic
    scenario = load_scenario(SCENARIO)
    dt, rates = scenario.dt, scenario.graph
    steps = round(DURATION / dt)
    step_ns = round(dt * 1e9)
    for topics, rate in (
        (("/sim/state",), rates.state_rate),
        (("/vehicle/imu", "/surface/imu"), rates.imu_rate),
        (("/vehicle/depth", "/surface/depth"), rates.depth_rate),
    ):
        every = max(1, round(1.0 / (rate * dt)))  # the simulator's publishing period in steps
        for topic in topics:
            after = [s for s in (_ns(m.header.stamp) for m in messages[topic]) if s > 0]
            assert after == [k * every * step_ns for k in range(1, steps // every + 1)], topic
    clocks = [_ns(m.clock) for m in messages["/clock"]]
    assert max(clocks) == steps * step_ns

    info = subprocess.run(
        ["bash", str(BAG_SH), "info", str(bag), "--json"],
        capture_output=True, text=True, env=_env(), timeout=60, check=False,
    )  # fmt: skip
    assert info.returncode == 0, info.stderr
    assert '"storage": "mcap"' in info.stdout


def test_replay_reproduces_the_controller(
    recorded: tuple[subprocess.CompletedProcess[str], Path], graph: Graph
) -> None:
    """A fresh orientation_controller fed from the bag answers as the recorded one did."""
    proc, bag = recorded
    assert proc.returncode == 0, proc.stderr[-3000:]
    types, messages = _messages(bag)
    topic = next(t for t in CONTROLLER_TOPICS if t in types)
    recorded_cmds = {_ns(m.header.stamp): m for m in messages[topic] if _ns(m.header.stamp) > 0}
    assert len(recorded_cmds) >= 0.95 * DURATION / SAMPLE, "too few recorded commands"

    got: list[BodyCommand] = graph.collect(BodyCommand, "/surface/body_command")
    graph.start("uv_control_nodes", "orientation_controller", f"scenario:={SCENARIO}")
    # This test's subscriber must know the controller before the replay starts.
    listens = lambda: graph.observer().count_publishers("/surface/body_command") >= 1  # noqa: E731
    assert graph.spin_until(listens, 60.0), graph.log("orientation_controller")
    graph.spin_for(0.3)
    graph.start(
        "uv_sim_node", "bag_play", f"bag:={bag}", f"rate:={RTF}",
        "topics:=['/surface/imu', '/surface/depth']",
        "wait_for_subscribers:=['/surface/imu=1', '/surface/depth=1', '/clock=1']",
        "wait_for_answer:=/surface/body_command", sim_time=False,
    )  # fmt: skip
    player = graph.procs["bag_play"]
    assert graph.spin_until(lambda: player.poll() is not None, 60.0, ("bag_play",))
    assert player.returncode == 0, graph.log("bag_play")
    last = max(recorded_cmds)
    graph.spin_until(lambda: any(_ns(m.header.stamp) >= last for m in got), 5.0, ("bag_play",))
    replayed = {_ns(m.header.stamp): m for m in got if _ns(m.header.stamp) > 0}
    common = sorted(set(recorded_cmds) & set(replayed))
    assert len(common) == len(recorded_cmds), (
        f"replay answered {len(common)} of {len(recorded_cmds)} recorded samples"
    )
    worst = 0.0
    for t in common:
        a, b = recorded_cmds[t].wrench, replayed[t].wrench
        for va, vb in zip(
            (a.force.x, a.force.y, a.force.z, a.torque.x, a.torque.y, a.torque.z),
            (b.force.x, b.force.y, b.force.z, b.torque.x, b.torque.y, b.torque.z),
            strict=True,
        ):
            worst = max(worst, abs(va - vb) / max(1.0, abs(va)))
    # The controller is a deterministic function of the IMU and depth messages it is given; the
    # replay gives it the same ones in the same order, so the commands are equal (measured: 0).
    assert worst <= 1e-9, f"worst relative difference {worst:.2e}"


def test_run_refuses_an_existing_bag(tmp_path: Path) -> None:
    """--bag DIR that exists: exit 2 before anything starts, naming it."""
    (tmp_path / "bag").mkdir()
    proc = subprocess.run(
        ["bash", str(RUN), "default", "--bag", str(tmp_path / "bag")],
        capture_output=True, text=True, env=_env(), timeout=60, check=False,
    )  # fmt: skip
    assert proc.returncode == 2
    assert "exists already" in proc.stderr


def test_interrupted_recording_loses_nothing(graph: Graph, tmp_path: Path) -> None:
    """SIGINT to run.sh --record mid-run: exit 0, and the bag holds every /sim/state message
    from the first to the last the test's subscriber received (the recorder stops last)."""
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    out = tmp_path / "out"
    env = dict(_env(), ROS_DOMAIN_ID=str(graph.domain))
    proc = subprocess.Popen(
        ["bash", str(RUN), "default", "--record", "--duration", "60", "--realtime-factor", "2",
         "--out", str(out)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    try:
        running = lambda: bool(states) and _ns(states[-1].header.stamp) >= 2e9  # noqa: E731
        assert graph.spin_until(running, 90.0), "the run did not get going"
        proc.send_signal(signal.SIGINT)
        graph.spin_until(lambda: proc.poll() is not None, 30.0)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-3000:]
    assert "interrupted: stopping the graph" in err
    _types, messages = _messages(out / "bag")
    in_bag = sorted(s for s in (_ns(m.header.stamp) for m in messages["/sim/state"]) if s > 0)
    seen = sorted({_ns(m.header.stamp) for m in states} - {0})
    # The simulator waits for the recorder, not for this test's subscriber, which may hear
    # the first messages late: what it heard is all in the bag, and the bag has no gap.
    assert not set(seen) - set(in_bag), "messages the subscriber received are not in the bag"
    period = in_bag[1] - in_bag[0]
    assert in_bag == list(range(in_bag[0], in_bag[-1] + 1, period)), "a gap in the bag"
    assert in_bag[0] == period, "the bag misses the run's first messages"
    assert in_bag[-1] >= seen[-1], "the bag misses the last messages before the stop"
