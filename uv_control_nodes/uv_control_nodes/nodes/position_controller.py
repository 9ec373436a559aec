"""The ``position_controller`` node: the surface computer's position controller (ch. 5).

Builds :class:`~uv_control_nodes.core.position.PositionController` from the scenario's
``control`` section (the same :func:`control_from_mapping` and factory as the closed-loop batch
run) and closes the loop through the link: attitude comes up as ``/surface/imu``, depth as
``/surface/depth``, the ship's tracking fix as ``/surface/position_fix`` (NED, noisy, ~1 Hz);
body force demands go down as ``/surface/body_command``.

**Pacing** as ``orientation_controller``: the first IMU message stamped at or after each ``k *
sample_time`` (sim time) triggers sample ``k``, whose attitude is interpolated to exactly ``k *
sample_time``; while the simulator holds the world at t = 0, every IMU message stamped 0 is
answered with the first demand again (the start handshake).

**The fix.** Each fix is handed to the core once (``Measurement.position_fix``), at the first
sample at or after its stamp, as the batch run does (the newest fix stamped at or before the
sample; None when no new one came). Depth is the newest ``/surface/depth``.

**Set points.** The scenario's ``control.setpoints`` rows are applied when the sim time reaches
them; ``/surface/position/setpoint`` (geometry_msgs/PointStamped, m NED: z depth, >= 0) applies
at once, until the next row. A refused set point (NaN, beyond the limits) leaves the last good
one in force and its reason goes out on the status topic.

Parameters:
    scenario: a shipped scenario name or file with a ``control`` section of mode ``position``.
    sample_time: s, default the scenario's (>= 0.030, the report's rule).
    redesign: bool, default the scenario's: online redesign on (false: the fixed design).

Topics:
    sub /surface/imu (sensor_msgs/Imu), /surface/depth (uv_msgs/Depth),
        /surface/position_fix (geometry_msgs/PointStamped),
        /surface/position/setpoint (geometry_msgs/PointStamped)
    pub /surface/body_command (uv_msgs/BodyCommand),
        /surface/position/status (uv_msgs/ControllerStatus, ~5 Hz of sim time and on every
        change of reason)

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 5.1 (not with orientation control), 5.4
    (the fix from the ship, the surface computer), 5.6.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from typing import Any

import numpy as np
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from sensor_msgs.msg import Imu

from uv_control_nodes.core.axis_model import DesignError, FloatArray
from uv_control_nodes.core.closed_loop import control_from_mapping, position_controller
from uv_control_nodes.core.measurement import Measurement
from uv_control_nodes.core.position import exclusive_with_orientation
from uv_msgs.msg import BodyCommand, ControllerStatus, Depth
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.errors import MISSING, ConfigError, ModelError
from uv_sim_node.core.kinematics import quaternion_to_euler
from uv_sim_node.core.vehicle import load_vehicle
from uv_sim_node.nodes.common import (
    RELIABLE,
    SENSOR,
    declare_float,
    declare_scenario,
    run_node,
)

STATUS_PERIOD_NS = 200_000_000  # 5 Hz of sim time

ImuSample = tuple[int, FloatArray, FloatArray]
"""(stamp ns of sim time, quaternion [x, y, z, w], body rates [p, q, r] rad/s)."""


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _interpolate(
    before: ImuSample | None, after: ImuSample, t_ns: int
) -> tuple[FloatArray, FloatArray]:
    """Attitude (normalised linear quaternion interpolation) and rates at ``t_ns``.

    ``t_ns`` lies in ``(before, after]``; without a usable ``before`` the ``after`` sample is
    returned. Over one IMU period (20 ms) the nlerp's angle error is far below the sensor's.
    """
    t_after, q_after, w_after = after
    if before is None or not before[0] < t_ns < t_after:
        return q_after, w_after
    t_before, q_before, w_before = before
    s = (t_ns - t_before) / (t_after - t_before)
    if float(np.dot(q_before, q_after)) < 0.0:
        q_before = -q_before  # the same attitude: take the short way
    q: FloatArray = (1.0 - s) * q_before + s * q_after
    rates: FloatArray = (1.0 - s) * w_before + s * w_after
    return q, rates


class PositionControllerNode(Node):
    """Thin shell around :class:`PositionController`."""

    def __init__(self) -> None:
        super().__init__("position_controller")
        scenario = declare_scenario(self)
        source = scenario.source
        if not scenario.control:
            raise ConfigError(
                "control", "is required (this node runs the scenario's control section)",
                MISSING, source=source,
            )  # fmt: skip
        spec = control_from_mapping(scenario.control, source)
        if spec.mode != "position":
            raise ConfigError(
                "control.mode", "must be position for this node", spec.mode, source=source
            )
        sample_time = declare_float(self, "sample_time", spec.sample_time, minimum=0.0, strict=True)
        redesign = self.declare_parameter("redesign", spec.redesign).value
        if not isinstance(redesign, bool):
            raise ConfigError("redesign", "must be true or false", redesign)
        position = spec.position
        if position is not None:
            position = dataclasses.replace(position, sample_time=sample_time, redesign=redesign)
        vehicle = load_vehicle(scenario.vehicle)
        allocator = Allocator(vehicle)
        try:
            spec = dataclasses.replace(
                spec, sample_time=sample_time, redesign=redesign, position=position
            )
            self.core = position_controller(scenario, spec, allocator)
        except DesignError as exc:
            raise ConfigError("control", str(exc), MISSING, source=source) from None
        self.open_loop = scenario.body_wrench
        self.schedule_t = [float(t) for t in spec.setpoint_times]
        self.schedule = [list(map(float, row)) for row in spec.setpoints]
        self.row = -1
        self.period_ns = round(sample_time * 1e9)
        self.next_ns = 0
        self.next_status_ns = 0
        self.seq = 0
        self.depth = math.nan
        self.last_demand: FloatArray | None = None
        self.prev_imu: ImuSample | None = None
        self.fixes: list[tuple[int, FloatArray]] = []  # (stamp ns, NED m), not yet handed over
        self.published_reason: str | None = None
        self.pub_cmd = self.create_publisher(BodyCommand, "/surface/body_command", RELIABLE)
        self.pub_status = self.create_publisher(
            ControllerStatus, "/surface/position/status", RELIABLE
        )
        self.create_subscription(Imu, "/surface/imu", self._on_imu, SENSOR)
        self.create_subscription(Depth, "/surface/depth", self._on_depth, SENSOR)
        self.create_subscription(PointStamped, "/surface/position_fix", self._on_fix, SENSOR)
        self.create_subscription(
            PointStamped, "/surface/position/setpoint", self._on_setpoint, RELIABLE
        )
        imu_period = 1.0 / scenario.graph.imu_rate
        ratio = sample_time / imu_period
        jitter = "" if abs(ratio - round(ratio)) < 1e-6 else f", up to {imu_period:g} s late"
        exclusive = (
            ", not together with orientation control (ch. 5.1)"
            if exclusive_with_orientation(vehicle)
            else ""
        )
        self.get_logger().info(
            f"position control of {allocator.params.name}: axes {list(self.core.active_axes)}, "
            f"sample {sample_time:g} s on the IMU's stamps{jitter}, fix every "
            f"{self.core.config.fix_period:g} s, redesign {'on' if redesign else 'off'}, "
            f"{len(self.schedule)} scheduled set point(s){exclusive}"
        )

    # -- callbacks: translate, call the core, publish ---------------------------------------

    def _on_depth(self, msg: Depth) -> None:
        self.depth = float(msg.depth)

    def _on_fix(self, msg: PointStamped) -> None:
        p = msg.point
        self.fixes.append((_ns(msg.header.stamp), np.array([p.x, p.y, p.z], dtype=float)))

    def _on_setpoint(self, msg: PointStamped) -> None:
        p = msg.point
        reason = self.core.set_setpoint([p.x, p.y, p.z])
        if reason:
            self.get_logger().warning(f"set point refused: {reason}; keeping the last good one")
        self._publish_status_if_changed(self.get_clock().now().to_msg())

    def _on_imu(self, msg: Imu) -> None:
        now_ns = _ns(msg.header.stamp)
        q, w = msg.orientation, msg.angular_velocity
        sample = (now_ns, np.array([q.x, q.y, q.z, q.w]), np.array([w.x, w.y, w.z]))
        prev, self.prev_imu = self.prev_imu, sample
        if now_ns < self.next_ns:
            # The world held at t = 0: answer every sensor message until the clock runs.
            if now_ns == 0 and self.last_demand is not None:
                self._send(self.last_demand, msg)
            return
        if (
            now_ns == 0
            and self.last_demand is None
            and not (self.fixes and math.isfinite(self.depth))
        ):
            # The first sample waits for the t = 0 fix and depth the held world repeats: the
            # batch run starts the x and y estimates from the fix at t = 0, not 1 s later.
            return
        # Sample k at k * sample_time exactly, whatever the IMU's period.
        grid_ns = now_ns // self.period_ns * self.period_ns
        self.next_ns = grid_ns + self.period_ns
        quaternion, rates = _interpolate(prev, sample, grid_ns)
        t = grid_ns * 1e-9
        self._apply_schedule(t)
        try:
            euler = quaternion_to_euler(quaternion)
            fix = self._take_fix(grid_ns)
            demand = self.core.update(Measurement(t, euler, rates, self.depth, fix))
        except (DesignError, ModelError) as exc:
            # No command: the interpreter's watchdog stops the thrusters if this persists.
            self.get_logger().warning(f"no update at t={t:.3f} s: {exc}", throttle_duration_sec=2.0)
            self._publish_status(msg.header.stamp, reason=f"no update: {exc}")
            return
        self.last_demand = demand + self.open_loop.at(t)
        self._send(self.last_demand, msg)
        if now_ns >= self.next_status_ns:
            self._publish_status(msg.header.stamp)
        else:
            self._publish_status_if_changed(msg.header.stamp)

    def _take_fix(self, grid_ns: int) -> FloatArray | None:
        """The newest fix stamped at or before ``grid_ns`` not yet handed over, else None."""
        due = [f for f in self.fixes if f[0] <= grid_ns]
        if not due:
            return None
        self.fixes = [f for f in self.fixes if f[0] > grid_ns]
        return max(due, key=lambda f: f[0])[1]

    def _apply_schedule(self, t: float) -> None:
        while self.row + 1 < len(self.schedule_t) and self.schedule_t[self.row + 1] <= t + 1e-9:
            self.row += 1
            reason = self.core.set_setpoint(self.schedule[self.row])
            if reason:
                self.get_logger().warning(f"scheduled set point refused: {reason}")

    # -- publishing --------------------------------------------------------------------------

    def _send(self, demand: FloatArray, imu: Imu) -> None:
        self.seq = (self.seq + 1) & 0xFFFFFFFF
        cmd = BodyCommand()
        cmd.header.stamp = imu.header.stamp
        cmd.header.frame_id = "base_link_frd"
        cmd.seq = self.seq
        cmd.source = "position_controller"
        f, m = cmd.wrench.force, cmd.wrench.torque
        f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in demand)
        self.pub_cmd.publish(cmd)

    def _publish_status_if_changed(self, stamp: Any) -> None:
        if self.core.status().reason != self.published_reason:
            self._publish_status(stamp)

    def _publish_status(self, stamp: Any, reason: str | None = None) -> None:
        s = self.core.status()
        self.next_status_ns = _ns(stamp) + STATUS_PERIOD_NS
        msg = ControllerStatus()
        msg.header.stamp = stamp
        msg.name = s.name
        msg.active_axes = list(s.active_axes)
        msg.setpoint = [float(v) for v in s.setpoint]
        msg.sample_time = float(self.core.sample_time)
        msg.poles = [float(v) for a in s.active_axes for pole in s.poles.get(a, []) for v in pole]
        msg.gains = [float(v) for a in s.active_axes for v in s.gains.get(a, [])]
        msg.model = [
            float(s.model[a][k]) for a in s.active_axes if a in s.model
            for k in ("K1", "T", "K2", "J", "C")
        ]  # fmt: skip
        msg.redesigns = int(s.redesigns)
        msg.overruns = int(s.overruns)
        msg.saturated = bool(s.saturated)
        msg.reason = s.reason if reason is None else reason
        self.published_reason = s.reason if reason is None else None
        self.pub_status.publish(msg)


def main(args: list[str] | None = None) -> int:
    """Run the controller until stopped."""
    return run_node("position_controller", PositionControllerNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
