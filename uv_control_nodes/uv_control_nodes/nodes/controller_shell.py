"""The shell the surface controller nodes share (``orientation_controller``,
``position_controller``): a :class:`~uv_control_nodes.core.measurement.BodyController` core
from the scenario's ``control`` section, paced by the attitude messages that come up the link.

**Pacing.** A controller is paced by its sensor messages, not by a sim-time timer (which falls
behind above real time): the first IMU message stamped at or after each ``k * sample_time``
(sim time) triggers sample ``k``. The sample is the attitude and rates at exactly
``k * sample_time``, interpolated between that message and the one before it, so the sampling
stays regular, as the discrete design assumes, when the IMU period does not divide the sample
time (50 Hz IMU, 50 ms sample: stamps 0, 20, 40, 60 ms, ...); the demand then goes out up to
one IMU period late, like a transport delay. (Taking the 60 ms message as the 50 ms sample
instead, the irregular 60/40 ms sampling of Fig. 4.6's step cost 0.65 s of yaw settling time
against the batch run.) While the simulator holds the world at t = 0, every IMU message
stamped 0 is answered with the first demand again (new seq): the first may be lost to
discovery, and its arrival at the simulator starts the clock.

**Set points** come from the scenario's schedule (by sim time) and from the node's set-point
topic, which applies at once, until the next row. A refused set point leaves the last good one
in force and its reason goes out on the status topic (uv_msgs/ControllerStatus, ~5 Hz of sim
time and on every change of reason). A sample whose update fails (a design or model error: no
command) is published at once with ``trouble`` set and the error as the reason. The scenario's
open-loop ``inputs.body_wrench`` is added to the demand, as in the batch run.

**Sync pacing** (docs/sync.md): the controller takes part in the rounds. A round's messages
are handed over in order of their stamps, and an IMU message after the others of its stamp,
so a sample sees the depth, fix and pings of its own time whichever came first; it asks the
world to stop at the IMU sample that will trigger its next sample.

**Sonars.** A controller that reads them (``hears_sonars``: bottom following, the ALVIN
autopilot) hears every sonar of the vehicle through the link: fixed beams on
``/surface/sonar/<name>`` (sensor_msgs/Range, +Inf: no echo), steerable ones on
``/surface/sonar_ping/<name>`` (uv_msgs/SonarPing). A sample hands the core the pings stamped
strictly before it (``Measurement.sonars``), as the batch run does. A core with
``sonar_commands()`` has them published on ``/surface/sonar_angle/<name>`` (std_msgs/Float64,
rad) after every update, for its steerable sonars.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import Imu, Range
from std_msgs.msg import Float64

from uv_control_nodes.core.axis_model import DesignError
from uv_control_nodes.core.closed_loop import ControlSpec, control_from_mapping
from uv_control_nodes.core.measurement import (
    BodyController,
    ImuSample,
    Measurement,
    SonarEcho,
    echo_from_ping,
    echo_from_range,
    implausible_depth,
    interpolate,
    ping_problem,
    rotation_problem,
)
from uv_control_nodes.core.supervisor import control_section
from uv_control_nodes.nodes.supervised import Supervision
from uv_msgs.msg import BodyCommand, ControllerStatus, Depth, SonarPing
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.errors import MISSING, ConfigError, UvError
from uv_sim_node.core.kinematics import quaternion_to_euler, warm_up
from uv_sim_node.core.scenario import Scenario, publish_every
from uv_sim_node.core.sync import NEVER, ceil_to_step
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import SonarSpec, load_vehicle
from uv_sim_node.nodes.convert import body_command, next_seq, ns_to_stamp, stamp_ns
from uv_sim_node.nodes.shell import RELIABLE, SENSOR, declare_float, declare_scenario
from uv_sim_node.nodes.sync import Participant, declare_pacing, declare_timeout

STATUS_PERIOD_NS = 200_000_000  # 5 Hz of sim time
DEPTHS_KEPT = 16  # depth messages remembered (a round holds a few; acoustic: a delay's worth)


class ControllerShell(Node):
    """One surface controller node; subclasses say which core, set-point message and extras.

    Args:
        name: node and executable name (also the commands' ``source``).
        mode: the control mode this node runs (``control.mode`` must match).
        topic: the node's topic prefix (``/surface/orientation``: ``.../setpoint``,
            ``.../status``).
        setpoint_type: the set-point message class.
    """

    def __init__(self, name: str, mode: str, topic: str, setpoint_type: type) -> None:
        super().__init__(name)
        self.node_name = name
        scenario = declare_scenario(self)
        source = scenario.source
        # Supervised graphs (docs/supervision.md): default_control runs this mode's defaults
        # on a scenario of another mode, so the supervisor may switch to it.
        default_control = self.declare_parameter("default_control", False).value
        if not isinstance(default_control, bool):
            raise ConfigError("default_control", "must be true or false", default_control)
        section, own = control_section(scenario.control, mode, source, default_control)
        spec = control_from_mapping(section, source)
        sample_time = declare_float(self, "sample_time", spec.sample_time, minimum=0.0, strict=True)
        redesign = self.declare_parameter("redesign", spec.redesign).value
        if not isinstance(redesign, bool):
            raise ConfigError("redesign", "must be true or false", redesign)
        self.vehicle = load_vehicle(scenario.vehicle)
        allocator = Allocator(self.vehicle)
        # The numba kinematics kernels now: an inactive controller would otherwise load them
        # (~0.7 s) on its first sample after the supervisor switches to it.
        warm_up()
        try:
            spec = self.configure(spec, sample_time, redesign)
            self.core: Any = self.build(scenario, spec, allocator)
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
        self.depth = math.nan  # m, the newest depth message's
        self.depths: list[tuple[int, float]] = []  # (stamp ns, m): the newest few
        self.last_demand: FloatArray | None = None
        self.prev_imu: ImuSample | None = None
        self.published_reason: str | None = None
        self.sync = Participant(
            self, name, declare_pacing(self, scenario), self._on_round, declare_timeout(self)
        )
        self.imu_period_ns = publish_every(scenario.graph.imu_rate, scenario.dt) * round(
            scenario.dt * 1e9
        )
        self.pub_cmd = self.sync.publisher(BodyCommand, "/surface/body_command", RELIABLE)
        self.pub_status = self.sync.publisher(ControllerStatus, f"{topic}/status", RELIABLE)
        # In sync the sensors are recorded as they come (keyed by their stamps) and the IMU
        # messages replayed at the round's end: a sample sees the depth, fix and pings of its
        # own time whichever topic's message came first.
        self.imu_queue: list[Imu] = []
        imu_handler = self.imu_queue.append if self.sync.sync else self._on_imu
        self.sync.subscribe(Imu, "/surface/imu", imu_handler, SENSOR, hold=False)
        self.sync.subscribe(Depth, "/surface/depth", self._on_depth, SENSOR, hold=False)
        self.sync.gate.subscription(setpoint_type, f"{topic}/setpoint", self._on_setpoint, RELIABLE)
        self.pings: dict[str, list[tuple[int, SonarEcho]]] = {}
        self.pub_sonar_angle: dict[str, Any] = {}
        # Only a mode that follows the bottom hears the sonars: for the others the link would
        # carry (and in sync count) four pings a sample for nobody.
        for sonar in self.vehicle.sonars if self.hears_sonars else ():
            self._listen_to_sonar(sonar)
        # Active while the supervisor forwards this mode (always, without a supervisor).
        self.supervision = Supervision(
            self, mode, topic, functools.partial(self.build, scenario, spec, allocator)
        )
        # Joins once the constructors are done: a subclass adds its own loop entities first.
        self.sync.start()
        imu_period = 1.0 / scenario.graph.imu_rate
        ratio = sample_time / imu_period
        jitter = "" if abs(ratio - round(ratio)) < 1e-6 else f", up to {imu_period:g} s late"
        axes = list(self.core.status().active_axes)
        self.get_logger().info(
            f"{mode} control of {allocator.params.name}: axes {axes}, "
            f"sample {sample_time:g} s on the IMU's stamps{jitter}{self.describe()}, redesign "
            f"{'on' if redesign else 'off'}, {len(self.schedule)} scheduled set point(s)"
            f"{self.describe_tail()}"
            + ("" if own else " (the mode's default control: not the scenario's mode)")
        )

    # -- what a subclass says -----------------------------------------------------------------

    hears_sonars = False
    """Whether the core reads ``Measurement.sonars`` (bottom following, the autopilot)."""

    def configure(self, spec: ControlSpec, sample_time: float, redesign: bool) -> ControlSpec:
        """The control spec with the node's ``sample_time`` and ``redesign`` parameters."""
        return dataclasses.replace(spec, sample_time=sample_time, redesign=redesign)

    def build(self, scenario: Scenario, spec: ControlSpec, allocator: Allocator) -> BodyController:
        """The controller core (the closed-loop batch run's factory for this mode)."""
        raise NotImplementedError

    def setpoint_values(self, msg: Any) -> list[float]:
        """The set point a set-point message carries, in the core's units."""
        raise NotImplementedError

    def ready_for_first_sample(self) -> bool:
        """Whether the first sample (at t = 0) may run now (a subclass may wait for data)."""
        return True

    def extra_fix(self, grid_ns: int) -> FloatArray | None:
        """The position fix to hand over at this sample (None: none)."""
        return None

    def describe(self) -> str:
        """Extra words for the start-up log line, after the sampling."""
        return ""

    def describe_tail(self) -> str:
        """Extra words at the end of the start-up log line."""
        return ""

    def publish_extra_status(self, stamp: Any) -> None:
        """Publish a mode's own status message next to ControllerStatus (default: none)."""

    # -- sonars ------------------------------------------------------------------------------

    def _listen_to_sonar(self, sonar: SonarSpec) -> None:
        name = sonar.name
        self.pings[name] = []
        if sonar.steerable:
            self.sync.subscribe(
                SonarPing, f"/surface/sonar_ping/{name}",
                lambda msg, spec=sonar: self._on_ping(spec, msg), SENSOR, hold=False,
            )  # fmt: skip
            self.pub_sonar_angle[name] = self.sync.publisher(
                Float64, f"/surface/sonar_angle/{name}", RELIABLE
            )
        else:
            self.sync.subscribe(
                Range, f"/surface/sonar/{name}",
                lambda msg, spec=sonar: self._on_range(spec, msg), SENSOR, hold=False,
            )  # fmt: skip

    def _refused_ping(self, spec: SonarSpec, rng: float, angle: float = 0.0) -> bool:
        why = ping_problem(spec, rng, angle)
        if why:
            self.get_logger().warning(
                f"refused the {spec.name} sonar's ping: {why}", throttle_duration_sec=5.0
            )
        return bool(why)

    def _on_range(self, spec: SonarSpec, msg: Range) -> None:
        if self._refused_ping(spec, float(msg.range)):
            return
        t_ns = stamp_ns(msg.header.stamp)
        self.pings[spec.name].append((t_ns, echo_from_range(spec, t_ns, float(msg.range))))

    def _on_ping(self, spec: SonarSpec, msg: SonarPing) -> None:
        if self._refused_ping(spec, float(msg.range), float(msg.angle)):
            return
        t_ns = stamp_ns(msg.header.stamp)
        echo = echo_from_ping(
            spec, t_ns, float(msg.range), float(msg.angle), bool(msg.valid), bool(msg.trusted)
        )
        self.pings[spec.name].append((t_ns, echo))

    def _take_pings(self, grid_ns: int) -> dict[str, tuple[SonarEcho, ...]]:
        """The pings stamped strictly before the sample, per sonar, oldest first."""
        out: dict[str, tuple[SonarEcho, ...]] = {}
        for name, pings in self.pings.items():
            if not pings:
                continue
            pings.sort(key=lambda p: p[0])
            due = [echo for t_ns, echo in pings if t_ns < grid_ns]
            if due:
                out[name] = tuple(due)
                self.pings[name] = [p for p in pings if p[0] >= grid_ns]
        return out

    def _point_sonars(self) -> None:
        commands = getattr(self.core, "sonar_commands", None)
        if commands is None:
            return
        for name, value in commands().items():
            pub = self.pub_sonar_angle.get(name)
            if pub is not None and math.isfinite(float(value)):
                pub.publish(Float64(data=float(value)))

    # -- callbacks: translate, call the core, publish ---------------------------------------

    def _on_round(self, t_ns: int) -> int:
        """Sync: every message of the round is in; take its samples (the IMU messages in
        order), and stop the world again at the IMU sample that triggers the next one (none
        while inactive)."""
        queued, self.imu_queue[:] = list(self.imu_queue), []
        for msg in queued:
            self._on_imu(msg)
        if not self.supervision.active:
            return NEVER
        return ceil_to_step(max(self.next_ns, t_ns + 1), self.imu_period_ns)

    def _on_depth(self, msg: Depth) -> None:
        why = implausible_depth(float(msg.depth))
        if why:
            self.get_logger().warning(f"refused /surface/depth: {why}", throttle_duration_sec=5.0)
            return
        self.depth = float(msg.depth)
        self.depths = [*self.depths[-(DEPTHS_KEPT - 1) :], (stamp_ns(msg.header.stamp), self.depth)]

    def _depth_at(self, t_ns: int) -> float:
        """m: the newest depth message stamped at or before ``t_ns`` (a depth message of the
        IMU's own step counts: the simulator sends it with the IMU's), NaN if none."""
        due = [d for stamp, d in self.depths if stamp <= t_ns]
        return due[-1] if due else math.nan

    def _on_setpoint(self, msg: Any) -> None:
        reason = self.core.set_setpoint(self.setpoint_values(msg))
        if reason:
            self.get_logger().warning(f"set point refused: {reason}; keeping the last good one")
        self._publish_status_if_changed(self.get_clock().now().to_msg())

    def _on_imu(self, msg: Imu) -> None:
        now_ns = stamp_ns(msg.header.stamp)
        q, w = msg.orientation, msg.angular_velocity
        why = rotation_problem((q.x, q.y, q.z, q.w))
        if not why and not all(map(math.isfinite, (w.x, w.y, w.z))):
            why = f"angular velocity {[w.x, w.y, w.z]} is not finite"
        if why:
            # Refused at the door: interpolated with the next good sample, a NaN quaternion
            # made the sample "no update" and the supervisor fell back (fault campaign).
            self.get_logger().warning(f"refused /surface/imu: {why}", throttle_duration_sec=5.0)
            return
        sample = (now_ns, np.array([q.x, q.y, q.z, q.w]), np.array([w.x, w.y, w.z]))
        prev, self.prev_imu = self.prev_imu, sample
        if not self.supervision.active:
            return  # the supervisor forwards another mode: no command
        if now_ns < self.next_ns:
            # The world held at t = 0: answer every sensor message until the clock runs.
            if now_ns == 0 and self.last_demand is not None:
                self._send(self.last_demand, msg)
            return
        if now_ns == 0 and self.last_demand is None and not self.ready_for_first_sample():
            return
        # Sample k at k * sample_time exactly, whatever the IMU's period.
        grid_ns = now_ns // self.period_ns * self.period_ns
        self.next_ns = grid_ns + self.period_ns
        quaternion, rates = interpolate(prev, sample, grid_ns)
        t = grid_ns * 1e-9
        self._apply_schedule(t)
        try:
            euler = quaternion_to_euler(quaternion)
            fix = self.extra_fix(grid_ns)
            pings = self._take_pings(grid_ns)
            depth = self._depth_at(now_ns)
            demand = self.core.update(Measurement(t, euler, rates, depth, fix, pings))
        except UvError as exc:
            # Any sample a core cannot use (a design, model, servo or line-fit error: a NaN from
            # a bad message had stopped the ALVIN autopilot, found by the fault campaign).
            # No command: the interpreter's watchdog stops the thrusters if this persists.
            self.get_logger().warning(f"no update at t={t:.3f} s: {exc}", throttle_duration_sec=2.0)
            self._publish_status(msg.header.stamp, reason=f"no update: {exc}")
            return
        self.last_demand = demand + self.open_loop.at(t)
        self._send(self.last_demand, msg)
        self._point_sonars()
        if now_ns >= self.next_status_ns:
            self._publish_status(msg.header.stamp)
        else:
            self._publish_status_if_changed(msg.header.stamp)

    def _apply_schedule(self, t: float) -> None:
        while self.row + 1 < len(self.schedule_t) and self.schedule_t[self.row + 1] <= t + 1e-9:
            self.row += 1
            reason = self.core.set_setpoint(self.schedule[self.row])
            if reason:
                self.get_logger().warning(f"scheduled set point refused: {reason}")

    # -- publishing --------------------------------------------------------------------------

    def _send(self, demand: FloatArray, imu: Imu) -> None:
        self.seq = next_seq(self.seq)
        # The sim time it was sent: the IMU's stamp (realtime: the sample runs as it comes), or
        # in sync the round it was sent in (later than the IMU's stamp over an acoustic link,
        # whose sensors come up range / c late).
        stamp = ns_to_stamp(self.sync.now_ns()) if self.sync.sync else imu.header.stamp
        self.pub_cmd.publish(body_command(stamp, self.seq, demand, self.node_name))

    def _publish_status_if_changed(self, stamp: Any) -> None:
        if self.core.status().reason != self.published_reason:
            self._publish_status(stamp)

    def _publish_status(self, stamp: Any, reason: str | None = None) -> None:
        s = self.core.status()
        self.next_status_ns = stamp_ns(stamp) + STATUS_PERIOD_NS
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
        # Trouble (the supervisor hands over to manual with the reason): no command could be
        # computed, or the core says so itself (bottom following, the autopilot).
        msg.trouble = reason is not None or bool(getattr(s, "trouble", False))
        self.published_reason = s.reason if reason is None else None
        self.pub_status.publish(msg)
        self.publish_extra_status(stamp)
