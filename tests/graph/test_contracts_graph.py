"""Header contracts over real DDS: a wrong frame, a stale and a future stamp are refused by the
first node that reads them, with the reason in its log, and never reach the thrusters."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sensor_msgs.msg import Imu

from tests.graph.harness import QOS, Graph
from tests.graph.test_vehicle_graph import Commander
from uv_msgs.msg import InterpreterStatus, ThrusterCommand, VehicleState
from uv_sim_node.core.vehicle import load_vehicle

pytestmark = pytest.mark.ros
SCENARIO = Path(__file__).parent / "scenarios" / "hold_tether.yaml"
VEHICLE = load_vehicle("rcv150")  # the vehicle of hold_tether.yaml
GOOD = (500.0, 0.0, 0.0, 0.0, 0.0, 0.0)
BAD_SEQ = 4242


def _stamp(msg: Any, t: float) -> None:
    sec = int(t)
    msg.header.stamp.sec = sec
    msg.header.stamp.nanosec = round((t - sec) * 1e9) % 1_000_000_000


def test_wrong_frame_stale_and_future_messages_are_refused(graph: Graph) -> None:
    """The link refuses an IMU in the map frame, the interpreter a body command older than
    its watchdog, the simulator a thruster command 1e9 s ahead; /sim/state shows none."""
    graph.start("uv_sim_node", "link", f"scenario:={SCENARIO}")
    graph.start("uv_control_nodes", "thruster_interpreter", f"scenario:={SCENARIO}")
    graph.start("uv_sim_node", "simulator", f"scenario:={SCENARIO}", sim_time=False)
    statuses: list[InterpreterStatus] = graph.collect(
        InterpreterStatus, "/vehicle/interpreter/status"
    )
    commands: list[ThrusterCommand] = graph.collect(ThrusterCommand, "/vehicle/thruster_command")
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    surface_imu: list[Imu] = graph.collect(Imu, "/surface/imu")
    cmd = Commander(graph)
    node = graph.observer()
    # The bad messages' publishers are made now, seconds before their one message: a writer
    # that knows its reader may still be unknown to it (discovery runs both ways), and a
    # one-shot message sent in between was lost on a loaded machine.
    imu_pub = node.create_publisher(Imu, "/vehicle/imu", QOS)
    thr_pub = node.create_publisher(ThrusterCommand, "/vehicle/thruster_command", QOS)
    cmd.wait_ready()
    # Good commands at 20 Hz of wall time keep the watchdog (1 s) fed throughout.
    node.create_timer(0.05, lambda: cmd.send(GOOD))
    assert graph.spin_until(lambda: cmd.now() > 6.0, 30.0), "the clock did not reach 6 s"
    assert graph.spin_until(lambda: bool(states) and states[-1].applied_body_seq > 0, 10.0)
    assert all(c.header.frame_id == "base_link_frd" for c in commands)

    # 1. An IMU in the wrong frame, on the vehicle side: the link is its first reader.
    bad_imu = Imu()
    bad_imu.header.frame_id = "map"
    _stamp(bad_imu, cmd.now())
    bad_imu.orientation.w = 1.0
    # 2. A body command 5 s old (the watchdog is 1 s): the link carries it (its limit is the
    # acoustic one, 30 s), the interpreter refuses it as stale.
    stale = cmd.send(GOOD)  # only to take a seq; the stale one follows with the next
    cmd.seq += 1
    stale.seq = cmd.seq
    stale.wrench.force.x = 900.0
    _stamp(stale, cmd.now() - 5.0)
    stale_seq = stale.seq
    # 3. A thruster command 1e9 s ahead, straight to the simulator.
    future = ThrusterCommand()
    future.header.frame_id = "base_link_frd"
    _stamp(future, cmd.now() + 1e9)
    future.body_seq = BAD_SEQ
    future.name = [t.name for t in VEHICLE.thrusters]
    future.thrust = [123.0] * len(future.name)
    future.angle = [0.0] * len(future.name)
    assert graph.spin_until(
        lambda: imu_pub.get_subscription_count() >= 1 and thr_pub.get_subscription_count() >= 2,
        10.0,
    )
    rejected_before = statuses[-1].rejected
    imu_pub.publish(bad_imu)
    cmd.pub.publish(stale)
    thr_pub.publish(future)
    n_states = len(states)

    def logged() -> bool:
        return (
            "refused /vehicle/imu: header.frame_id 'map' (expected 'base_link_frd')"
            in graph.log("link")
            and "refused /vehicle/body_command: header.stamp" in graph.log("thruster_interpreter")
            and "refused /vehicle/thruster_command: header.stamp" in graph.log("simulator")
        )

    assert graph.spin_until(logged, 10.0), (
        graph.log("link")[-2000:],
        graph.log("thruster_interpreter")[-2000:],
        graph.log("simulator")[-2000:],
    )
    graph.spin_for(1.0)
    interp = graph.log("thruster_interpreter")
    # 5 s older when sent; the interpreter judges it at its own time, later by the link's and
    # the middleware's delay (more on a loaded machine: realtime pacing).
    age = re.search(r"s is stale: ([0-9.]+) s older than now", interp)
    assert age is not None, interp[-1500:]
    assert 5.0 <= float(age.group(1)) < 6.0, age.group(0)
    assert "(max 1 s, the watchdog_timeout)" in interp
    sim = graph.log("simulator")
    assert "s is 1e+09 s ahead of now" in sim, sim[-1500:]
    assert "(max 1 s)" in sim

    # Counted in the interpreter's status, with the reason.
    assert statuses[-1].rejected == rejected_before + 1
    assert any("is stale" in s.reason for s in statuses), [s.reason for s in statuses[-20:]]
    # Nothing of them reached anybody downstream.
    assert all(m.header.frame_id != "map" for m in surface_imu)
    assert all(c.body_seq != stale_seq for c in commands)
    after = states[n_states:]
    assert after, "no /sim/state after the bad messages"
    assert all(s.applied_body_seq not in (stale_seq, BAD_SEQ) for s in states)
    assert all(not np.allclose(s.thrust, 123.0) for s in states)
    good = next(c for c in reversed(commands) if c.body_seq > stale_seq)
    graph.spin_until(lambda: states[-1].applied_body_seq >= good.body_seq, 5.0)
    assert states[-1].applied_body_seq > stale_seq  # the good ones are still applied
    assert all(s.state == "ACTIVE" for s in statuses[-5:])
