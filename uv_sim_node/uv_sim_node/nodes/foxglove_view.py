"""``foxglove_view``: the running graph in the Foxglove app, over Foxglove's WebSocket protocol.

Serves ``ws://HOST:PORT`` (default 127.0.0.1:8765; it listens beyond this machine only when
``host`` says so) with the Foxglove SDK's server:

- ``/view/scene`` (foxglove.SceneUpdate): the hull to scale in ``base_link_frd``, each
  thruster's thrust as an arrow scaled by its level, each sonar beam from its mount to its
  echo (green) or to max range (red), the track, the set point or wanted clearance;
  ``/view/terrain`` (foxglove.SceneUpdate): the bottom as a surface, sent to each new
  subscriber; ``/view/tf`` (foxglove.FrameTransforms): ``map`` -> ``map_ned`` ->
  ``base_link_frd`` at every ``/sim/state``. All stamped in sim time (core/foxglove_view.py).
- every topic of the graph under its own name, its CDR bytes relayed untouched with its
  ``ros2msg`` schema: what a user plots (``/sim/state.euler[1]``, ``/vehicle/depth.depth``,
  ``/surface/supervisor/status.mode``, ...).
- the server's time is the graph's ``/clock``.

**Costs nothing when nobody looks.** The node subscribes to a graph topic only while a client
subscribes to a channel that needs it (the scene's inputs while the scene or the transforms
are watched, a relayed topic while it is watched); with no client it has no subscription at
all and only looks up the graph's topics every ``discovery_period``. It publishes nothing on
ROS and takes no part in sync pacing, so it never holds the world; its subscriptions keep the
newest ``depth`` messages (a viewer that falls behind drops old ones, the world never waits).
The scene goes out at most ``scene_rate`` times a second of wall time (the transforms with
every state).

Parameters: ``scenario`` (the run's: its vehicle and terrain), ``host``, ``port`` (0: any free
port, logged), ``scene_rate`` (Hz wall), ``terrain_half_width`` (m), ``discovery_period`` (s
wall), ``exclude`` (topic globs not relayed; default the sync protocol's), ``depth``.
A port that is taken or a bad parameter: one line naming it, exit 2.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import foxglove
from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
from foxglove.websocket import Capability, ServerListener
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from uv_sim_node.core.bags import TopicFilter, ensure_type, recording_qos, typestore
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.foxglove_view import (
    SCENE_TOPIC,
    TERRAIN_TOPIC,
    TF_TOPIC,
    ViewModel,
    ros2_schema,
)
from uv_sim_node.core.scene import SceneParams
from uv_sim_node.core.stamps import stamp_ns
from uv_sim_node.core.terrain import load_terrain
from uv_sim_node.core.vehicle import load_vehicle
from uv_sim_node.nodes.bag_recorder import declare_strings, offered
from uv_sim_node.nodes.link import message_class
from uv_sim_node.nodes.shell import declare_float, declare_int, declare_scenario, run_node, spin

HOUSEKEEPING = 0.1  # s wall between checks of who watches what
TRACK_PERIOD = 1.0  # s wall between two tracks in the scene (it grows; the app keeps the last)
EXCLUDE = ("/sync/*", "/parameter_events")  # bookkeeping: nothing to plot


class _Listener(ServerListener):
    """The server's callbacks (its own thread): a new terrain subscriber gets the terrain."""

    def __init__(self) -> None:
        self.terrain_due = False

    def on_subscribe(self, client: Any, channel: Any) -> None:
        if channel.topic == TERRAIN_TOPIC:
            self.terrain_due = True  # a flag: the node's thread sends it


class FoxgloveViewNode(Node):
    """The graph's topics to Foxglove channels, and the scene built from them."""

    def __init__(self) -> None:
        super().__init__("foxglove_view")
        scenario = declare_scenario(self)
        host = str(self.declare_parameter("host", "127.0.0.1").value)
        port = declare_int(self, "port", 8765, minimum=0)
        if port > 65535:
            raise ConfigError("port", "must be <= 65535", port)
        self.scene_period = 1.0 / declare_float(self, "scene_rate", 20.0, minimum=0.0, strict=True)
        half_width = declare_float(self, "terrain_half_width", 15.0, minimum=0.0, strict=True)
        self.discovery_period = declare_float(
            self, "discovery_period", 1.0, minimum=0.0, strict=True
        )
        self.depth = declare_int(self, "depth", 50, minimum=1)
        self.filter = TopicFilter((), declare_strings(self, "exclude") or EXCLUDE)
        terrain = load_terrain(scenario.terrain) if scenario.terrain else None
        self.model = ViewModel(
            load_vehicle(scenario.vehicle), terrain, SceneParams(terrain_half_width=half_width)
        )
        self.store = typestore()
        self.fox = foxglove.Context()
        self.scene_ch = SceneUpdateChannel(SCENE_TOPIC, context=self.fox)
        self.terrain_ch = SceneUpdateChannel(TERRAIN_TOPIC, context=self.fox)
        self.tf_ch = FrameTransformsChannel(TF_TOPIC, context=self.fox)
        self.listener = _Listener()
        try:
            self.server = foxglove.start_server(
                name="uv-sim foxglove_view", host=host, port=port,
                capabilities=[Capability.Time], server_listener=self.listener,
                supported_encodings=["cdr"], context=self.fox,
            )  # fmt: skip
        except RuntimeError as exc:
            # The SDK says "Failed to bind port: <the OS's reason>"; a port in use is the
            # port's fault, anything else (no such name, not this machine's address) the host's.
            reason = str(exc).split(": ", 2)[-1]
            field, value = ("port", port) if "in use" in reason else ("host", host)
            raise ConfigError(field, f"cannot serve on {host}:{port}: {reason}", value) from None
        self.relays: dict[str, foxglove.Channel] = {}
        self.relay_subs: dict[str, Any] = {}
        self.skipped: set[str] = set()
        self.scene_subs: list[Any] = []
        self.clock_sub: Any = None
        self.sim_ns = 0
        self.next_scene = 0.0
        self.next_track = 0.0
        self.next_housekeeping = 0.0
        self.next_discovery = 0.0
        self.scenes = 0
        self.get_logger().info(
            f"serving ws://{host}:{self.server.port} for the Foxglove app "
            f"({scenario.name}: {self.model.vehicle.name}, terrain {scenario.terrain or 'none'})"
        )

    # -- who watches what ---------------------------------------------------------------------

    def housekeeping(self) -> bool:
        """Between callbacks: discovery, and subscriptions to what clients watch; never done."""
        now = time.monotonic()
        if now < self.next_housekeeping:
            return False
        self.next_housekeeping = now + HOUSEKEEPING
        if now >= self.next_discovery:
            self.next_discovery = now + self.discovery_period
            self._discover()
        relays = self._follow_relays()
        scene = self._follow_scene()
        self._follow_clock(scene or relays or self.terrain_ch.has_sinks())
        if self.listener.terrain_due:
            self.listener.terrain_due = False
            self._send_terrain()
        return False

    def _follow_relays(self) -> bool:
        """A raw subscription per relayed topic while a client watches it; True if any."""
        for topic, channel in self.relays.items():
            watched = channel.has_sinks()
            if watched and topic not in self.relay_subs:
                self._relay(topic, channel)
            elif not watched and topic in self.relay_subs:
                self.destroy_subscription(self.relay_subs.pop(topic))
        return bool(self.relay_subs)

    def _follow_scene(self) -> bool:
        """The scene's inputs subscribed while the scene or the transforms are watched."""
        scene = self.scene_ch.has_sinks() or self.tf_ch.has_sinks()
        if scene and not self.scene_subs:
            self._subscribe_scene()
        elif not scene and self.scene_subs:
            for sub in self.scene_subs:
                self.destroy_subscription(sub)
            self.scene_subs = []
        return scene

    def _follow_clock(self, watched: bool) -> None:
        """/clock (the server's time and the relays' log times) while anything is watched."""
        if watched and self.clock_sub is None:
            self.clock_sub = self.create_subscription(Clock, "/clock", self._on_clock, 1)
        elif not watched and self.clock_sub is not None:
            self.destroy_subscription(self.clock_sub)
            self.clock_sub = None

    def _send_terrain(self) -> None:
        update = self.model.terrain_update(self.sim_ns)
        if update is not None:
            self.terrain_ch.log(update, log_time=self.sim_ns)

    def _discover(self) -> None:
        """A Foxglove channel for every published topic of the graph not seen yet."""
        for name, types in self.get_topic_names_and_types():
            if name in self.relays or name in self.skipped or not self.filter.selects(name):
                continue
            if name.startswith("/view/") or self.count_publishers(name) == 0:
                continue
            msgtype = types[0]
            if not ensure_type(self.store, msgtype):
                self.skipped.add(name)
                self.get_logger().warning(f"not relaying {name}: unknown type {msgtype}")
                continue
            self.relays[name] = foxglove.Channel(
                name, schema=ros2_schema(self.store, msgtype), message_encoding="cdr",
                context=self.fox,
            )  # fmt: skip

    def _qos(self, topic: str) -> QoSProfile:
        """Reliable and transient local only if every publisher offers it (a latched status
        is then heard at once); the newest ``depth`` messages kept."""
        match = recording_qos([offered(i) for i in self.get_publishers_info_by_topic(topic)])
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=self.depth,
            reliability=ReliabilityPolicy.RELIABLE if match.reliable
            else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if match.transient_local
            else DurabilityPolicy.VOLATILE,
        )  # fmt: skip

    def _relay(self, topic: str, channel: foxglove.Channel) -> None:
        msgtype = channel.schema_name() or ""
        self.relay_subs[topic] = self.create_subscription(
            message_class(msgtype), topic,
            lambda data, ch=channel: ch.log(data, log_time=self.sim_ns),
            self._qos(topic), raw=True,
        )  # fmt: skip

    def _subscribe_scene(self) -> None:
        for topic, msgtype in self.model.inputs.items():
            callback = self._on_state if topic == "/sim/state" else self._feeder(topic)
            self.scene_subs.append(
                self.create_subscription(message_class(msgtype), topic, callback, self._qos(topic))
            )
        self._send_terrain()

    # -- callbacks: translate, call the core, log ---------------------------------------------

    def _feeder(self, topic: str) -> Any:
        return lambda msg: self.model.feed(topic, msg)

    def _on_clock(self, msg: Clock) -> None:
        self.sim_ns = stamp_ns(msg.clock)
        self.server.broadcast_time(self.sim_ns)

    def _on_state(self, msg: Any) -> None:
        self.model.feed("/sim/state", msg)
        t_ns = stamp_ns(msg.header.stamp)
        transforms = self.model.transforms()
        if transforms is not None and self.tf_ch.has_sinks():
            self.tf_ch.log(transforms, log_time=t_ns)
        now = time.monotonic()
        if now >= self.next_scene and self.scene_ch.has_sinks():
            self.next_scene = now + self.scene_period
            track = now >= self.next_track
            if track:
                self.next_track = now + TRACK_PERIOD
            update = self.model.scene(track=track)
            if update is not None:
                self.scene_ch.log(update, log_time=t_ns)
                self.scenes += 1

    def destroy_node(self) -> None:
        """Stop the server (its clients see the connection close), then the node."""
        self.server.stop()
        self.get_logger().info(f"stopped: {self.scenes} scene updates sent")
        super().destroy_node()


def _run(node: FoxgloveViewNode) -> None:
    spin(node, done=node.housekeeping, timeout=lambda: HOUSEKEEPING)


def main(args: list[str] | None = None) -> int:
    """Serve the graph to Foxglove until stopped."""
    return run_node("foxglove_view", FoxgloveViewNode, _run, args=args)


if __name__ == "__main__":
    sys.exit(main())
