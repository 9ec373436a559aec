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

import numpy as np
from geometry_msgs.msg import PointStamped

from uv_control_nodes.core.closed_loop import ControlSpec, position_controller
from uv_control_nodes.core.measurement import BodyController, implausible_fix, take_fix
from uv_control_nodes.nodes.controller_shell import ControllerShell
from uv_sim_node.core.allocation import Allocator, exclusive_with_orientation
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.core.types import FloatArray
from uv_sim_node.nodes.convert import stamp_ns
from uv_sim_node.nodes.shell import SENSOR, run_node


class PositionControllerNode(ControllerShell):
    """Thin shell around :class:`~uv_control_nodes.core.position.PositionController`."""

    def __init__(self) -> None:
        self.fixes: list[tuple[int, FloatArray]] = []  # (stamp ns, NED m), not yet handed over
        super().__init__("position_controller", "position", "/surface/position", PointStamped)
        self.sync.subscribe(PointStamped, "/surface/position_fix", self._on_fix, SENSOR, hold=False)

    def configure(self, spec: ControlSpec, sample_time: float, redesign: bool) -> ControlSpec:
        position = spec.position
        if position is not None:
            position = dataclasses.replace(position, sample_time=sample_time, redesign=redesign)
        return dataclasses.replace(
            spec, sample_time=sample_time, redesign=redesign, position=position
        )

    def build(self, scenario: Scenario, spec: ControlSpec, allocator: Allocator) -> BodyController:
        return position_controller(scenario, spec, allocator)

    def setpoint_values(self, msg: PointStamped) -> list[float]:
        p = msg.point  # m, NED
        return [p.x, p.y, p.z]

    def ready_for_first_sample(self) -> bool:
        # The first sample waits for the t = 0 fix and depth the held world repeats: the batch
        # run starts the x and y estimates from the fix at t = 0, not 1 s later.
        return bool(self.fixes) and math.isfinite(self.depth)

    def extra_fix(self, grid_ns: int) -> FloatArray | None:
        """The newest fix stamped at or before ``grid_ns`` not yet handed over, else None."""
        fix, self.fixes = take_fix(self.fixes, grid_ns)
        return fix

    def describe(self) -> str:
        return f", fix every {self.core.config.fix_period:g} s"

    def describe_tail(self) -> str:
        if exclusive_with_orientation(self.vehicle):
            return ", not together with orientation control (ch. 5.1)"
        return ""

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
    """Run the controller until stopped."""
    return run_node("position_controller", PositionControllerNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
