"""Bags of real graphs, read back with rosbags' own readers (not the recorder's code path).

1. Three recorders on one simulator run: one stopped with SIGTERM after the scenario's end
   (every message the simulator published after t = 0 is in the bag: the counts follow from
   the duration, dt and the rates), one with SIGTERM in the middle of the run (a clean stop: the
   bag closes and holds every message up to the stop without a gap), one killed with SIGKILL
   at the same moment (no metadata.yaml; ``recover`` keeps the complete chunks, and what is
   lost is bounded by the flush period: measured and asserted).
2. QoS: a latched message published before the recorder started, and a best-effort stream.
3. The player's pacing on the wall clock at a rate, with a remap and /clock from the bag.
(The replay of a recorded controller run is in test_run_bag.py, on run.sh's own bag.)
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from tests.graph.harness import QOS, Graph, executable, next_domain
from uv_msgs.msg import Depth, VehicleState
from uv_sim_node.core.bags import BagError, BagWriter, make_qos, recover, summarize, typestore
from uv_sim_node.core.scenario import load_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]
RTF = 2.0
DURATION = 4.0  # s of sim time
STOP_AT = 2.0  # s of sim time: SIGTERM to one recorder, SIGKILL to another
FLUSH_PERIOD = 0.5  # s of wall time, the killed recorder's (default 1 s)
# What a SIGKILL may lose: the chunk being filled, one flush period, plus the time the recorder
# is behind the graph (this 2-core VM, shared, stalls processes for ~0.1-0.3 s).
KILL_LOSS = FLUSH_PERIOD + 0.5  # s of wall time


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _start_recorder(graph: Graph, key: str, path: Path, *params: str) -> subprocess.Popen[bytes]:
    """A bag_record process of its own name (the harness keys processes by executable)."""
    args = [str(executable("uv_sim_node", "bag_record")), "--ros-args", "-r", f"__node:={key}"]
    for p in (f"path:={path}", *params):
        args += ["-p", p]
    with (graph.logdir / f"{key}.log").open("wb") as log:
        proc = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, env=graph.env())
    graph.procs[key] = proc
    return proc


def _read(path: Path) -> dict[str, list[tuple[int, Any]]]:
    """(bag time, message) per topic, by rosbags' AnyReader with the Jazzy + uv_msgs types."""
    out: dict[str, list[tuple[int, Any]]] = {}
    with AnyReader([path], default_typestore=typestore()) as reader:
        for conn in reader.connections:
            out[conn.topic] = []
        for conn, t_ns, raw in reader.messages():
            out[conn.topic].append((t_ns, reader.deserialize(raw, conn.msgtype)))
    return out


def _types(path: Path) -> dict[str, str]:
    with AnyReader([path], default_typestore=typestore()) as reader:
        return {c.topic: c.msgtype for c in reader.connections}


def _expected_after_zero(rate: float, dt: float, duration: float) -> int:
    """Messages with stamp > 0 the simulator publishes at ``rate`` Hz (every n-th step)."""
    every = max(1, round(1.0 / (rate * dt)))  # the simulator's _every
    return round(duration / dt) // every


def _stamps(messages: list[tuple[int, Any]]) -> list[int]:
    return [_ns(m.header.stamp) for _, m in messages]


def test_record_stop_and_kill(graph: Graph, tmp_path: Path) -> None:
    """After the end and on SIGTERM nothing is lost; SIGKILL loses < one flush period."""
    scenario = load_scenario("default")
    dt, rates = scenario.dt, scenario.graph
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    nodes = "nodes:=['simulator']"
    end = _start_recorder(graph, "rec_end", tmp_path / "end", nodes)
    term = _start_recorder(graph, "rec_term", tmp_path / "term", nodes)
    kill = _start_recorder(
        graph, "rec_kill", tmp_path / "kill", nodes, f"flush_period:={FLUSH_PERIOD}"
    )
    graph.start(
        "uv_sim_node", "simulator", "scenario:=default", f"realtime_factor:={RTF}",
        f"duration:={DURATION}", "wait_for_subscribers:=['/bag_recorder/ready=3', '/sim/state=4']",
        sim_time=False,
    )  # fmt: skip
    now = lambda: _ns(states[-1].header.stamp) * 1e-9 if states else 0.0  # noqa: E731
    # (90 s: four processes start at once; at a load of 18 on this VM that took 30 s once.)
    assert graph.spin_until(lambda: now() >= STOP_AT, 90.0), "the run did not get going"
    term.send_signal(signal.SIGTERM)
    kill.kill()
    at_stop = _ns(states[-1].header.stamp)
    assert term.wait(timeout=10) == 0, graph.log("rec_term")
    kill.wait(timeout=5)
    del graph.procs["rec_kill"], graph.procs["rec_term"]  # ended on purpose
    sim = graph.procs["simulator"]
    assert graph.spin_until(lambda: sim.poll() is not None, DURATION / RTF + 20.0, ("simulator",))
    assert sim.returncode == 0, graph.log("simulator")
    graph.spin_for(0.3, ("simulator",))
    end.send_signal(signal.SIGTERM)
    assert end.wait(timeout=10) == 0, graph.log("rec_end")

    # 1. Stopped after the end: every topic, with its type, and every message after t = 0.
    types = _types(tmp_path / "end")
    sonars = {f"/vehicle/sonar/{s.name}" for s in scenario_sonars(scenario)}
    assert types["/clock"] == "rosgraph_msgs/msg/Clock"
    assert types["/sim/state"] == "uv_msgs/msg/VehicleState"
    assert types["/vehicle/imu"] == "sensor_msgs/msg/Imu"
    assert types["/vehicle/depth"] == "uv_msgs/msg/Depth"
    assert types["/surface/position_fix"] == "geometry_msgs/msg/PointStamped"
    assert {t for t in types if t.startswith("/vehicle/sonar/")} == sonars
    bag = _read(tmp_path / "end")
    step = round(dt * 1e9)
    for topic, rate in (
        ("/sim/state", rates.state_rate),
        ("/vehicle/imu", rates.imu_rate),
        ("/vehicle/depth", rates.depth_rate),
        ("/surface/position_fix", rates.position_fix_rate),
    ):
        after = [s for s in _stamps(bag[topic]) if s > 0]
        every = max(1, round(1.0 / (rate * dt)))
        assert after == [k * every * step for k in range(1, len(after) + 1)], topic
        assert len(after) == _expected_after_zero(rate, dt, DURATION), topic
    clocks = [_ns(m.clock) for _, m in bag["/clock"]]
    assert clocks[-1] == round(DURATION / dt) * step
    assert [t for t, _ in bag["/clock"]] == clocks  # a /clock's bag time is its own stamp
    # The test's own subscriber saw the same /sim/state messages after t = 0.
    seen = [_ns(s.header.stamp) for s in states if _ns(s.header.stamp) > 0]
    assert [s for s in _stamps(bag["/sim/state"]) if s > 0] == seen
    # Bag time = the newest /clock taken before the message: typically within a step or two of
    # its header stamp; when the loaded VM makes the recorder queue up, its /clock queue can
    # lag its /sim/state queue (seen: 0.11 s). Wall-clock or missing stamps would be far off.
    lag = sorted(abs(_ns(msg.header.stamp) - t_ns) for t_ns, msg in bag["/sim/state"])
    assert lag[len(lag) // 2] <= 2 * step, f"median |header - bag time| {lag[len(lag) // 2]} ns"
    assert lag[-1] <= 0.5e9, f"worst |header - bag time| {lag[-1]} ns"
    info = summarize(tmp_path / "end")
    assert info.end == pytest.approx(DURATION, abs=dt)

    # 2. SIGTERM in the middle: a closed bag, no gap, nothing before the stop missing.
    term_states = [s for s in _stamps(_read(tmp_path / "term")["/sim/state"]) if s > 0]
    every = max(1, round(1.0 / (rates.state_rate * dt)))
    assert term_states[0] == every * step
    assert term_states == list(range(term_states[0], term_states[-1] + 1, every * step))
    assert term_states[-1] >= at_stop, "messages published before the SIGTERM are missing"

    # 3. SIGKILL: unreadable until recovered; the complete chunks come back, without a gap.
    with pytest.raises(BagError, match="no metadata"):
        summarize(tmp_path / "kill")
    found = recover(tmp_path / "kill", tmp_path / "kill_fixed")
    kill_states = [s for s in _stamps(_read(tmp_path / "kill_fixed")["/sim/state"]) if s > 0]
    lost_sim = (at_stop - (kill_states[-1] if kill_states else 0)) * 1e-9
    print(
        f"SIGKILL at sim t={at_stop * 1e-9:.2f} s: recovered {found.messages} messages in "
        f"{found.complete_chunks} chunks up to t={kill_states[-1] * 1e-9 if kill_states else 0:.2f}"
        f" s; lost {lost_sim:.2f} s of sim time = {lost_sim / RTF:.2f} s wall"
    )
    assert kill_states == list(range(kill_states[0], kill_states[-1] + 1, every * step))
    assert lost_sim / RTF <= KILL_LOSS


def scenario_sonars(scenario: Any) -> list[Any]:
    from uv_sim_node.core.vehicle import load_vehicle  # noqa: PLC0415

    return list(load_vehicle(scenario.vehicle).sonars)


def test_qos_latched_and_best_effort_topics_are_recorded(graph: Graph, tmp_path: Path) -> None:
    """A latched message published before the recorder started, and a best-effort stream."""
    node = graph.observer()
    latched = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )  # fmt: skip
    best_effort = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT
    )
    pub_latched = node.create_publisher(Float64, "/test/latched", latched)
    pub_be = node.create_publisher(Float64, "/test/best_effort", best_effort)
    pub_latched.publish(Float64(data=42.0))  # before the recorder exists
    rec = _start_recorder(graph, "bag_record", tmp_path / "qos", "topics:=['/test/*']")
    # Ready = it listens to both topics (the observer keeps publishing best effort meanwhile).
    k = 0
    while graph.observer().count_subscribers("/bag_recorder/ready") < 1:
        pub_be.publish(Float64(data=float(k)))
        k += 1
        graph.spin_for(0.02)
        assert k < 1500, graph.log("bag_record")
    for i in range(50):
        pub_be.publish(Float64(data=1000.0 + i))
        graph.spin_for(0.01)
    graph.spin_for(0.3)
    rec.send_signal(signal.SIGINT)
    assert rec.wait(timeout=10) == 0, graph.log("bag_record")
    del graph.procs["bag_record"]
    bag = _read(tmp_path / "qos")
    assert [m.data for _, m in bag["/test/latched"]] == [42.0]
    got = [m.data for _, m in bag["/test/best_effort"] if m.data >= 1000.0]
    assert len(got) >= 45, f"best effort: {len(got)} of 50 on loopback"
    info = {t.name: t.offered_qos[0] for t in summarize(tmp_path / "qos").topics}
    assert info["/test/latched"].durability.name == "TRANSIENT_LOCAL"
    assert info["/test/best_effort"].reliability.name == "BEST_EFFORT"


def test_player_paces_on_the_wall_clock_with_rate_and_remap(graph: Graph, tmp_path: Path) -> None:
    """2 s of bag at rate 2: every message, remapped, each at t_bag / 2 of wall time."""
    store = typestore()
    clock_t = store.types["rosgraph_msgs/msg/Clock"]
    time_t = store.types["builtin_interfaces/msg/Time"]
    depth_t = store.types["uv_msgs/msg/Depth"]
    header_t = store.types["std_msgs/msg/Header"]
    with BagWriter(tmp_path / "synthetic", store=store) as writer:
        writer.add_topic("/clock", "rosgraph_msgs/msg/Clock", [make_qos()])
        writer.add_topic("/x/depth", "uv_msgs/msg/Depth", [make_qos()])
        for k in range(201):  # 0..2 s of /clock at 100 Hz, /x/depth at 10 Hz
            t_ns = k * 10_000_000
            stamp = time_t(*divmod(t_ns, 1_000_000_000))
            writer.write(
                "/clock", store.serialize_cdr(clock_t(stamp), "rosgraph_msgs/msg/Clock"), t_ns
            )
            if k % 10 == 0:
                msg = depth_t(header_t(stamp, "map_ned"), 0.5 * k)
                writer.write("/x/depth", store.serialize_cdr(msg, "uv_msgs/msg/Depth"), t_ns)
    arrivals: list[tuple[float, Depth]] = []
    clocks: list[Clock] = []
    node = graph.observer()
    node.create_subscription(
        Depth, "/y/depth", lambda m: arrivals.append((time.monotonic(), m)), QOS
    )
    node.create_subscription(Clock, "/clock", clocks.append, QOS)
    graph.start(
        "uv_sim_node", "bag_play", f"bag:={tmp_path / 'synthetic'}", "rate:=2.0",
        "remap:=['/x/depth:=/y/depth']", "wait_for_subscribers:=['/y/depth=1', '/clock=1']",
        sim_time=False,
    )  # fmt: skip
    player = graph.procs["bag_play"]
    assert graph.spin_until(lambda: player.poll() is not None, 30.0, ("bag_play",))
    assert player.returncode == 0, graph.log("bag_play")
    graph.spin_until(lambda: len(arrivals) >= 21 and len(clocks) >= 201, 5.0, ("bag_play",))
    assert [m.depth for _, m in arrivals] == [0.5 * k for k in range(0, 201, 10)]
    assert [_ns(c.clock) for c in clocks] == [k * 10_000_000 for k in range(201)]
    # Wall time of arrival (when this test's callback ran: DDS latency plus the test's own lag
    # on the loaded VM) against bag time / rate. Unpaced, or paced at rate 1, the errors would
    # be 0.5-1 s.
    t0 = arrivals[0][0]
    late = [abs((t - t0) - _ns(m.header.stamp) * 1e-9 / 2.0) for t, m in arrivals]
    assert max(late) <= 0.2, f"worst pacing error {max(late):.3f} s"


def test_bad_parameters_exit_2_with_one_line(tmp_path: Path) -> None:
    """Player and recorder refuse bad parameters with exit 2 and a line naming field and value."""
    store = typestore()
    with BagWriter(tmp_path / "bag", store=store) as writer:
        writer.add_topic("/clock", "rosgraph_msgs/msg/Clock", [make_qos()])
    play = str(executable("uv_sim_node", "bag_play"))
    record = str(executable("uv_sim_node", "bag_record"))
    bag = f"bag:={tmp_path / 'bag'}"
    cases = {
        "rate: must be > 0 (got 0.0)": [play, "--ros-args", "-p", bag, "-p", "rate:=0.0"],
        "topics: no topic of": [play, "--ros-args", "-p", bag, "-p", "topics:=['/nope']"],
        "path: " + f"{tmp_path / 'bag'}: exists already": [
            record, "--ros-args", "-p", f"path:={tmp_path / 'bag'}",
        ],
    }  # fmt: skip
    # (The parsers behind remap, wait_for_subscribers and chunk_size are tested in-process.)
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(next_domain()),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    }
    procs = {
        expected: subprocess.Popen(args, stderr=subprocess.PIPE, text=True, env=env)
        for expected, args in cases.items()
    }
    for expected, proc in procs.items():
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 2, f"{expected}: {proc.returncode}\n{err}"
        assert expected in err, err
        assert "Traceback" not in err, err
        assert len(err.strip().splitlines()) == 1, err
