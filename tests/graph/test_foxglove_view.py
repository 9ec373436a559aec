"""foxglove_view as a Foxglove client sees it, against the simulator's ground truth.

A WebSocket client of the protocol's own (tests/graph/foxglove_client.py) subscribes to the
scene, the transforms, the terrain and two plotted channels of a running simulator; the
decoded content is compared with what the test itself hears on DDS (``/sim/state``, the
sonars) and with the terrain and vehicle files.
"""

from __future__ import annotations

import math
import signal
import socket
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import Range

from tests.foxglove_proto import decode, read_descriptor_set, stamp_ns
from tests.graph.foxglove_client import SCENARIO, SUBPROTOCOL, Received, start_view, watch
from tests.graph.harness import QOS, ROOT, Graph, isolated_env
from uv_msgs.msg import ThrusterCommand, VehicleState
from uv_sim_node.core.bags import typestore
from uv_sim_node.core.scenario import load_scenario
from uv_sim_node.core.vehicle import load_vehicle

pytestmark = [pytest.mark.ros, pytest.mark.slow]
DATA = Path(__file__).resolve().parents[2] / "uv_sim_node" / "uv_sim_node" / "data"
SCENE, TF, TERRAIN = "/view/scene", "/view/tf", "/view/terrain"


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _view_subscribes(graph: Graph, topic: str) -> bool:
    infos = graph.observer().get_subscriptions_info_by_topic(topic)
    return any(i.node_name == "foxglove_view" for i in infos)


def _decoded(got: Received, topic: str) -> list[tuple[int, dict[str, Any]]]:
    ch = got.channels[topic]
    types = read_descriptor_set(got.schema(topic))
    return [(t, decode(types, ch["schemaName"], data)) for t, data in got.messages.get(topic, [])]


def _xyz(p: dict[str, float]) -> np.ndarray:
    return np.array([p.get("x", 0.0), p.get("y", 0.0), p.get("z", 0.0)])


def test_a_client_sees_the_ground_truth(graph: Graph) -> None:
    """Hull pose = /sim/state at the same stamp, each beam ends at the echo the sonar
    reported (on the terrain, at the reported range) or runs to max range, thrust arrows at
    their levels, the terrain's vertices the file's, plotted channels the graph's bytes; and
    the view subscribes to the graph only while a client watches."""
    scenario = load_scenario(SCENARIO)
    vehicle = load_vehicle(scenario.vehicle)
    states = graph.collect(VehicleState, "/sim/state")
    ranges = {s.name: graph.collect(Range, f"/vehicle/sonar/{s.name}") for s in vehicle.sonars}
    graph.start("uv_sim_node", "simulator", f"scenario:={SCENARIO}", "duration:=0.0",
                "realtime_factor:=2.0", sim_time=False)  # fmt: skip
    port = start_view(graph)
    # Thrust to see: the simulator holds the last command it got (the watchdog is the
    # interpreter's, not running here).
    pub = graph.observer().create_publisher(ThrusterCommand, "/vehicle/thruster_command", QOS)
    assert graph.spin_until(lambda: pub.get_subscription_count() > 0 and len(states) > 5, 30)
    command = ThrusterCommand(body_seq=1, name=[t.name for t in vehicle.thrusters],
                              thrust=[600.0, -300.0, 200.0, 0.0], angle=[0.0] * 4)  # fmt: skip
    pub.publish(command)
    graph.spin_for(1.0)
    graph_topics = [name for name, _types in graph.observer().get_topic_names_and_types()]
    assert "/sim/state" in graph_topics
    watched = [t for t in graph_topics if _view_subscribes(graph, t)]
    assert not watched, f"nobody watches, yet the view subscribes to {watched}"

    topics = [SCENE, TF, TERRAIN, "/sim/state", "/vehicle/sonar/C"]
    got = watch(f"ws://127.0.0.1:{port}", topics, 20.0,
                until=lambda r: len(r.messages.get(SCENE, [])) >= 30)  # fmt: skip
    # The test's own /sim/state catches up with what the client saw: through the newest stamp
    # of its transforms (a fixed 0.5 s wait lost the race on a loaded machine).
    newest = max((stamp_ns(m["transforms"][1]) for _t, m in _decoded(got, TF)), default=0)
    graph.spin_until(lambda: bool(states) and _ns(states[-1].header.stamp) >= newest, 20.0)
    assert got.subprotocol == SUBPROTOCOL
    assert got.server_info["op"] == "serverInfo"
    assert "time" in got.server_info["capabilities"]
    assert set(topics) <= set(got.channels), sorted(got.channels)
    assert got.channels["/sim/state"]["encoding"] == "cdr"
    assert got.channels["/sim/state"]["schemaEncoding"] == "ros2msg"
    assert got.channels[SCENE]["schemaName"] == "foxglove.SceneUpdate"
    assert got.times, "the server's time (the graph's /clock)"

    truth = {_ns(s.header.stamp): s for s in states}
    # The transforms: the hull's frame at /sim/state's pose at the same stamp.
    compared = 0
    for _t, msg in _decoded(got, TF):
        fixed, body = msg["transforms"]
        assert (fixed["parent_frame_id"], fixed["child_frame_id"]) == ("map", "map_ned")
        assert (body["parent_frame_id"], body["child_frame_id"]) == ("map_ned", "base_link_frd")
        state = truth[stamp_ns(body)]
        assert list(_xyz(body["translation"])) == list(state.position)
        r = body["rotation"]
        quat = [r.get("x", 0.0), r.get("y", 0.0), r.get("z", 0.0), r.get("w", 0.0)]
        expected = Rotation.from_euler("ZYX", list(state.euler)[::-1]).as_matrix()
        np.testing.assert_allclose(Rotation.from_quat(quat).as_matrix(), expected, atol=1e-9)
        compared += 1
    assert compared >= 30

    # The scene: hull box, arrows, beams ending at the reported echoes.
    dims = yaml.safe_load((DATA / "vehicles" / "rcv150.yaml").read_text())["dimensions"]
    sonar_truth = {
        name: {_ns(m.header.stamp): float(m.range) for m in msgs} for name, msgs in ranges.items()
    }
    specs = {s.name: s for s in vehicle.sonars}
    beams = echoes = misses = arrows_checked = 0
    for _t, update in _decoded(got, SCENE):
        entities = {e["id"]: e for e in update["entities"]}
        hull = entities["hull"]
        assert hull["frame_id"] == "base_link_frd"
        assert list(_xyz(hull["cubes"][0]["size"])) == dims
        state = truth[stamp_ns(hull)]
        lengths = sorted(a["shaft_length"] + a["head_length"]
                         for a in entities["thrusters"].get("arrows", []))  # fmt: skip
        levels = sorted(abs(f) / (t.max_forward if f >= 0 else t.max_reverse)
                        for f, t in zip(state.thrust, vehicle.thrusters, strict=True)
                        if abs(f) > 1e-9)  # fmt: skip
        np.testing.assert_allclose(lengths, levels, rtol=1e-9)
        arrows_checked += bool(levels)
        for name, spec in specs.items():
            beam = entities.get(f"beam/{name}")
            if beam is None:
                continue
            t = stamp_ns(beam)
            reported = sonar_truth[name][t]
            pose = truth[t]
            rot = Rotation.from_euler("ZYX", list(pose.euler)[::-1])
            start, end = (_xyz(p) for p in beam["lines"][0]["points"])
            w_start = np.array(pose.position) + rot.apply(start)
            w_end = np.array(pose.position) + rot.apply(end)
            np.testing.assert_allclose(start, spec.position, atol=1e-12)
            color = beam["lines"][0]["color"]
            if math.isfinite(reported):
                assert color.get("g", 0.0) > color.get("r", 0.0), "an echo is green"
                assert np.linalg.norm(w_end - w_start) == pytest.approx(reported, abs=1e-9)
                bottom = scenario_terrain_depth(float(w_end[0]))
                assert w_end[2] == pytest.approx(bottom, abs=1e-3)  # float32 ranges
                echoes += 1
            else:
                assert color.get("r", 0.0) > color.get("g", 0.0), "no echo is red"
                assert np.linalg.norm(w_end - w_start) == pytest.approx(spec.max_range)
                misses += 1
            beams += 1
    assert beams >= 30
    assert echoes > 0
    assert misses > 0
    assert arrows_checked > 0

    # The terrain: the file's vertices on both edges of the strip.
    (_t, terrain), *_ = _decoded(got, TERRAIN)
    points = terrain["entities"][0]["triangles"][0]["points"]
    file_points = yaml.safe_load((DATA / "terrains" / "gentle_slope.yaml").read_text())["points"]
    assert [[p.get("x", 0.0), p.get("z", 0.0)] for p in points[0::2]] == file_points

    # Two plotted channels: the graph's own bytes (rosbags decodes them), as the test heard.
    store = typestore()
    relayed: list[Any] = [
        store.deserialize_cdr(d, "uv_msgs/msg/VehicleState") for _t, d in got.messages["/sim/state"]
    ]
    assert len(relayed) >= 30
    for plotted in relayed:
        assert list(plotted.position) == list(truth[_ns(plotted.header.stamp)].position)
    sonars: list[Any] = [
        store.deserialize_cdr(d, "sensor_msgs/msg/Range")
        for _t, d in got.messages["/vehicle/sonar/C"]
    ]
    assert sonars
    for ping in sonars:
        assert float(ping.range) == sonar_truth["C"][_ns(ping.header.stamp)]
    # Log times are sim time, not the wall clock.
    assert max(t for t, _d in got.messages["/sim/state"]) < 10**12

    # Nobody watches again: the subscriptions go.
    assert graph.spin_until(lambda: not _view_subscribes(graph, "/sim/state"), 5.0)
    # And it stops like every node: within 2 s of SIGINT, exit 0 (test_stop.py's rule).
    view = graph.procs["foxglove_view"]
    sent = time.monotonic()
    view.send_signal(signal.SIGINT)
    assert view.wait(timeout=10) == 0
    assert time.monotonic() - sent < 2.0


def scenario_terrain_depth(x: float) -> float:
    """m, the bottom under ``x`` from the terrain file itself (linear between its vertices)."""
    points = np.array(
        yaml.safe_load((DATA / "terrains" / "gentle_slope.yaml").read_text())["points"]
    )
    return float(np.interp(x, points[:, 0], points[:, 1]))


@pytest.mark.parametrize(
    ("param", "line"),
    [("port:=TAKEN", "port: cannot serve on 127.0.0.1:TAKEN: Address already in use"),
     ("port:=70000", "port: must be <= 65535 (got 70000)"),
     ("host:=nonsense.invalid", "host: cannot serve on nonsense.invalid:8765"),
     ("scene_rate:=0", "scene_rate: must be > 0 (got 0")],
)  # fmt: skip
def test_a_taken_port_or_a_bad_parameter_is_one_line_and_exit_2(
    graph: Graph, param: str, line: str
) -> None:
    """A port in use, or a bad parameter: one line naming it, exit code 2, no traceback."""
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = str(taken.getsockname()[1])
        graph.start("uv_sim_node", "foxglove_view", f"scenario:={SCENARIO}",
                    param.replace("TAKEN", port), sim_time=False)  # fmt: skip
        proc = graph.procs.pop("foxglove_view")
        try:
            code = proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise
    log = graph.log("foxglove_view")
    assert code == 2, log
    assert f"foxglove_view: error: {line.replace('TAKEN', port)}" in log
    assert "Traceback" not in log


def test_run_sh_view_serves_the_run_and_never_holds_it(tmp_path: Path) -> None:
    """``run.sh --view`` in sync: the view serves the run's scene while the run goes on to its
    end (the world never waits for it), and every node, the view too, stops cleanly."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    args = ["bash", str(ROOT / "scripts" / "run.sh"), "default", "--pacing", "sync",
            "--realtime-factor", "2", "--duration", "4", "--view-port", str(port),
            "--out", str(tmp_path / "run")]  # fmt: skip
    run = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           env=isolated_env(), text=True)  # fmt: skip
    try:
        got = Received()
        end = time.monotonic() + 60.0
        while time.monotonic() < end and run.poll() is None and not got.server_info:
            try:
                got = watch(f"ws://127.0.0.1:{port}", [SCENE, "/sim/state"], 30.0)
            except OSError:
                time.sleep(0.2)  # not serving yet
        _out, err = run.communicate(timeout=60)
    finally:
        if run.poll() is None:
            run.kill()
    assert run.returncode == 0, err[-3000:]
    assert f"live view: open ws://localhost:{port}" in err
    assert "done: every node stopped cleanly" in err
    assert got.server_info.get("name") == "uv-sim foxglove_view"
    scenes = _decoded(got, SCENE)
    assert scenes, "scene updates while the run went on"
    assert max(stamp_ns(u["entities"][0]) for _t, u in scenes) > 0
    log = (tmp_path / "run" / "logs" / "simulator.log").read_text()
    assert "scenario finished at t=4.000 s" in log
