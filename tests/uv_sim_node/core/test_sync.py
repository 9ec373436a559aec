"""The sync bookkeeping (core/sync.py): a round closes only when everything it needs has come,
whatever order the middleware delivers it in, and the cycles of the loop do not deadlock."""

from __future__ import annotations

import itertools
import random
from collections.abc import Callable
from dataclasses import dataclass, field

import pytest

from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import scenario_from_mapping
from uv_sim_node.core.sync import (
    JOINED,
    MAX_ROUND_NS,
    NEVER,
    WORLD,
    Done,
    Ledger,
    Pacing,
    WorldLedger,
    ceil_to_step,
    done_topic,
    parse_pacing,
)

MS = 1_000_000


def world_round(t_ns: int, members: tuple[str, ...], sent: dict[str, int] | None = None) -> Done:
    topics = tuple(sent or {})
    return Done(
        WORLD, t_ns, topics=topics, sent=tuple((sent or {}).values()), world=True,
        participants=members,
    )  # fmt: skip


def test_pacing_parses_and_names_the_field() -> None:
    """``realtime`` and ``sync`` (any case); anything else names the field and the value."""
    assert parse_pacing("SYNC") is Pacing.SYNC
    assert parse_pacing(" realtime ") is Pacing.REALTIME
    with pytest.raises(ConfigError, match=r"graph\.pacing: must be one of realtime, sync"):
        parse_pacing("lockstep", "graph.pacing")


def test_scenario_pacing_and_the_zero_factor() -> None:
    """``graph.pacing: sync`` allows ``realtime_factor: 0`` (no ceiling); realtime does not."""
    base = {"vehicle": "rcv150", "duration": 1.0}
    sync = scenario_from_mapping({**base, "graph": {"pacing": "sync", "realtime_factor": 0}})
    assert sync.graph.pacing is Pacing.SYNC
    assert sync.graph.realtime_factor == 0.0
    assert scenario_from_mapping(base).graph.pacing is Pacing.REALTIME
    with pytest.raises(ConfigError, match=r"graph\.realtime_factor: must be > 0"):
        scenario_from_mapping({**base, "graph": {"realtime_factor": 0}})
    with pytest.raises(ConfigError, match=r"graph\.pacing"):
        scenario_from_mapping({**base, "graph": {"pacing": 1}})


def test_ceil_to_step() -> None:
    """The first step at or after a time, on the step grid."""
    assert ceil_to_step(0, 10 * MS) == 0
    assert ceil_to_step(1, 10 * MS) == 10 * MS
    assert ceil_to_step(10 * MS, 10 * MS) == 10 * MS
    assert ceil_to_step(20 * MS + 1, 10 * MS) == 30 * MS


def test_a_round_waits_for_the_done_and_for_every_counted_message() -> None:
    """Data before the done, or the done before the data: either way the round closes only
    once both are in (a done and its data travel on different topics)."""
    for done_first in (True, False):
        ledger = Ledger("controller", {"/surface/imu": 0})
        ledger.heard(Done("link/up", JOINED, topics=("/surface/imu",), sent=(0,)))
        ledger.heard(world_round(0, ("controller", "link/up")))
        assert not ledger.complete()
        link_done = Done("link/up", 0, topics=("/surface/imu",), sent=(3,))
        if done_first:
            ledger.heard(link_done)
        for _ in range(3):
            assert not ledger.complete()
            ledger.received("/surface/imu")
        if not done_first:
            assert not ledger.complete(), "all data, but the sender has not said it is done"
            ledger.heard(link_done)
        assert ledger.complete()
        assert ledger.missing() == []
        mine = ledger.finish(next_ns=100 * MS)
        assert (mine.node, mine.through_ns, mine.next_ns) == ("controller", 0, 100 * MS)


def test_what_is_missing_is_said_in_words() -> None:
    """The diagnostics name the participant and the topic with its shortfall."""
    ledger = Ledger("supervisor", {"/surface/imu": 0, "/surface/position/body_command": 0})
    ledger.heard(Done("link/up", JOINED, topics=("/surface/imu",), sent=(0,)))
    ledger.heard(world_round(20 * MS, ("link/up", "position_controller", "supervisor")))
    ledger.heard(Done("link/up", 20 * MS, topics=("/surface/imu",), sent=(2,)))
    ledger.received("/surface/imu")
    missing = ledger.missing()
    assert "position_controller: not heard from" in missing
    assert "/surface/imu: 1 message(s) not received" in missing


def test_a_participant_that_does_not_feed_us_is_not_waited_for() -> None:
    """Only the senders of our inputs (and the world) matter."""
    ledger = Ledger("thruster_interpreter", {"/vehicle/body_command": 0})
    ledger.heard(Done("link/down", JOINED, topics=("/vehicle/body_command",), sent=(0,)))
    ledger.heard(Done("teleop_logger", JOINED, topics=("/x",), sent=(0,)))
    ledger.heard(world_round(0, ("link/down", "teleop_logger", "thruster_interpreter")))
    ledger.heard(Done("link/down", 0, topics=("/vehicle/body_command",), sent=(0,)))
    assert ledger.complete()


def test_a_lagged_input_is_needed_only_through_the_round_before() -> None:
    """The vehicle's status comes back up from downstream: link/up needs the interpreter's done
    only through the previous round (else the cycle would never close)."""
    ledger = Ledger("link/up", {"/vehicle/imu": 0, "/vehicle/interpreter/status": 1})
    interp = ("/vehicle/thruster_command", "/vehicle/interpreter/status")
    ledger.heard(Done("thruster_interpreter", JOINED, topics=interp, sent=(0, 0)))
    members = ("link/up", "thruster_interpreter")
    ledger.heard(world_round(0, members, {"/vehicle/imu": 1}))
    ledger.received("/vehicle/imu")
    assert ledger.complete(), "round 0: nothing of the interpreter's is needed yet"
    ledger.finish(NEVER)
    ledger.heard(world_round(20 * MS, members, {"/vehicle/imu": 2}))
    ledger.received("/vehicle/imu")
    assert not ledger.complete(), "round 20 ms needs the interpreter done through 0"
    ledger.heard(Done("thruster_interpreter", 0, topics=interp, sent=(1, 1)))
    assert not ledger.complete(), "its status of round 0 has not come"
    ledger.received("/vehicle/interpreter/status")
    assert ledger.complete(), "the interpreter is not done through 20 ms, and need not be"


def test_a_round_that_does_not_name_us_closes_at_once_and_writes_off() -> None:
    """A participant the world has dropped (or that joined late) catches up at once."""
    ledger = Ledger("late", {"/surface/imu": 0})
    ledger.heard(Done("link/up", 40 * MS, topics=("/surface/imu",), sent=(9,)))
    ledger.heard(world_round(40 * MS, ("link/up",)))
    assert not ledger.takes_part()
    assert ledger.complete()
    ledger.finish(NEVER)
    ledger.heard(world_round(60 * MS, ("link/up", "late")))
    ledger.heard(Done("link/up", 60 * MS, topics=("/surface/imu",), sent=(10,)))
    assert not ledger.complete()
    ledger.received("/surface/imu")
    assert ledger.complete(), "the 9 before it joined were written off, the 10th counts"


def test_rebase_writes_off_what_never_came() -> None:
    """Messages published and lost (the middleware, a restart) stop stalling the round."""
    ledger = Ledger("c", {"/a": 0})
    ledger.heard(world_round(0, ("c", "p")))
    ledger.heard(Done("p", 0, topics=("/a",), sent=(2,)))
    ledger.received("/a")
    assert not ledger.complete()
    assert ledger.rebase() == ["/a: 1"]
    assert ledger.complete()


def test_a_hello_never_hides_a_done() -> None:
    """A hello delivered late (kept by the durable topic) leaves the newer done in force."""
    ledger = Ledger("c", {"/a": 0})
    ledger.heard(Done("p", 20 * MS, topics=("/a",), sent=(4,)))
    ledger.heard(Done("p", JOINED, topics=("/a",), sent=(0,)))
    assert ledger.latest["p"].through_ns == 20 * MS
    assert "p" in ledger.hellos
    ledger.heard(Done("p", 0, topics=("/a",), sent=(1,)))
    assert ledger.latest["p"].through_ns == 20 * MS, "an older done never replaces a newer"


def test_bad_lag_is_refused() -> None:
    """Only 0 and 1 mean anything."""
    with pytest.raises(ConfigError, match="lag must be 0 or 1"):
        Ledger("c", {"/a": 2})


def test_world_starts_when_everyone_has_joined_and_every_reader_is_matched() -> None:
    """Required participants, and per topic as many matched readers as participants read it
    (the world's own and each participant's done topic too)."""
    world = WorldLedger({"/vehicle/thruster_command": 0}, ("/vehicle/imu",), ["link/up", "c"])
    own = {"/vehicle/imu": 1, done_topic(WORLD): 2}
    assert "link/up: not joined" in world.start_missing(own)
    up_topics = ("/surface/imu",)
    world.heard(Done("link/up", JOINED, topics=up_topics, inputs=("/vehicle/imu",),
                     matched=(0, 1)))  # fmt: skip
    world.heard(Done("c", JOINED, topics=("/vehicle/thruster_command",),
                     inputs=("/surface/imu",), matched=(1, 1)))  # fmt: skip
    missing = world.start_missing(own)
    # /surface/imu is read by c: link/up's publisher must be matched to 1 (it says 0); its
    # done topic by the world and c (it says 1).
    assert "link/up: /surface/imu matched to 0 of 1" in missing
    assert f"link/up: {done_topic('link/up')} matched to 1 of 2" in missing
    world.heard(Done("link/up", JOINED, topics=up_topics, inputs=("/vehicle/imu",),
                     matched=(1, 2)))  # fmt: skip
    assert world.start_missing(own) == []
    assert world.start_missing({**own, "/vehicle/imu": 0}) == [
        "simulator: /vehicle/imu matched to 0 of 1"
    ]


def test_world_round_next_stop_and_drop() -> None:
    """A round closes when every member is done with it and every command has come; the next
    stop is the earliest next_ns on the step grid; stragglers are dropped and come back."""
    dt = 10 * MS
    world = WorldLedger({"/cmd": 0}, ())
    for name in ("a", "b"):
        world.heard(Done(name, JOINED))
    opened = world.open(0)
    assert opened.world
    assert opened.participants == ("a", "b")
    world.heard(Done("a", 0, next_ns=95 * MS, topics=("/cmd",), sent=(1,)))
    assert not world.complete()
    world.heard(Done("b", 0, next_ns=NEVER))
    assert not world.complete(), "a's command has not come"
    world.received("/cmd")
    assert world.complete()
    assert world.next_stop(dt, end_ns=10_000 * MS) == 100 * MS, "95 ms: the step at or after"
    world.heard(Done("b", 0, next_ns=0))
    assert world.next_stop(dt, 10_000 * MS) == dt, "a time already past: the next step"
    world.open(100 * MS)
    world.heard(Done("a", 100 * MS, topics=("/cmd",), sent=(1,)))
    assert world.missing() == ["b: done through t=0.000 s, not t=0.100 s"]
    assert world.drop() == ["b"]
    assert world.complete()
    assert world.announce().participants == ("a",)
    world.heard(Done("b", 100 * MS))
    assert world.open(200 * MS).participants == ("a", "b"), "back from the next round"


def test_a_late_joiner_stops_waiting_for_a_member_never_heard_from() -> None:
    """A restarted participant in a round listing "c", whose hello it never got: it waits, gives
    up on c (the node does so after sync_timeout), closes; once c is heard from, c counts."""
    ledger = Ledger("b", {"/cmd": 0})
    ledger.heard(Done(WORLD, 500 * MS, world=True, participants=("a", "b", "c")))
    ledger.heard(Done("a", 500 * MS, topics=("/cmd",), sent=(0,)))
    assert not ledger.complete()
    assert ledger.missing() == ["c: not heard from"]
    ledger.give_up_on(["c", "a"])  # a has been heard from: it stays waited for
    assert ledger.complete()
    assert ledger.members() == (WORLD, "a")
    ledger.finish(NEVER)
    ledger.heard(Done(WORLD, 600 * MS, world=True, participants=("a", "b", "c")))
    ledger.heard(Done("a", 600 * MS, topics=("/cmd",), sent=(0,)))
    ledger.heard(Done("c", JOINED, topics=("/cmd",), sent=(1,)))
    assert "c" in ledger.members(), "heard from again: waited for"
    assert not ledger.complete(), "c's message has not come"


def test_a_late_joiner_writes_off_what_was_sent_before_it_listened() -> None:
    """Restarted at t = 12 s: the world's IMU count runs from its start (1200); the joiner's
    first round closes once the senders are done, without waiting for the 1200; from then on
    every message counts again."""
    ledger = Ledger("c", {"/imu": 0})
    ledger.heard(Done(WORLD, 12_000 * MS, world=True, participants=("c",),
                      topics=("/imu",), sent=(1200,)))  # fmt: skip
    ledger.received("/imu")  # the round's own message came
    assert ledger.complete(), ledger.missing()
    ledger.finish(NEVER)
    ledger.heard(Done(WORLD, 12_100 * MS, world=True, participants=("c",),
                      topics=("/imu",), sent=(1210,)))  # fmt: skip
    assert not ledger.complete(), "the next round's messages are waited for"
    for _ in range(9):
        ledger.received("/imu")
    assert ledger.missing() == ["/imu: 1 message(s) not received"]
    ledger.received("/imu")
    assert ledger.complete()


def test_a_participant_there_from_the_start_writes_nothing_off() -> None:
    ledger = Ledger("c", {"/imu": 0})
    ledger.heard(Done(WORLD, 0, world=True, participants=("c",), topics=("/imu",), sent=(1,)))
    assert not ledger.complete(), "the t = 0 IMU is waited for"


def test_a_world_nobody_stops_still_ticks_every_max_round() -> None:
    """Members that only react (or none left after a drop): the next round is at most
    MAX_ROUND_NS after the open one, never the run's end in one leap."""
    dt = 10 * MS
    world = WorldLedger({}, ())
    world.heard(Done("a", JOINED))
    world.open(0)
    world.heard(Done("a", 0, next_ns=NEVER))
    assert world.complete()
    assert world.next_stop(dt, end_ns=10**18) == MAX_ROUND_NS
    assert world.next_stop(dt, end_ns=300 * MS) == 300 * MS, "the end comes first"
    world.open(2 * MAX_ROUND_NS + 5 * MS)
    world.heard(Done("a", 2 * MAX_ROUND_NS + 5 * MS, next_ns=NEVER))
    assert world.next_stop(dt, end_ns=10**18) == 3 * MAX_ROUND_NS + 10 * MS, "on the step grid"


@dataclass
class _Net:
    """Messages in flight between ledgers, delivered in any order (but in order per topic)."""

    rng: random.Random
    queues: dict[tuple[str, str], list[Callable[[], None]]] = field(default_factory=dict)

    def send(self, to: str, topic: str, deliver: Callable[[], None]) -> None:
        self.queues.setdefault((to, topic), []).append(deliver)

    def deliver_one(self) -> bool:
        live = [k for k, q in self.queues.items() if q]
        if not live:
            return False
        self.queues[self.rng.choice(live)].pop(0)()
        return True


class _Chain:
    """A world and a three-hop chain (relay up, controller, relay down), the vehicle's status
    going back up a round late, over a :class:`_Net` that delivers in a seeded random order."""

    def __init__(self, seed: int) -> None:
        self.net = _Net(random.Random(seed))
        self.world = WorldLedger({"/vehicle/cmd": 0}, ("/vehicle/imu",))
        self.parts = {
            "up": Ledger("up", {"/vehicle/imu": 0, "/vehicle/status": 1}, ("/surface/imu",)),
            "ctrl": Ledger("ctrl", {"/surface/imu": 0}, ("/surface/cmd",)),
            "down": Ledger("down", {"/surface/cmd": 0}, ("/vehicle/cmd", "/vehicle/status")),
        }
        self.ledgers: dict[str, Ledger | WorldLedger] = {**self.parts, WORLD: self.world}
        self.readers = {"/vehicle/imu": "up", "/surface/imu": "ctrl", "/surface/cmd": "down",
                        "/vehicle/status": "up", "/vehicle/cmd": WORLD}  # fmt: skip
        self.heard: dict[str, list[int]] = {"/surface/imu": [], "/vehicle/cmd": []}

    def publish(self, sender: Ledger | WorldLedger, topic: str, stamp: int) -> None:
        sender.sent(topic)
        reader = self.ledgers[self.readers[topic]]

        def deliver() -> None:
            reader.received(topic)
            self.heard.setdefault(topic, []).append(stamp)
            self.advance()

        self.net.send(self.readers[topic], topic, deliver)

    def announce(self, done: Done) -> None:
        for name, ledger in self.ledgers.items():
            if name != done.node:
                self.net.send(name, f"done/{done.node}", lambda ledger=ledger: self._heard(
                    ledger, done))  # fmt: skip

    def _heard(self, ledger: Ledger | WorldLedger, done: Done) -> None:
        ledger.heard(done)
        self.advance()

    def advance(self) -> None:
        for name, ledger in self.parts.items():
            while ledger.complete():
                t = ledger.pending()
                assert t is not None
                if name == "up":
                    self.publish(ledger, "/surface/imu", t)
                elif name == "ctrl":
                    assert self.heard["/surface/imu"], "sampled without its IMU"
                    assert max(self.heard["/surface/imu"]) == t, "sampled an old IMU"
                    self.publish(ledger, "/surface/cmd", t)
                else:
                    self.publish(ledger, "/vehicle/cmd", t)
                    self.publish(ledger, "/vehicle/status", t)
                self.announce(ledger.finish(NEVER))


def test_a_chain_of_rounds_in_any_delivery_order() -> None:
    """For any order of delivery across topics (40 seeds), every participant acts on a round
    only with all of its inputs, the world never steps on before the command of the round has
    come, and the cycle through the vehicle's status does not deadlock."""
    for seed in range(40):
        chain = _Chain(seed)
        for p in chain.parts.values():
            chain.announce(p.hello(()))
        while chain.net.deliver_one():
            pass
        for t in (0, 20 * MS, 40 * MS):
            chain.publish(chain.world, "/vehicle/imu", t)
            chain.announce(chain.world.open(t))
            while not chain.world.complete():
                assert chain.net.deliver_one(), f"seed {seed}: deadlock in round {t}"
            commands = chain.heard["/vehicle/cmd"]
            assert commands, "stepped on without any command"
            assert max(commands) == t, "stepped on without the round's command"
        assert [p.finished_ns for p in chain.parts.values()] == [40 * MS] * 3


def test_done_counts_are_a_mapping() -> None:
    """``Done.counts`` reads the sent count of a topic (0 for one it does not publish)."""
    d = Done("p", 0, topics=("/a", "/b"), sent=(3, 4))
    assert d.counts == {"/a": 3, "/b": 4}
    assert d.counts.get("/c", 0) == 0
    assert list(itertools.islice(d.counts, 1)) == ["/a"]


def test_the_world_drops_the_one_that_stopped_not_those_waiting_for_it() -> None:
    """A controller dies: the supervisor downstream of it is late too, but only waiting; the
    world drops the controller alone (its own inputs are in), and the supervisor goes on."""
    world = WorldLedger({"/cmd": 0}, ("/imu",))
    world.heard(Done("ctrl", JOINED, topics=("/demand",), inputs=("/imu",), lags=(0,)))
    world.heard(Done("sup", JOINED, topics=("/cmd", "/status"), inputs=("/demand",),
                     lags=(0,)))  # fmt: skip
    world.heard(Done("logger", JOINED, inputs=("/status",), lags=(1,)))
    world.open(0)
    for name in ("ctrl", "sup", "logger"):
        world.heard(Done(name, 0, topics=world.latest[name].topics))
    world.open(100 * MS)
    world.heard(Done("logger", 100 * MS))
    assert world.drop(previous_ns=0) == ["ctrl"]
    assert world.members == ["logger", "sup"]
