"""The console's ``status`` display: a node that listens to the surface side and draws it live.

It subscribes to the topics a console reads (docs/supervision.md, "Status topics a console
reads"), keeps the newest value of each as plain data, and every refresh (wall time, a few
times a second) builds a :class:`~uv_control_nodes.core.console_view.Snapshot` and hands it to
rich's :class:`~rich.live.Live` on the alternate screen. Sonar topics are found as they appear.

Topics:
    sub /clock, /surface/supervisor/status (latched), /surface/{orientation,position}/status,
        /surface/bottom_follow/status, /surface/alvin_autopilot/status, /link/status,
        /surface/interpreter/status, /surface/imu, /surface/depth, /surface/position_fix,
        /surface/sonar/<name>, /surface/sonar_ping/<name>, /vehicle/thruster_command
"""

from __future__ import annotations

import math
import os
import signal
import sys
import time
from collections.abc import Callable
from typing import Any

import rclpy
from geometry_msgs.msg import PointStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rich.console import Console
from rich.live import Live
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, Range

from uv_control_nodes.core.console_model import (
    CONSOLE_PREFIX,
    TALKERS,
    RateWindow,
    altitude,
    identify_vehicle,
    is_console,
    stale_threshold,
    thruster_fraction,
)
from uv_control_nodes.core.console_view import (
    AlvinView,
    BottomFollowView,
    ControllerView,
    InterpreterView,
    LinkView,
    Snapshot,
    SonarView,
    SupervisorView,
    TalkerView,
    ThrusterView,
    render,
)
from uv_msgs.msg import (
    AutopilotStatus,
    BottomFollowStatus,
    ControllerStatus,
    Depth,
    InterpreterStatus,
    LinkStatus,
    SonarPing,
    SupervisorStatus,
    ThrusterCommand,
)
from uv_sim_node.core.errors import ConfigError, ModelError
from uv_sim_node.core.kinematics import quaternion_to_euler
from uv_sim_node.core.vehicle import VehicleParams, load_vehicle, shipped_vehicles
from uv_sim_node.nodes.convert import stamp_s
from uv_sim_node.nodes.shell import LATCHED

# A monitor must never hold a publisher back: best effort, newest only, for the fast streams.
FAST = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT
)
STATUS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE
)
SONAR_PREFIXES = ("/surface/sonar/", "/surface/sonar_ping/")
TOPIC_SCAN_PERIOD = 1.0  # s wall between looks for new sonar topics


def domain_id() -> str:
    """The ROS domain this process joins (rclpy reads the same variable)."""
    return os.environ.get("ROS_DOMAIN_ID", "") or "0"


class ConsoleNode(Node):
    """Keeps the newest word of every surface topic and makes snapshots of them."""

    def __init__(self, *, vehicle: VehicleParams | None = None, stale_after: float = 3.0) -> None:
        super().__init__(f"{CONSOLE_PREFIX}{os.getpid()}")
        self.started = time.monotonic()
        self.stale_after = stale_after
        self.heard: dict[str, float] = {}  # topic -> wall time of its last message
        self.latest: dict[str, Any] = {}
        self.sonar_msgs: dict[str, Any] = {}
        self.rtf = RateWindow(2.0)
        self.vehicle = vehicle
        self.vehicle_fixed = vehicle is not None
        self._next_scan = 0.0
        self.sonar_topics: set[str] = set()
        self._identified_by: list[str] | None = None
        topics: list[tuple[Any, str, QoSProfile]] = [
            (Clock, "/clock", FAST),
            (SupervisorStatus, "/surface/supervisor/status", LATCHED),
            (ControllerStatus, "/surface/orientation/status", STATUS),
            (ControllerStatus, "/surface/position/status", STATUS),
            (BottomFollowStatus, "/surface/bottom_follow/status", STATUS),
            (AutopilotStatus, "/surface/alvin_autopilot/status", STATUS),
            (LinkStatus, "/link/status", STATUS),
            (InterpreterStatus, "/surface/interpreter/status", STATUS),
            (Imu, "/surface/imu", FAST),
            (Depth, "/surface/depth", FAST),
            (PointStamped, "/surface/position_fix", FAST),
            (ThrusterCommand, "/vehicle/thruster_command", FAST),
        ]
        for msg_type, topic, qos in topics:
            self.create_subscription(msg_type, topic, self._keeper(topic), qos)
        self._listen_to_vehicle_sonars()

    def _keeper(self, topic: str) -> Callable[[Any], None]:
        def keep(msg: Any) -> None:
            now = time.monotonic()
            self.heard[topic] = now
            self.latest[topic] = msg
            if topic == "/clock":
                self.rtf.add(now, stamp_s(msg.clock))
            elif topic == "/vehicle/thruster_command" and not self.vehicle_fixed:
                self._identify(list(msg.name))
            elif topic.startswith(SONAR_PREFIXES):
                self.sonar_msgs[topic] = msg

        return keep

    def _identify(self, names: list[str]) -> None:
        if names == self._identified_by:
            return  # looked up once per set of names (a command comes at 20-100 Hz)
        self._identified_by = names
        loaded: list[VehicleParams] = []
        for name in shipped_vehicles():
            try:
                loaded.append(load_vehicle(name))
            except ConfigError:
                continue
        found = identify_vehicle(names, [(v.name, v.thrusters) for v in loaded])
        self.vehicle = next((v for v in loaded if v.name == found), None)
        self._listen_to_vehicle_sonars()

    def scan_topics(self) -> None:
        """Subscribe to sonar topics that have appeared since the last look."""
        now = time.monotonic()
        if now < self._next_scan:
            return
        self._next_scan = now + TOPIC_SCAN_PERIOD
        for name, types in self.get_topic_names_and_types():
            if name.startswith(SONAR_PREFIXES):
                steerable = name.startswith("/surface/sonar_ping/")
                if any(t.endswith(SonarPing.__name__ if steerable else "/Range") for t in types):
                    self._listen_to_sonar(name, steerable=steerable)

    def _listen_to_sonar(self, topic: str, *, steerable: bool) -> None:
        if topic in self.sonar_topics:
            return
        self.sonar_topics.add(topic)
        msg_type = SonarPing if steerable else Range
        self.create_subscription(msg_type, topic, self._keeper(topic), FAST)

    def _listen_to_vehicle_sonars(self) -> None:
        """The vehicle file names its sonars: listen at once, before discovery shows them."""
        for spec in () if self.vehicle is None else self.vehicle.sonars:
            prefix = SONAR_PREFIXES[1] if spec.steerable else SONAR_PREFIXES[0]
            self._listen_to_sonar(prefix + spec.name, steerable=spec.steerable)

    def snapshot(self) -> Snapshot:
        """What the graph last said, for the view."""
        now = time.monotonic()
        latest = self.latest
        nodes = tuple(sorted(n for n in self.get_node_names() if not is_console(n)))
        clock = latest.get("/clock")
        rtf = self.rtf.rate()
        stale = stale_threshold(self.stale_after, rtf)
        return Snapshot(
            domain=domain_id(),
            wall_clock=time.strftime("%H:%M:%S UTC", time.gmtime()),
            uptime=now - self.started,
            stale_after=stale,
            graph_nodes=nodes,
            sim_time=None if clock is None else stamp_s(clock.clock),
            clock_age=self._age("/clock", now),
            rtf=rtf,
            vehicle=None if self.vehicle is None else self.vehicle.name,
            supervisor=_supervisor(latest.get("/surface/supervisor/status")),
            attitude=_attitude(latest.get("/surface/imu")),
            yaw_rate=_yaw_rate(latest.get("/surface/imu")),
            orientation=_controller(latest.get("/surface/orientation/status"), "orientation"),
            position=_controller(latest.get("/surface/position/status"), "position"),
            position_fix=_point(latest.get("/surface/position_fix")),
            depth=None if "/surface/depth" not in latest else float(latest["/surface/depth"].depth),
            altitude=self._altitude(),
            thrusters=self._thrusters(latest.get("/vehicle/thruster_command")),
            interpreter=_interpreter(latest.get("/surface/interpreter/status")),
            link=_link(latest.get("/link/status")),
            sonars=self._sonars(),
            bottom_follow=_bottom_follow(latest.get("/surface/bottom_follow/status")),
            alvin=_alvin(latest.get("/surface/alvin_autopilot/status")),
            talkers=tuple(
                TalkerView(node, topic, self._age(topic, now), node in nodes)
                for node, topic in TALKERS
                if topic in self.heard or node in nodes
            ),
        )

    def _age(self, topic: str, now: float) -> float | None:
        wall = self.heard.get(topic)
        return None if wall is None or not math.isfinite(wall) else now - wall

    def _thrusters(self, msg: Any) -> tuple[ThrusterView, ...]:
        if msg is None:
            return ()
        specs = {} if self.vehicle is None else {t.name: t for t in self.vehicle.thrusters}
        angles = list(msg.angle)
        return tuple(
            ThrusterView(
                name,
                thruster_fraction(float(thrust), specs.get(name)),
                float(thrust),
                float(angles[i]) if i < len(angles) else 0.0,
            )
            for i, (name, thrust) in enumerate(zip(msg.name, msg.thrust, strict=False))
        )

    def _sonars(self) -> tuple[SonarView, ...]:
        out = []
        for topic in sorted(self.sonar_msgs):
            msg = self.sonar_msgs[topic]
            name = topic.rsplit("/", 1)[-1]
            if isinstance(msg, SonarPing):
                out.append(SonarView(name, float(msg.range), bool(msg.valid), float(msg.angle)))
            else:
                value = float(msg.range)
                valid = math.isfinite(value) and msg.min_range <= value <= msg.max_range
                out.append(SonarView(name, value, valid))
        return tuple(out)

    def _altitude(self) -> float | None:
        # Only from the downward sonars and where the vehicle file mounts them: the bottom
        # follower's clearance is hull to bottom, another quantity (it is on the status line).
        if self.vehicle is None:
            return None
        ranges = {s.name: (s.range, s.valid) for s in self._sonars() if s.angle is None}
        return altitude(ranges, self.vehicle.sonars)


def _supervisor(msg: Any) -> SupervisorView | None:
    if msg is None:
        return None
    return SupervisorView(
        mode=str(msg.mode),
        owner=str(msg.owner),
        available_modes=tuple(msg.available_modes),
        last_fallback_reason=str(msg.last_fallback_reason),
        last_fallback_time=float(msg.last_fallback_time),
        last_request=str(msg.last_request),
        sources=tuple(msg.sources),
        link_ok=bool(msg.link_ok),
    )


def _attitude(msg: Any) -> tuple[float, float, float] | None:
    if msg is None:
        return None
    q = msg.orientation
    try:
        phi, theta, psi = quaternion_to_euler([q.x, q.y, q.z, q.w])
    except ModelError:
        return None
    return (float(phi), float(theta), float(psi))


def _yaw_rate(msg: Any) -> float | None:
    return None if msg is None else float(msg.angular_velocity.z)


def _controller(msg: Any, name: str) -> ControllerView | None:
    if msg is None:
        return None
    pairs = tuple(zip(msg.active_axes, (float(v) for v in msg.setpoint), strict=False))
    return ControllerView(
        name=str(msg.name) or name,
        setpoint=pairs,
        saturated=bool(msg.saturated),
        trouble=bool(msg.trouble),
        reason=str(msg.reason),
    )


def _point(msg: Any) -> tuple[float, float, float] | None:
    if msg is None:
        return None
    return (float(msg.point.x), float(msg.point.y), float(msg.point.z))


def _interpreter(msg: Any) -> InterpreterView | None:
    if msg is None:
        return None
    return InterpreterView(
        str(msg.state), str(msg.reason), bool(msg.saturated), float(msg.scale), int(msg.rejected)
    )


def _link(msg: Any) -> LinkView | None:
    if msg is None:
        return None

    def pair(values: Any) -> tuple[int, int]:
        return (int(values[0]), int(values[1]))

    return LinkView(
        str(msg.mode),
        float(msg.delay),
        float(msg.range),
        pair(msg.queued),
        pair(msg.lost),
        pair(msg.dropped_queue),
    )


def _bottom_follow(msg: Any) -> BottomFollowView | None:
    if msg is None:
        return None
    return BottomFollowView(
        int(msg.terrain_type),
        float(msg.clearance),
        float(msg.distance_setpoint),
        float(msg.speed),
        float(msg.speed_setpoint),
        bool(msg.trouble),
        str(msg.reason),
    )


def _alvin(msg: Any) -> AlvinView | None:
    if msg is None:
        return None
    return AlvinView(
        float(msg.slope),
        float(msg.track_range),
        float(msg.wanted_range),
        bool(msg.track_valid),
        int(msg.vertical_command),
        bool(msg.trouble),
        str(msg.reason),
    )


_stop = False


def _request_stop(signum: int, frame: object) -> None:
    global _stop  # noqa: PLW0603  (the one process-wide stop flag)
    _stop = True


def run_status(
    *,
    refresh: float = 4.0,
    stale_after: float = 3.0,
    vehicle: str | None = None,
    once: float | None = None,
) -> int:
    """Draw the live display until Ctrl-C (or SIGTERM/SIGHUP); 0 on a clean stop.

    Args:
        refresh: Hz of wall time.
        stale_after: wall s of silence (at 1x real time) before a node "stopped talking".
        vehicle: a vehicle name or file for the thrusters' limits (default: found from the
            thruster names of /vehicle/thruster_command among the shipped vehicles).
        once: listen this many wall seconds, print one frame to stdout and return (no
            alternate screen; for pipes and logs).
    """
    console = Console()
    if once is None and not console.is_terminal:
        print(
            "console status: stdout is not a terminal: use --once S for one frame", file=sys.stderr
        )
        return 2
    try:
        params = None if vehicle is None else load_vehicle(vehicle)
    except ConfigError as exc:
        print(f"console status: error: --vehicle: {exc}", file=sys.stderr)
        return 2
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _request_stop)
    node = ConsoleNode(vehicle=params, stale_after=stale_after)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        if once is not None:
            _spin_for(node, executor, once)
            console.print(render(node.snapshot(), console.size.height))
            return 0
        period = 1.0 / refresh
        with Live(console=console, screen=True, auto_refresh=False) as live:
            next_draw = time.monotonic()
            while not _stop and rclpy.ok(context=node.context):
                executor.spin_once(timeout_sec=max(0.0, next_draw - time.monotonic()))
                now = time.monotonic()
                if now >= next_draw:
                    node.scan_topics()
                    live.update(render(node.snapshot(), console.size.height), refresh=True)
                    next_draw = max(next_draw + period, now)
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _spin_for(node: ConsoleNode, executor: SingleThreadedExecutor, seconds: float) -> None:
    end = time.monotonic() + seconds
    while not _stop and time.monotonic() < end:
        node.scan_topics()
        executor.spin_once(timeout_sec=0.05)


if __name__ == "__main__":
    sys.exit(run_status())
