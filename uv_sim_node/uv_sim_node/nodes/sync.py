"""The node side of synchronous pacing (docs/sync.md; the bookkeeping is ``core/sync.py``).

A node that takes part makes its loop publishers and subscriptions through a
:class:`Participant`. In ``realtime`` pacing the participant is transparent: publishers are the
plain ones and every message goes to its handler at once. In ``sync`` pacing it

* counts what the node publishes and receives on its loop topics;
* holds every message it receives until the round is complete (every participant that feeds
  the node is done with it, and every message they published has come), then hands them to
  their handlers in one canonical order (by stamp, then by input, then as they came), so that
  what the node does with them never depends on which topic's message the middleware
  delivered first;
* calls the node's ``on_round(t_ns)`` (the sample, the forwarding, the watchdog tick) and
  publishes its done on ``/sync/done`` with the time it next wants to act.

The world's side (the simulator) is :class:`WorldSync`.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from uv_msgs.msg import SyncDone
from uv_sim_node.core.contracts import Contract, Kind, Refusal, RefusalLog, contract_for, judge
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.core.sync import (
    HELLO_TOPIC,
    JOINED,
    NEVER,
    WORLD,
    Done,
    Ledger,
    Pacing,
    WorldLedger,
    done_topic,
    parse_pacing,
)
from uv_sim_node.nodes.convert import ns_to_stamp, stamp_ns
from uv_sim_node.nodes.shell import declare_float

# Each writer keeps its newest done for a reader that matches late (a done is cumulative: the
# newest is all a reader needs); a hello reader keeps many, since every participant's hello
# shares its one history.
DONE_WRITER = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)  # fmt: skip
DONE_READER = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)  # fmt: skip
# In sync a loop topic must lose nothing: every message is counted.
LOOP = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE
)
LAST = 1_000_000  # the order index of an input whose messages go after the others' (same stamp)
HELLO_PERIOD = 0.1  # s of wall time between hellos before the first round
DEFAULT_TIMEOUT = 10.0  # s of wall time a round may take before its stragglers are reported


def declare_pacing(node: Node, scenario: Scenario) -> Pacing:
    """The ``pacing`` parameter (default the scenario's ``graph.pacing``).

    Raises:
        ConfigError: not ``realtime`` or ``sync``.
    """
    return parse_pacing(node.declare_parameter("pacing", scenario.graph.pacing.value).value)


def declare_timeout(node: Node) -> float:
    """The ``sync_timeout`` parameter: s of wall time (> 0).

    Raises:
        ConfigError: not a number > 0.
    """
    return declare_float(node, "sync_timeout", DEFAULT_TIMEOUT, minimum=0.0, strict=True)


def to_msg(done: Done) -> Any:
    """A :class:`Done` as ``uv_msgs/SyncDone``."""
    msg = SyncDone()
    if done.through_ns >= 0:
        msg.header.stamp = ns_to_stamp(done.through_ns)
    msg.node = done.node
    msg.world = done.world
    msg.through_ns = done.through_ns
    msg.next_ns = done.next_ns
    msg.topics = list(done.topics)
    msg.sent = [int(v) for v in done.sent]
    msg.participants = list(done.participants)
    msg.inputs = list(done.inputs)
    msg.matched = [int(v) for v in done.matched]
    msg.lags = [int(v) for v in done.lags]
    return msg


def from_msg(msg: Any) -> Done:
    """``uv_msgs/SyncDone`` as a :class:`Done`."""
    return Done(
        node=str(msg.node),
        through_ns=int(msg.through_ns),
        next_ns=int(msg.next_ns),
        topics=tuple(msg.topics),
        sent=tuple(int(v) for v in msg.sent),
        world=bool(msg.world),
        participants=tuple(msg.participants),
        inputs=tuple(msg.inputs),
        matched=tuple(int(v) for v in msg.matched),
        lags=tuple(int(v) for v in msg.lags),
    )


def has_header(msg_type: Any) -> bool:
    """Whether a message type's first field is a ``std_msgs/Header``."""
    fields = msg_type.get_fields_and_field_types()
    first = next(iter(fields.items()), ("", ""))
    return first == ("header", "std_msgs/Header")


def raw_stamp_ns(data: bytes) -> int | None:
    """The header stamp of a serialised message whose first field is a Header (CDR, either
    byte order), or None if it cannot be read."""
    if len(data) < 12 or data[0] != 0:
        return None
    order = "<" if data[1] & 1 else ">"
    sec, nanosec = struct.unpack_from(f"{order}iI", data, 4)
    return int(sec) * 1_000_000_000 + int(nanosec)


def raw_header(data: bytes) -> tuple[str, int] | None:
    """The header (frame_id, stamp ns) of a serialised message whose first field is a Header
    (CDR, either byte order), or None if it cannot be read."""
    stamp = raw_stamp_ns(data)
    if stamp is None or len(data) < 16:
        return None
    order = "<" if data[1] & 1 else ">"
    (n,) = struct.unpack_from(f"{order}I", data, 12)
    # The CDR string's length counts its terminating NUL.
    if n < 1 or 16 + n > len(data):
        return None
    return data[16 : 16 + n - 1].decode("utf-8", "replace"), stamp


class _Auto:
    """The contract of a subscription: the topic's own (``core.contracts.contract_for``)."""


AUTO: Final = _Auto()


class Gate:
    """The node side of ``core/contracts.py``: judges each message's header before its handler,
    counts and logs (throttled) what it refuses.

    Args:
        node: the node (its logger).
        now: the node's sim time in ns (None: it knows none; no age is judged).
    """

    def __init__(self, node: Node, now: Callable[[], int | None]) -> None:
        self.node = node
        self.now = now
        self.log = RefusalLog()
        # Called after the count and the log (the interpreter counts it in its status).
        self.on_refused: Callable[[str, Refusal], None] | None = None

    @staticmethod
    def contract(msg_type: Any, topic: str, contract: Contract | _Auto | None) -> Contract | None:
        """The contract a subscription is judged by (None: a message without a header)."""
        if not has_header(msg_type):
            return None
        return contract_for(topic) if isinstance(contract, _Auto) else contract

    def judge(
        self, topic: str, contract: Contract, msg: Any, raw: bool, now_ns: int | None
    ) -> Refusal | None:
        """Why ``msg`` is refused at ``now_ns``, or None."""
        if raw:
            header = raw_header(msg)
            if header is None:
                return Refusal(Kind.FRAME, f"refused {topic}: header unreadable")
            frame_id, stamp = header
        else:
            frame_id, stamp = str(msg.header.frame_id), stamp_ns(msg.header.stamp)
        return judge(topic, contract, frame_id, stamp, now_ns)

    def refuse(self, topic: str, refusal: Refusal) -> None:
        """Count and (throttled) log a refusal."""
        line = self.log.refused(topic, refusal, time.monotonic())
        if line is not None:
            self.node.get_logger().warning(line)
        if self.on_refused is not None:
            self.on_refused(topic, refusal)

    def wrap(
        self,
        msg_type: Any,
        topic: str,
        handler: Callable[..., Any],
        *,
        raw: bool = False,
        contract: Contract | _Auto | None = AUTO,
    ) -> Callable[..., Any]:
        """``handler`` behind the gate (itself if the topic has no contract)."""
        checked = self.contract(msg_type, topic, contract)
        if checked is None:
            return handler

        def gated(msg: Any) -> None:
            refusal = self.judge(topic, checked, msg, raw, self.now())
            if refusal is not None:
                self.refuse(topic, refusal)
                return
            handler(msg)

        return gated

    def subscription(
        self,
        msg_type: Any,
        topic: str,
        handler: Callable[..., Any],
        qos: QoSProfile,
        *,
        contract: Contract | _Auto | None = AUTO,
    ) -> Any:
        """A plain subscription behind the gate."""
        gated = self.wrap(msg_type, topic, handler, contract=contract)
        return self.node.create_subscription(msg_type, topic, gated, qos)


def sim_now_ns(node: Node) -> int | None:
    """The node's sim time (ns), or None if it is not on ``use_sim_time`` (the wall clock
    says nothing about the stamps) or has had no ``/clock`` yet."""
    clock = node.get_clock()
    if not getattr(clock, "ros_time_is_active", False):
        return None
    return int(clock.now().nanoseconds) or None


class CountingPublisher:
    """A publisher whose messages the participant counts (in sync)."""

    def __init__(self, pub: Any, ledger: Ledger | WorldLedger) -> None:
        self.pub = pub
        self.ledger = ledger
        self.topic_name: str = pub.topic_name
        ledger.add_output(self.topic_name)

    def publish(self, msg: Any) -> None:
        """Publish and count."""
        self.pub.publish(msg)
        self.ledger.sent(self.topic_name)

    def get_subscription_count(self) -> int:
        """Subscriptions matched to the publisher."""
        return int(self.pub.get_subscription_count())


@dataclass
class _Held:
    stamp_ns: int | None  # None: no stamp, ordered at the round's time
    index: int  # the input's declaration order
    seq: int  # arrival order
    handler: Callable[..., Any]
    msg: Any
    topic: str = ""
    contract: Contract | None = None  # judged at the round's time, before the handler
    raw: bool = False


class Participant:
    """One node's (or one direction's, for the link) part in the sync protocol.

    Args:
        node: the node.
        name: the participant's name on ``/sync/done`` (usually the node's name).
        pacing: ``realtime`` makes it transparent.
        on_round: called with each round's time (ns) once every input of the round has been
            handed to its handler; returns the sim time (ns) it next wants to act, or
            :data:`NEVER`.
        timeout: s of wall time a round may wait before what it misses is logged (and
            messages published but never received are written off as lost).
    """

    def __init__(
        self,
        node: Node,
        name: str,
        pacing: Pacing,
        on_round: Callable[[int], int],
        timeout: float = DEFAULT_TIMEOUT,
    ) -> None:
        self.node = node
        self.name = name
        self.sync = pacing is Pacing.SYNC
        self.on_round = on_round
        self.timeout = timeout
        self.ledger = Ledger(name, {}, ())
        self._held: list[_Held] = []
        self._arrivals = 0
        self._index: dict[str, int] = {}
        self._publishers: list[CountingPublisher] = []
        self._waiting_since: float | None = None
        self._warned_at = 0.0
        self._started = False
        self._pub_done: Any = None
        self.rounds = 0
        self.round_ns = 0  # the round being closed (its messages' handlers may read it)
        # The header contracts: in realtime at the node's sim time, in sync at the round's.
        self.gate = Gate(node, self._gate_now)

    def _gate_now(self) -> int | None:
        return self.now_ns() if self.sync else sim_now_ns(self.node)

    # -- making the node's entities ---------------------------------------------------------

    def publisher(
        self, msg_type: Any, topic: str, qos: QoSProfile, *, keep_qos: bool = False
    ) -> Any:
        """A loop publisher (counted in sync; ``keep_qos``: with ``qos`` there too, e.g. a
        latched status, else with the deep :data:`LOOP` profile)."""
        if not self.sync:
            return self.node.create_publisher(msg_type, topic, qos)
        made = self.node.create_publisher(msg_type, topic, qos if keep_qos else LOOP)
        pub = CountingPublisher(made, self.ledger)
        self._publishers.append(pub)
        return pub

    def subscribe(
        self,
        msg_type: Any,
        topic: str,
        handler: Callable[..., Any],
        qos: QoSProfile,
        *,
        lag: int = 0,
        raw: bool = False,
        last: bool = False,
        keep_qos: bool = False,
        hold: bool = True,
        contract: Contract | _Auto | None = AUTO,
    ) -> Any:
        """A loop subscription: in sync its messages are counted and held for the round.

        Every message is judged by its header contract (``contract``: default the topic's,
        ``core.contracts.contract_for``; None: none) before its handler; a refused one is
        counted and logged by :attr:`gate` and never handled. In sync it is counted first (a
        real sender's bad message must not stall the round) and judged at the round's time.

        Args:
            lag: 1 for an input that comes back from downstream of this participant (it is
                needed only through the round before).
            raw: the handler gets the serialised bytes (the stamp is read from them).
            last: its messages go after those of the other inputs with the same stamp.
            keep_qos: subscribe with ``qos`` in sync too (a latched topic), not :data:`LOOP`.
            hold: False for a handler whose result does not depend on the order of messages
                across topics (it only records, keyed by stamp, or passes through): it runs as
                each message comes, so that the work overlaps the senders' instead of piling
                up at the round's end; the round still closes only once every counted
                message has come.
        """
        checked = self.gate.contract(msg_type, topic, contract)
        if not self.sync:
            gated = self.gate.wrap(msg_type, topic, handler, raw=raw, contract=checked)
            return self.node.create_subscription(msg_type, topic, gated, qos, raw=raw)
        stamped = has_header(msg_type)
        holder: dict[str, str] = {}

        def held(msg: Any) -> None:
            name = holder["topic"]
            self.ledger.received(name)
            if not hold:
                refusal = None
                if checked is not None:
                    refusal = self.gate.judge(name, checked, msg, raw, self.now_ns())
                # Ahead of the round this participant knows may only mean that the message
                # came before the world's done that opens its round: judged at the round's
                # close instead (the handler's result does not depend on when it runs).
                if refusal is None or refusal.kind is not Kind.AHEAD:
                    if refusal is None:
                        handler(msg)
                    else:
                        self.gate.refuse(name, refusal)
                    self.advance()
                    return
            stamp: int | None = None
            if stamped:
                stamp = raw_stamp_ns(msg) if raw else stamp_ns(msg.header.stamp)
            self._arrivals += 1
            self._held.append(
                _Held(stamp, self._index[name], self._arrivals, handler, msg, name, checked, raw)
            )
            self.advance()

        profile = qos if keep_qos else LOOP
        sub = self.node.create_subscription(msg_type, topic, held, profile, raw=raw)
        holder["topic"] = sub.topic_name
        self._index.setdefault(sub.topic_name, len(self._index) + (LAST if last else 0))
        self.ledger.add_input(sub.topic_name, lag)
        return sub

    def start(self) -> None:
        """Join: after the node has made its loop entities (nothing in realtime)."""
        if not self.sync or self._started:
            return
        self._started = True
        self._pub_done = self.node.create_publisher(SyncDone, done_topic(self.name), DONE_WRITER)
        self._pub_hello = self.node.create_publisher(SyncDone, HELLO_TOPIC, DONE_WRITER)
        self._done_subs: dict[str, Any] = {}
        self.node.create_subscription(SyncDone, HELLO_TOPIC, self._on_hello, DONE_READER)
        self._listen(WORLD)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # The first hello comes from the timer, once the node's constructors have returned: a
        # subclass may still be making loop entities after this call.
        self.node.create_timer(HELLO_PERIOD, self._on_wall_timer, clock=steady)

    def _listen(self, name: str) -> None:
        """Read ``name``'s dones (the world's, and those of every participant that feeds us)."""
        if name not in self._done_subs:
            self._done_subs[name] = self.node.create_subscription(
                SyncDone, done_topic(name), self._on_done, DONE_WRITER
            )

    def now_ns(self) -> int:
        """The sim time (ns) this participant is at: the open round it works on, else the last
        it closed (0 before the first)."""
        pending = self.ledger.pending()
        return pending if pending is not None else max(0, self.ledger.finished_ns)

    # -- the protocol ------------------------------------------------------------------------

    def _hello(self) -> None:
        matched = [p.get_subscription_count() for p in self._publishers]
        matched.append(self._pub_done.get_subscription_count())
        self._pub_hello.publish(to_msg(self.ledger.hello(matched)))

    def _on_wall_timer(self) -> None:
        now = time.monotonic()
        if self.ledger.finished_ns == JOINED and self.ledger.pending() is None:
            self._hello()
            return
        if self._waiting_since is None or now - self._waiting_since < self.timeout:
            return
        if now - self._warned_at < self.timeout:
            return
        self._warned_at = now
        missing = self.ledger.missing()
        unheard = [m.split(":", 1)[0] for m in missing if m.endswith(": not heard from")]
        if len(unheard) != len(missing):
            unheard = []  # others are waited for too: not yet
        self.ledger.give_up_on(unheard)
        lost = self.ledger.rebase() if all(": done" not in m and "heard" not in m
                                           for m in missing) else []  # fmt: skip
        self.node.get_logger().warning(
            f"sync: round t={_sec(self.ledger.pending())} s still waits after "
            f"{now - self._waiting_since:.1f} s for {missing}"
            + (f"; written off as lost: {lost}" if lost else "")
            + (f"; no longer waiting for {unheard}, never heard from" if unheard else "")
        )
        self.advance()

    def _on_hello(self, msg: Any) -> None:
        hello = from_msg(msg)
        self.ledger.heard(hello)
        if hello.node != self.name and self.ledger.feeds(hello.node) is not None:
            self._listen(hello.node)
        self.advance()

    def _on_done(self, msg: Any) -> None:
        self.ledger.heard(from_msg(msg))
        self.advance()

    def advance(self) -> None:
        """Close every round that is complete (called after each message)."""
        while self.ledger.pending() is not None:
            if not self.ledger.complete():
                if self._waiting_since is None:
                    self._waiting_since = time.monotonic()
                return
            t_ns = self.ledger.pending()
            assert t_ns is not None
            self.round_ns = t_ns
            held, self._held = self._held, []
            held.sort(key=lambda h: (t_ns if h.stamp_ns is None else h.stamp_ns, h.index, h.seq))
            for h in held:
                if h.contract is not None:
                    refusal = self.gate.judge(h.topic, h.contract, h.msg, h.raw, t_ns)
                    if refusal is not None:
                        self.gate.refuse(h.topic, refusal)
                        continue
                h.handler(h.msg)
            next_ns = self.on_round(t_ns)
            done = self.ledger.finish(next_ns)
            self._pub_done.publish(to_msg(done))
            self._waiting_since = None
            self.rounds += 1


def _sec(t_ns: int | None) -> str:
    return "-" if t_ns is None else f"{t_ns * 1e-9:.3f}"


class WorldSync:
    """The world's part: opens rounds, waits for them to close, says where to stop next.

    Args:
        node: the simulator node.
        required: participants that must have joined before the first round.
        timeout: s of wall time a round may wait for a participant before the world goes on
            without it (it is back from the round after it next reports).
    """

    def __init__(self, node: Node, required: list[str], timeout: float) -> None:
        self.node = node
        self.ledger = WorldLedger({}, (), required)
        self.timeout = timeout
        self._publishers: list[CountingPublisher] = []
        self._pub_done = node.create_publisher(SyncDone, done_topic(WORLD), DONE_WRITER)
        self._done_subs: dict[str, Any] = {}
        node.create_subscription(SyncDone, HELLO_TOPIC, self._on_hello, DONE_READER)
        self.opened_at = 0.0
        self.previous_ns = JOINED
        self.dropped_total = 0

    def publisher(self, msg_type: Any, topic: str) -> Any:
        """A counted loop publisher of the world (a sensor)."""
        pub = CountingPublisher(self.node.create_publisher(msg_type, topic, LOOP), self.ledger)
        self._publishers.append(pub)
        return pub

    def subscribe(self, msg_type: Any, topic: str, handler: Callable[[Any], None]) -> Any:
        """A counted loop subscription of the world; the handler runs at once (the world
        steps only once the round is closed, so when a message of the round comes makes no
        difference)."""
        holder: dict[str, str] = {}

        def counted(msg: Any) -> None:
            self.ledger.received(holder["topic"])
            handler(msg)

        sub = self.node.create_subscription(msg_type, topic, counted, LOOP)
        holder["topic"] = sub.topic_name
        self.ledger.add_input(sub.topic_name)
        return sub

    def _on_hello(self, msg: Any) -> None:
        hello = from_msg(msg)
        self.ledger.heard(hello)
        if hello.node not in self._done_subs and hello.node != WORLD:
            self._done_subs[hello.node] = self.node.create_subscription(
                SyncDone, done_topic(hello.node), self._on_done, DONE_WRITER
            )

    def _on_done(self, msg: Any) -> None:
        self.ledger.heard(from_msg(msg))

    def start_missing(self) -> list[str]:
        """Before the first round: who or what is not there yet."""
        own: dict[str, int] = {p.topic_name: p.get_subscription_count() for p in
                               self._publishers}  # fmt: skip
        own[done_topic(WORLD)] = self._pub_done.get_subscription_count()
        return self.ledger.start_missing(own)

    def open(self, t_ns: int) -> None:
        """Open the round at ``t_ns``: the world has stepped there and published."""
        self.previous_ns = self.ledger.round_ns
        self._pub_done.publish(to_msg(self.ledger.open(t_ns)))
        self.opened_at = time.monotonic()

    def closed(self) -> bool:
        """Whether the open round is complete; drops stragglers after the timeout."""
        if self.ledger.complete():
            return True
        if time.monotonic() - self.opened_at > self.timeout:
            missing = self.ledger.missing()
            dropped = self.ledger.drop(self.previous_ns)
            self.dropped_total += len(dropped)
            self.node.get_logger().warning(
                f"sync: round t={self.ledger.round_ns * 1e-9:.3f} s waited "
                f"{self.timeout:g} s for {missing}; going on without {dropped}, which stopped "
                "(each takes part again from the round after it next reports)"
            )
            self._pub_done.publish(to_msg(self.ledger.announce()))
            self.opened_at = time.monotonic()
            return self.ledger.complete()
        return False

    def next_stop(self, dt_ns: int, end_ns: int) -> int:
        """The next round's time (ns)."""
        return self.ledger.next_stop(dt_ns, end_ns)


def never_acts(_t_ns: int) -> int:
    """An ``on_round`` for a participant that only reacts to its inputs."""
    return NEVER
