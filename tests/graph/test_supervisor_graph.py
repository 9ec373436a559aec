"""The supervisor (and teleop) as real processes over DDS, driven by a test node.

The test node plays the rest of the graph: it publishes /clock, /surface/imu, the interpreter's
status and the depth with a sim time it advances itself (0.02 s per 20 ms of wall), and stands
in for the controllers (their body commands, statuses and set-point services). That makes each
fallback reason cheap to drive for real: a trouble status, a depth gone NaN, a stick on /joy.
The link lost by killing the real link process is in test_supervised_vehicle_graph.py.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import Vector3Stamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, Joy

from tests.graph.harness import LATEST, QOS, Graph
from uv_msgs.msg import (
    BodyCommand,
    BottomFollowStatus,
    ControllerStatus,
    Depth,
    InterpreterStatus,
    SupervisorStatus,
)
from uv_msgs.srv import SetMode, SetSetpoint

pytestmark = [pytest.mark.ros]
STEP = 0.02  # s of sim time per pump


def _latched() -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


class FakeSurface:
    """The link's surface side and the controllers, played by the test node."""

    def __init__(self, graph: Graph) -> None:
        node = graph.observer()
        self.graph = graph
        self.t = 0.0
        self.wall = time.monotonic()
        self.depth_value = 10.0
        self.imu_on = True
        self.attitude_w = 1.0  # the quaternion's w (NaN: an invalid attitude)
        self.pub_clock = node.create_publisher(Clock, "/clock", LATEST)
        self.pub_imu = node.create_publisher(Imu, "/surface/imu", QOS)
        self.pub_interp = node.create_publisher(
            InterpreterStatus, "/surface/interpreter/status", QOS
        )
        self.pub_depth = node.create_publisher(Depth, "/surface/depth", QOS)
        self.pub_orientation: Any = None  # made when a command is first sent
        self.pub_status = node.create_publisher(
            ControllerStatus, "/surface/orientation/status", QOS
        )
        self.pub_joy = node.create_publisher(Joy, "/joy", QOS)
        self.out: list[BodyCommand] = graph.collect(BodyCommand, "/surface/body_command")
        self.status: list[SupervisorStatus] = []
        node.create_subscription(
            SupervisorStatus, "/surface/supervisor/status", self.status.append, _latched()
        )
        self.set_mode = node.create_client(SetMode, "/surface/supervisor/set_mode")
        self.set_setpoint = node.create_client(SetSetpoint, "/surface/supervisor/set_setpoint")
        self.controller_answers: list[list[float]] = []
        node.create_service(SetSetpoint, "/surface/orientation/set_setpoint", self._setpoint)
        self.joy: tuple[list[float], list[int]] | None = None
        self.orientation_cmd: list[float] | None = None

    def _setpoint(self, request: Any, response: Any) -> Any:
        self.controller_answers.append(list(request.values))
        response.accepted = abs(request.values[2]) <= math.pi
        response.reason = "" if response.accepted else "yaw beyond +-pi"
        return response

    def _stamp(self, msg: Any) -> None:
        sec = math.floor(self.t)
        msg.header.stamp.sec = int(sec)
        msg.header.stamp.nanosec = round((self.t - sec) * 1e9) % 1_000_000_000

    def pump(self) -> None:
        """Advance sim time with the wall clock and publish what the link would."""
        now = time.monotonic()
        while now - self.wall >= STEP:
            self.wall += STEP
            self.t = round(self.t + STEP, 6)
            clock = Clock()
            clock.clock.sec = math.floor(self.t)
            clock.clock.nanosec = round((self.t - math.floor(self.t)) * 1e9) % 1_000_000_000
            self.pub_clock.publish(clock)
            if self.imu_on:
                imu = Imu()
                self._stamp(imu)
                imu.orientation.w = self.attitude_w
                self.pub_imu.publish(imu)
                depth = Depth()
                self._stamp(depth)
                depth.depth = self.depth_value
                self.pub_depth.publish(depth)
                if round(self.t / STEP) % 10 == 0:
                    status = InterpreterStatus()
                    self._stamp(status)
                    status.state = "ACTIVE"
                    self.pub_interp.publish(status)
            if self.orientation_cmd is not None:
                if self.pub_orientation is None:
                    self.pub_orientation = self.graph.observer().create_publisher(
                        BodyCommand, "/surface/orientation/body_command", QOS
                    )
                cmd = BodyCommand()
                self._stamp(cmd)
                f, m = cmd.wrench.force, cmd.wrench.torque
                f.x, f.y, f.z, m.x, m.y, m.z = self.orientation_cmd
                self.pub_orientation.publish(cmd)
            if self.joy is not None and round(self.t / STEP) % 5 == 0:
                joy = Joy()
                joy.axes, joy.buttons = self.joy
                self.pub_joy.publish(joy)

    def until(self, predicate: Callable[[], bool], timeout: float) -> bool:
        def step() -> bool:
            self.pump()
            return predicate()

        return self.graph.spin_until(step, timeout)

    def call(self, client: Any, request: Any) -> Any:
        assert self.until(client.service_is_ready, 10.0), "service not up"
        future = client.call_async(request)
        assert self.until(future.done, 10.0), "no answer"
        return future.result()

    def mode(self, mode: str, requester: str = "test") -> Any:
        req = SetMode.Request()
        req.mode, req.requester = mode, requester
        return self.call(self.set_mode, req)

    def latest(self) -> SupervisorStatus | None:
        return self.status[-1] if self.status else None

    def wrench(self, msg: BodyCommand) -> list[float]:
        f, m = msg.wrench.force, msg.wrench.torque
        return [f.x, f.y, f.z, m.x, m.y, m.z]


def _t(stamp: Any) -> float:
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def _start_supervisor(graph: Graph, *extra: str) -> FakeSurface:
    fake = FakeSurface(graph)
    graph.start("uv_control_nodes", "supervisor", "scenario:=yaw_step", "mode:=manual", *extra)
    assert fake.until(lambda: fake.latest() is not None, 15.0), graph.log("supervisor")
    return fake


def test_manual_holds_zero_and_modes_are_accepted_or_refused(graph: Graph) -> None:
    """Manual without teleop: zeros at the IMU's pace; requests answered with reasons; the
    forwarding table; a set point relayed to the controller's service; trouble -> manual."""
    fake = _start_supervisor(graph)
    status = fake.latest()
    assert status is not None
    assert status.mode == "manual"
    assert status.owner == "scenario"
    assert "alvin_autopilot" not in status.available_modes
    # Manual, no teleop: a zero wrench keeps the watchdog fed, paced by the IMU (50 Hz).
    assert fake.until(lambda: len(fake.out) >= 25, 10.0)
    t0, n0 = fake.t, len(fake.out)
    fake.until(lambda: False, 0.5)
    rate = (len(fake.out) - n0) / (fake.t - t0)
    assert 35.0 < rate < 65.0, rate
    assert all(fake.wrench(m) == [0.0] * 6 for m in fake.out)
    # No orientation controller in the graph: refused, naming its topic.
    answer = fake.mode("orientation")
    assert not answer.accepted
    assert "/surface/orientation/body_command" in answer.reason
    # A controller: accepted; only its moments go through.
    fake.orientation_cmd = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    fake.until(lambda: False, 0.8)  # the supervisor discovers the new publisher
    answer = fake.mode("orientation")
    assert answer.accepted, answer.reason
    assert answer.mode == "orientation"
    assert fake.until(lambda: fake.latest().mode == "orientation", 5.0)  # type: ignore[union-attr]
    n = len(fake.out)
    assert fake.until(lambda: len(fake.out) > n + 5, 5.0)
    assert fake.wrench(fake.out[-1]) == [0.0, 0.0, 0.0, 4.0, 5.0, 6.0]
    assert fake.out[-1].source == "orientation"
    assert all(b.seq > a.seq for a, b in zip(fake.out, fake.out[1:], strict=False))
    # Unknown and unavailable modes.
    assert "unknown mode" in fake.mode("hover").reason
    assert "ALVIN" in fake.mode("alvin_autopilot").reason
    # A set point: relayed to /surface/orientation/set_setpoint, its answer back.
    req = SetSetpoint.Request()
    req.mode, req.values, req.requester = "orientation", [0.0, 0.0, 0.5], "test"
    answer = fake.call(fake.set_setpoint, req)
    assert answer.accepted, answer.reason
    req.values = [0.0, 0.0, 7.0]
    answer = fake.call(fake.set_setpoint, req)
    assert not answer.accepted
    assert answer.reason == "yaw beyond +-pi"
    assert fake.controller_answers == [[0.0, 0.0, 0.5], [0.0, 0.0, 7.0]]
    req.mode = "position"
    answer = fake.call(fake.set_setpoint, req)
    assert not answer.accepted
    assert "not in force" in answer.reason
    # The controller reports trouble: manual, the reason quoted, then the hold: level (the
    # stand-in IMU's identity attitude), the RCV-150's net buoyancy B - W = 66.72 N down.
    trouble = ControllerStatus()
    trouble.name, trouble.trouble, trouble.reason = "orientation", True, "saturated too long"
    fake._stamp(trouble)
    fake.pub_status.publish(trouble)
    assert fake.until(lambda: fake.latest().mode == "manual", 5.0)  # type: ignore[union-attr]
    s = fake.latest()
    assert s is not None
    assert s.last_fallback_reason == "trouble: orientation: saturated too long"
    assert s.owner == "fallback"
    n = len(fake.out)
    fake.until(lambda: len(fake.out) > n + 10, 5.0)
    b_minus_w = 4781.838 - 480.808 * 9.80665
    for m in fake.out[n:]:
        np.testing.assert_allclose(fake.wrench(m), [0, 0, b_minus_w, 0, 0, 0], atol=1e-6)


def test_only_allowed_requesters_are_served(graph: Graph) -> None:
    """allowed_requesters: a stranger's mode request and set point are refused by name and the
    mode stays; a listed requester is served (the wheels' DDS has no security plugins)."""
    fake = _start_supervisor(graph, "allowed_requesters:=[console,teleop]")
    fake.orientation_cmd = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    fake.until(lambda: False, 0.8)  # the supervisor discovers the controller's publisher
    refused = fake.mode("orientation", requester="intruder")
    assert not refused.accepted
    assert "requester 'intruder' is not allowed" in refused.reason
    assert refused.mode == "manual"
    req = SetSetpoint.Request()
    req.mode, req.values, req.requester = "orientation", [0.0, 0.0, 0.5], "intruder"
    answer = fake.call(fake.set_setpoint, req)
    assert not answer.accepted
    assert "not allowed" in answer.reason
    assert fake.controller_answers == []  # never forwarded
    answer = fake.mode("orientation", requester="console")
    assert answer.accepted, answer.reason


def test_sensor_invalid_and_silent_controller_fall_back(graph: Graph) -> None:
    """A controller going quiet, then the attitude (the IMU's quaternion) NaN for longer than
    sensor_timeout: manual each time, with the reason."""
    fake = _start_supervisor(graph, "sensor_timeout:=0.4", "source_timeout:=0.4")
    fake.orientation_cmd = [0.0] * 6
    fake.until(lambda: False, 0.8)  # the supervisor discovers the new publisher
    assert fake.mode("orientation").accepted
    # The controller stops: silent.
    fake.orientation_cmd = None
    assert fake.until(lambda: fake.latest().mode == "manual", 5.0)  # type: ignore[union-attr]
    assert fake.latest().last_fallback_reason.startswith("silent: orientation")  # type: ignore[union-attr]
    # Back in orientation; then the attitude goes NaN.
    fake.orientation_cmd = [0.0] * 6
    fake.until(lambda: False, 0.3)
    assert fake.mode("orientation").accepted
    fake.attitude_w = math.nan
    assert fake.until(lambda: fake.latest().mode == "manual", 5.0)  # type: ignore[union-attr]
    reason = fake.latest().last_fallback_reason  # type: ignore[union-attr]
    assert reason.startswith("sensor invalid: imu"), reason


def test_sticks_in_an_automatic_mode_are_an_intervention(graph: Graph) -> None:
    """teleop + supervisor: a stick past the threshold in orientation -> manual, reason
    operator, and the stick's demand is forwarded at once."""
    fake = _start_supervisor(graph)
    graph.start("uv_control_nodes", "teleop", "scenario:=yaw_step")
    fake.orientation_cmd = [0.0] * 6
    fake.until(lambda: False, 0.8)  # the supervisor discovers the new publisher
    assert fake.until(
        lambda: graph.observer().count_publishers("/surface/teleop/body_command") > 0, 15.0
    ), graph.log("teleop")
    assert fake.mode("orientation").accepted
    lb = 4
    neutral = ([0.0] * 8, [1 if i == lb else 0 for i in range(11)])
    fake.joy = neutral
    fake.until(lambda: False, 0.5)
    assert fake.latest().mode == "orientation"  # type: ignore[union-attr]
    fake.joy = ([0.0, 0.8] + [0.0] * 6, neutral[1])  # left stick 80 % up: surge
    assert fake.until(lambda: fake.latest().mode == "manual", 5.0), graph.log("teleop")  # type: ignore[union-attr]
    assert fake.latest().last_fallback_reason == "operator"  # type: ignore[union-attr]
    surge = lambda: [m for m in fake.out if m.source == "manual" and m.wrench.force.x > 0]  # noqa: E731
    assert fake.until(lambda: bool(surge()), 5.0)
    # RCV-150 reach 2787.8 N x gain_fraction 0.5 x (0.8 - 0.1) / 0.9 of the stick.
    assert surge()[-1].wrench.force.x == pytest.approx(2787.8 * 0.5 * 0.7 / 0.9, rel=1e-3)
    # Joy goes stale (no message for > 1 s of sim time): the demand goes to zero.
    fake.joy = None
    n = len(fake.out)
    fake.until(lambda: False, 1.6)
    assert fake.out[-1].wrench.force.x == 0.0
    assert len(fake.out) > n
    # The X button asks for orientation through the supervisor's service (requester teleop).
    x_button = 2
    fake.joy = ([0.0] * 8, [1 if i in (lb, x_button) else 0 for i in range(11)])
    assert fake.until(lambda: fake.latest().mode == "orientation", 5.0), graph.log("teleop")  # type: ignore[union-attr]
    assert fake.latest().owner == "teleop"  # type: ignore[union-attr]


def test_set_point_mode_moves_the_controllers_set_point(graph: Graph) -> None:
    """teleop with the set-point mode on, in orientation: the yaw stick moves the heading set
    point from the controller's own (its status) at 10 deg/s, on the set-point topic, and is
    no intervention."""
    fake = _start_supervisor(graph)
    setpoints: list[Vector3Stamped] = graph.collect(Vector3Stamped, "/surface/orientation/setpoint")
    graph.start("uv_control_nodes", "teleop", "scenario:=yaw_step", "setpoint_mode:=true")
    fake.orientation_cmd = [0.0] * 6
    assert fake.until(
        lambda: graph.observer().count_publishers("/surface/teleop/body_command") > 0, 15.0
    ), graph.log("teleop")
    fake.until(lambda: False, 0.8)  # the supervisor discovers the new publisher
    assert fake.mode("orientation").accepted
    own = ControllerStatus()
    own.name, own.active_axes, own.setpoint = "orientation", ["yaw"], [0.5]
    fake._stamp(own)
    fake.pub_status.publish(own)
    fake.until(lambda: False, 0.3)
    lb = 4
    fake.joy = ([0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0], [1 if i == lb else 0 for i in range(11)])
    assert fake.until(lambda: len(setpoints) > 20, 10.0), graph.log("teleop")
    first, last = setpoints[0], setpoints[-1]
    span = _t(last.header.stamp) - _t(first.header.stamp)
    assert first.vector.z == pytest.approx(0.5, abs=0.02)  # started from the controller's
    rate = (last.vector.z - first.vector.z) / span
    assert rate == pytest.approx(math.radians(10.0), rel=0.15), rate
    assert fake.latest().mode == "orientation"  # type: ignore[union-attr]


def test_clearance_below_the_margin_falls_back(graph: Graph) -> None:
    """bottom_follow on the RCV-150; its status says 0.6 m of clearance (margin 1 m): manual."""
    fake = _start_supervisor(graph)
    node = graph.observer()
    pub_cmd = node.create_publisher(BodyCommand, "/surface/bottom_follow/body_command", QOS)
    pub_status = node.create_publisher(BottomFollowStatus, "/surface/bottom_follow/status", QOS)

    def follower(clearance: float) -> Callable[[], bool]:
        def step() -> bool:
            cmd, status = BodyCommand(), BottomFollowStatus()
            fake._stamp(cmd)
            fake._stamp(status)
            status.clearance = clearance
            pub_cmd.publish(cmd)
            pub_status.publish(status)
            return False

        return step

    fake.until(follower(3.0), 0.8)  # the supervisor discovers the follower
    answer = fake.mode("bottom_follow")
    assert answer.accepted, answer.reason
    fake.until(follower(3.0), 0.5)
    assert fake.latest().mode == "bottom_follow"  # type: ignore[union-attr]
    low = follower(0.6)
    fake.until(lambda: low() or fake.latest().mode == "manual", 5.0)  # type: ignore[union-attr]
    s = fake.latest()
    assert s is not None
    assert s.mode == "manual"
    assert s.last_fallback_reason.startswith("clearance: 0.60 m below the margin 1 m"), s
