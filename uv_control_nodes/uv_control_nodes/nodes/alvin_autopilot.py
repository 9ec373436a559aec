"""The ``alvin_autopilot`` node: ALVIN's bottom-following autopilot (report ch. 7).

Builds :class:`~uv_control_nodes.core.alvin_autopilot.AlvinAutopilot` from the scenario's
``control`` section (mode ``alvin_autopilot``: the same ``parse_control`` and
``make_controller`` as the closed-loop batch run) and closes the loop through the link:
attitude comes up as ``/surface/imu``, depth as ``/surface/depth``, the two steerable sonars'
pings as ``/surface/sonar_ping/sweep`` and ``/surface/sonar_ping/track``; the body demand
(stern prop surge, the vertical props' bang-bang heave, the yaw hold) goes down as
``/surface/body_command`` and the two beam angles (MOTOR7's sweep, TANG's aim) as
``/surface/sonar_angle/<name>``. Pacing, the start handshake, sonars and the generic status:
:mod:`uv_control_nodes.nodes.controller_shell`.

**Set points** ``[wanted range m, speed m/s]``: the scenario's ``control.setpoints`` rows when
the sim time reaches them; ``/surface/alvin_autopilot/setpoint`` (std_msgs/Float64MultiArray,
data = [range, speed]) and the ``/surface/alvin_autopilot/set_setpoint`` service
(uv_msgs/SetSetpoint, mode ``alvin_autopilot`` or "") apply at once. A refused one leaves the
last good one in force; its reason is answered and published. Under the supervisor
(:mod:`uv_control_nodes.nodes.supervised`) a fresh core starts on activation; without a set
point it holds the clearance of its first fit and a zero speed (there is no velocity sensor to
hold the speed it finds: it hovers over the bottom until given one).

Parameters:
    scenario: a shipped scenario name or file with a ``control`` section of mode
        ``alvin_autopilot``.
    sample_time: s, default the scenario's (>= 0.030).

Topics:
    sub /surface/imu, /surface/depth, /surface/sonar_ping/{sweep,track} (uv_msgs/SonarPing),
        /surface/alvin_autopilot/setpoint (std_msgs/Float64MultiArray)
    pub /surface/body_command (uv_msgs/BodyCommand), /surface/sonar_angle/{sweep,track}
        (std_msgs/Float64, rad), /surface/alvin_autopilot/status (uv_msgs/AutopilotStatus:
        slope, offset, track angle and range, dead zone, hysteresis, vertical command,
        switchings, trouble and reason), /surface/alvin_autopilot/controller/status (the
        uv_msgs/ControllerStatus every controller shell publishes; one topic cannot carry two
        types, so it moves down one level here)
    srv /surface/alvin_autopilot/set_setpoint (uv_msgs/SetSetpoint)

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 7 (Fig. 7.1: STERN, TANG, ALVIN).
"""

from __future__ import annotations

import math
import sys
from typing import Any

from std_msgs.msg import Float64MultiArray

from uv_control_nodes.core.alvin_autopilot import MODE, AlvinAutopilot, make_controller
from uv_control_nodes.core.measurement import BodyController
from uv_control_nodes.nodes.controller_shell import ControllerShell
from uv_msgs.msg import AutopilotStatus
from uv_msgs.srv import SetSetpoint
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.nodes.shell import RELIABLE, run_node

TOPIC = "/surface/alvin_autopilot"


class AlvinAutopilotNode(ControllerShell):
    """Thin shell around :class:`~uv_control_nodes.core.alvin_autopilot.AlvinAutopilot`."""

    hears_sonars = True

    def __init__(self) -> None:
        # The shell's generic ControllerStatus goes to .../controller/status; the mode's own
        # AutopilotStatus takes .../status (docs/supervision.md's status topic).
        super().__init__("alvin_autopilot", MODE, f"{TOPIC}/controller", Float64MultiArray)
        self.pub_autopilot = self.sync.publisher(AutopilotStatus, f"{TOPIC}/status", RELIABLE)
        # The documented service, answered as the shell's own (.../controller/set_setpoint):
        # the core checks the values, a set point taken while inactive waits for activation.
        self.create_service(SetSetpoint, f"{TOPIC}/set_setpoint", self.supervision._on_set_setpoint)
        # The setpoint topic the shell made is .../controller/setpoint: add the documented one.
        self.create_subscription(
            Float64MultiArray, f"{TOPIC}/setpoint", self._on_setpoint, RELIABLE
        )

    def build(self, scenario: Scenario, spec: Any, allocator: Allocator) -> BodyController:
        return make_controller(scenario, spec, allocator)

    def setpoint_values(self, msg: Float64MultiArray) -> list[float]:
        return [float(v) for v in msg.data]

    def ready_for_first_sample(self) -> bool:
        return math.isfinite(self.depth)

    def describe_tail(self) -> str:
        core: AlvinAutopilot = self.core
        sw = core.config.sweep
        return (
            f", sweep {sw.period:g} s ({math.degrees(sw.amplitude):g} deg, offset "
            f"{math.degrees(sw.offset):g} deg), grazing {math.degrees(core.config.grazing):g} deg"
        )

    def publish_extra_status(self, stamp: Any) -> None:
        s = self.core.autopilot_state()
        msg = AutopilotStatus()
        msg.header.stamp = stamp
        msg.header.frame_id = "base_link_frd"
        msg.slope = float(s.slope)
        msg.offset = float(s.offset)
        msg.fit_points = int(s.fit_points)
        msg.track_angle = float(s.track_angle)
        msg.track_range = float(s.track_range)
        msg.track_valid = bool(s.track_valid)
        msg.wanted_range = float(s.wanted_range)
        msg.dead_zone = float(s.dead_zone)
        msg.hysteresis = float(s.hysteresis)
        msg.vertical_command = int(s.vertical_command)
        msg.switchings = int(s.switchings)
        msg.switchings_per_minute = float(s.switchings_per_minute)
        msg.trouble = bool(s.trouble)
        msg.reason = s.reason
        self.pub_autopilot.publish(msg)


def main(args: list[str] | None = None) -> int:
    """Run the autopilot until stopped."""
    return run_node("alvin_autopilot", AlvinAutopilotNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
