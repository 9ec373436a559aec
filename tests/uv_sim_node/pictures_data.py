"""Hand-made runs for the picture tests: an MCAP bag of the graph's topics and an ALVIN batch CSV.

Shared by tests/uv_sim_node/core/test_run_data.py and the tools' tests (not a test module).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer

from uv_sim_node.core.bags import typestore
from uv_sim_node.core.batch import run_open_loop, write_csv
from uv_sim_node.core.scenario import load_scenario

ALVIN_SCENARIO = Path(__file__).resolve().parent / "scenarios" / "alvin_pictures.yaml"
"""ALVIN open loop over the foot of alvin_ridge, 40 s at dt 0.05 s."""

STORE = typestore()


def alvin_csv(path: Path) -> Path:
    """Run the ALVIN test scenario in batch and write its CSV."""
    write_csv(run_open_loop(load_scenario(ALVIN_SCENARIO)), path)
    return path


def _msg(msgtype: str, /, **fields: Any) -> Any:
    return STORE.types[msgtype](**fields)


def _header(t: float) -> Any:
    sec = math.floor(t)
    stamp = _msg("builtin_interfaces/msg/Time", sec=sec, nanosec=round((t - sec) * 1e9))
    return _msg("std_msgs/msg/Header", stamp=stamp, frame_id="map_ned")


def _state(t: float, x: float, theta: float, thrust: Sequence[float]) -> Any:
    return _msg(
        "uv_msgs/msg/VehicleState",
        header=_header(t),
        position=np.array([x, 1.0, 20.0 + t]),
        euler=np.array([0.01, theta, -0.5]),
        velocity=np.array([0.5, 0.0, 1.0, 0.0, 0.02, 0.0]),
        thrust_wrench=np.zeros(6),
        thrust=np.array(thrust, dtype=np.float64),
        angle=np.zeros(len(thrust)),
        applied_body_seq=0,
        altitude=10.0 - t,
        current=np.zeros(3),
    )


def _status(t: float, name: str, axes: Sequence[str], setpoint: Sequence[float]) -> Any:
    return _msg(
        "uv_msgs/msg/ControllerStatus",
        header=_header(t),
        name=name,
        active_axes=list(axes),
        setpoint=np.array(setpoint, dtype=np.float64),
        sample_time=0.05,
        poles=np.zeros(0),
        gains=np.zeros(0),
        model=np.zeros(0),
        redesigns=0,
        overruns=0,
        saturated=False,
        reason="",
        trouble=False,
    )


def _supervisor(t: float, mode: str, reason: str = "", fallback_t: float = 0.0) -> Any:
    return _msg(
        "uv_msgs/msg/SupervisorStatus",
        header=_header(t),
        mode=mode,
        owner="operator",
        available_modes=["manual", "orientation"],
        last_fallback_reason=reason,
        last_fallback_time=fallback_t,
        last_request="",
        sources=[],
        link_ok=True,
    )


def _range(t: float, value: float) -> Any:
    return _msg(
        "sensor_msgs/msg/Range",
        header=_header(t),
        radiation_type=0,
        field_of_view=0.1,
        min_range=0.5,
        max_range=30.0,
        range=value,
        variance=0.0,
    )


def _ping(t: float, angle: float, value: float, valid: bool) -> Any:
    return _msg(
        "uv_msgs/msg/SonarPing",
        header=_header(t),
        sonar="sweep",
        angle=angle,
        range=value,
        max_range=33.0,
        valid=valid,
        trusted=valid,
    )


def _command(t: float, thrust: Sequence[float]) -> Any:
    return _msg(
        "uv_msgs/msg/ThrusterCommand",
        header=_header(t),
        body_seq=1,
        name=["stern", "port_control"],
        thrust=np.array(thrust, dtype=np.float64),
        angle=np.zeros(2),
    )


def body_command(t: float, fx: float, mz: float) -> Any:
    vec = "geometry_msgs/msg/Vector3"
    wrench = _msg(
        "geometry_msgs/msg/Wrench",
        force=_msg(vec, x=fx, y=0.0, z=0.0),
        torque=_msg(vec, x=0.0, y=0.0, z=mz),
    )
    return _msg("uv_msgs/msg/BodyCommand", header=_header(t), seq=1, wrench=wrench, source="x")


def write_bag(path: Path, topics: Mapping[str, tuple[str, Sequence[tuple[float, Any]]]]) -> Path:
    """A rosbag2 MCAP bag: per topic its type and (recording time s, message) pairs."""
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for topic, (msgtype, msgs) in topics.items():
            conn = writer.add_connection(topic, msgtype, typestore=STORE)
            for t, msg in msgs:
                writer.write(conn, round(t * 1e9), STORE.serialize_cdr(msg, msgtype))
    return path


def graph_bag(path: Path) -> Path:
    states = [(t, _state(t, 2.0 * t, 0.1 * t, [10.0 * t, -5.0])) for t in (0.0, 0.5, 1.0, 1.5)]
    states[1], states[2] = states[2], states[1]  # recorded out of stamp order
    return write_bag(
        path,
        {
            "/sim/state": ("uv_msgs/msg/VehicleState", states),
            "/surface/orientation/status": (
                "uv_msgs/msg/ControllerStatus",
                [(0.2, _status(0.2, "orientation", ["roll", "pitch", "yaw"], [0.0, 0.3, -0.5]))],
            ),
            "/surface/position/status": (
                "uv_msgs/msg/ControllerStatus",
                [(0.4, _status(0.4, "position", ["z"], [25.0]))],
            ),
            "/vehicle/thruster_command": (
                "uv_msgs/msg/ThrusterCommand",
                [(0.1, _command(0.1, [100.0, -50.0])), (1.1, _command(1.1, [80.0, 0.0]))],
            ),
            "/surface/supervisor/status": (
                "uv_msgs/msg/SupervisorStatus",
                [
                    (0.0, _supervisor(0.0, "manual")),
                    (0.3, _supervisor(0.3, "manual")),
                    (0.6, _supervisor(0.6, "orientation")),
                    (1.2, _supervisor(1.2, "manual", "operator", 1.2)),
                ],
            ),
            "/surface/sonar/A": (
                "sensor_msgs/msg/Range",
                [(0.5, _range(0.5, 12.5)), (1.0, _range(1.0, math.inf))],
            ),
            "/vehicle/sonar_ping/sweep": (
                "uv_msgs/msg/SonarPing",
                [(0.5, _ping(0.5, -1.0, 11.0, True)), (1.0, _ping(1.0, -0.8, 33.0, False))],
            ),
            "/surface/sonar_ping/sweep": (  # the surface copy: the vehicle's one is used
                "uv_msgs/msg/SonarPing",
                [(0.7, _ping(0.5, -1.0, 11.0, True))],
            ),
            "/surface/body_command": (
                "uv_msgs/msg/BodyCommand",
                [(0.1, body_command(0.1, 300.0, -20.0))],
            ),
        },
    )
