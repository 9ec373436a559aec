"""What a controller node does under the supervisor: activation, a set-point service, defaults.

Used by :class:`~uv_control_nodes.nodes.controller_shell.ControllerShell` (every controller
node), kept here so the shell stays about sampling and publishing.

* **Activation.** The controller follows ``/surface/supervisor/status`` (latched): it is active
  while its mode's name is among the status ``sources`` (``orientation`` in mode orientation,
  and ``orientation:yaw`` under position). Inactive, it sends no command. On becoming active it
  starts a fresh core (new observers, integrators and estimates), which holds the state it
  first measures until it is given a set point, so a mode change never jumps; scheduled set
  points already past are skipped. Without any supervisor status it is active from the start
  (a graph without a supervisor runs as before).
* **Set-point service** ``/surface/<mode>/set_setpoint`` (uv_msgs/srv/SetSetpoint): the core
  checks the values; the answer says why one is refused. While inactive an accepted set point
  waits and is taken on activation instead of the hold.
* **Defaults** (:func:`~uv_control_nodes.core.supervisor.control_section`): with
  ``default_control`` true, a scenario without a control section of the node's mode runs the
  mode's defaults (``{"mode": mode}``), with no schedule, so a supervisor may switch to it;
  otherwise such a scenario is refused, as before.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable
from typing import Any

from rclpy.node import Node

from uv_control_nodes.core.modes import parse_mode
from uv_msgs.msg import SupervisorStatus
from uv_msgs.srv import SetSetpoint
from uv_sim_node.nodes.shell import LATCHED


class Supervision:
    """A controller node's side of the supervisor contract (see the module docstring).

    Args:
        node: the controller node; its ``core``, ``row``, ``schedule_t``, ``last_demand`` and
            ``prev_imu`` are what activation resets.
        mode: the node's mode.
        topic: its topic prefix (``/surface/orientation``).
        rebuild: makes a fresh core.
    """

    def __init__(self, node: Node, mode: str, topic: str, rebuild: Callable[[], Any]) -> None:
        self.node: Any = node
        self.mode = mode
        self.rebuild = rebuild
        self.active = True
        self.supervised = False
        self.pending: list[float] | None = None
        # In sync it comes back from downstream of the controller (its commands went through
        # the supervisor): a cycle, taken a round late (docs/sync.md).
        sync = getattr(node, "sync", None)
        if sync is not None:
            sync.subscribe(
                SupervisorStatus, "/surface/supervisor/status", self._on_status, LATCHED,
                lag=1, keep_qos=True,
            )  # fmt: skip
        else:
            node.create_subscription(
                SupervisorStatus, "/surface/supervisor/status", self._on_status, LATCHED
            )
        node.create_service(SetSetpoint, f"{topic}/set_setpoint", self._on_set_setpoint)

    def _on_status(self, msg: SupervisorStatus) -> None:
        active = any(s.split(":", 1)[0] == self.mode for s in msg.sources)
        self.supervised = True
        if active == self.active:
            return
        self.active = active
        if active:
            self._activate()
        else:
            self.node.get_logger().info(
                f"inactive: the supervisor is in {msg.mode} (forwarding {list(msg.sources)})"
            )

    def _activate(self) -> None:
        node = self.node
        node.core = self.rebuild()
        node.last_demand = None
        for pings in getattr(node, "pings", {}).values():
            pings.clear()  # echoes heard while inactive are not the fresh core's
        t = node.prev_imu[0] * 1e-9 if node.prev_imu is not None else 0.0
        # Scheduled set points already past are not replayed: the mode starts by holding.
        node.row = bisect.bisect_right(node.schedule_t, t + 1e-9) - 1
        what = "holding what it measures first"
        if self.pending is not None:
            reason = node.core.set_setpoint(self.pending)
            what = f"set point {self.pending}" if not reason else f"{what} ({reason})"
            self.pending = None
        node.get_logger().info(f"active at t={t:.3f} s: a fresh {self.mode} controller, {what}")

    def _on_set_setpoint(self, request: Any, response: Any) -> Any:
        asked = parse_mode(request.mode) if request.mode else None
        if request.mode and (asked is None or asked.value != self.mode):
            response.accepted = False
            response.reason = f"this is the {self.mode} controller (asked for {request.mode!r})"
            return response
        values = [float(v) for v in request.values]
        reason = self.node.core.set_setpoint(values)
        if not reason and not self.active:
            self.pending = values
        response.accepted = not reason
        response.reason = reason
        if reason:
            self.node.get_logger().warning(f"set point {values} refused: {reason}")
        else:
            self.node.get_logger().info(f"set point {values} by {request.requester or '?'}")
        return response
