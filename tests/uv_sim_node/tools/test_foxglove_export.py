"""foxglove_export: a bag to one MCAP file with the view's scene, read back from the spec."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose
from rosbags.rosbag2 import Reader
from scipy.spatial.transform import Rotation

from tests.foxglove_proto import decode, read_descriptor_set, stamp_ns
from tests.mcap_read import Mcap, read_mcap
from uv_sim_node.core.bags import BagWriter, typestore
from uv_sim_node.core.sonar import measure
from uv_sim_node.core.terrain import load_terrain
from uv_sim_node.core.vehicle import load_vehicle
from uv_sim_node.tools.foxglove_export import main

DATA = Path(__file__).resolve().parents[3] / "uv_sim_node" / "uv_sim_node" / "data"
SCENARIO = "bottom_follow_slope"  # rcv150 over gentle_slope
STEP = 20_000_000  # ns: 50 Hz states
DURATION = 2_000_000_000


def _pose(t_ns: int) -> tuple[np.ndarray, np.ndarray]:
    """A made-up run: along x at 0.5 m/s, pitching and yawing a little."""
    t = t_ns * 1e-9
    return np.array([10.0 + 0.5 * t, 0.1 * t, 26.0]), np.array([0.01, 0.1 * math.sin(t), 0.05])


def _write_bag(path: Path) -> None:
    store = typestore()
    types = store.types
    vehicle = load_vehicle("rcv150")
    terrain = load_terrain("gentle_slope")
    header = types["std_msgs/msg/Header"]
    time = types["builtin_interfaces/msg/Time"]
    writer = BagWriter(path, store=store)
    writer.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    writer.add_topic("/sim/state", "uv_msgs/msg/VehicleState")
    for s in vehicle.sonars:
        writer.add_topic(f"/vehicle/sonar/{s.name}", "sensor_msgs/msg/Range")
    thrust = np.array([700.0, -200.0, 100.0, 0.0])
    for t_ns in range(0, DURATION, STEP):
        stamp = time(sec=t_ns // 10**9, nanosec=t_ns % 10**9)
        clock = types["rosgraph_msgs/msg/Clock"](clock=stamp)
        writer.write("/clock", store.serialize_cdr(clock, clock.__msgtype__), t_ns)
        position, euler = _pose(t_ns)
        state = types["uv_msgs/msg/VehicleState"](
            header=header(stamp=stamp, frame_id="map_ned"), position=position, euler=euler,
            velocity=np.zeros(6), thrust_wrench=np.zeros(6), thrust=thrust,
            angle=np.zeros(4), applied_body_seq=0, altitude=1.0, current=np.zeros(3),
        )  # fmt: skip
        writer.write("/sim/state", store.serialize_cdr(state, state.__msgtype__), t_ns)
        if t_ns % 100_000_000:
            continue
        for s in vehicle.sonars:
            reading = measure(terrain, position, euler, s)
            value = float(np.float32(reading.range)) if reading.valid else math.inf
            msg = types["sensor_msgs/msg/Range"](
                header=header(stamp=stamp, frame_id=f"sonar_{s.name}"), radiation_type=0,
                field_of_view=0.1, min_range=0.0, max_range=s.max_range, range=value,
                variance=0.0,
            )  # fmt: skip
            writer.write(f"/vehicle/sonar/{s.name}", store.serialize_cdr(msg, msg.__msgtype__),
                         t_ns)  # fmt: skip
    writer.close()


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Mcap]:
    """A bag of the made-up run and its export."""
    folder = tmp_path_factory.mktemp("export")
    _write_bag(folder / "bag")
    assert main([str(folder / "bag"), str(folder / "view.mcap"), "--scenario", SCENARIO]) == 0
    return folder / "bag", read_mcap(folder / "view.mcap")


def _decoded(mcap: Mcap, topic: str) -> list[tuple[int, dict[str, Any]]]:
    name, encoding, data = mcap.schema_of(topic)
    assert encoding == "protobuf"
    types = read_descriptor_set(data)
    return [(t, decode(types, name, d)) for t, d in mcap.topic_messages(topic)]


def test_every_bag_message_is_in_the_mcap_as_it_was_recorded(exported: tuple[Path, Mcap]) -> None:
    """Each topic of the bag, with its type as a ros2msg schema, the same bytes and times."""
    bag, mcap = exported
    with Reader(bag) as reader:
        for conn in reader.connections:
            recorded = [(t, bytes(d)) for _c, t, d in reader.messages(connections=[conn])]
            assert mcap.topic_messages(conn.topic) == recorded, conn.topic
            name, encoding, _data = mcap.schema_of(conn.topic)
            assert (name, encoding) == (conn.msgtype, "ros2msg")
    assert {ch[1] for ch in mcap.channels.values() if ch[0].startswith("/view/")} == {"protobuf"}


def test_the_scene_is_the_runs_ground_truth(exported: tuple[Path, Mcap]) -> None:
    """A transform per state at its pose, a scene every 0.1 s of sim time, beams ending at
    the reported echoes on the terrain, the terrain the file's."""
    _bag, mcap = exported
    tfs = _decoded(mcap, "/view/tf")
    assert len(tfs) == DURATION // STEP
    for log_time, msg in tfs:
        body = msg["transforms"][1]
        t = stamp_ns(body)
        assert t == log_time
        position, euler = _pose(t)
        tr = body["translation"]
        assert [tr.get("x", 0.0), tr.get("y", 0.0), tr.get("z", 0.0)] == list(position)
        r = body["rotation"]
        quat = [r.get("x", 0.0), r.get("y", 0.0), r.get("z", 0.0), r.get("w", 0.0)]
        expected = Rotation.from_euler("ZYX", euler[::-1]).as_matrix()
        assert_allclose(Rotation.from_quat(quat).as_matrix(), expected, atol=1e-12)
    scenes = _decoded(mcap, "/view/scene")
    assert [t for t, _m in scenes] == list(range(0, DURATION, 100_000_000))
    # The growing track once a second of sim time (at t = 0 it is a single point: none).
    tracks = [t for t, m in scenes if any(e["id"] == "track" for e in m["entities"])]
    assert tracks == [1_000_000_000]
    terrain = load_terrain("gentle_slope")
    echoes = 0
    for _t, scene in scenes[1:]:  # the first scene comes before the first pings' beams
        entities = {e["id"]: e for e in scene["entities"]}
        for name in "ABCD":
            beam = entities[f"beam/{name}"]
            position, euler = _pose(stamp_ns(beam))
            rot = Rotation.from_euler("ZYX", euler[::-1])
            start, end = ([p.get(k, 0.0) for k in "xyz"] for p in beam["lines"][0]["points"])
            w_start, w_end = position + rot.apply(start), position + rot.apply(end)
            green = beam["lines"][0]["color"].get("g", 0.0) > 0.5
            if green:
                bottom = terrain.depth_below(float(w_end[0]))
                assert bottom is not None
                assert w_end[2] == pytest.approx(bottom, abs=1e-4)  # a float32 range
                echoes += 1
            else:
                assert np.linalg.norm(w_end - w_start) == pytest.approx(30.0)
    assert echoes > 0
    ((t0, update),) = _decoded(mcap, "/view/terrain")
    assert t0 == 0
    points = update["entities"][0]["triangles"][0]["points"]
    file_points = yaml.safe_load((DATA / "terrains" / "gentle_slope.yaml").read_text())["points"]
    assert [[p.get("x", 0.0), p.get("z", 0.0)] for p in points[0::2]] == file_points


def test_errors_are_one_line(exported: tuple[Path, Mcap], tmp_path: Path,
                             capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    """An existing OUT and a bad period are exit 2, a missing bag exit 1; one line each."""
    bag, _mcap = exported
    existing = tmp_path / "x.mcap"
    existing.write_bytes(b"")
    assert main([str(bag), str(existing), "--scenario", SCENARIO]) == 2
    assert main([str(bag), str(tmp_path / "y.mcap"), "--scenario", SCENARIO,
                 "--scene-period", "0"]) == 2  # fmt: skip
    assert main([str(tmp_path / "nobag"), str(tmp_path / "z.mcap"), "--scenario", SCENARIO]) == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 3
    assert "OUT: exists already" in lines[0]
    assert "--scene-period: must be > 0" in lines[1]
    assert str(tmp_path / "nobag") in lines[2]
    assert existing.read_bytes() == b""
