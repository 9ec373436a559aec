"""The ``simulator`` node: the world (report's STERN / MODEL).

Steps the vehicle's physics at a fixed dt, paced against the wall clock at ``realtime_factor``,
publishes ``/clock`` after every step and the sensors at their rates; applies the thruster
commands of the vehicle's interpreter.

**Pacing** (parameter ``pacing``, default the scenario's ``graph.pacing``): ``realtime``
follows the wall clock at ``realtime_factor`` and slips when the machine stalls; ``sync`` runs
in rounds and steps past one only when every participant of the closed loop is done with it
(docs/sync.md; ``realtime_factor`` is then a ceiling, 0: as fast as the graph goes).

Topics (namespaces: ``/vehicle`` is what the vehicle's own computer sees, ``/surface`` what the
surface ship measures, ``/sim`` ground truth):
    pub /clock (rosgraph_msgs/Clock), /sim/state (uv_msgs/VehicleState),
        /vehicle/imu (sensor_msgs/Imu: attitude NED->FRD and body rates),
        /vehicle/depth (uv_msgs/Depth), /vehicle/sonar/<name> (sensor_msgs/Range, fixed beams),
        /vehicle/sonar_ping/<name> (uv_msgs/SonarPing, steerable beams),
        /surface/position_fix (geometry_msgs/PointStamped, map_ned, noisy, low rate),
        /sync/done (uv_msgs/SyncDone, sync pacing: the world's round)
    sub /vehicle/thruster_command (uv_msgs/ThrusterCommand),
        /vehicle/sonar_angle/<name> (std_msgs/Float64, rad, steerable beams),
        /sync/done (sync pacing), /surface/supervisor/status (the mode, for the progress line)

Every input's header is judged first (``core/contracts.py``: a thruster command in a frame
other than ``base_link_frd``, older than 3 s or more than 1 s ahead of the world's time is
refused, counted and logged with the reason).

Parameters of the world's faults (README "Parameters"):
    thruster_timeout: s of sim time (default 1.0; 0: off). The thrusters' drives' own
        failsafe: with no thruster command for that long (the interpreter, the vehicle's
        computer, died or hangs) the drives cut their thrust to zero (the props spin down with
        their time constants, the steering holds), with one log line; the next good command
        turns them on again. Judged before every physics step, on sim time: the same step
        every run in sync.
    sensor_faults: string array (default none), ``kind:sonar:start_s:duration_s`` each, s of
        sim time, "" entries ignored: ``blind`` (no echo: a fixed beam's Range carries +Inf, a
        steered ping ``valid`` false at ``max_range``) or ``stuck`` (the reading at the
        fault's start repeated), on ``/vehicle/sonar/<name>`` and ``/vehicle/sonar_ping/<name>``
        alike, e.g. ``["blind:C:20:10", "stuck:D:40:10"]``; a line in the log when each starts
        and ends. A bad entry exits 2 naming ``sensor_faults`` and the entry.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, Range
from std_msgs.msg import Float64

from uv_msgs.msg import Depth, SonarPing, SupervisorStatus, ThrusterCommand, VehicleState
from uv_sim_node.core.contracts import thrust_problem
from uv_sim_node.core.drive_failsafe import DriveFailsafe
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.kinematics import euler_to_quaternion
from uv_sim_node.core.position_fix import PositionFix
from uv_sim_node.core.progress import ProgressFile, Snapshot
from uv_sim_node.core.scenario import publish_every
from uv_sim_node.core.sensor_faults import SensorFaults, parse_sensor_faults
from uv_sim_node.core.simulation import Simulation, simulation_from_scenario
from uv_sim_node.core.sonar import SonarReading, range_message_value
from uv_sim_node.core.sync import Pacing
from uv_sim_node.core.vehicle import SonarSpec
from uv_sim_node.nodes import shell
from uv_sim_node.nodes.convert import ns_to_stamp
from uv_sim_node.nodes.shell import (
    LATCHED,
    LATEST,
    RELIABLE,
    SENSOR,
    declare_float,
    declare_scenario,
    make_executor,
    run_node,
    spin,
)
from uv_sim_node.nodes.sync import Gate, WorldSync, declare_pacing, declare_timeout

# Steps run back to back before incoming messages are served again: after a VM freeze the world
# catches up a few steps at a time, so that commands are applied within a few steps.
MAX_CATCH_UP_STEPS = 5
SLIP_STEPS = 20  # steps behind the wall clock beyond which the world slips instead (see advance)
WAIT_POLL = 0.05  # s wall, while waiting for the graph at start-up
PROGRESS_PERIOD = 0.25  # s wall between progress lines (progress_path)
DEFAULT_THRUSTER_TIMEOUT = 1.0  # s of sim time: the drives' failsafe (0: off)


def parse_wait_for(entries: list[str]) -> dict[str, int]:
    """``["/clock=3", "/sim/state=1"]``: subscribers each topic needs before the world starts.

    Raises:
        ConfigError: an entry not of the form ``/topic=N`` with N >= 1.
    """
    out: dict[str, int] = {}
    for entry in entries:
        if not entry:
            continue
        topic, _, count = str(entry).partition("=")
        if not topic.startswith("/") or not count.isdigit() or int(count) < 1:
            raise ConfigError("wait_for_subscribers", "entries must look like /topic=N", entry)
        out[topic] = int(count)
    return out


class SimulatorNode(Node):
    """Thin shell around :class:`Simulation`."""

    def __init__(self) -> None:
        super().__init__("simulator")
        scenario = declare_scenario(self)
        self.pacing = declare_pacing(self, scenario)
        self.sync = self.pacing is Pacing.SYNC
        # In sync the factor is a ceiling, and 0 means none: as fast as the graph goes.
        rtf = declare_float(
            self, "realtime_factor", scenario.graph.realtime_factor, minimum=0.0,
            strict=not self.sync,
        )  # fmt: skip
        duration = declare_float(self, "duration", scenario.duration, minimum=0.0)
        self.sim: Simulation = simulation_from_scenario(scenario)
        self.scenario = scenario
        self.duration = duration
        self.rtf = rtf
        self.fix = PositionFix.from_scenario(scenario)  # the batch runs draw the same noise
        dt = scenario.dt
        g = scenario.graph
        self.every_imu = publish_every(g.imu_rate, dt)
        self.every_depth = publish_every(g.depth_rate, dt)
        self.every_state = publish_every(g.state_rate, dt)
        # Every node of the graph wakes on each /clock message; above real time, cap its wall
        # rate so that the clock does not eat the CPU the graph needs (2 cores here).
        max_clock_rate = declare_float(self, "max_clock_rate", 250.0, minimum=0.0, strict=True)
        self.every_clock = max(1, math.ceil(rtf / (dt * max_clock_rate) - 1e-9))
        self.applied_seq = 0
        self.rejected_commands = 0
        # The drives' own failsafe (core/drive_failsafe.py): judged before every step.
        self.drives = DriveFailsafe.from_seconds(
            declare_float(self, "thruster_timeout", DEFAULT_THRUSTER_TIMEOUT, minimum=0.0)
        )
        self.dt_ns = round(dt * 1e9)
        self.held_angle = np.zeros(len(self.sim.thruster_names))
        # The sonars' faults of the world (core/sensor_faults.py), on sim time.
        self.sensor_faults = SensorFaults(
            parse_sensor_faults(
                [str(e) for e in self.declare_parameter("sensor_faults", [""]).value],
                [spec.name for spec in self.sim.vehicle.sonars],
            )
        )
        self.rounds = 0
        self.slowest = ""
        self.last_progress = 0.0

        # The header contracts of its inputs (core/contracts.py), judged at the world's time.
        self.gate = Gate(self, lambda: self.sim.step_count * round(self.sim.dt * 1e9))
        self.pub_clock = self.create_publisher(Clock, "/clock", RELIABLE)
        self.pub_state = self.create_publisher(VehicleState, "/sim/state", RELIABLE)
        # The world's part in sync pacing: the sensors are loop topics (counted), the thruster
        # commands and the steered sonars' angles its loop inputs.
        self.world: WorldSync | None = None
        # Declared (and checked) in either pacing: a bad value is an error, not ignored.
        required = [str(n) for n in self.declare_parameter("sync_participants", [""]).value]
        sync_timeout = declare_timeout(self)
        if self.sync:
            self.world = WorldSync(self, [n for n in required if n], sync_timeout)
        self.pub_imu = self._sensor_publisher(Imu, "/vehicle/imu")
        self.pub_depth = self._sensor_publisher(Depth, "/vehicle/depth")
        self.pub_fix = self._sensor_publisher(PointStamped, "/surface/position_fix")
        self.sonars: list[tuple[SonarSpec, int, object]] = []
        self.sonar_angle: dict[str, float] = {}
        for spec in self.sim.vehicle.sonars:
            every = publish_every(spec.rate, dt)
            if spec.steerable:
                pub = self._sensor_publisher(SonarPing, f"/vehicle/sonar_ping/{spec.name}")
                self.sonar_angle[spec.name] = spec.pitch
                self._loop_subscription(
                    Float64,
                    f"/vehicle/sonar_angle/{spec.name}",
                    lambda msg, name=spec.name: self._on_sonar_angle(name, msg),
                    RELIABLE,
                )
            else:
                pub = self._sensor_publisher(Range, f"/vehicle/sonar/{spec.name}")
            self.sonars.append((spec, every, pub))
        # Depth 1 in realtime: only the newest command matters; when the world is busy
        # catching up, a queue of stale commands would only delay the newest one.
        self._loop_subscription(
            ThrusterCommand, "/vehicle/thruster_command", self._on_thruster_command, LATEST
        )
        self.mode = ""
        self.create_subscription(
            SupervisorStatus, "/surface/supervisor/status", self._on_supervisor, LATCHED
        )
        self.progress = ProgressFile(str(self.declare_parameter("progress_path", "").value))

        # Don't start the world before the graph can hear it: commands sent before discovery
        # completes would be lost, and the run would not be the scenario. While waiting, the
        # world stands at t = 0 and says so on /clock (and, once every awaited subscriber is
        # there, its sensors), so that the command path can prove itself end to end: with
        # wait_for_command, the first thruster command that comes back (the answer to t = 0)
        # starts the clock.
        self.wait_for = parse_wait_for(self.declare_parameter("wait_for_subscribers", [""]).value)
        self.wait_for_command = bool(self.declare_parameter("wait_for_command", False).value)
        self.startup_timeout = declare_float(self, "startup_timeout", 20.0, minimum=0.0)
        self.got_command = False
        self.slips = 0
        self.warned_surface = False
        self.slipped = 0.0
        self.wall_start = 0.0
        self.started = False
        self.asked = False  # t = 0's sensors published with every awaited subscriber there
        self.finished = False
        self._publish_clock()
        self.get_logger().info(
            f"simulating {self.sim.vehicle.name} ({scenario.name}) dt={dt:g} s at "
            f"{rtf:g}x real time for {duration:g} s; /clock every {self.every_clock} step(s)"
        )

    def _sensor_publisher(self, msg_type: type, topic: str) -> Any:
        if self.world is not None:
            return self.world.publisher(msg_type, topic)
        return self.create_publisher(msg_type, topic, SENSOR)

    def _loop_subscription(self, msg_type: type, topic: str, handler: Any, qos: Any) -> None:
        # In sync the world counts a message before the gate may refuse it: a real sender's
        # bad message must not stall the round.
        handler = self.gate.wrap(msg_type, topic, handler)
        if self.world is not None:
            self.world.subscribe(msg_type, topic, handler)
        else:
            self.create_subscription(msg_type, topic, handler, qos)

    # -- callbacks: translate, call the core, publish ---------------------------------------

    def _on_supervisor(self, msg: SupervisorStatus) -> None:
        self.mode = str(msg.mode)

    def _on_thruster_command(self, msg: ThrusterCommand) -> None:
        if tuple(msg.name) != self.sim.thruster_names:
            self.rejected_commands += 1
            self.get_logger().warning(
                f"thruster_command.name: expected {list(self.sim.thruster_names)}, got "
                f"{list(msg.name)}; ignored",
                throttle_duration_sec=5.0,
            )
            return
        limits = [(t.max_reverse, t.max_forward) for t in self.sim.vehicle.thrusters]
        refusal = thrust_problem("/vehicle/thruster_command", list(msg.thrust), limits)
        if refusal is not None:
            # The drives ignore a corrupt frame and keep the last good one (their failsafe
            # stops them if no good one follows); the interpreter never sends such a command.
            self.rejected_commands += 1
            self.gate.refuse("/vehicle/thruster_command", refusal)
            return
        try:
            self.sim.command_thrusters(np.asarray(msg.thrust), np.asarray(msg.angle))
        except ConfigError as exc:
            self.rejected_commands += 1
            self.get_logger().warning(f"{exc}; ignored", throttle_duration_sec=5.0)
            return
        self.applied_seq = msg.body_seq
        self.got_command = True
        self.held_angle = np.asarray(msg.angle, dtype=np.float64)
        line = self.drives.command(self.sim.step_count * self.dt_ns)
        if line is not None:
            self.get_logger().info(line)

    def _step(self) -> None:
        """One physics step, after the drives' failsafe has had its say."""
        line = self.drives.check(self.sim.step_count * self.dt_ns)
        if line is not None:
            # The drives cut their own output; the props spin down with their time constants,
            # the steering holds where it was.
            self.sim.command_thrusters(np.zeros(len(self.held_angle)), self.held_angle)
            self.get_logger().warning(line)
        self.sim.step()

    def _on_sonar_angle(self, name: str, msg: Float64) -> None:
        if math.isfinite(msg.data):
            self.sonar_angle[name] = float(msg.data)

    def _ready(self) -> bool:
        """True once the graph is listening (or the wait timed out); holds the world at t=0."""
        if self.started:
            return True
        now = time.monotonic()
        if self.wall_start == 0.0:
            self.wall_start = now
        missing = {t: n for t, n in self.wait_for.items() if self.count_subscribers(t) < n}
        ready = not missing and (self.got_command or not self.wait_for_command)
        if not ready and now - self.wall_start > self.startup_timeout:
            self.get_logger().warning(
                f"starting without the graph after {self.startup_timeout:g} s: "
                f"too few subscribers on {sorted(missing) or 'no topic'}, "
                f"{'a' if self.got_command else 'no'} thruster command"
            )
            ready = True
        if not ready:
            self._publish_clock()
            if not missing:
                # The first command is asked for (t = 0's sensors) only once everyone awaited
                # listens: the surface answers at once, and a recorder not yet subscribed
                # would lack its answers (fault campaign: the bag short of 6 commands).
                self._publish_sensors()
                self.asked = True
            return False
        if not self.asked:
            # t = 0 is heard by everyone once, even when nothing had to be asked for (an open
            # loop run's bag began at 0.02 s: a two-view GIF a frame short).
            self._publish_sensors()
        self.started = True
        self.wall_start = time.monotonic()
        return True

    def run(self) -> None:
        """Step the world until the scenario's end (or shutdown), then log where it ended."""
        if self.world is not None:
            self.run_sync(self.world)
        else:
            spin(self, done=lambda: self.finished, timeout=self.advance)
        self.progress.write(self._snapshot())
        if self.finished:
            x = self.sim.state
            self.get_logger().info(
                f"scenario finished at t={self.sim.t:.3f} s: position NED "
                f"[{x[0]:.3f}, {x[1]:.3f}, {x[2]:.3f}] m, euler "
                f"[{math.degrees(x[3]):.2f}, {math.degrees(x[4]):.2f}, "
                f"{math.degrees(x[5]):.2f}] deg; "
                + (
                    f"{self.rounds} sync rounds, {self.sim.t / self._wall_elapsed():.1f}x real time"
                    if self.sync
                    else f"slipped {self.slipped:.3f} s of wall time in {self.slips} stall(s)"
                )
            )

    def _wall_elapsed(self) -> float:
        return max(1e-9, time.monotonic() - self.wall_start) if self.wall_start else 1e-9

    def _snapshot(self) -> Snapshot:
        """Where the run is, for run.sh's progress line."""
        return Snapshot(
            t=self.sim.t,
            duration=self.duration,
            speed=self.sim.t / self._wall_elapsed() if self.started else 0.0,
            pacing=self.pacing.value,
            mode=self.mode,
            slip=self.slipped,
            slowest=self.slowest,
            rounds=self.rounds,
        )

    # -- sync pacing --------------------------------------------------------------------------

    def run_sync(self, world: WorldSync) -> None:
        """Step the world in rounds: at each, wait until every participant is done with it.

        Before the first round the world stands at t = 0 (publishing only /clock) until every
        required participant has joined and every loop reader is matched, so that nothing of
        the first round is lost to discovery; the recorder's ``wait_for_subscribers`` too.
        """
        executor = make_executor(self)
        dt_ns = round(self.sim.dt * 1e9)
        end_ns = round(self.duration * 1e9) if self.duration > 0.0 else 2**62
        if not self._sync_start(world, executor):
            return
        self.started = True
        self.wall_start = time.monotonic()
        self._publish_clock()
        self._publish_sensors()
        world.open(0)
        last_progress = time.monotonic()
        while not self._stopped():
            while not world.closed():
                if self._stopped():
                    return
                executor.spin_once(timeout_sec=0.05)
                self.slowest = world.ledger.slowest() or self.slowest
            self.rounds += 1
            stop_ns = world.next_stop(dt_ns, end_ns)
            step_ns = self.sim.step_count * dt_ns
            if step_ns >= end_ns:
                self.finished = True
                return
            while step_ns < stop_ns:
                self._pace_ceiling(executor)
                self._step()
                step_ns += dt_ns
                if self.sim.state[2] < 0.0 and not self.warned_surface:
                    self._warn_surface()
                now = time.monotonic()
                if step_ns == stop_ns:
                    # /clock at the rounds only: between two, nobody of the loop acts, and every
                    # node on sim time wakes on each tick (2 callbacks each: its own and its
                    # time source's), which was most of the CPU of a round.
                    self._publish_clock()
                self._publish_sensors()
                if now - last_progress >= PROGRESS_PERIOD:
                    last_progress = now
                    self.progress.write(self._snapshot())
                    executor.spin_once(timeout_sec=0.0)  # keep the inbound queues drained
                    # A world nobody waits for (every participant gone, no end) steps here
                    # for ever: a stop must still end it (found by the fault campaign).
                    if self._stopped():
                        return
            if step_ns >= end_ns:
                self.finished = True
                return
            world.open(step_ns)

    def _stopped(self) -> bool:
        return not rclpy.ok(context=self.context) or shell.stop_requested()

    def _pace_ceiling(self, executor: Any) -> None:
        """In sync with a real-time factor: never run ahead of the wall clock (but never slip:
        the world only waits)."""
        if self.rtf <= 0.0:
            return
        due = self.wall_start + (self.sim.step_count + 1) * self.sim.dt / self.rtf
        wait = due - time.monotonic()
        if wait > 0.0:
            executor.spin_once(timeout_sec=wait)

    def _sync_start(self, world: WorldSync, executor: Any) -> bool:
        """Hold t = 0 until the graph is there; False if stopped meanwhile."""
        start = time.monotonic()
        warned = False
        while not self._stopped():
            missing = world.start_missing()
            missing += [
                f"{t}: {self.count_subscribers(t)} of {n} subscriber(s)"
                for t, n in self.wait_for.items() if self.count_subscribers(t) < n
            ]  # fmt: skip
            if not missing:
                return True
            if not warned and time.monotonic() - start > self.startup_timeout:
                warned = True
                self.get_logger().warning(
                    f"sync: still waiting for the graph after {self.startup_timeout:g} s: {missing}"
                )
            self._publish_clock()
            executor.spin_once(timeout_sec=WAIT_POLL)
        return False

    def advance(self) -> float:
        """Run the physics steps that are due by the wall clock; seconds until the next one.

        Not a timer callback: an always-ready timer (the world behind schedule at a high
        real-time factor) is served before subscriptions by rclpy's executor and would starve
        the thruster commands. ``main`` alternates this with serving callbacks instead.
        """
        if not self._ready():
            return WAIT_POLL
        target = int((time.monotonic() - self.wall_start) * self.rtf / self.sim.dt)
        behind = target - self.sim.step_count
        if behind > SLIP_STEPS:
            # Far behind means the process (or the whole VM) was frozen; so were the other
            # nodes. Racing to catch up would run the world ahead of its commands, so slip:
            # the lost wall time is dropped and the real-time factor is a target, not a debt.
            slip = (behind - 1) * self.sim.dt / self.rtf
            self.wall_start += slip
            self.slipped += slip
            self.slips += 1
            behind = 1
        for _ in range(min(MAX_CATCH_UP_STEPS, behind)):
            if self.duration > 0.0 and self.sim.t >= self.duration - 1e-9:
                self.finished = True
                return 0.0
            self._step()
            if self.sim.state[2] < 0.0 and not self.warned_surface:
                self._warn_surface()
            if self.sim.step_count % self.every_clock == 0:
                self._publish_clock()
            self._publish_sensors()
        now = time.monotonic()
        if now - self.last_progress >= PROGRESS_PERIOD:
            self.last_progress = now
            self.progress.write(self._snapshot())
        due = self.wall_start + (self.sim.step_count + 1) * self.sim.dt / self.rtf
        return max(0.0, due - now)

    def _warn_surface(self) -> None:
        # The model has no free surface (DESIGN §3: buoyancy acts at any depth): a vehicle
        # left without thrust and positively buoyant (manual after a fallback) rises through
        # z = 0 and on. Say so once, plainly, rather than publish a depth < 0 in silence.
        self.warned_surface = True
        self.get_logger().warning(
            f"the vehicle is above the sea surface at t={self.sim.t:.3f} s (z = "
            f"{self.sim.state[2]:.3f} m): the model has no free surface, the run goes on as if "
            "the water went on above it"
        )

    # -- publishing --------------------------------------------------------------------------

    def _stamp(self) -> Any:
        return ns_to_stamp(self.sim.step_count * round(self.sim.dt * 1e9))

    def _publish_clock(self) -> None:
        msg = Clock()
        msg.clock = self._stamp()
        self.pub_clock.publish(msg)

    def _publish_sensors(self) -> None:
        k = self.sim.step_count
        state = self.sim.state
        stamp = self._stamp()
        if self.sensor_faults:
            for line in self.sensor_faults.events(k * self.dt_ns):
                self.get_logger().warning(line)
        if k % self.every_imu == 0:
            imu = Imu()
            imu.header.stamp = stamp
            imu.header.frame_id = "base_link_frd"
            qx, qy, qz, qw = euler_to_quaternion(state[3:6])
            imu.orientation.x, imu.orientation.y = float(qx), float(qy)
            imu.orientation.z, imu.orientation.w = float(qz), float(qw)
            imu.angular_velocity.x = float(state[9])
            imu.angular_velocity.y = float(state[10])
            imu.angular_velocity.z = float(state[11])
            imu.linear_acceleration_covariance[0] = -1.0  # not measured
            self.pub_imu.publish(imu)
        if k % self.every_depth == 0:
            depth = Depth()
            depth.header.stamp = stamp
            depth.header.frame_id = "map_ned"
            depth.depth = float(state[2])
            self.pub_depth.publish(depth)
        if self.fix.is_due(k):
            fix = PointStamped()
            fix.header.stamp = stamp
            fix.header.frame_id = "map_ned"
            noisy = self.fix.measure(k, state)
            fix.point.x, fix.point.y, fix.point.z = (float(v) for v in noisy)
            self.pub_fix.publish(fix)
        for spec, every, pub in self.sonars:
            if k % every == 0:
                self._publish_sonar(spec, pub, stamp)
        if k % self.every_state == 0:
            self._publish_state(stamp)

    def _publish_sonar(self, spec: SonarSpec, pub: object, stamp: object) -> None:
        if spec.steerable:
            angle = self.sonar_angle[spec.name]
            reading = self._faulty(spec, self.sim.sonar(spec, angle=angle))
            ping = SonarPing()
            ping.header.stamp = stamp
            ping.header.frame_id = "base_link_frd"
            ping.sonar = spec.name
            ping.angle = float(reading.angle)
            ping.range = float(reading.range)
            ping.max_range = float(spec.max_range)
            ping.valid = bool(reading.valid)
            ping.trusted = bool(reading.trusted)
            pub.publish(ping)  # type: ignore[attr-defined]
            return
        reading = self._faulty(spec, self.sim.sonar(spec))
        msg = Range()
        msg.header.stamp = stamp
        msg.header.frame_id = f"sonar_{spec.name}"
        msg.radiation_type = Range.ULTRASOUND
        msg.field_of_view = float(spec.field_of_view)
        msg.min_range = float(spec.min_range)
        msg.max_range = float(spec.max_range)
        # sensor_msgs/Range: +Inf means nothing detected within max_range.
        msg.range = range_message_value(reading.range, reading.valid)
        pub.publish(msg)  # type: ignore[attr-defined]

    def _faulty(self, spec: SonarSpec, reading: SonarReading) -> SonarReading:
        """The reading as the sonar reports it, its faults (``sensor_faults``) applied."""
        if not self.sensor_faults:
            return reading
        t_ns = self.sim.step_count * self.dt_ns
        return self.sensor_faults.apply(spec.name, t_ns, reading, spec.max_range)

    def _publish_state(self, stamp: object) -> None:
        sample = self.sim.sample()
        msg = VehicleState()
        msg.header.stamp = stamp
        msg.header.frame_id = "map_ned"
        msg.position = [float(v) for v in sample.state[0:3]]
        msg.euler = [float(v) for v in sample.state[3:6]]
        msg.velocity = [float(v) for v in sample.state[6:12]]
        msg.thrust_wrench = [float(v) for v in sample.thrust_wrench]
        msg.thrust = [float(v) for v in self.sim.thrusters.thrust]
        msg.angle = [float(v) for v in self.sim.thrusters.angle]
        msg.applied_body_seq = int(self.applied_seq)
        msg.altitude = self.sim.altitude()
        msg.current = [float(v) for v in sample.current]
        self.pub_state.publish(msg)


def main(args: list[str] | None = None) -> int:
    """Run the simulator until its scenario's duration (0: until stopped)."""
    return run_node("simulator", SimulatorNode, SimulatorNode.run, args=args)


if __name__ == "__main__":
    sys.exit(main())
