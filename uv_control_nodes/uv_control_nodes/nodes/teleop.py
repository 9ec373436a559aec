"""The ``teleop`` node: sensor_msgs/Joy on ``/joy`` to the operator's demands and requests.

A thin shell around :class:`~uv_control_nodes.core.teleop.Teleop`. In ``manual`` the sticks
become the body wrench on ``/surface/teleop/body_command`` (the supervisor forwards it); in an
automatic mode a stick past ``intervention_threshold`` asks the supervisor for manual as
requester ``operator`` (fallback reason ``operator``); in ``orientation`` or ``position`` with the
set-point mode on (its button toggles it) the sticks move the controller's set point on its
set-point topic instead, at a rate and within limits. Mode buttons call
``/surface/supervisor/set_mode`` (requester ``teleop``).

**Pacing.** On ``/joy`` and ``/clock`` messages, not on sim-time timers: the demand goes out on
each Joy message and every ``1 / command_rate`` of sim time on ``/clock`` (on every tick while
the simulator holds the world at t = 0, like ``command_player``: the first command may be lost
to discovery). A Joy older than ``joy_timeout`` s of sim time (arrival, by the clock) is no
demand.

Parameters:
    scenario: the scenario (its vehicle gives the default gains: ``gain_fraction`` of the
        allocator's reach per axis).
    mapping: a shipped mapping (``xbox``) or a mapping file; see docs/teleop.md.
    gains: 6 numbers, N and N m at full stick (default: ``gain_fraction`` x reach).
    gain_fraction: default 0.5.
    dead_zone, joy_timeout, intervention_threshold, attitude_rate_deg, speed,
    attitude_limit_deg: see :class:`~uv_control_nodes.core.teleop.TeleopConfig`.
    setpoint_mode: bool, start with the sticks on the set point (default false).
    command_rate: Hz of sim time (default the scenario's ``graph.command_rate``).

Topics:
    sub /joy (sensor_msgs/Joy), /clock, /surface/supervisor/status (latched),
        /surface/orientation/status, /surface/position/status (their set points: where the
        set-point mode starts), /surface/imu (the heading, for position set points)
    pub /surface/teleop/body_command (uv_msgs/BodyCommand),
        /surface/orientation/setpoint (geometry_msgs/Vector3Stamped),
        /surface/position/setpoint (geometry_msgs/PointStamped)
"""

from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped, Vector3Stamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, Joy

from uv_control_nodes.core.measurement import rotation_problem
from uv_control_nodes.core.modes import Mode, parse_mode
from uv_control_nodes.core.supervisor import INTERVENTION
from uv_control_nodes.core.teleop import Teleop, TeleopConfig, load_mapping
from uv_msgs.msg import BodyCommand, ControllerStatus, SupervisorStatus
from uv_msgs.srv import SetMode
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.kinematics import quaternion_to_euler
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import load_vehicle
from uv_sim_node.nodes.convert import body_command, next_seq, ns_to_stamp
from uv_sim_node.nodes.shell import (
    LATCHED,
    LATEST,
    RELIABLE,
    SENSOR,
    declare_float,
    declare_scenario,
    run_node,
)
from uv_sim_node.nodes.sync import Gate

_EULER_INDEX = {"roll": 0, "pitch": 1, "yaw": 2, "x": 0, "y": 1, "z": 2}


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class TeleopNode(Node):
    """Joy in; demands, set points and mode requests out."""

    def __init__(self) -> None:
        super().__init__("teleop")
        scenario = declare_scenario(self)
        mapping = load_mapping(str(self.declare_parameter("mapping", "xbox").value))
        reach = Allocator(load_vehicle(scenario.vehicle)).max_wrench
        fraction = declare_float(self, "gain_fraction", 0.5, minimum=0.0)
        if fraction > 1.0:
            raise ConfigError("gain_fraction", "must be <= 1 (beyond the thrusters' reach)",
                              fraction)  # fmt: skip
        default_gains = [float(fraction * r) for r in reach]
        gains = self.declare_parameter(
            "gains", default_gains, ParameterDescriptor(dynamic_typing=True)
        ).value
        try:
            gain_values = tuple(float(g) for g in gains)
        except (TypeError, ValueError):
            raise ConfigError("gains", "must be 6 numbers", gains) from None
        d = TeleopConfig(gains=(0.0,) * 6)
        config = TeleopConfig(
            gains=gain_values,
            dead_zone=declare_float(self, "dead_zone", d.dead_zone, minimum=0.0),
            joy_timeout=declare_float(self, "joy_timeout", d.joy_timeout, minimum=0.0, strict=True),
            intervention_threshold=declare_float(
                self, "intervention_threshold", d.intervention_threshold, minimum=0.0, strict=True
            ),
            attitude_rate=math.radians(
                declare_float(self, "attitude_rate_deg", math.degrees(d.attitude_rate),
                              minimum=0.0, strict=True)
            ),
            speed=declare_float(self, "speed", d.speed, minimum=0.0, strict=True),
            attitude_limit=math.radians(
                declare_float(self, "attitude_limit_deg", math.degrees(d.attitude_limit),
                              minimum=0.0, strict=True)
            ),
        )  # fmt: skip
        setpoint_mode = self.declare_parameter("setpoint_mode", False).value
        if not isinstance(setpoint_mode, bool):
            raise ConfigError("setpoint_mode", "must be true or false", setpoint_mode)
        rate = declare_float(
            self, "command_rate", scenario.graph.command_rate, minimum=0.0, strict=True
        )
        self.core = Teleop(mapping, config, setpoint_mode=setpoint_mode)
        self.period_ns = round(1e9 / rate)
        self.next_ns = 0
        self.now_ns = 0
        self.last_setpoint_ns: int | None = None
        self.seq = 0
        self.heading = 0.0
        self.controller_setpoints: dict[Mode, FloatArray] = {}
        self.pub_cmd = self.create_publisher(BodyCommand, "/surface/teleop/body_command", RELIABLE)
        self.pub_orientation = self.create_publisher(
            Vector3Stamped, "/surface/orientation/setpoint", RELIABLE
        )
        self.pub_position = self.create_publisher(
            PointStamped, "/surface/position/setpoint", RELIABLE
        )
        self.create_subscription(Joy, "/joy", self._on_joy, RELIABLE)
        self.create_subscription(Clock, "/clock", self._on_clock, LATEST)
        self.create_subscription(
            SupervisorStatus, "/surface/supervisor/status", self._on_supervisor, LATCHED
        )
        for mode in (Mode.ORIENTATION, Mode.POSITION):
            self.create_subscription(
                ControllerStatus, f"/surface/{mode.value}/status",
                lambda msg, m=mode: self._on_controller(m, msg), RELIABLE,
            )  # fmt: skip
        # The IMU's header is judged at this node's time (its /clock); /joy is not: joystick
        # drivers stamp with the wall clock and have no frame of ours.
        self.gate = Gate(self, lambda: self.now_ns or None)
        self.gate.subscription(Imu, "/surface/imu", self._on_imu, SENSOR)
        self.set_mode_client = self.create_client(SetMode, "/surface/supervisor/set_mode")
        self.get_logger().info(
            f"teleop with mapping {mapping.name}: gains {[round(g, 1) for g in gain_values]} "
            f"N/N m at full stick, dead zone {config.dead_zone:g}, deadman button "
            f"{mapping.deadman}, set-point toggle {mapping.setpoint_mode}, modes "
            f"{ {m.value: b for m, b in mapping.modes.items()} }"
        )

    # -- inputs ------------------------------------------------------------------------------

    def _on_clock(self, msg: Clock) -> None:
        now = _ns(msg.clock)
        self.now_ns = max(self.now_ns, now)
        if now < self.next_ns and now > 0:
            return
        self.next_ns = (now // self.period_ns + 1) * self.period_ns
        self._act()

    def _on_joy(self, msg: Joy) -> None:
        why = self.core.joy_problem(list(msg.axes))
        if why:
            # The last good sticks stand until joy_timeout zeroes them.
            self.get_logger().warning(f"refused /joy: {why}", throttle_duration_sec=5.0)
            return
        t = self.now_ns * 1e-9
        for mode in self.core.on_joy(t, list(msg.axes), list(msg.buttons)):
            self._request(mode.value, "teleop")
        self._act()

    def _on_supervisor(self, msg: SupervisorStatus) -> None:
        mode = parse_mode(msg.mode)
        if mode is not None:
            self.core.set_mode(mode)

    def _on_controller(self, mode: Mode, msg: ControllerStatus) -> None:
        sp = np.zeros(3)
        for name, value in zip(msg.active_axes, msg.setpoint, strict=False):
            if name in _EULER_INDEX:
                sp[_EULER_INDEX[name]] = float(value)
        if np.all(np.isfinite(sp)) and len(msg.setpoint) > 0:
            self.controller_setpoints[mode] = sp

    def _on_imu(self, msg: Imu) -> None:
        q = np.array([msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w])
        why = rotation_problem(q.tolist())
        if why:
            # The heading stays the last good one (a NaN one had stopped the node).
            self.get_logger().warning(f"ignored /surface/imu: {why}", throttle_duration_sec=5.0)
            return
        self.heading = float(quaternion_to_euler(q)[2])

    # -- acting ------------------------------------------------------------------------------

    def _act(self) -> None:
        t = self.now_ns * 1e-9
        if self.core.intervention(t):
            self.get_logger().warning(
                f"sticks moved in {self.core.mode.value} mode: asking for manual (operator)"
            )
            self._request(Mode.MANUAL.value, INTERVENTION)
        self._send(self.core.demand(t))
        self._drive_setpoints(t)

    def _drive_setpoints(self, t: float) -> None:
        if not self.core.setpoint_mode:
            self.last_setpoint_ns = None
            return
        dt = 0.0 if self.last_setpoint_ns is None else (self.now_ns - self.last_setpoint_ns) * 1e-9
        self.last_setpoint_ns = self.now_ns
        for mode in (Mode.ORIENTATION, Mode.POSITION):
            driver = self.core.driver(mode)
            if driver.base is None and mode in self.controller_setpoints:
                driver.base = self.controller_setpoints[mode].copy()
        for mode, sp in self.core.setpoints(t, dt, self.heading).items():
            if mode is Mode.ORIENTATION:
                v = Vector3Stamped()
                v.header.stamp = self._stamp()
                v.vector.x, v.vector.y, v.vector.z = (float(x) for x in sp)
                self.pub_orientation.publish(v)
            else:
                p = PointStamped()
                p.header.stamp = self._stamp()
                p.header.frame_id = "map_ned"
                p.point.x, p.point.y, p.point.z = (float(x) for x in sp)
                self.pub_position.publish(p)

    def _stamp(self) -> Time:
        # The time base of the demands (this node's /clock), not rclpy's time source, which
        # has its own /clock subscription and reads 0 until that one is matched.
        return ns_to_stamp(self.now_ns)

    def _send(self, demand: FloatArray) -> None:
        self.seq = next_seq(self.seq)
        self.pub_cmd.publish(body_command(self._stamp(), self.seq, demand, "teleop"))

    def _request(self, mode: str, requester: str) -> None:
        if not self.set_mode_client.service_is_ready():
            self.get_logger().warning(f"no supervisor to ask for {mode}")
            return
        req = SetMode.Request()
        req.mode, req.requester = mode, requester
        future = self.set_mode_client.call_async(req)
        future.add_done_callback(lambda f, m=mode: self._answered(m, f))

    def _answered(self, mode: str, future: Any) -> None:
        answer = future.result()
        if answer is None:
            return
        if answer.accepted:
            self.get_logger().info(f"mode {mode}: accepted: {answer.reason}")
        else:
            self.get_logger().warning(f"mode {mode}: refused: {answer.reason}")


def main(args: list[str] | None = None) -> int:
    """Run the teleop until stopped."""
    return run_node("teleop", TeleopNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
