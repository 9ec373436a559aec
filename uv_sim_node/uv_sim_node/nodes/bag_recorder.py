"""``bag_record``: record every topic of the graph into a rosbag2 bag (MCAP) with sim-time stamps.

Topics are discovered every ``discovery_period`` (wall s) and subscribed raw (the CDR bytes as
they came, never deserialized), each with a QoS that matches all of its publishers (reliable
and transient-local only if every publisher offers it, so a latched topic's last message is
recorded too; see :func:`~uv_sim_node.core.bags.recording_qos`).

**Time.** A message's bag time is the stamp of the newest ``/clock`` received before it (0
before the first one): sim time at reception, the same as ``ros2 bag record --use-sim-time``.
A sensor message therefore carries a bag time up to one ``/clock`` period (one physics step at
1x, a few above real time, where /clock is capped at 250 Hz of wall time) before its header
stamp; the header stamps are in the messages, untouched.

**Start.** Once the nodes named in ``nodes`` are all in the graph, the list of published topics
has not changed for ``settle_time`` (wall s) and ``/clock`` (when published and selected) is
subscribed, the recorder subscribes to
``ready_topic`` (``/bag_recorder/ready``; nothing is published there): a simulator told to
wait for it (``wait_for_subscribers:=['/bag_recorder/ready=1', ...]``, as run.sh does) starts
the world only after the recorder listens to every topic of the graph. (Counting ``/clock``
subscribers cannot tell: a node under use_sim_time that also ticks on /clock has two. Without
``nodes``, a node that takes longer to start than ``settle_time`` would be missed.)

**Stop.** SIGINT or SIGTERM (run.sh's end of scenario, Ctrl-C) ends the spin loop; the recorder
then takes what is still queued (until ``drain_time`` of quiet, at most 1 s), closes the last
chunk and writes the MCAP summary and metadata.yaml: nothing that was received is lost. A
SIGKILL loses the chunk being filled, at most ``flush_period`` (wall s) of messages or
``chunk_size`` bytes, and leaves no metadata.yaml: ``bag_info --recover`` rebuilds the bag from
the complete chunks (docs/bags.md has the measurements).
"""

from __future__ import annotations

import sys
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Empty

from uv_sim_node.core.bags import (
    DEFAULT_CHUNK_SIZE,
    BagError,
    BagWriter,
    TopicFilter,
    clock_ns,
    make_qos,
    recording_qos,
    typestore,
)
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.nodes.link import message_class
from uv_sim_node.nodes.shell import declare_float, declare_int, make_executor, run_node, spin

CLOCK = "/clock"
READY = "/bag_recorder/ready"
MAX_DRAIN = 1.0  # s (wall): the longest a stop takes (a graph still publishing)


def declare_strings(node: Node, name: str) -> tuple[str, ...]:
    """A string-array parameter (``['']`` is the empty default) without empty entries."""
    value = node.declare_parameter(name, [""]).value
    if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
        raise ConfigError(name, "must be a list of strings", value)
    return tuple(v for v in value if v)


def offered(info: Any) -> Any:
    """An rclpy endpoint's QoS as a rosbags Qos (what the bag's metadata carries)."""
    qos = info.qos_profile
    return make_qos(
        reliable=qos.reliability == ReliabilityPolicy.RELIABLE,
        transient_local=qos.durability == DurabilityPolicy.TRANSIENT_LOCAL,
        depth=int(qos.depth),
    )


class BagRecorderNode(Node):
    """Discovers topics, subscribes raw, writes every message to the bag."""

    def __init__(self) -> None:
        super().__init__("bag_recorder")
        path = str(self.declare_parameter("path", "").value)
        if not path:
            path = f"bag-{datetime.now(UTC).strftime('%Y%m%d-%H%M%S')}"
        self.filter = TopicFilter(declare_strings(self, "topics"), declare_strings(self, "exclude"))
        self.discovery_period = declare_float(
            self, "discovery_period", 0.1, minimum=0.0, strict=True
        )
        self.settle_time = declare_float(self, "settle_time", 0.5, minimum=0.0)
        self.flush_period = declare_float(self, "flush_period", 1.0, minimum=0.0, strict=True)
        self.drain_time = declare_float(self, "drain_time", 0.2, minimum=0.0)
        chunk_size = declare_int(self, "chunk_size", DEFAULT_CHUNK_SIZE, minimum=1)
        self.depth = declare_int(self, "depth", 1000, minimum=1)
        self.ready_topic = str(self.declare_parameter("ready_topic", READY).value)
        self.ready: Any = None
        self.wait_nodes = declare_strings(self, "nodes")
        try:
            self.writer = BagWriter(
                path,
                store=typestore(),
                chunk_size=chunk_size,
                custom_data={
                    "time_base": "sim time: stamp of the newest /clock at reception",
                    "wall_start": datetime.now(UTC).isoformat(timespec="milliseconds"),
                    "recorder": "uv_sim_node bag_record",
                },
            )
        except BagError as exc:
            raise ConfigError("path", str(exc), path) from None
        self.path = Path(path)
        self.sim_ns = 0
        self.received = 0
        self.subs: dict[str, Any] = {}
        self.skipped: set[str] = set()
        self.published: frozenset[str] = frozenset()
        now = time.monotonic()
        self.changed_at = now
        self.next_discovery = now
        self.next_flush = now + self.flush_period
        self.get_logger().info(
            f"recording into {self.path} (mcap, chunks of {chunk_size} B, flushed every "
            f"{self.flush_period:g} s)"
        )
        self.discover()

    # -- discovery -----------------------------------------------------------------------------

    def discover(self) -> None:
        """Subscribe to every new selected topic that has a publisher (``/clock`` last)."""
        now = time.monotonic()
        topics = {
            name: types
            for name, types in self.get_topic_names_and_types()
            if self.count_publishers(name) > 0
        }
        if frozenset(topics) != self.published:
            self.published = frozenset(topics)
            self.changed_at = now
        for name, types in sorted(topics.items()):
            if name in self.subs or name in self.skipped or not self.filter.selects(name):
                continue
            self._subscribe(name, types)
        clock_wanted = CLOCK in topics and self.filter.selects(CLOCK) and CLOCK not in self.skipped
        present = set(self.get_node_names()) if self.wait_nodes else set()
        if self.wait_nodes and not present.issuperset(self.wait_nodes):
            self.changed_at = now  # settle only once every awaited node is there
        settled = now - self.changed_at >= self.settle_time and bool(self.subs)
        if self.ready is None and settled and (CLOCK in self.subs or not clock_wanted):
            # The recorder listens to the whole graph: say so to whoever waits for it.
            self.ready = self.create_subscription(Empty, self.ready_topic, lambda _: None, 1)
            self.get_logger().info(f"ready: listening to {len(self.subs)} topics")

    def _subscribe(self, name: str, types: list[str]) -> None:
        if len(types) != 1:
            self.get_logger().warning(f"{name}: {len(types)} types {types}; recording {types[0]}")
        msgtype = types[0]
        infos = self.get_publishers_info_by_topic(name)
        qos_list = [offered(i) for i in infos]
        try:
            cls = message_class(msgtype)
            self.writer.add_topic(name, msgtype, qos_list)
        except (ConfigError, BagError) as exc:
            self.skipped.add(name)
            self.get_logger().warning(f"not recording {name}: {exc}")
            return
        ours = self.writer.store.hash_rihs01(msgtype)
        theirs = {str(i.topic_type_hash) for i in infos} - {ours}
        if any(h.startswith("RIHS01_") for h in theirs):
            # A definition that differs from the graph's (an interface changed, not rebuilt):
            # the bag would describe its bytes wrongly.
            self.get_logger().warning(
                f"{name}: the graph's type hash {sorted(theirs)} differs from the typestore's "
                f"{ours} for {msgtype}; recording with the typestore's definition"
            )
        match = recording_qos(qos_list)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=self.depth,
            reliability=ReliabilityPolicy.RELIABLE
            if match.reliable
            else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL
            if match.transient_local
            else DurabilityPolicy.VOLATILE,
        )
        self.subs[name] = self.create_subscription(
            cls, name, lambda data, topic=name: self._on_message(topic, data), qos, raw=True
        )
        self.get_logger().info(
            f"recording {name} [{msgtype}] "
            f"({'reliable' if match.reliable else 'best effort'}"
            f"{', transient local' if match.transient_local else ''})"
        )

    # -- messages --------------------------------------------------------------------------------

    def _on_message(self, topic: str, data: bytes) -> None:
        if topic == CLOCK:
            try:
                self.sim_ns = clock_ns(data)
            except BagError as exc:
                self.get_logger().warning(f"{CLOCK}: {exc}", throttle_duration_sec=5.0)
        self.writer.write(topic, data, self.sim_ns)
        self.received += 1

    def housekeeping(self) -> bool:
        """Discovery and flushing on the wall clock, between callbacks; never 'done'."""
        now = time.monotonic()
        if now >= self.next_discovery:
            self.next_discovery = now + self.discovery_period
            self.discover()
        if now >= self.next_flush:
            self.next_flush = now + self.flush_period
            self.writer.flush()
        return False

    def drain(self) -> None:
        """Take what is still queued after a stop request: until ``drain_time`` of quiet."""
        executor = make_executor(self)
        end = time.monotonic() + MAX_DRAIN
        quiet_since = time.monotonic()
        last = self.received
        try:
            while time.monotonic() < end and time.monotonic() - quiet_since < self.drain_time:
                executor.spin_once(timeout_sec=0.02)
                if self.received != last:
                    last = self.received
                    quiet_since = time.monotonic()
        finally:
            executor.remove_node(self)
            executor.shutdown(timeout_sec=0.5)

    def close(self) -> None:
        self.writer.close()
        total = sum(self.writer.counts.values())
        self.get_logger().info(
            f"bag {self.path} closed: {total} messages on {len(self.writer.counts)} topics, "
            f"last sim time {self.sim_ns * 1e-9:.3f} s"
        )


def run(node: BagRecorderNode) -> None:
    """Record until SIGINT/SIGTERM, then drain the queues and close the bag (always)."""
    try:
        spin(node, done=node.housekeeping, timeout=lambda: 0.05)
        node.drain()
    finally:
        node.close()


def main(args: list[str] | None = None) -> int:
    """Record every (selected) topic until stopped."""
    return run_node("bag_record", BagRecorderNode, run, args=args)


if __name__ == "__main__":
    sys.exit(main())
