"""``scripts/run.sh --record`` and ``scripts/bag.sh``: the bag of a real run, read back by rosbags.

The bag is read with rosbags' rosbag2 ``Reader`` and deserialized with the typestore of the
Jazzy types plus uv_msgs' .msg files (not the recorder's code path): every topic of the
open-loop graph is there with its type, and the simulator's topics have, after t = 0, exactly
the messages the duration, dt and rates give, also after the link (tether: no loss, no delay
that would push a message past the end).
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Any

import pytest
from rosbags.rosbag2 import Reader

from tests.graph.harness import ROOT, next_domain
from uv_sim_node.core.bags import typestore
from uv_sim_node.core.scenario import load_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]
RUN = ROOT / "scripts" / "run.sh"
BAG_SH = ROOT / "scripts" / "bag.sh"
DURATION = 2.0  # s of sim time
RTF = 4.0


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(next_domain())
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def test_run_records_every_topic_with_the_expected_counts(tmp_path: Path) -> None:
    """run.sh --record: exit 0, the summary printed, all topics, counts from the rates."""
    out = tmp_path / "run"
    proc = subprocess.run(
        ["bash", str(RUN), "default", "--record", "--duration", str(DURATION),
         "--realtime-factor", str(RTF), "--out", str(out)],
        capture_output=True, text=True, env=_env(), timeout=120, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    bag = out / "bag"
    assert f"bag: {bag}" in proc.stderr
    assert "Messages:" in proc.stderr
    store = typestore()
    stamps: dict[str, list[int]] = {}
    with Reader(bag) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, _t, raw in reader.messages():
            msg: Any = store.deserialize_cdr(raw, conn.msgtype)
            if hasattr(msg, "header"):
                stamps.setdefault(conn.topic, []).append(_ns(msg.header.stamp))
    expected_types = {
        "/clock": "rosgraph_msgs/msg/Clock",
        "/sim/state": "uv_msgs/msg/VehicleState",
        "/vehicle/imu": "sensor_msgs/msg/Imu",
        "/surface/imu": "sensor_msgs/msg/Imu",
        "/vehicle/depth": "uv_msgs/msg/Depth",
        "/surface/depth": "uv_msgs/msg/Depth",
        "/surface/position_fix": "geometry_msgs/msg/PointStamped",
        "/vehicle/body_command": "uv_msgs/msg/BodyCommand",
        "/vehicle/thruster_command": "uv_msgs/msg/ThrusterCommand",
        "/vehicle/interpreter/status": "uv_msgs/msg/InterpreterStatus",
        "/link/status": "uv_msgs/msg/LinkStatus",
        "/rosout": "rcl_interfaces/msg/Log",
    }
    for topic, msgtype in expected_types.items():
        assert types.get(topic) == msgtype, topic
    scenario = load_scenario("default")
    dt, rates = scenario.dt, scenario.graph
    steps = round(DURATION / dt)
    for topics, rate in (
        (("/sim/state",), rates.state_rate),
        (("/vehicle/imu", "/surface/imu"), rates.imu_rate),
        (("/vehicle/depth", "/surface/depth"), rates.depth_rate),
    ):
        every = max(1, round(1.0 / (rate * dt)))  # the simulator's publishing period in steps
        for topic in topics:
            after = sorted(s for s in stamps[topic] if s > 0)
            assert len(after) == steps // every, topic
            assert len(set(after)) == len(after), f"{topic}: duplicates"
    # Commands went round the loop all the run long (open loop: 20 Hz from the player).
    assert max(stamps["/vehicle/thruster_command"]) >= (DURATION - 0.2) * 1e9

    info = subprocess.run(
        ["bash", str(BAG_SH), "info", str(bag), "--json"],
        capture_output=True, text=True, env=_env(), timeout=60, check=False,
    )  # fmt: skip
    assert info.returncode == 0, info.stderr
    assert '"storage": "mcap"' in info.stdout


def test_run_refuses_an_existing_bag(tmp_path: Path) -> None:
    """--bag DIR that exists: exit 2 before anything starts, naming it."""
    (tmp_path / "bag").mkdir()
    proc = subprocess.run(
        ["bash", str(RUN), "default", "--bag", str(tmp_path / "bag")],
        capture_output=True, text=True, env=_env(), timeout=60, check=False,
    )  # fmt: skip
    assert proc.returncode == 2
    assert "exists already" in proc.stderr
