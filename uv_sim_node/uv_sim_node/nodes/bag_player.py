"""``bag_play``: play a bag into a graph, paced on the wall clock, publishing ``/clock`` from it.

Every message is published raw (its recorded CDR bytes) with its recorded type at
``wall_start + (t - t_first) / rate``, ``t`` its bag time (sim time, see ``bag_record``), so a
node under ``use_sim_time`` re-runs against the recorded data: ``/clock`` comes from the bag's
own ``/clock`` messages (or, for a bag without them, is made from the bag times at
``clock_rate`` Hz). The pacing is the wall clock (``time.monotonic``), not a sim-time timer.

Parameters: ``bag`` (the bag directory), ``rate`` (playback speed factor, > 0), ``topics``
(names or globs to play, default all; ``/clock`` is played whenever ``clock`` is true),
``exclude``, ``remap`` (``['/from:=/to', ...]``), ``clock`` (publish /clock, default true),
``wait_for_subscribers`` (``['/topic=N', ...]``: hold the start until they listen, at most
``startup_timeout`` s), ``start_delay`` (wall s from then to the first message, so that the
publishers are matched), ``wait_for_answer`` (a topic: after the messages of the bag's first
instant, hold until a message arrives there, at most ``startup_timeout`` s; the simulator's own
t = 0 handshake, so a node whose first answer is slow, a controller compiling its core, misses
nothing).
The node exits 0 at the end of the bag.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from typing import Any

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from uv_sim_node.core.bags import (
    BagError,
    BagReader,
    TopicFilter,
    parse_counts,
    parse_remaps,
    recording_qos,
)
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.nodes.bag_recorder import CLOCK, declare_strings
from uv_sim_node.nodes.link import message_class
from uv_sim_node.nodes.shell import declare_float, run_node, spin

PUBLISH_DEPTH = 1000
ACK_TIMEOUT = 2.0  # s (wall): how long the end of the bag waits for deliveries


class BagPlayerNode(Node):
    """Publishes a bag's messages at their recorded times (scaled by ``rate``)."""

    def __init__(self) -> None:
        super().__init__("bag_player")
        bag = str(self.declare_parameter("bag", "").value)
        if not bag:
            raise ConfigError("bag", "must name a bag directory", bag)
        self.rate = declare_float(self, "rate", 1.0, minimum=0.0, strict=True)
        selection = TopicFilter(declare_strings(self, "topics"), declare_strings(self, "exclude"))
        remap = parse_remaps(declare_strings(self, "remap"))
        self.clock = bool(self.declare_parameter("clock", True).value)
        self.clock_rate = declare_float(self, "clock_rate", 100.0, minimum=0.0, strict=True)
        waits = declare_strings(self, "wait_for_subscribers")
        self.wait_for = parse_counts("wait_for_subscribers", waits)
        self.startup_timeout = declare_float(self, "startup_timeout", 10.0, minimum=0.0)
        self.start_delay = declare_float(self, "start_delay", 0.5, minimum=0.0)
        self.answer_topic = str(self.declare_parameter("wait_for_answer", "").value)
        self.answered = not self.answer_topic
        self.hold_since = 0.0
        try:
            self.reader = BagReader(bag)
        except BagError as exc:
            raise ConfigError("bag", str(exc), bag) from None
        for pattern in selection.include:
            if not any(selection.selects(t) and _matches(pattern, t) for t in self.reader.topics):
                raise ConfigError("topics", f"no topic of {bag} matches", pattern)
        played = [t for t in self.reader.topics if selection.selects(t)]
        if self.clock and CLOCK in self.reader.topics and CLOCK not in played:
            played.append(CLOCK)
        self.synthetic_clock = self.clock and CLOCK not in self.reader.topics
        self.pubs: dict[str, Any] = {}
        for topic in played:
            info = self.reader.topics[topic]
            match = recording_qos(info.offered_qos)
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=PUBLISH_DEPTH,
                reliability=ReliabilityPolicy.RELIABLE
                if match.reliable
                else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL
                if match.transient_local and info.offered_qos
                else DurabilityPolicy.VOLATILE,
            )
            self.pubs[topic] = self.create_publisher(
                message_class(info.msgtype), remap.get(topic, topic), qos
            )
        self.pub_clock = (
            self.create_publisher(Clock, remap.get(CLOCK, CLOCK), PUBLISH_DEPTH)
            if self.synthetic_clock
            else None
        )
        if self.answer_topic:
            self._listen_for_answer(self.answer_topic)
        self.messages: Iterator[tuple[str, int, bytes]] = self.reader.messages(sorted(self.pubs))
        self.pending: tuple[str, int, bytes] | None = next(self.messages, None)
        self.t0 = self.reader.start_ns
        self.created = time.monotonic()
        self.wall0 = 0.0
        self.listeners_at = 0.0
        self.next_clock_ns = self.t0
        self.published = 0
        self.finished = False
        names = ", ".join(f"{t}->{remap[t]}" if t in remap else t for t in sorted(self.pubs))
        self.get_logger().info(f"playing {bag} at {self.rate:g}x: {names}")

    def _listen_for_answer(self, topic: str) -> None:
        """Subscribe (raw, any type: the bag's or the graph's) to the topic of the answer."""
        msgtype = self.reader.topics[topic].msgtype if topic in self.reader.topics else ""
        if not msgtype:
            known = dict(self.get_topic_names_and_types())
            if topic not in known:
                raise ConfigError("wait_for_answer", "not in the bag nor in the graph", topic)
            msgtype = known[topic][0]

        def on_answer(_: bytes) -> None:
            self.answered = True

        self.create_subscription(message_class(msgtype), topic, on_answer, 10, raw=True)

    def _due(self, t_ns: int) -> float:
        """Wall time (monotonic s) at which the message of bag time ``t_ns`` goes out."""
        return self.wall0 + (t_ns - self.t0) * 1e-9 / self.rate

    def _started(self) -> bool:
        """True once the subscribers are there (or the wait timed out) and start_delay passed.

        The delay runs from the moment the subscribers are seen: a subscription counted in
        the graph may not be matched to this node's publishers yet, and a volatile reader
        misses what is published before the match.
        """
        if self.wall0:
            return True
        now = time.monotonic()
        if not self.listeners_at:
            missing = [t for t, n in self.wait_for.items() if self.count_subscribers(t) < n]
            if missing and now - self.created < self.startup_timeout:
                return False
            if missing:
                self.get_logger().warning(f"starting without subscribers on {missing}")
            self.listeners_at = now
        if now - self.listeners_at < self.start_delay:
            return False
        self.wall0 = time.monotonic()
        return True

    def step(self) -> bool:
        """Publish every message that is due by the wall clock; True at the end of the bag."""
        if not self._started():
            return False
        now = time.monotonic()
        if not self.answered and self.pending is not None and self.pending[1] > self.t0:
            # Hold after the first instant until the answer comes (or the timeout passes).
            self.hold_since = self.hold_since or now
            if now - self.hold_since < self.startup_timeout:
                self.wall0 = now - (self.pending[1] - self.t0) * 1e-9 / self.rate
                return False
            self.get_logger().warning(f"no answer on {self.answer_topic}: playing on")
            self.answered = True
        while self.pending is not None and self._due(self.pending[1]) <= now:
            topic, t_ns, data = self.pending
            self._clock_until(t_ns)
            self.pubs[topic].publish(data)
            self.published += 1
            self.pending = next(self.messages, None)
        if self.pending is None and not self.finished:
            self.finished = True
            self.get_logger().info(
                f"end of bag: {self.published} messages in {now - self.wall0:.2f} s"
            )
        return self.finished

    def _clock_until(self, t_ns: int) -> None:
        """A made-up /clock for a bag without one: every 1/clock_rate s of bag time."""
        if self.pub_clock is None:
            return
        period = round(1e9 / self.clock_rate)
        while self.next_clock_ns <= t_ns:
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(self.next_clock_ns, 1_000_000_000)
            self.pub_clock.publish(msg)
            self.next_clock_ns += period

    def wait(self) -> float:
        """Seconds until the next message is due (bounded, so a stop is seen quickly)."""
        if not self.wall0 or self.pending is None or not self.answered:
            return 0.02
        return min(0.05, max(0.0, self._due(self.pending[1]) - time.monotonic()))

    def wait_for_delivery(self) -> None:
        """At the end, wait (<= ACK_TIMEOUT s) until reliable subscribers have every message:
        an exiting publisher drops what its readers have not acknowledged yet."""
        end = time.monotonic() + ACK_TIMEOUT
        for pub in [*self.pubs.values(), self.pub_clock]:
            left = end - time.monotonic()
            if pub is not None and left > 0 and not pub.wait_for_all_acked(Duration(seconds=left)):
                self.get_logger().warning(f"{pub.topic_name}: not every message acknowledged")

    def close(self) -> None:
        self.reader.close()


def _matches(pattern: str, topic: str) -> bool:
    return TopicFilter((pattern,)).selects(topic)


def run(node: BagPlayerNode) -> None:
    """Play to the end of the bag (or until SIGINT/SIGTERM)."""
    try:
        spin(node, done=node.step, timeout=node.wait)
        if node.finished:
            node.wait_for_delivery()
    finally:
        node.close()


def main(args: list[str] | None = None) -> int:
    """Play a bag; exit 0 at its end."""
    return run_node("bag_play", BagPlayerNode, run, args=args)


if __name__ == "__main__":
    sys.exit(main())
