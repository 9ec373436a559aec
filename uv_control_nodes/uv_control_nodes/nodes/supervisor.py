"""The ``supervisor`` node: the one writer of ``/surface/body_command`` (report ch. 1).

A thin shell around :class:`~uv_control_nodes.core.supervisor.Supervisor`: every source of
demands publishes on its own topic (``/surface/<source>/body_command``), and the supervisor
forwards, per wrench component, what the mode in force allows (the table in
docs/supervision.md), the moment a source's command arrives. In ``manual`` with no fresh teleop
demand it sends a zero wrench at the IMU's pace, so the interpreter's watchdog stays fed and
the thrusters stay still. It falls back to manual, with the reason, on an operator
intervention, a mode in trouble, a lost link, a sensor invalid too long, a clearance below the
margin or a silent controller; manual then holds the vehicle with the trim that cancels its net
buoyancy (not a zero wrench, under which a buoyant RCV-150 rises) until the operator acts.

**Timing.** Sim time comes from the messages: ``/clock`` and the stamps of the IMU, the
interpreter's status and the demands. No sim-time timer (they fall behind above real time): the
time-outs are checked on every ``/clock`` message, the status is republished on every change
and every ``status_period`` of sim time on the same messages. A stream is quiet only once the
wall clock has moved ``stall_tolerance`` (1 s) too: above real time, a relay starved for 0.3 s
by a loaded machine is 1.5 s of sim time at 5x, which is not a lost link (measured: a 300 s
``position_step`` at 5x with the bag recorder fell back at 7.8 s before this rule).

**Sync pacing** (docs/sync.md): the supervisor takes part in the rounds. A round's messages are
handed over in one order once all have come; the time-outs are judged at the round's time (no
``stall_tolerance``: in sync a stream is quiet only in sim time); it forwards at most once per
round, the last wrench the round asked for; in manual it asks the world to stop at every IMU
sample, where the keep-alive goes out, and it asks for a round just after each time-out's
deadline, so that a fallback comes at the same sim time however the machine runs. Which
sources are in the graph is read from the participants' declared topics (and the graph), not
from discovery alone.

Parameters:
    scenario: the scenario (its vehicle says which modes are allowed; its ``control.mode`` is
        the default initial mode).
    mode: the initial mode ("" = the scenario's ``control.mode``, or manual without one).
    owner: who chose it (default ``scenario``).
    wait_for_source: a source (e.g. ``teleop``) whose first command must be the first to reach
        the simulator: while the world is held at t = 0 the supervisor sends no zero of its
        own until that source's command has come (run.sh: ``teleop``, which the command
        player or the teleop node answers). "" = send zeros from the first IMU message.
    link_timeout, sensor_timeout, source_timeout, teleop_timeout, clearance_margin,
    status_period, stall_tolerance: see :class:`~uv_control_nodes.core.supervisor.SupervisorConfig`
        (``link_timeout`` defaults to 5 s instead of 1.5 s over an acoustic link).

Topics:
    sub /clock, /surface/imu, /surface/interpreter/status, /surface/depth,
        /surface/position_fix, /surface/<source>/body_command (teleop, orientation, position,
        bottom_follow, alvin_autopilot), /surface/{orientation,position}/status
        (uv_msgs/ControllerStatus), /surface/bottom_follow/status (uv_msgs/BottomFollowStatus),
        /surface/alvin_autopilot/status (uv_msgs/AutopilotStatus)
    pub /surface/body_command (uv_msgs/BodyCommand), /surface/supervisor/status
        (uv_msgs/SupervisorStatus, transient local, depth 1)

Services:
    /surface/supervisor/set_mode (uv_msgs/srv/SetMode)
    /surface/supervisor/set_setpoint (uv_msgs/srv/SetSetpoint): checked here (the mode in
        force, the RCV-150 rule), then relayed to /surface/<mode>/set_setpoint; the
        controller's answer comes back.
"""

from __future__ import annotations

import functools
import math
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu

from uv_control_nodes.core.measurement import depth_problem, fix_problem, rotation_problem
from uv_control_nodes.core.modes import AUTOMATIC, SOURCES, TELEOP, Mode, parse_mode
from uv_control_nodes.core.supervisor import Capabilities, Supervisor, SupervisorConfig
from uv_control_nodes.nodes.setpoint_relay import SetpointRelay
from uv_msgs.msg import (
    AutopilotStatus,
    BodyCommand,
    BottomFollowStatus,
    ControllerStatus,
    Depth,
    InterpreterStatus,
    SupervisorStatus,
)
from uv_msgs.srv import SetMode, SetSetpoint
from uv_sim_node.core.contracts import Kind, Refusal, wrench_problem
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.kinematics import quaternion_to_euler, warm_up
from uv_sim_node.core.scenario import publish_every
from uv_sim_node.core.sync import NEVER, ceil_to_step
from uv_sim_node.core.vehicle import load_vehicle
from uv_sim_node.nodes.convert import body_command, next_seq, ns_to_stamp, stamp_s, wrench_of
from uv_sim_node.nodes.shell import (
    LATCHED,
    LATEST,
    RELIABLE,
    SENSOR,
    declare_float,
    declare_scenario,
    run_node,
)
from uv_sim_node.nodes.sync import Participant, declare_pacing, declare_timeout

ACOUSTIC_LINK_TIMEOUT = 5.0  # s of sim time, the default link_timeout over an acoustic link


class SupervisorNode(Node):
    """Mode machine, mux and request services of the surface side."""

    def __init__(self) -> None:
        super().__init__("supervisor")
        scenario = declare_scenario(self)
        d = SupervisorConfig()
        defaults = {name: getattr(d, name) for name in (
            "link_timeout", "sensor_timeout", "source_timeout", "teleop_timeout",
            "clearance_margin", "status_period", "stall_tolerance",
        )}  # fmt: skip
        if scenario.link.mode.value == "acoustic":
            # Seconds of propagation and a slow channel's queue: a tether's 1.5 s is too tight.
            defaults["link_timeout"] = ACOUSTIC_LINK_TIMEOUT
        # A string array needs a typed default: [""] stands for "any requester".
        requesters = [str(n) for n in self.declare_parameter("allowed_requesters", [""]).value]
        config = SupervisorConfig(
            **{
                name: declare_float(
                    self, name, value, minimum=0.0, strict=name != "stall_tolerance"
                )
                for name, value in defaults.items()
            },
            allowed_requesters=tuple(n for n in requesters if n != ""),
        )
        name = str(self.declare_parameter("mode", "").value) or scenario.control_mode or "manual"
        mode = parse_mode(name)
        if mode is None:
            raise ConfigError("mode", f"must be one of {', '.join(m.value for m in Mode)}", name)
        owner = str(self.declare_parameter("owner", "scenario").value)
        self.wait_for_source = str(self.declare_parameter("wait_for_source", "").value)
        if self.wait_for_source not in ("", *SOURCES):
            raise ConfigError(
                "wait_for_source", f"must be one of {', '.join(SOURCES)} or empty",
                self.wait_for_source,
            )  # fmt: skip
        self.heard_from: set[str] = set()
        self.part = Participant(
            self, "supervisor", declare_pacing(self, scenario), self._on_round,
            declare_timeout(self),
        )  # fmt: skip
        self.sync = self.part.sync
        dt_ns = round(scenario.dt * 1e9)
        self.imu_period_ns = publish_every(scenario.graph.imu_rate, scenario.dt) * dt_ns
        self.wanted: tuple[np.ndarray, Any] | None = None  # sync: the round's forward
        caps = Capabilities.from_vehicle(load_vehicle(scenario.vehicle))
        self.core = Supervisor(caps, config, mode=mode, owner=owner, deferred=self.sync)
        # The numba kinematics kernels now, not at the first fallback's hold: that first call
        # froze the supervisor for ~4.7 s of wall time in a 3x run (the watchdog fired).
        warm_up()
        self.seq = 0
        self.published_version = -1
        self.next_status = 0.0
        self.logged_fallback = math.nan
        self.pub_cmd = self.part.publisher(BodyCommand, "/surface/body_command", RELIABLE)
        # Latched in sync too (a late reader must get the newest), and counted: the
        # controllers take it (a round late) before they sample.
        self.pub_status = self.part.publisher(
            SupervisorStatus, "/surface/supervisor/status", LATCHED, keep_qos=True
        )
        # The demands first: the executor serves ready subscriptions in the order they were
        # made, so a command waits behind no sensor message (the hop costs ~2 ms, p50).
        # In sync every input is taken as it comes (the time-outs are judged and the wrench
        # forwarded once, at the round's end: nothing depends on the order across topics).
        sub = functools.partial(self.part.subscribe, hold=False)
        for source in SOURCES:
            sub(
                BodyCommand, f"/surface/{source}/body_command",
                lambda msg, s=source: self._on_demand(s, msg), RELIABLE,
            )  # fmt: skip
        if not self.sync:
            self.create_subscription(Clock, "/clock", self._on_clock, LATEST)
        sub(Imu, "/surface/imu", self._on_imu, SENSOR)
        sub(InterpreterStatus, "/surface/interpreter/status", self._on_interpreter, RELIABLE)
        sub(Depth, "/surface/depth", self._on_depth, SENSOR)
        sub(PointStamped, "/surface/position_fix", self._on_fix, SENSOR)
        for source in ("orientation", "position"):
            sub(
                ControllerStatus, f"/surface/{source}/status",
                lambda msg, s=source: self._on_status(s, msg, math.nan), RELIABLE,
            )  # fmt: skip
        sub(
            BottomFollowStatus, "/surface/bottom_follow/status",
            lambda msg: self._on_status("bottom_follow", msg, float(msg.clearance)), RELIABLE,
        )  # fmt: skip
        sub(
            AutopilotStatus, "/surface/alvin_autopilot/status",
            lambda msg: self._on_status(
                "alvin_autopilot", msg, float(msg.track_range) if msg.track_valid else math.nan
            ),
            RELIABLE,
        )  # fmt: skip
        self.create_service(SetMode, "/surface/supervisor/set_mode", self._on_set_mode)
        self.create_service(SetSetpoint, "/surface/supervisor/set_setpoint", self._on_set_setpoint)
        # The controllers' set-point services are called from a thread of their own: the
        # answer is waited for in the callback (nodes/setpoint_relay.py says why).
        self.relay = SetpointRelay(self.context, [m.value for m in AUTOMATIC])
        self.part.start()
        self._publish_status()
        allowed = self.core.state().available_modes
        self.get_logger().info(
            f"supervising {caps.vehicle}: modes {list(allowed)}; initial {mode.value} "
            f"(owner {owner}); forwarding {list(self.core.state().sources)}"
            + ("; position keeps only the yaw hold (ch. 5.1)" if caps.exclusive else "")
        )

    # -- inputs ------------------------------------------------------------------------------

    def _wall(self) -> None:
        # The stall tolerance is for realtime pacing; in sync a stream is quiet in sim time.
        if not self.sync:
            self.core.set_wall(time.monotonic())

    def _on_round(self, t_ns: int) -> int:
        """Sync: the round's messages are in; judge the time-outs at its time, forward the
        round's wrench once, publish the status if due. In manual the keep-alive needs the
        world at every IMU sample."""
        self.core.settle(t_ns * 1e-9)
        if self.wanted is not None:
            wrench, stamp = self.wanted
            self.wanted = None
            self._send(wrench, stamp)
        self._publish_status_if_due(round_end=True)
        wants = []
        if self.core.mode is Mode.MANUAL:
            wants.append(ceil_to_step(t_ns + 1, self.imu_period_ns))
        deadline = self.core.next_deadline()
        if deadline is not None:
            wants.append(max(t_ns + 1, math.floor(deadline * 1e9) + 1))
        return min(wants) if wants else NEVER

    def _on_clock(self, msg: Clock) -> None:
        self._wall()
        self.core.tick(stamp_s(msg.clock))
        self._publish_status_if_due()

    def _on_imu(self, msg: Imu) -> None:
        t = stamp_s(msg.header.stamp)
        q = msg.orientation
        self._wall()
        self.core.on_link("imu", t)
        why = rotation_problem((q.x, q.y, q.z, q.w))
        if why:
            self._refuse("/surface/imu", why)
        self.core.on_sensor("imu", t, not why)
        if not why:
            self.core.on_attitude(quaternion_to_euler(np.array([q.x, q.y, q.z, q.w])))
        out = self.core.keepalive(t)
        # While the world is held at t = 0 the teleop (or the command player) answers the
        # sensors itself; its first command must be the first to reach the simulator (a zero
        # of ours would start the clock before discovery has matched it: its first commands
        # were lost). Without wait_for_source, the publisher count is the best guess.
        if out is not None and (t > 0.0 or self.sync or self._may_start_the_world()):
            self._forward(out, msg.header.stamp)
        self._publish_status_if_due()

    def _on_interpreter(self, msg: InterpreterStatus) -> None:
        self._wall()
        self.core.on_link("interpreter", stamp_s(msg.header.stamp))
        self._publish_status_if_due()

    def _on_depth(self, msg: Depth) -> None:
        self._wall()
        why = depth_problem(float(msg.depth))
        if why:
            self._refuse("/surface/depth", why)
        self.core.on_sensor("depth", stamp_s(msg.header.stamp), not why)
        self._publish_status_if_due()

    def _on_fix(self, msg: PointStamped) -> None:
        p = msg.point
        why = fix_problem(float(p.x), float(p.y), float(p.z))
        if why:
            self._refuse("/surface/position_fix", why)
        self._wall()
        self.core.on_sensor("position_fix", stamp_s(msg.header.stamp), not why)
        self._publish_status_if_due()

    def _refuse(self, topic: str, why: str) -> None:
        """A sample that is no reading: not fresh for its sensor's timeout, and said (throttled)."""
        self.part.gate.refuse(topic, Refusal(Kind.VALUE, f"refused {topic}: {why}"))

    def _on_status(self, source: str, msg: Any, clearance: float) -> None:
        t = stamp_s(msg.header.stamp)
        self._wall()
        self.core.on_status(source, t, bool(msg.trouble), str(msg.reason), clearance)
        self._publish_status_if_due()

    def _may_start_the_world(self) -> bool:
        if self.wait_for_source:
            return self.wait_for_source in self.heard_from
        return self.count_publishers(self._topic(TELEOP)) == 0

    def _on_demand(self, source: str, msg: BodyCommand) -> None:
        self.heard_from.add(source)
        self._wall()
        wrench = wrench_of(msg)
        refusal = wrench_problem(self._topic(source), wrench.tolist())
        if refusal is not None:
            self.part.gate.refuse(self._topic(source), refusal)  # the core drops it too
        late = self.core.late_demand(source, stamp_s(msg.header.stamp))
        if late:
            self._refuse(self._topic(source), late)  # the core drops it too
        out = self.core.on_demand(source, stamp_s(msg.header.stamp), wrench)
        if out is not None:
            self._forward(out, msg.header.stamp)
        self._publish_status_if_due()

    # -- services ----------------------------------------------------------------------------

    def _on_set_mode(self, request: Any, response: Any) -> Any:
        self._wall()
        answer = self.core.request_mode(request.mode, request.requester, self._present())
        response.accepted = answer.accepted
        response.reason = answer.reason
        response.mode = answer.mode.value
        self._log_request(answer.accepted)
        self._publish_status_if_due()
        return response

    def _on_set_setpoint(self, request: Any, response: Any) -> Any:
        values: Sequence[float] = [float(v) for v in request.values]
        who = request.requester or "?"
        reason = self.core.check_requester(request.requester) or self.core.check_setpoint(
            request.mode, values
        )
        mode = parse_mode(request.mode)
        if not reason and mode is not None:
            service = f"/surface/{mode.value}/set_setpoint"
            if not self.relay.ready(mode.value):
                reason = f"no {mode.value} controller answers {service}"
            else:
                forward = SetSetpoint.Request()
                forward.mode, forward.values, forward.requester = mode.value, list(values), who
                answer = self.relay.call(mode.value, forward)
                if answer is None:
                    reason = f"the {mode.value} controller did not answer {service} in time"
                else:
                    reason = (
                        "" if answer.accepted else (answer.reason or "refused by the controller")
                    )
        response.accepted = not reason
        response.reason = reason
        word = "accepted" if not reason else f"refused: {reason}"
        self.core.note_request(f"set point {request.mode} {list(values)} by {who}: {word}")
        self._log_request(not reason)
        self._publish_status_if_due()
        return response

    def _log_request(self, accepted: bool) -> None:
        # One call site per severity: rclpy refuses a severity change at one site.
        if accepted:
            self.get_logger().info(self.core.state().last_request)
        else:
            self.get_logger().warning(self.core.state().last_request)

    # -- outputs -----------------------------------------------------------------------------

    @staticmethod
    def _topic(source: str) -> str:
        return f"/surface/{source}/body_command"

    def _forward(self, wrench: np.ndarray, stamp: Any) -> None:
        if self.sync:
            self.wanted = (wrench, stamp)  # the round's last ask goes out at its end
            return
        self._send(wrench, stamp)

    def _send(self, wrench: np.ndarray, stamp: Any) -> None:
        self.seq = next_seq(self.seq)
        self.pub_cmd.publish(body_command(stamp, self.seq, wrench, self.core.mode.value))

    def _publish_status_if_due(self, *, round_end: bool = False) -> None:
        if self.sync and not round_end:
            return  # once, at the round's end
        if self.core.version != self.published_version or self.core.t >= self.next_status:
            self._publish_status()

    def _present(self) -> list[str]:
        """The sources that have a publisher now (in sync: a participant that declares the
        topic, so that the routes do not depend on when discovery saw it, or one seen)."""
        declared: set[str] = set()
        if self.sync:
            for done in self.part.ledger.latest.values():
                declared.update(done.topics)
        return [
            s for s in SOURCES
            if self._topic(s) in declared or self.count_publishers(self._topic(s)) > 0
        ]  # fmt: skip

    def _publish_status(self) -> None:
        # Optional routes (the yaw hold under position) follow the controllers in the graph.
        self.core.set_present(self._present())
        s = self.core.state()
        if s.last_fallback_reason and s.last_fallback_time != self.logged_fallback:
            self.logged_fallback = s.last_fallback_time
            self.get_logger().warning(
                f"fallback to manual at t={s.last_fallback_time:.3f} s: {s.last_fallback_reason}"
            )
        self.published_version = self.core.version
        self.next_status = self.core.t + self.core.config.status_period
        msg = SupervisorStatus()
        msg.header.stamp = ns_to_stamp(round(self.core.t * 1e9))
        msg.mode = s.mode.value
        msg.owner = s.owner
        msg.available_modes = list(s.available_modes)
        msg.last_fallback_reason = s.last_fallback_reason
        msg.last_fallback_time = float(s.last_fallback_time)
        msg.last_request = s.last_request
        msg.sources = list(s.sources)
        msg.link_ok = bool(s.link_ok)
        self.pub_status.publish(msg)

    def destroy_node(self) -> None:
        """The relay's thread and node first."""
        self.relay.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the supervisor until stopped."""
    return run_node("supervisor", SupervisorNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
