"""The ``bottom_follower`` node: bottom following at constant pitch (report ch. 6).

Builds :class:`~uv_control_nodes.core.bottom_follow.BottomFollower` from the scenario's
``control`` section (mode ``bottom_follow``: the same ``parse_control`` and ``make_controller``
as the closed-loop batch run) and closes the loop through the link: attitude comes up as
``/surface/imu``, depth as ``/surface/depth``, the sonars A-D as ``/surface/sonar/<name>``
(sensor_msgs/Range), the ship's tracking fix as ``/surface/position_fix``; the body demand
(X and Z from the servos of the terrain type, N from the yaw hold) goes down as
``/surface/body_command``. Pacing, the start handshake, sonars and the generic status:
:mod:`uv_control_nodes.nodes.controller_shell`. The fix is handed to the core once, at the
first sample at or after its stamp, as ``position_controller`` does; the first sample waits
for the t = 0 fix and depth.

**Set points** ``[distance m, speed m/s]`` (or ``[distance, speed, depth m, yaw rad]`` through
the service): the scenario's ``control.setpoints`` rows when the sim time reaches them;
``/surface/bottom_follow/setpoint`` (geometry_msgs/Vector3Stamped: x = distance m, y = speed
m/s, z ignored) and the ``/surface/bottom_follow/set_setpoint`` service (uv_msgs/SetSetpoint,
mode ``bottom_follow`` or "") apply at once. A refused one leaves the last good one in force;
its reason is answered and published.

**Under the supervisor** (docs/supervision.md, the shell's ``Supervision``): no command while
the supervisor forwards another mode; on activation a fresh core, which holds the clearance it
first sees when the section has no ``distance`` (and hovers when it has no ``speed``); a set
point accepted while inactive is taken on activation.

Parameters:
    scenario: a shipped scenario name or file with a ``control`` section of mode
        ``bottom_follow``.
    sample_time: s, default the scenario's (>= 0.030).
    redesign: bool, default the scenario's: the servos' online redesign.

Topics:
    sub /surface/imu, /surface/depth, /surface/sonar/{A,B,C,D} (sensor_msgs/Range),
        /surface/position_fix (geometry_msgs/PointStamped),
        /surface/bottom_follow/setpoint (geometry_msgs/Vector3Stamped)
    pub /surface/body_command (uv_msgs/BodyCommand),
        /surface/bottom_follow/status (uv_msgs/BottomFollowStatus: terrain type, assignment,
        clearance, speed, sonar validity and ranges, trouble and reason; ~5 Hz of sim time and
        on every change of reason or trouble),
        /surface/bottom_follow/controller/status (the uv_msgs/ControllerStatus every controller
        shell publishes; one topic cannot carry two types, so it moves down one level, as
        alvin_autopilot's)
    srv /surface/bottom_follow/set_setpoint (uv_msgs/SetSetpoint)

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 6.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from typing import Any

import numpy as np
from geometry_msgs.msg import PointStamped, Vector3Stamped

from uv_control_nodes.core.bottom_follow import MODE, BottomFollower, make_controller
from uv_control_nodes.core.measurement import BodyController, implausible_fix, take_fix
from uv_control_nodes.nodes.controller_shell import ControllerShell
from uv_msgs.msg import BottomFollowStatus
from uv_msgs.srv import SetSetpoint
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.core.types import FloatArray
from uv_sim_node.nodes.convert import stamp_ns
from uv_sim_node.nodes.shell import RELIABLE, SENSOR, run_node

TOPIC = "/surface/bottom_follow"


class BottomFollowerNode(ControllerShell):
    """Thin shell around :class:`~uv_control_nodes.core.bottom_follow.BottomFollower`."""

    hears_sonars = True

    def __init__(self) -> None:
        self.fixes: list[tuple[int, FloatArray]] = []  # (stamp ns, NED m), not yet handed over
        self.published_trouble: bool | None = None
        super().__init__("bottom_follower", MODE, f"{TOPIC}/controller", Vector3Stamped)
        self.pub_bottom = self.sync.publisher(BottomFollowStatus, f"{TOPIC}/status", RELIABLE)
        # The documented service name (the shell's is under .../controller), answered by the
        # shell's supervision handler: while the mode is inactive an accepted set point waits
        # and is taken on activation.
        self.create_service(SetSetpoint, f"{TOPIC}/set_setpoint", self.supervision._on_set_setpoint)
        # The shell's setpoint topic is .../controller/setpoint: add the documented one.
        self.sync.gate.subscription(
            Vector3Stamped, f"{TOPIC}/setpoint", self._on_setpoint, RELIABLE
        )
        self.sync.subscribe(PointStamped, "/surface/position_fix", self._on_fix, SENSOR, hold=False)

    def configure(self, spec: Any, sample_time: float, redesign: bool) -> Any:
        return dataclasses.replace(spec, sample_time=sample_time, redesign=redesign)

    def build(self, scenario: Scenario, spec: Any, allocator: Allocator) -> BodyController:
        return make_controller(scenario, spec, allocator)

    def setpoint_values(self, msg: Vector3Stamped) -> list[float]:
        v = msg.vector  # x: distance m, y: speed m/s
        return [float(v.x), float(v.y)]

    def ready_for_first_sample(self) -> bool:
        return bool(self.fixes) and math.isfinite(self.depth)

    def extra_fix(self, grid_ns: int) -> FloatArray | None:
        """The newest fix stamped at or before ``grid_ns`` not yet handed over, else None."""
        fix, self.fixes = take_fix(self.fixes, grid_ns)
        return fix

    def describe_tail(self) -> str:
        core: BottomFollower = self.core
        cfg = core.config
        held = "the clearance at the start" if math.isnan(cfg.distance) else f"{cfg.distance:g} m"
        return f", distance {held}, speed {cfg.speed:g} m/s, sonars A-D"

    def publish_extra_status(self, stamp: Any) -> None:
        r = self.core.report()
        msg = BottomFollowStatus()
        msg.header.stamp = stamp
        msg.header.frame_id = "base_link_frd"
        msg.terrain_type = int(r.terrain_type)
        msg.assignment = r.assignment
        msg.clearance = float(r.clearance)
        msg.distance_setpoint = float(r.distance_setpoint)
        msg.speed = float(r.speed)
        msg.speed_setpoint = float(r.speed_setpoint)
        msg.sonar_names = list(r.sonar_names)
        msg.sonar_valid = [bool(v) for v in r.sonar_valid]
        msg.sonar_ranges = [float(v) for v in r.sonar_ranges]
        msg.trouble = bool(r.trouble)
        msg.reason = r.reason
        self.published_trouble = bool(r.trouble)
        self.pub_bottom.publish(msg)

    def _publish_status_if_changed(self, stamp: Any) -> None:
        # Trouble goes out at once (the supervisor falls back on it), not at the next 5 Hz tick.
        if self.core.report().trouble != self.published_trouble:
            self._publish_status(stamp)
        else:
            super()._publish_status_if_changed(stamp)

    def _on_fix(self, msg: PointStamped) -> None:
        p = msg.point
        why = implausible_fix(float(p.x), float(p.y), float(p.z))
        if why:
            self.get_logger().warning(
                f"refused /surface/position_fix: {why}", throttle_duration_sec=5.0
            )
            return
        self.fixes.append((stamp_ns(msg.header.stamp), np.array([p.x, p.y, p.z], dtype=float)))


def main(args: list[str] | None = None) -> int:
    """Run the bottom follower until stopped."""
    return run_node("bottom_follower", BottomFollowerNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
