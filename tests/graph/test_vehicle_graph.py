"""The vehicle side of the graph over real DDS: simulator + link + thruster_interpreter."""

from __future__ import annotations

import re
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from tests.graph.harness import LATEST, QOS, Graph
from uv_msgs.msg import (
    BodyCommand,
    InterpreterStatus,
    LinkStatus,
    ThrusterCommand,
    VehicleState,
)
from uv_sim_node.core.scenario import load_scenario

pytestmark = pytest.mark.ros
SCENARIOS = Path(__file__).parent / "scenarios"


def _t(stamp: Any) -> float:
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def _assert_watchdog_reason(status: InterpreterStatus, timeout: float, last_seq: int) -> None:
    """The stop's reason (interpreter.tick) names the silence, the timeout and the last command:
    "no command for 1.040 s (watchdog_timeout 1 s), last seq 30"."""
    found = re.fullmatch(
        r"no command for (\d+\.\d{3}) s \(watchdog_timeout (\S+) s\), last seq (\d+)",
        status.reason,
    )
    assert found, f"watchdog reason {status.reason!r}"
    # Judged at the first /clock tick past the deadline; the same allowance as the stop's
    # delay in test_watchdog_stops_thrusters_after_timeout (ticks a few steps late).
    assert timeout <= float(found[1]) <= timeout + 0.10, status.reason
    assert float(found[2]) == timeout, status.reason
    assert int(found[3]) == last_seq == status.last_seq, status.reason


def _start_vehicle_graph(graph: Graph, scenario: Path, *extra: str) -> None:
    params = (f"scenario:={scenario}", *extra)
    graph.start("uv_sim_node", "link", *params)
    graph.start("uv_control_nodes", "thruster_interpreter", *params)
    graph.start("uv_sim_node", "simulator", *params, sim_time=False)


class Commander:
    """Publishes body commands on the surface side, stamped with the latest sim time."""

    def __init__(self, graph: Graph) -> None:
        self.graph = graph
        node = graph.observer()
        self.pub = node.create_publisher(BodyCommand, "/surface/body_command", QOS)
        # Depth 1: the test must read the newest sim time, never a queued old one.
        self.clock: list[Clock] = []
        node.create_subscription(Clock, "/clock", self.clock.append, LATEST)
        self.seq = 0
        self.sent: list[tuple[int, float]] = []

    def wait_ready(self, vehicle_side_listeners: int = 1) -> None:
        """Wait for /clock and for discovery along the whole command path."""
        node = self.graph.observer()
        ok = self.graph.spin_until(
            lambda: (
                len(self.clock) > 10
                and self.pub.get_subscription_count() >= 1
                and node.count_subscribers("/vehicle/body_command") >= vehicle_side_listeners
                and node.count_subscribers("/vehicle/thruster_command") >= 1
            ),
            30.0,
        )
        assert ok, "graph not ready: no /clock or the command path was not discovered"
        self.graph.spin_for(0.5)

    def now(self) -> float:
        return _t(self.clock[-1].clock) if self.clock else 0.0

    def send(self, wrench: tuple[float, ...]) -> BodyCommand:
        self.seq += 1
        msg = BodyCommand()
        msg.seq = self.seq
        msg.source = "test"
        f, m = msg.wrench.force, msg.wrench.torque
        f.x, f.y, f.z, m.x, m.y, m.z = wrench
        self.pub.publish(msg)
        self.sent.append((self.seq, self.now()))
        return msg

    def stream(self, wrench: tuple[float, ...], sim_seconds: float, rate: float = 20.0) -> None:
        """Send at ``rate`` Hz of sim time for ``sim_seconds`` of sim time."""
        start = self.now()
        next_t = start
        while self.now() < start + sim_seconds:
            if self.now() >= next_t:
                self.send(wrench)
                next_t += 1.0 / rate
            self.graph.spin_until(lambda: False, 0.005)


class ClockSource:
    """The test as the clock of one node under test, with a command publisher next to it."""

    def __init__(self, graph: Graph, command_topic: str, published: str) -> None:
        self.graph = graph
        node = graph.observer()
        self.pub_cmd = node.create_publisher(BodyCommand, command_topic, QOS)
        self.pub_clock = node.create_publisher(Clock, "/clock", QOS)
        self.published = published

    def wait_ready(self) -> None:
        """Until the node subscribes to both and its ``published`` topic is discovered."""
        node = self.graph.observer()
        assert self.graph.spin_until(
            lambda: (
                self.pub_cmd.get_subscription_count() >= 1
                and self.pub_clock.get_subscription_count() >= 1
                and node.count_publishers(self.published) >= 1
            ),
            20.0,
        ), f"the node did not subscribe or publish {self.published}"
        self.graph.spin_for(0.5)  # discovery: its publishers match the test's subscriptions

    def tick(self, t: float, settle: float) -> None:
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = int(t), round((t - int(t)) * 1e9)
        self.pub_clock.publish(clock)
        self.graph.spin_for(settle)


def test_surface_command_reaches_the_thrusters(graph: Graph) -> None:
    """A surge demand on the surface side becomes the demanded thrust on the simulated body."""
    _start_vehicle_graph(graph, SCENARIOS / "hold_tether.yaml")
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    cmd = Commander(graph)
    cmd.wait_ready()
    cmd.stream((500.0, 0.0, 0.0, 0.0, 0.0, 0.0), sim_seconds=3.0)
    # The state at the end of the stream (the test's /sim/state stream may trail its /clock
    # by a second or two on a loaded machine: states[-1] then is from mid-ramp).
    end = cmd.now() - 0.05
    assert graph.spin_until(lambda: bool(states) and _t(states[-1].header.stamp) >= end, 10.0)
    last = next(m for m in states if _t(m.header.stamp) >= end)
    # Thruster lag 0.3 s: after >= 2.5 s of demand the thrust is within exp(-8) of it.
    np.testing.assert_allclose(last.thrust_wrench[0], 500.0, rtol=0.01)
    np.testing.assert_allclose(last.thrust_wrench[1:], 0.0, atol=1.0)
    assert last.velocity[0] > 0.2, f"surge speed {last.velocity[0]} m/s: the body did not move"
    assert last.applied_body_seq >= cmd.seq - 5


def test_watchdog_stops_thrusters_after_timeout(graph: Graph) -> None:
    """When commands stop, the interpreter zeroes the thrusters after its timeout, not before."""
    _start_vehicle_graph(graph, SCENARIOS / "hold_tether.yaml")
    arrived: list[tuple[float, BodyCommand]] = []
    cmd = Commander(graph)
    graph.observer().create_subscription(
        BodyCommand, "/vehicle/body_command", lambda m: arrived.append((cmd.now(), m)), QOS
    )
    statuses: list[InterpreterStatus] = graph.collect(
        InterpreterStatus, "/vehicle/interpreter/status"
    )
    thruster_cmds: list[ThrusterCommand] = graph.collect(
        ThrusterCommand, "/vehicle/thruster_command"
    )
    cmd.wait_ready(vehicle_side_listeners=2)
    cmd.stream((300.0, 0.0, 0.0, 0.0, 0.0, 100.0), sim_seconds=1.5)
    t_last = arrived[-1][0]

    def fired_after(t: float) -> list[InterpreterStatus]:
        return [s for s in statuses if s.state == "WATCHDOG" and _t(s.header.stamp) > t]

    assert graph.spin_until(lambda: bool(fired_after(t_last)), 10.0), "no watchdog stop"
    # Every stop, also one in the stream if the test's sending stalled for a second on a busy
    # machine (seen in a fresh-clone CI run), comes one timeout after the command before it.
    # Timeout 1.0 s; the watchdog ticks every 0.05 s of sim time and the test reads the clock
    # up to a few steps late, so it must fire in [1.0 - 0.03, 1.0 + 0.05 + 0.05] s.
    stops = [s for i, s in enumerate(statuses) if s.state == "WATCHDOG"
             and (i == 0 or statuses[i - 1].state != "WATCHDOG")]  # fmt: skip
    for stop in stops:
        t_stop = _t(stop.header.stamp)
        before = [t for t, _ in arrived if t <= t_stop]
        assert before, f"a watchdog stop at t={t_stop:.3f} s before any command arrived"
        delay = t_stop - before[-1]
        assert 0.97 <= delay <= 1.10, f"watchdog fired {delay:.3f} s after the last command"
    graph.spin_for(0.3)
    after = [c for c in thruster_cmds if _t(c.header.stamp) > t_last + 0.5]
    assert after, "no thruster command after the watchdog fired"
    for c in after:
        np.testing.assert_allclose(c.thrust, 0.0, atol=0.0)
    timeout = load_scenario(SCENARIOS / "hold_tether.yaml").graph.watchdog_timeout
    _assert_watchdog_reason(fired_after(t_last)[0], timeout, arrived[-1][1].seq)


def test_watchdog_counts_from_the_first_clock_for_a_command_before_it(graph: Graph) -> None:
    """A command that reaches the interpreter before it knows the time is judged at its first
    tick: the watchdog fires one timeout after that tick, not at it.

    The test is the clock (t = 100 s on). Judged at time 0, the command would be 100 s old at
    the first tick and the thrusters stopped at once.
    """
    path = SCENARIOS / "hold_tether.yaml"
    timeout = load_scenario(path).graph.watchdog_timeout
    graph.start("uv_control_nodes", "thruster_interpreter", f"scenario:={path}")
    clock = ClockSource(graph, "/vehicle/body_command", "/vehicle/interpreter/status")
    statuses: list[InterpreterStatus] = graph.collect(
        InterpreterStatus, "/vehicle/interpreter/status"
    )
    outputs: list[ThrusterCommand] = graph.collect(ThrusterCommand, "/vehicle/thruster_command")
    clock.wait_ready()
    msg = BodyCommand()
    msg.seq = 7
    msg.wrench.force.x = 100.0
    clock.pub_cmd.publish(msg)
    graph.spin_for(0.5)

    t0 = 100.0
    for t in (t0, t0 + 0.5 * timeout, t0 + timeout):
        clock.tick(t, 0.3)
        states = [s.state for s in statuses]
        assert "WATCHDOG" not in states, f"watchdog stop by t = {t - t0:g} s: {states}"
    assert any(o.body_seq == 7 and o.thrust[0] != 0.0 for o in outputs), "command not applied"
    assert statuses[-1].last_seq == 7
    clock.tick(t0 + timeout + 0.05, 0.3)
    assert graph.spin_until(lambda: statuses[-1].state == "WATCHDOG", 5.0), "no watchdog stop"


def test_acoustic_link_delays_by_range_over_sound_speed(graph: Graph) -> None:
    """Commands arrive range / c (+ serialisation at the bit rate) later, within one step."""
    path = SCENARIOS / "hold_acoustic.yaml"
    scenario = load_scenario(path)
    _start_vehicle_graph(graph, path)
    cmd = Commander(graph)
    arrived: dict[int, float] = {}
    graph.observer().create_subscription(
        BodyCommand, "/vehicle/body_command", lambda m: arrived.setdefault(m.seq, cmd.now()), QOS
    )
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    # The link publishes its status on its clock ticks: once one is heard, the link knows the
    # time (before that it holds what it gets, and the delay would count the wait).
    link_status: list[LinkStatus] = graph.collect(LinkStatus, "/link/status")
    cmd.wait_ready(vehicle_side_listeners=2)
    assert graph.spin_until(lambda: len(states) > 2 and len(link_status) > 0, 20.0)
    delays = []
    for _ in range(5):
        msg = cmd.send((0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        seq, t_sent = cmd.sent[-1]
        assert graph.spin_until(partial(arrived.__contains__, seq), 10.0), "command never arrived"
        depth = states[-1].position[2]
        size = len(serialize_message(msg)) + scenario.link.overhead_bytes
        expected = depth / scenario.link.sound_speed + 8.0 * size / scenario.link.bit_rate
        delays.append((arrived[seq] - t_sent, expected))
        graph.spin_for(0.3)
    for measured, expected in delays:
        # Released at the first physics step after it is due; the test's clock readings at
        # send and arrival may each lag by a step: +-2 dt.
        assert abs(measured - expected) <= 2 * scenario.dt + 1e-9, (measured, expected)
    assert delays[0][1] > 0.45, "the scenario should put the vehicle ~750 m from the ship"


def test_acoustic_link_holds_what_comes_before_its_first_clock(graph: Graph) -> None:
    """A command that reaches the link before it knows the time still takes its full delay.

    The test is the clock: it sends a command, waits, then starts /clock at t = 100 s. Had the
    link submitted the command at its initial t = 0, the first tick would release it.
    """
    path = SCENARIOS / "hold_acoustic.yaml"
    scenario = load_scenario(path)
    graph.start("uv_sim_node", "link", f"scenario:={path}")
    clock = ClockSource(graph, "/surface/body_command", "/vehicle/body_command")
    arrived: list[BodyCommand] = graph.collect(BodyCommand, "/vehicle/body_command")
    clock.wait_ready()
    msg = BodyCommand()
    msg.seq = 1
    clock.pub_cmd.publish(msg)
    graph.spin_for(0.5)
    assert not arrived, "an acoustic link released a command before it knew the time"
    size = len(serialize_message(msg)) + scenario.link.overhead_bytes
    depth = scenario.initial.position[2]  # no fix yet: the range is the starting point's
    expected = depth / scenario.link.sound_speed + 8.0 * size / scenario.link.bit_rate
    t0 = 100.0
    for t in (t0, t0 + expected - 0.01):
        clock.tick(t, 0.5)
        assert not arrived, f"released {t - t0:.3f} s after the first clock, due {expected:.3f} s"
    clock.tick(t0 + expected + 0.001, 0.0)
    assert graph.spin_until(lambda: bool(arrived), 10.0), "not released once due"
