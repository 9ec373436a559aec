"""The ``thruster_interpreter`` node: the vehicle's own computer (the report's remote micro).

Takes body-axis demands that came down the link, allocates them to the vehicle's thrusters,
saturates keeping the demanded direction, rejects bad commands, and stops the thrusters when the
command stream is lost for longer than ``watchdog_timeout`` (s of sim time).

Time is the newest ``/clock`` message this node's own subscription has had (not the node's
sim-time clock: rclpy's time source has its own ``/clock`` subscription, which may be matched
later; a command judged at its time 0 made the watchdog fire on the first tick after it in a
fresh-clone CI run). A command that comes before the first clock is judged at the first tick.

In ``sync`` pacing (docs/sync.md) the time is the round's instead: the commands of a round are
judged at its time, then the watchdog ticks, and the interpreter asks the world to stop at the
watchdog's deadline, so that it fires at the same sim time however slow the machine.

Every command's header is judged first (``uv_sim_node.core.contracts``): a frame other than
``base_link_frd``, a stamp more than 1 s ahead or older than ``command_max_age`` (default the
``watchdog_timeout``: a command that old is as good as none; 5 s over an acoustic link, whose
realtime commands are stamped with the IMU sample they answer, two propagation delays back) is
refused as stale, counted in ``InterpreterStatus.rejected`` and logged with the reason.

Topics:
    sub /clock, /vehicle/body_command (uv_msgs/BodyCommand), /sync/done (sync)
    pub /vehicle/thruster_command (uv_msgs/ThrusterCommand),
        /vehicle/interpreter/status (uv_msgs/InterpreterStatus, on every change and at 5 Hz),
        /sync/done (sync)
"""

from __future__ import annotations

import sys

import numpy as np
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from uv_control_nodes.core.interpreter import InterpreterConfig, ThrusterInterpreter
from uv_msgs.msg import BodyCommand, InterpreterStatus, ThrusterCommand
from uv_sim_node.core.allocation import Allocation, Allocator
from uv_sim_node.core.contracts import BODY_FRAME, Contract, Refusal
from uv_sim_node.core.sync import NEVER
from uv_sim_node.core.vehicle import load_vehicle
from uv_sim_node.nodes.convert import ns_to_stamp, stamp_ns, stamp_s, wrench_of
from uv_sim_node.nodes.shell import (
    LATEST,
    RELIABLE,
    declare_float,
    declare_scenario,
    run_node,
)
from uv_sim_node.nodes.sync import Participant, declare_pacing, declare_timeout

STATUS_PERIOD = 0.2  # s of sim time: 5 Hz
# s of sim time: the oldest body command taken over an acoustic link (the supervisor's default
# link_timeout there); on a tether the watchdog_timeout.
ACOUSTIC_COMMAND_MAX_AGE = 5.0


class ThrusterInterpreterNode(Node):
    """Thin shell around :class:`ThrusterInterpreter`."""

    def __init__(self) -> None:
        super().__init__("thruster_interpreter")
        scenario = declare_scenario(self)
        vehicle_name = str(self.declare_parameter("vehicle", scenario.vehicle).value)
        timeout = declare_float(
            self, "watchdog_timeout", scenario.graph.watchdog_timeout, minimum=0.0, strict=True
        )
        vehicle = load_vehicle(vehicle_name)
        self.names = [t.name for t in vehicle.thrusters]
        self.core = ThrusterInterpreter(
            Allocator(vehicle), InterpreterConfig(watchdog_timeout=timeout)
        )
        self.sync = Participant(
            self, "thruster_interpreter", declare_pacing(self, scenario), self._on_round,
            declare_timeout(self),
        )  # fmt: skip
        self.pub_cmd = self.sync.publisher(ThrusterCommand, "/vehicle/thruster_command", RELIABLE)
        self.pub_status = self.sync.publisher(
            InterpreterStatus, "/vehicle/interpreter/status", RELIABLE
        )
        self.clock: Clock | None = None  # the newest tick; None until the first
        self.before_clock: BodyCommand | None = None  # the newest command that came before it
        self.next_status = 0.0
        self.last_state = self.core.status().state
        # The watchdog ticks on every /clock message (every physics step, or a few above real
        # time), not on a sim-time timer, which falls behind above real time. Made before the
        # command subscription: rclpy's executor serves ready subscriptions in the order they
        # were made, so after a stall a command is judged at the newest time. In sync the
        # rounds are the time.
        if not self.sync.sync:
            self.create_subscription(Clock, "/clock", self._tick, LATEST)
            # The same time as the watchdog's: this node's newest tick (the module docstring).
            self.sync.gate.now = lambda: (
                None if self.clock is None else stamp_ns(self.clock.clock) or None
            )
        # A command older than the watchdog's timeout is as good as none: refused as stale. Over
        # an acoustic link a realtime command is stamped with the IMU sample it answers, which
        # came up the link: it is two propagation delays old when it arrives (1 s at 750 m),
        # so there the limit is the supervisor's own for a lost link (5 s).
        acoustic = scenario.link.mode.value == "acoustic"
        max_age = declare_float(
            self, "command_max_age", ACOUSTIC_COMMAND_MAX_AGE if acoustic else timeout,
            minimum=0.0, strict=True,
        )  # fmt: skip
        limit = "command_max_age" if acoustic or max_age != timeout else "watchdog_timeout"
        contract = Contract(BODY_FRAME, max_age=max_age, age_limit=limit)
        self.sync.gate.on_refused = self._on_refused
        self.sync.subscribe(
            BodyCommand, "/vehicle/body_command", self._on_command, RELIABLE, hold=False,
            contract=contract,
        )  # fmt: skip
        self.sync.start()
        self.get_logger().info(
            f"interpreting for {vehicle.name}: thrusters {self.names}, watchdog {timeout:g} s"
        )

    def _now(self) -> float:
        return 0.0 if self.clock is None else stamp_s(self.clock.clock)

    def _on_round(self, t_ns: int) -> int:
        """Sync: the round's commands have been judged at its time; tick the watchdog, and
        stop the world again just after its deadline."""
        self._tick(Clock(clock=ns_to_stamp(t_ns)))
        deadline = self.core.watchdog_deadline()
        return NEVER if deadline is None else round(deadline * 1e9) + 1

    def _on_command(self, msg: BodyCommand) -> None:
        if self.sync.sync:
            # Judged as it comes, at the time of the round it belongs to (the link releases
            # commands only in rounds).
            self.clock = Clock(clock=ns_to_stamp(self.sync.now_ns()))
        if self.clock is None:
            self.before_clock = msg
            return
        result = self.core.on_command(self._now(), int(msg.seq), wrench_of(msg))
        if result.accepted:
            # Published here with its seq; the next tick must not see WAITING/WATCHDOG ->
            # ACTIVE as a change and send the same output again labelled body_seq 0.
            changed = self.core.status().state != self.last_state
            self.last_state = self.core.status().state
            self._publish_output(int(msg.seq))
            # The status on a change of state and at 5 Hz, not for every command: each one
            # goes up the link to the surface.
            if changed or self._now() >= self.next_status:
                self._publish_status()
            return
        self.get_logger().warning(
            f"rejected body_command {msg.seq} from '{msg.source}': {result.reason}",
            throttle_duration_sec=2.0,
        )
        # The status that counts the rejection says why (the state's own reason is empty
        # while ACTIVE); the periodic ones go back to the state's reason.
        self._publish_status(reason=f"rejected body_command {msg.seq}: {result.reason}")

    def _on_refused(self, _topic: str, refusal: Refusal) -> None:
        # Counted with the other rejections (InterpreterStatus.rejected); the status says why.
        self.core.refuse(refusal.reason)
        self._publish_status(reason=refusal.reason)

    def _tick(self, clock: Clock) -> None:
        # One time base for commands and ticks: a tick must never see an older time than the
        # command before it, or the core reads a clock reset.
        first = self.clock is None
        self.clock = clock
        if first and self.before_clock is not None:
            self._on_command(self.before_clock)
            self.before_clock = None
        now = self._now()
        self.core.tick(now)
        state = self.core.status().state
        if state != self.last_state:
            self.last_state = state
            if self.core.status().reason:
                self.get_logger().warning(f"{state.name}: {self.core.status().reason}")
            self._publish_output(0)
            self._publish_status()
        elif now >= self.next_status:
            self._publish_status()

    def _stamp(self):  # type: ignore[no-untyped-def]
        return self.clock.clock if self.clock is not None else Clock().clock

    def _publish_output(self, seq: int) -> None:
        out: Allocation = self.core.output()
        msg = ThrusterCommand()
        msg.header.stamp = self._stamp()
        msg.header.frame_id = BODY_FRAME
        msg.body_seq = seq
        msg.name = self.names
        msg.thrust = [float(v) for v in out.thrust]
        msg.angle = [float(v) for v in out.angle]
        self.pub_cmd.publish(msg)

    def _publish_status(self, reason: str | None = None) -> None:
        self.next_status = self._now() + STATUS_PERIOD
        s = self.core.status()
        msg = InterpreterStatus()
        msg.header.stamp = self._stamp()
        msg.state = s.state.name
        msg.reason = s.reason if reason is None else reason
        msg.last_seq = int(s.last_seq) & 0xFFFFFFFF
        msg.accepted = int(s.accepted)
        msg.rejected = int(s.rejected)
        msg.command_age = float(s.command_age) if np.isfinite(s.command_age) else -1.0
        msg.saturated = bool(s.saturated)
        msg.scale = float(s.scale)
        self.pub_status.publish(msg)


def main(args: list[str] | None = None) -> int:
    """Run the interpreter until stopped."""
    return run_node("thruster_interpreter", ThrusterInterpreterNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
