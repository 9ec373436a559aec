"""Synchronous pacing: the bookkeeping of who is done with which sim time (docs/sync.md).

In ``sync`` pacing the world (the simulator) runs in **rounds**. A round opens at a sim time
``t`` when the world has stepped to ``t`` and published what it measured up to then; it closes
when every participant (the link's two directions, the interpreter, the supervisor, the
controllers, a user's node that joins) has said that it is done through ``t``: it has handled
every message of the closed loop up to ``t`` and published everything they caused. Only then
does the world step on, to the next time at which some participant wants to act (its
``next_ns``: a controller's next sample, a message due out of the acoustic link, a time-out).
Between two rounds nobody in the loop acts, so every message the world receives in a round
takes effect at the round's step, whatever the machine's load: the graph's answer is the batch
answer.

The difficulty is that a "done" and the data it vouches for travel on different topics, and
DDS orders messages only within one topic. So a done carries, per loop topic, how many
messages its sender has published on it since it started; a reader has everything up to the
sender's done once it has *received* that many (:meth:`Ledger.complete`). A message the model
drops (the acoustic link's losses) is never published and never counted.

The loop has cycles (the vehicle's status goes up to the supervisor, whose command comes back
down; the supervisor's status tells the controllers whether they are active): a reader marks
such an input ``lag`` 1, and needs it only through the round before. Every cycle has one.

Each participant announces itself once on ``/sync/hello`` (what it reads and publishes) and
then publishes its dones on its own ``/sync/done/<name>``, so that a participant reads the
dones of only those that feed it, and the world reads everyone's.

This module is the pure part: plain data and counting, no rclpy. The node side is
``uv_sim_node.nodes.sync``.

References:
    K. M. Chandy and J. Misra, "Distributed simulation: a case study in design and verification
    of distributed programs", IEEE Trans. Softw. Eng. SE-5(5), 1979 (conservative
    synchronisation: a process advances only to the time its inputs guarantee). Gazebo's
    controller synchronization, Webots' ``synchronization`` and CARLA's synchronous mode are
    the simulators' form of the same idea.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum

from uv_sim_node.core.errors import ConfigError

__all__ = [
    "HELLO_TOPIC",
    "JOINED",
    "NEVER",
    "WORLD",
    "Done",
    "Ledger",
    "Pacing",
    "WorldLedger",
    "ceil_to_step",
    "done_topic",
    "parse_pacing",
]

NEVER = -1
"""``next_ns`` of a participant that acts only when its inputs make it act."""
JOINED = -1
"""``through_ns`` of a participant's hello: it has joined, and is done with no time yet."""
WORLD = "simulator"
MAX_ROUND_NS = 1_000_000_000
"""ns of sim time: the longest round; a world nobody stops still ticks ``/clock`` this often."""
"""The world's participant name."""
HELLO_TOPIC = "/sync/hello"
"""Where each participant says once what it reads and publishes (uv_msgs/SyncDone, JOINED)."""


def done_topic(name: str) -> str:
    """The topic of a participant's dones: ``/sync/done/<name>``."""
    return f"/sync/done/{name}"


class Pacing(StrEnum):
    """How the world's time relates to the wall clock."""

    REALTIME = "realtime"
    """The world follows the wall clock at ``realtime_factor`` and slips when the machine
    stalls: the emulation of the real vehicle pair, latency and all."""
    SYNC = "sync"
    """The world steps past a round only when every participant is done with it;
    ``realtime_factor`` is a ceiling (0: as fast as the graph goes)."""


def parse_pacing(value: object, field_name: str = "pacing", source: str = "") -> Pacing:
    """``realtime`` or ``sync``.

    Raises:
        ConfigError: anything else, naming the field and the value.
    """
    try:
        return Pacing(str(value).strip().lower())
    except ValueError:
        raise ConfigError(
            field_name, f"must be one of {', '.join(p.value for p in Pacing)}", value,
            source=source,
        ) from None  # fmt: skip


def ceil_to_step(t_ns: int, dt_ns: int) -> int:
    """The first physics step time (ns) at or after ``t_ns``."""
    return -(-t_ns // dt_ns) * dt_ns


@dataclass(frozen=True)
class Done:
    """One ``uv_msgs/SyncDone`` message (field meanings there).

    Args:
        node: the participant's name.
        through_ns: sim time it is done through; :data:`JOINED` for its hello.
        next_ns: sim time it next acts by itself; :data:`NEVER` if only on its inputs.
        topics: the loop topics it publishes.
        sent: messages published on each of ``topics`` since it started.
        world: the world's own message (it opens the round ``through_ns``).
        participants: the world's message only: who it waits for in this round.
        inputs: hello only: the loop topics it reads.
        matched: hello only: subscriptions matched to its publisher of each of ``topics``,
            then to its done publisher.
        lags: hello only: the lag (0 or 1) of each of ``inputs``.
    """

    node: str
    through_ns: int
    next_ns: int = NEVER
    topics: tuple[str, ...] = ()
    sent: tuple[int, ...] = ()
    world: bool = False
    participants: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    matched: tuple[int, ...] = ()
    lags: tuple[int, ...] = ()
    counts: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "counts", dict(zip(self.topics, self.sent, strict=False)))


class _Counts:
    """Messages sent and received per loop topic, and the newest done of everyone heard."""

    def __init__(self, name: str, inputs: Mapping[str, int], outputs: Sequence[str]) -> None:
        self.name = name
        self.inputs: dict[str, int] = {}
        for topic, lag in inputs.items():
            self.add_input(topic, lag)
        self.outputs: tuple[str, ...] = ()
        self._sent: dict[str, int] = {}
        for topic in outputs:
            self.add_output(topic)
        self._received: dict[str, int] = defaultdict(int)
        # Messages given up for lost (rebase): counted as received.
        self._written_off: dict[str, int] = defaultdict(int)
        self.latest: dict[str, Done] = {}
        self.hellos: dict[str, Done] = {}

    def add_input(self, topic: str, lag: int = 0) -> None:
        """Read ``topic`` too (lag 0 or 1, see :class:`Ledger`).

        Raises:
            ConfigError: a lag other than 0 or 1.
        """
        if lag not in (0, 1):
            raise ConfigError(f"sync inputs[{topic}]", "lag must be 0 or 1", lag)
        self.inputs[topic] = lag

    def add_output(self, topic: str) -> None:
        """Publish ``topic`` too."""
        if topic not in self._sent:
            self.outputs = (*self.outputs, topic)
            self._sent[topic] = 0

    def sent(self, topic: str) -> None:
        """One message published on ``topic`` (not an output: not counted)."""
        if topic in self._sent:
            self._sent[topic] += 1

    def received(self, topic: str) -> None:
        """One message received on ``topic``."""
        self._received[topic] += 1

    def heard(self, done: Done) -> bool:
        """Take a hello or a done from someone; returns whether anything changed.

        Our own is ignored; an older done never replaces a newer.
        """
        if done.node == self.name and not done.world:
            return False
        old = self.latest.get(done.node)
        if done.through_ns == JOINED:
            self.hellos[done.node] = done
            if old is not None and old.through_ns != JOINED:
                return False  # a hello (re-sent, or delivered late) never hides a done
        elif old is not None and done.through_ns < old.through_ns:
            return False
        self.latest[done.node] = done
        return True

    def feeds(self, sender: str) -> int | None:
        """The smallest lag of our inputs that ``sender`` publishes.

        None: it feeds us none, or we have not heard what it publishes.
        """
        done = self.latest.get(sender)
        if done is None:
            return None
        lags = [self.inputs[t] for t in done.topics if t in self.inputs]
        return min(lags) if lags else None

    def shortfall(self, topic: str, senders: Sequence[str]) -> int:
        """Messages on ``topic`` that ``senders`` have published and we have not received."""
        needed = 0
        for s in senders:
            done = self.latest.get(s)
            if done is not None:
                needed += done.counts.get(topic, 0)
        return needed - self._received[topic] - self._written_off[topic]

    def write_off(self, topic: str, count: int) -> None:
        """Treat ``count`` messages on ``topic`` as received (they are lost)."""
        self._written_off[topic] += max(0, count)

    def own(self, through_ns: int, next_ns: int, **extra: object) -> Done:
        """Our own done, with the counts so far."""
        return Done(
            node=self.name,
            through_ns=through_ns,
            next_ns=next_ns,
            topics=self.outputs,
            sent=tuple(self._sent[t] for t in self.outputs),
            **extra,  # type: ignore[arg-type]
        )


@dataclass
class _Round:
    t_ns: int
    participants: tuple[str, ...]


class Ledger(_Counts):
    """A participant's view of the rounds: which it may close, and what it still misses.

    Args:
        name: its participant name.
        inputs: the loop topics it reads -> lag (0: needed through the round itself, 1: only
            through the round before, for an input that comes back from downstream).
        outputs: the loop topics it publishes.
    """

    def __init__(
        self, name: str, inputs: Mapping[str, int] | None = None, outputs: Sequence[str] = ()
    ) -> None:
        super().__init__(name, inputs or {}, outputs)
        self._rounds: list[_Round] = []
        self.finished_ns = JOINED
        self._newest_ns = JOINED  # the newest round the world has opened
        # Members never heard from that we stopped waiting for (see give_up_on).
        self._unheard: set[str] = set()
        # Joined a world already under way (restarted): what was sent before is not ours.
        self._late = False

    def heard(self, done: Done) -> bool:
        """As :meth:`_Counts.heard`; a world's done also opens its round or renews its list.

        Returns:
            Whether anything changed.
        """
        changed = super().heard(done)
        self._unheard.discard(done.node)
        if done.world and done.through_ns > self._newest_ns:
            if self._newest_ns == JOINED and done.through_ns > 0:
                self._late = True
            self._newest_ns = done.through_ns
            self._rounds.append(_Round(done.through_ns, tuple(done.participants)))
        elif done.world:
            # The same round again with a new list: someone was dropped or is back.
            for r in self._rounds:
                if r.t_ns == done.through_ns:
                    r.participants = tuple(done.participants)
        return changed

    def pending(self) -> int | None:
        """The round (sim time, ns) it must close next, or None (no open round)."""
        return self._rounds[0].t_ns if self._rounds else None

    def takes_part(self) -> bool:
        """Whether the world waits for us in the pending round (False: close it at once)."""
        return bool(self._rounds) and self.name in self._rounds[-1].participants

    def members(self) -> tuple[str, ...]:
        """Who else takes part, the world first.

        From the newest list: a participant the world has dropped is waited for no more, even in a
        round that opened before it was dropped.
        """
        others = self._rounds[-1].participants if self._rounds else ()
        skip = (self.name, WORLD, *self._unheard)
        return (WORLD, *(n for n in others if n not in skip))

    def give_up_on(self, names: Sequence[str]) -> None:
        """Stop waiting for members never heard from (no hello, no done) until they are.

        A participant that joins late (restarted) hears the others' hellos from their latched
        topic, but one can be missing: then the round waited for ever for "position_controller:
        not heard from" (found by the fault campaign's soak: a restarted interpreter stalled
        every round for ``sync_timeout``). A member that fed us would have been heard from; one
        never heard from in ``sync_timeout`` does not feed us, or is gone.
        """
        self._unheard.update(n for n in names if n not in self.latest)

    def complete(self) -> bool:
        """Whether the pending round may close now (the fast check; see :meth:`missing`)."""
        t_ns = self.pending()
        if t_ns is None:
            return False
        if not self.takes_part():
            return True
        members = self.members()
        for who in members:
            done = self.latest.get(who)
            if done is None:
                return False
            lag = self.feeds(who)
            if lag is not None and done.through_ns < (t_ns if lag == 0 else self.finished_ns):
                return False
        if self._late:
            # A late joiner's first round: the senders' counts run from their start, ours from
            # ours; what they sent before we listened will never come (a restarted controller
            # waited sync_timeout for 747 IMU messages of before its time, and fell silent).
            self._late = False
            self.rebase()
        return all(self.shortfall(topic, members) <= 0 for topic in self.inputs)

    def missing(self) -> list[str]:
        """What the pending round still waits for ([] when it may close), in words.

        A round whose list does not name us (we joined late, or were dropped) waits for
        nothing: we close it at once, writing off what did not come, and take part again.
        """
        t_ns = self.pending()
        if t_ns is None:
            return ["no open round"]
        if not self.takes_part():
            return []
        out: list[str] = []
        members = self.members()
        for who in members:
            done = self.latest.get(who)
            if done is None:
                out.append(f"{who}: not heard from")
                continue
            lag = self.feeds(who)
            if lag is None:
                continue  # it does not feed us
            need = t_ns if lag == 0 else self.finished_ns
            if done.through_ns < need:
                out.append(f"{who}: done through {_s(done.through_ns)}, not {_s(need)}")
        for topic in self.inputs:
            short = self.shortfall(topic, members)
            if short > 0:
                out.append(f"{topic}: {short} message(s) not received")
        return out

    def finish(self, next_ns: int) -> Done:
        """Close the pending round; our done for it (to publish).

        Raises:
            ValueError: no open round.
        """
        if not self._rounds:
            raise ValueError("no open round to finish")
        if not self.takes_part():
            self.rebase()
        self._late = False  # aligned: by that rebase, or by complete()'s for a listed round
        r = self._rounds.pop(0)
        self.finished_ns = r.t_ns
        return self.own(r.t_ns, next_ns)

    def rebase(self) -> list[str]:
        """Give up waiting for published messages that never came; returns them, in words.

        They were lost in the middleware, or sent before we joined.
        """
        members = self.members()
        out = []
        for topic in self.inputs:
            short = self.shortfall(topic, members)
            if short > 0:
                self.write_off(topic, short)
                out.append(f"{topic}: {short}")
        return out

    def hello(self, matched: Sequence[int]) -> Done:
        """Our hello: joined, with our inputs and matched subscriptions.

        ``matched``: the matched subscriptions per output topic, then of the done topic.
        """
        return self.own(
            JOINED, NEVER, inputs=tuple(self.inputs), matched=tuple(matched),
            lags=tuple(self.inputs.values()),
        )  # fmt: skip


class WorldLedger(_Counts):
    """The world's view: who takes part, whether a round may close, and where to stop next.

    Args:
        inputs: the loop topics the world reads (thruster commands, steered sonar angles).
        outputs: the loop topics it publishes (the sensors).
        required: participants that must have joined before the first round.
    """

    def __init__(
        self,
        inputs: Mapping[str, int] | None = None,
        outputs: Sequence[str] = (),
        required: Sequence[str] = (),
    ) -> None:
        super().__init__(WORLD, inputs or {}, outputs)
        self.required = tuple(dict.fromkeys(required))
        self.members: list[str] = []
        self.round_ns = JOINED
        self._admit: list[str] = []

    def heard(self, done: Done) -> bool:
        """As :meth:`_Counts.heard`; one heard late (joined late, back after a drop) is admitted.

        It takes part from the next round on.

        Returns:
            Whether anything changed.
        """
        changed = super().heard(done)
        name = done.node
        if not (done.world or name == WORLD or self.round_ns == JOINED) and (
            name not in self.members and name not in self._admit
        ):
            # Joined late, or back after a drop: it takes part from the next round on.
            self._admit.append(name)
        return changed

    def readers(self) -> dict[str, int]:
        """How many participants (the world included) read each topic.

        The topics are the loop topics and the participants' done topics; each must be matched
        before the first round.
        """
        out: dict[str, int] = defaultdict(int)
        hellos = list(self.hellos.values())
        for topic in self.inputs:
            out[topic] += 1
        for h in hellos:
            for topic in h.inputs:
                out[topic] += 1
        # A participant's dones are read by the world and by every participant it feeds.
        for h in hellos:
            fed = sum(1 for o in hellos if o is not h and set(h.topics) & set(o.inputs))
            out[done_topic(h.node)] += 1 + fed
        out[done_topic(WORLD)] += len(hellos)
        return out

    def start_missing(self, own_matched: Mapping[str, int]) -> list[str]:
        """Before the first round: who or what is not there yet ([] to start).

        Args:
            own_matched: the world's own outputs and done topic -> subscriptions matched to
                its publishers.
        """
        out = [f"{n}: not joined" for n in self.required if n not in self.hellos]
        readers = self.readers()
        for h in self.hellos.values():
            for topic, matched in zip((*h.topics, done_topic(h.node)), h.matched, strict=False):
                if matched < readers[topic]:
                    out.append(f"{h.node}: {topic} matched to {matched} of {readers[topic]}")
        for topic, matched in own_matched.items():
            if matched < readers[topic]:
                out.append(f"{WORLD}: {topic} matched to {matched} of {readers[topic]}")
        return out

    def open(self, t_ns: int) -> Done:
        """Open the round at ``t_ns`` (ns of sim time); returns the world's done, to publish.

        The world has stepped there and published its sensors.
        """
        if self.round_ns == JOINED:
            self.members = sorted(n for n in self.hellos if n != WORLD)
        self.members.extend(n for n in self._admit if n not in self.members)
        self._admit = []
        self.round_ns = t_ns
        return self.announce()

    def announce(self) -> Done:
        """The world's done for the open round (again, after a drop: the new list)."""
        return self.own(self.round_ns, NEVER, world=True, participants=tuple(self.members))

    def complete(self) -> bool:
        """Whether the open round may close (the fast check; see :meth:`missing`)."""
        for name in self.members:
            done = self.latest.get(name)
            if done is None or done.through_ns < self.round_ns:
                return False
        return all(self.shortfall(topic, self.members) <= 0 for topic in self.inputs)

    def missing(self) -> list[str]:
        """What the open round still waits for ([] when the world may step on), in words."""
        out = []
        for name in self.members:
            done = self.latest.get(name)
            if done is None or done.through_ns < self.round_ns:
                through = "nothing" if done is None else _s(done.through_ns)
                out.append(f"{name}: done through {through}, not {_s(self.round_ns)}")
        for topic in self.inputs:
            short = self.shortfall(topic, self.members)
            if short > 0:
                out.append(f"{topic}: {short} message(s) not received")
        return out

    def _late(self, name: str, through: int) -> bool:
        done = self.latest.get(name)
        return done is None or done.through_ns < through

    def _stuck_on_itself(self, name: str, previous_ns: int) -> bool:
        """Whether a late member's own inputs are all in (its feeders are done).

        Such a member is the one that stopped, not one waiting for it.
        """
        hello = self.hellos.get(name)
        if hello is None:
            return True
        for feeder in self.members:
            done = self.latest.get(feeder)
            if feeder == name or done is None:
                continue
            lags = [lag for topic, lag in zip(hello.inputs, hello.lags, strict=False)
                    if topic in done.topics]  # fmt: skip
            if lags and self._late(feeder, self.round_ns if min(lags) == 0 else previous_ns):
                return False
        return True

    def drop(self, previous_ns: int = JOINED) -> list[str]:
        """Go on without the members that stopped; returns their names.

        A member that stopped is one not done with the open round whose own inputs are all in;
        those waiting for it are not dropped, they go on as soon as the new list reaches them.
        Each is back from the round after it next reports.

        Args:
            previous_ns: the round before the open one (a lagged input is needed only
                through it).
        """
        late = [n for n in self.members if self._late(n, self.round_ns)]
        stopped = [n for n in late if self._stuck_on_itself(n, previous_ns)]
        late = stopped or late  # a cycle with nobody's inputs in: drop all of it
        for n in late:
            self.members.remove(n)
        for topic in self.inputs:
            short = self.shortfall(topic, self.members)
            if short > 0:
                self.write_off(topic, short)
        return late

    def next_stop(self, dt_ns: int, end_ns: int) -> int:
        """The next round's time (ns of sim time): on the step grid ``dt_ns``, at most ``end_ns``.

        It is the earliest ``next_ns`` after the open round among the members (one already past:
        the next step), and no later than :data:`MAX_ROUND_NS` after the open round: a world
        that nobody asks to stop (every participant dropped, or all waiting on their inputs)
        would otherwise run to its end in one round, with no ``/clock`` for the nodes on sim
        time and no round for a dropped participant to come back at (found by the fault
        campaign: a stopped supervisor left the world running alone, unstoppable).
        """
        stop = min(end_ns, ceil_to_step(self.round_ns + MAX_ROUND_NS, dt_ns))
        for name in self.members:
            done = self.latest.get(name)
            if done is None or done.next_ns == NEVER:
                continue
            want = max(done.next_ns, self.round_ns + dt_ns)
            stop = min(stop, ceil_to_step(want, dt_ns))
        return stop

    def slowest(self) -> str:
        """A member not yet done with the open round ("" when none): for progress lines."""
        for name in self.members:
            done = self.latest.get(name)
            if done is None or done.through_ns < self.round_ns:
                return name
        return ""


def _s(t_ns: int) -> str:
    return "nothing" if t_ns == JOINED else f"t={t_ns * 1e-9:.3f} s"
