"""The channel between the surface and the vehicle computers: a tether or an acoustic link.

Each direction (``down``: surface to vehicle, ``up``: vehicle to surface) is a FIFO channel with
one transmitter. A message submitted at time t starts transmitting when the transmitter is free,
takes ``8 * (size + overhead) / bit_rate`` seconds to send, and arrives ``range / sound_speed``
after its last bit left (acoustic; a tether adds no delay). Whether the receiver loses it is
drawn from the seeded generator at submit; a lost message still occupies the channel for its
transmission time (the transmitter cannot know). A message that finds ``max_queue`` messages
still at the transmitter (waiting or being sent) is dropped and counted separately. The model is
deterministic given the seed and the sequence of calls.

References: report ch. 1 (sonic link: ~1600 m/s, one second of delay per 1600 m, ~30 kbit/s in
good conditions, much less in poor), ch. 5.4 (data communication), DESIGN §7.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from uv_sim_node.core.config import get_float, get_int, get_str, reject_unknown
from uv_sim_node.core.errors import ConfigError

DIRECTIONS = ("down", "up")
"""``down``: surface to vehicle (commands); ``up``: vehicle to surface (telemetry)."""

ACOUSTIC_BIT_RATE = 30000.0
"""bit/s, the report's sonic link "under good conditions" (ch. 1)."""

ARRIVAL_TOLERANCE = 1e-12
"""s: a message whose arrival time is this close after ``t`` counts as arrived at ``t``."""

_FIELDS = (
    "mode",
    "sound_speed",
    "bit_rate",
    "loss_probability",
    "max_queue",
    "seed",
    "overhead_bytes",
    "latency",
)


class LinkMode(Enum):
    """How the two computers are connected."""

    TETHER = "tether"
    ACOUSTIC = "acoustic"


@dataclass(frozen=True)
class LinkSpec:
    """Parameters of the link.

    Args:
        mode: tether (no propagation delay) or acoustic.
        sound_speed: m/s, > 0, speed of sound (acoustic propagation delay = range / c).
        bit_rate: bit/s, > 0 (inf: no serialisation time). NaN (the default) means the mode's
            default: 30000 for acoustic, inf for a tether.
        loss_probability: in [0, 1], chance that the receiver loses a message.
        max_queue: >= 1, messages per direction that may wait or be in transmission.
        seed: seeds the loss draws (one independent stream per direction).
        overhead_bytes: >= 0, framing bytes added to every message's payload.
        latency: s, >= 0, a fixed delay added to every message on top of the propagation
            (a modem's processing, a relay or satellite hop; the fault campaign's 2 s delay).

    Raises:
        ConfigError: a field out of its range, named ``LinkSpec.<field>``.

    References: report ch. 1; DESIGN §7.
    """

    mode: LinkMode = LinkMode.TETHER
    sound_speed: float = 1500.0
    bit_rate: float = math.nan
    loss_probability: float = 0.0
    max_queue: int = 100
    seed: int = 0
    overhead_bytes: int = 0
    latency: float = 0.0

    def __post_init__(self) -> None:
        if math.isnan(self.bit_rate):
            default = ACOUSTIC_BIT_RATE if self.mode is LinkMode.ACOUSTIC else math.inf
            object.__setattr__(self, "bit_rate", default)  # frozen: resolve once, here
        problems = {  # field: (out of range, what it must be)
            "sound_speed": (
                not (math.isfinite(self.sound_speed) and self.sound_speed > 0.0),
                "must be finite and > 0 m/s",
            ),
            "bit_rate": (not self.bit_rate > 0.0, "must be > 0 bit/s (inf: no serialisation)"),
            "loss_probability": (not 0.0 <= self.loss_probability <= 1.0, "must be in [0, 1]"),
            "max_queue": (self.max_queue < 1, "must be >= 1"),
            "overhead_bytes": (self.overhead_bytes < 0, "must be >= 0"),
            "latency": (
                not (math.isfinite(self.latency) and self.latency >= 0.0),
                "must be finite and >= 0 s",
            ),
        }
        for name, (bad, rule) in problems.items():
            if bad:
                raise ConfigError(f"LinkSpec.{name}", rule, getattr(self, name))

    @property
    def propagation(self) -> bool:
        """True when messages take range / sound_speed to arrive (acoustic)."""
        return self.mode is LinkMode.ACOUSTIC

    @property
    def delayed(self) -> bool:
        """True when a message takes time to arrive besides its serialisation."""
        return self.propagation or self.latency > 0.0

    def delay(self, range_m: float) -> float:
        """s from the end of a message's transmission to its arrival, at ``range_m``."""
        travel = range_m / self.sound_speed if self.propagation else 0.0
        return travel + self.latency


@dataclass(frozen=True)
class DirectionStats:
    """Counters of one direction since the start.

    Args:
        sent: messages submitted (accepted or not).
        delivered: messages handed out by ``poll``.
        lost: messages lost in the channel (drawn at submit).
        dropped_queue: messages refused because the queue was full.
        queued: accepted messages still to be delivered (waiting, sending or propagating).
        bits_in_flight: bits of the messages still in the channel, lost ones included.
    """

    sent: int
    delivered: int
    lost: int
    dropped_queue: int
    queued: int
    bits_in_flight: int


@dataclass(frozen=True)
class LinkStats:
    """A snapshot of the link at the last time it was given (submit or poll).

    Args:
        down: surface to vehicle counters.
        up: vehicle to surface counters.
        delay: s, propagation delay at the last range submitted (0 for a tether).
        bits_in_flight: bits in both directions still in the channel.
    """

    down: DirectionStats
    up: DirectionStats
    delay: float
    bits_in_flight: int


@dataclass
class _Message:
    arrival: float
    bits: int
    lost: bool
    payload: object
    seq: int


@dataclass
class _Channel:
    """One direction's transmitter and the messages in the water."""

    rng: np.random.Generator
    busy_until: float = 0.0
    at_transmitter: deque[float] = dataclasses.field(
        default_factory=deque
    )  # end-of-transmission times
    in_flight: deque[_Message] = dataclasses.field(default_factory=deque)  # in arrival order
    last_arrival: float = 0.0
    sent: int = 0
    delivered: int = 0
    lost: int = 0
    dropped_queue: int = 0

    def prune(self, t: float) -> None:
        """Forget transmissions finished by t."""
        while self.at_transmitter and self.at_transmitter[0] <= t:
            self.at_transmitter.popleft()

    def stats(self) -> DirectionStats:
        return DirectionStats(
            sent=self.sent,
            delivered=self.delivered,
            lost=self.lost,
            dropped_queue=self.dropped_queue,
            queued=sum(1 for m in self.in_flight if not m.lost),
            bits_in_flight=sum(m.bits for m in self.in_flight),
        )


class LinkModel:
    """The tether / acoustic channel, deterministic given ``spec.seed`` and the calls.

    Args:
        spec: the link parameters.

    References: report ch. 1 and 5.4; DESIGN §7.
    """

    def __init__(self, spec: LinkSpec) -> None:
        self.spec = spec
        streams = np.random.SeedSequence(spec.seed).spawn(len(DIRECTIONS))
        self._channels = {
            d: _Channel(rng=np.random.default_rng(s))
            for d, s in zip(DIRECTIONS, streams, strict=True)
        }
        self._t = dict.fromkeys(DIRECTIONS, 0.0)
        self._delay = 0.0
        self._seq = 0

    def submit(
        self, t: float, direction: str, payload: object, size_bytes: int, range_m: float
    ) -> bool:
        """Offer a message to the channel.

        Args:
            t: s, now (must not go back in time).
            direction: ``down`` (surface to vehicle) or ``up``.
            payload: anything; handed back unchanged by ``poll``.
            size_bytes: >= 0, payload size (the overhead is added).
            range_m: m, >= 0, distance between the two ends now (held for this message).

        Returns:
            True if the message will be delivered; False if it was dropped (queue full) or lost.

        Raises:
            ConfigError: unknown direction, negative size or range, or time going backwards.
        """
        channel = self._channel(direction)
        if size_bytes < 0:
            raise ConfigError("size_bytes", "must be >= 0", size_bytes)
        if not (math.isfinite(range_m) and range_m >= 0.0):
            raise ConfigError("range_m", "must be finite and >= 0 m", range_m)
        self._advance(t, direction)
        channel.sent += 1
        channel.prune(t)
        if len(channel.at_transmitter) >= self.spec.max_queue:
            channel.dropped_queue += 1
            return False
        # Draw for every accepted message, so the loss pattern does not depend on p's value.
        lost = bool(channel.rng.random() < self.spec.loss_probability)
        bits = 8 * (size_bytes + self.spec.overhead_bytes)
        start = max(t, channel.busy_until)
        end = start + bits / self.spec.bit_rate
        channel.busy_until = end
        channel.at_transmitter.append(end)
        self._delay = self.spec.delay(range_m)
        # FIFO: a message never overtakes the previous one (the range may shrink between them).
        arrival = max(end + self._delay, channel.last_arrival)
        channel.last_arrival = arrival
        channel.in_flight.append(_Message(arrival, bits, lost, payload, self._seq))
        self._seq += 1
        if lost:
            channel.lost += 1
        return not lost

    def poll(self, t: float, direction: str | None = None) -> list[tuple[str, object]]:
        """Messages that have arrived by t, in arrival order (submit order on ties).

        Args:
            t: s, now (must not go back in time, per direction).
            direction: only this direction's (default: both).

        Returns:
            ``(direction, payload)`` pairs; lost messages are never returned.

        Raises:
            ConfigError: unknown direction, or time going backwards.
        """
        if direction is not None:
            self._channel(direction)  # an unknown direction is refused, not a KeyError
        directions = DIRECTIONS if direction is None else (direction,)
        for d in directions:
            self._advance(t, d)
        due: list[tuple[float, int, str, object]] = []
        for d in directions:
            channel = self._channels[d]
            channel.prune(t)
            # 1 ps of tolerance: an arrival computed in float at a step's time is due at it.
            while channel.in_flight and channel.in_flight[0].arrival <= t + ARRIVAL_TOLERANCE:
                msg = channel.in_flight.popleft()
                if not msg.lost:
                    channel.delivered += 1
                    due.append((msg.arrival, msg.seq, d, msg.payload))
        due.sort(key=lambda item: (item[0], item[1]))
        return [(direction, payload) for _, _, direction, payload in due]

    def next_arrival(self, direction: str) -> float | None:
        """s, when the next message still in the channel arrives (None: none in it)."""
        channel = self._channel(direction)
        return channel.in_flight[0].arrival if channel.in_flight else None

    @property
    def stats(self) -> LinkStats:
        """Counters as of the last submit or poll."""
        down = self._channels["down"].stats()
        up = self._channels["up"].stats()
        return LinkStats(
            down=down,
            up=up,
            delay=self._delay,
            bits_in_flight=down.bits_in_flight + up.bits_in_flight,
        )

    def _channel(self, direction: str) -> _Channel:
        try:
            return self._channels[direction]
        except KeyError:
            raise ConfigError(
                "direction", f"must be one of {', '.join(DIRECTIONS)}", direction
            ) from None

    def clock(self, direction: str) -> float:
        """s: the time of the latest submission in ``direction`` (0 before any)."""
        self._channel(direction)  # names a bad direction
        return self._t[direction]

    def _advance(self, t: float, direction: str) -> None:
        # Each direction's clock on its own: in sync pacing the two are served in their own
        # rounds (docs/sync.md), and only each channel's order matters.
        last = self._t[direction]
        if not math.isfinite(t) or t < last:
            raise ConfigError("t", f"must be finite and not go backwards (last {last!r} s)", t)
        self._t[direction] = t


def link_from_mapping(data: Mapping[str, Any], field: str, source: str) -> LinkSpec:
    """Read the scenario's ``link:`` mapping.

    Keys (all optional): ``mode`` (tether | acoustic, default tether), ``sound_speed`` (m/s),
    ``bit_rate`` (bit/s; default 30000 acoustic, unlimited tether), ``loss_probability``,
    ``max_queue``, ``seed``, ``overhead_bytes``, ``latency`` (s).

    Args:
        data: the mapping (empty for the defaults).
        field: its dotted path (``link``), for error messages.
        source: the file it came from.

    Raises:
        ConfigError: unknown key or bad value, naming ``field.key`` and the value.
    """
    reject_unknown(data, _FIELDS, field, source)
    mode = LinkMode(
        get_str(
            data,
            "mode",
            field,
            source,
            default=LinkMode.TETHER.value,
            choices=[m.value for m in LinkMode],
        )
    )
    return LinkSpec(
        mode=mode,
        sound_speed=get_float(
            data, "sound_speed", field, source, default=1500.0, minimum=0.0, strict_minimum=True
        ),
        bit_rate=get_float(
            data, "bit_rate", field, source, default=math.nan, minimum=0.0, strict_minimum=True
        ),
        loss_probability=get_float(
            data, "loss_probability", field, source, default=0.0, minimum=0.0, maximum=1.0
        ),
        max_queue=get_int(data, "max_queue", field, source, default=100, minimum=1),
        seed=get_int(data, "seed", field, source, default=0, minimum=0),
        overhead_bytes=get_int(data, "overhead_bytes", field, source, default=0, minimum=0),
        latency=get_float(data, "latency", field, source, default=0.0, minimum=0.0),
    )
