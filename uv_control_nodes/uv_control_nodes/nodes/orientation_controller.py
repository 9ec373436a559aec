"""The ``orientation_controller`` node: the surface computer's attitude controller (ch. 4).

Builds :class:`~uv_control_nodes.core.orientation.OrientationController` from the scenario's
``control`` section (the same :func:`control_from_mapping` and factory as the closed-loop batch
run) and closes the loop through the link: attitude and body rates come up as ``/surface/imu``,
body moment demands go down as ``/surface/body_command``.

**Pacing** and the start handshake: see :mod:`uv_control_nodes.nodes.controller_shell`.

**Set points.** The scenario's ``control.setpoints`` rows are applied when the sim time reaches
them; ``/surface/orientation/setpoint`` (geometry_msgs/Vector3Stamped, rad: x = phi, y = theta,
z = psi) applies at once, until the next row. A refused set point (NaN, beyond the limits)
leaves the last good one in force and its reason goes out on the status topic.

Parameters:
    scenario: a shipped scenario name or file with a ``control`` section of mode
        ``orientation``.
    sample_time: s, default the scenario's (>= 0.030, the report's rule).
    redesign: bool, default the scenario's: online redesign on (false: the fixed design).

Topics:
    sub /surface/imu (sensor_msgs/Imu), /surface/depth (uv_msgs/Depth),
        /surface/orientation/setpoint (geometry_msgs/Vector3Stamped)
    pub /surface/body_command (uv_msgs/BodyCommand),
        /surface/orientation/status (uv_msgs/ControllerStatus, ~5 Hz of sim time and on every
        change of reason)

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 4.6-4.7, ch. 5.4 (the surface computer).
"""

from __future__ import annotations

import sys

from geometry_msgs.msg import Vector3Stamped

from uv_control_nodes.core.closed_loop import ControlSpec, orientation_controller
from uv_control_nodes.core.measurement import BodyController
from uv_control_nodes.nodes.controller_shell import ControllerShell
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.nodes.shell import run_node


class OrientationControllerNode(ControllerShell):
    """Thin shell around :class:`~uv_control_nodes.core.orientation.OrientationController`."""

    def __init__(self) -> None:
        super().__init__(
            "orientation_controller", "orientation", "/surface/orientation", Vector3Stamped
        )

    def build(self, scenario: Scenario, spec: ControlSpec, allocator: Allocator) -> BodyController:
        return orientation_controller(scenario, spec, allocator)

    def setpoint_values(self, msg: Vector3Stamped) -> list[float]:
        v = msg.vector  # rad: x = phi, y = theta, z = psi
        return [v.x, v.y, v.z]


def main(args: list[str] | None = None) -> int:
    """Run the controller until stopped."""
    return run_node("orientation_controller", OrientationControllerNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
