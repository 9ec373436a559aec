"""Tests of the tether / acoustic link: delay, bit-rate budget, queue bound, loss, order."""

from __future__ import annotations

import math

import pytest
from numpy.testing import assert_allclose

from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.link_model import LinkMode, LinkModel, LinkSpec, link_from_mapping

ACOUSTIC = LinkSpec(mode=LinkMode.ACOUSTIC, bit_rate=8000.0)  # 1000 bytes/s: easy arithmetic


def test_tether_has_no_delay() -> None:
    """On a tether a message submitted at t is due at t, whatever the range."""
    link = LinkModel(LinkSpec())
    assert link.spec.bit_rate == math.inf
    assert link.submit(2.5, "down", "cmd", 1000, 3000.0)
    assert link.poll(2.5) == [("down", "cmd")]
    assert link.stats.delay == 0.0
    assert link.stats.down.delivered == 1


def test_acoustic_delay_is_range_over_c_plus_serialisation() -> None:
    """100 bytes at 8 kbit/s (0.1 s) over 1500 m at 1500 m/s (1 s) arrive 1.1 s later."""
    link = LinkModel(ACOUSTIC)
    assert link.submit(10.0, "up", "ping", 100, 1500.0)
    assert link.poll(11.0999) == []
    assert link.poll(11.1 + 1e-9) == [("up", "ping")]
    assert_allclose(link.stats.delay, 1.0, atol=1e-12)


def test_latency_adds_to_the_propagation_on_either_mode() -> None:
    """A 2 s latency: a tether's message arrives 2 s later; an acoustic one 2 s + range / c +
    serialisation (1 s + 0.1 s here)."""
    tether = LinkModel(LinkSpec(latency=2.0))
    assert tether.submit(5.0, "down", "cmd", 100, 3000.0)
    assert tether.poll(6.999) == []
    assert tether.poll(7.0 + 1e-9) == [("down", "cmd")]
    acoustic = LinkModel(LinkSpec(mode=LinkMode.ACOUSTIC, bit_rate=8000.0, latency=2.0))
    assert acoustic.submit(10.0, "up", "ping", 100, 1500.0)
    assert acoustic.poll(13.0999) == []
    assert acoustic.poll(13.1 + 1e-9) == [("up", "ping")]
    assert LinkSpec(latency=2.0).delay(3000.0) == 2.0
    assert LinkSpec(latency=2.0).delayed
    assert not LinkSpec().delayed


def test_each_directions_clock_is_its_latest_submission() -> None:
    link = LinkModel(LinkSpec())
    assert link.clock("up") == 0.0
    link.submit(3.5, "up", "imu", 10, 0.0)
    link.submit(1.0, "down", "cmd", 10, 0.0)
    assert (link.clock("up"), link.clock("down")) == (3.5, 1.0)
    with pytest.raises(ConfigError, match="direction"):
        link.clock("sideways")


def test_acoustic_default_bit_rate_and_overhead() -> None:
    """Default acoustic rate is 30 kbit/s; 10 overhead bytes on 365 bytes take 0.1 s to send."""
    spec = LinkSpec(mode=LinkMode.ACOUSTIC, overhead_bytes=10)
    assert spec.bit_rate == 30000.0
    link = LinkModel(spec)
    link.submit(0.0, "down", "a", 365, 0.0)
    assert link.poll(0.0999) == []
    assert link.poll(0.1 + 1e-9) == [("down", "a")]


def test_bit_rate_budget_queues_messages() -> None:
    """Three 500-byte messages at once leave at 0.5, 1.0, 1.5 s (+1 s of water)."""
    link = LinkModel(ACOUSTIC)
    for name in "abc":
        assert link.submit(0.0, "down", name, 500, 1500.0)
    assert link.stats.down.queued == 3
    assert link.stats.bits_in_flight == 3 * 4000
    assert link.poll(1.49) == []
    assert link.poll(1.51) == [("down", "a")]
    assert link.poll(2.01) == [("down", "b")]
    assert link.poll(2.51) == [("down", "c")]
    assert link.stats.down.queued == 0


def test_directions_are_independent_channels() -> None:
    """A long up message does not delay a down message."""
    link = LinkModel(ACOUSTIC)
    link.submit(0.0, "up", "video", 10000, 0.0)  # 10 s on the up channel
    link.submit(0.0, "down", "cmd", 10, 0.0)
    assert link.poll(0.02) == [("down", "cmd")]


def test_queue_bound_drops_and_counts() -> None:
    """With max_queue 2, a third message while two are still at the transmitter is dropped."""
    link = LinkModel(LinkSpec(mode=LinkMode.ACOUSTIC, bit_rate=8000.0, max_queue=2))
    assert link.submit(0.0, "down", "a", 1000, 0.0)  # sent 0..1 s
    assert link.submit(0.0, "down", "b", 1000, 0.0)  # waits, sent 1..2 s
    assert not link.submit(0.5, "down", "c", 1000, 0.0)
    assert link.submit(1.0, "down", "d", 1000, 0.0)  # a has left: room again
    stats = link.stats.down
    assert (stats.sent, stats.dropped_queue, stats.lost, stats.queued) == (4, 1, 0, 3)
    assert [p for _, p in link.poll(10.0)] == ["a", "b", "d"]


def test_seeded_loss_rate_within_binomial_tolerance() -> None:
    """With p = 0.2 over 5000 messages the lost fraction is within 4 sigma of 0.2."""
    n, p = 5000, 0.2
    link = LinkModel(LinkSpec(loss_probability=p, seed=42, max_queue=n))
    accepted = sum(link.submit(0.0, "up", i, 10, 0.0) for i in range(n))
    sigma = math.sqrt(n * p * (1 - p))  # binomial std of the count, ~28
    assert abs(link.stats.up.lost - n * p) < 4.0 * sigma
    assert accepted == n - link.stats.up.lost
    assert len(link.poll(0.0)) == accepted


def test_loss_is_deterministic_for_a_seed() -> None:
    """Two links with the same seed lose the same messages; another seed loses others."""

    def lost(seed: int) -> list[bool]:
        link = LinkModel(LinkSpec(loss_probability=0.5, seed=seed))
        return [link.submit(float(i), "down", i, 1, 0.0) for i in range(200)]

    assert lost(7) == lost(7)
    assert lost(7) != lost(8)


def test_loss_pattern_of_one_direction_ignores_the_other() -> None:
    """Up traffic does not change which down messages are lost (one stream per direction)."""

    def down_pattern(with_up: bool) -> list[bool]:
        link = LinkModel(LinkSpec(loss_probability=0.5, seed=3))
        out = []
        for i in range(100):
            if with_up:
                link.submit(float(i), "up", i, 1, 0.0)
            out.append(link.submit(float(i), "down", i, 1, 0.0))
        return out

    assert down_pattern(True) == down_pattern(False)


def test_lost_message_still_uses_airtime() -> None:
    """A lost 1000-byte message still keeps the transmitter busy for 1 s."""
    link = LinkModel(LinkSpec(mode=LinkMode.ACOUSTIC, bit_rate=8000.0, loss_probability=1.0))
    assert not link.submit(0.0, "down", "lost", 1000, 0.0)
    assert link.stats.bits_in_flight == 8000
    assert link.stats.down.queued == 0
    link2 = LinkModel(
        LinkSpec(mode=LinkMode.ACOUSTIC, bit_rate=8000.0, max_queue=1, loss_probability=1.0)
    )
    link2.submit(0.0, "down", "lost", 1000, 0.0)
    assert not link2.submit(0.5, "down", "next", 1, 0.0)
    assert link2.stats.down.dropped_queue == 1


def test_order_preserved_when_range_shrinks() -> None:
    """A later message never overtakes an earlier one, even if the range shrank meanwhile."""
    link = LinkModel(LinkSpec(mode=LinkMode.ACOUSTIC, bit_rate=1e9))
    link.submit(0.0, "up", "far", 1, 3000.0)  # arrives at ~2 s
    link.submit(0.1, "up", "near", 1, 15.0)  # would arrive at ~0.11 s
    assert link.poll(1.0) == []
    assert [p for _, p in link.poll(3.0)] == ["far", "near"]


def test_poll_merges_directions_in_arrival_order() -> None:
    """Messages from both directions come out sorted by arrival time."""
    link = LinkModel(ACOUSTIC)
    link.submit(0.0, "down", "d1", 100, 0.0)  # 0.1
    link.submit(0.0, "up", "u1", 50, 0.0)  # 0.05
    link.submit(0.0, "up", "u2", 100, 0.0)  # 0.15
    assert link.poll(1.0) == [("up", "u1"), ("down", "d1"), ("up", "u2")]


def test_bad_calls_rejected() -> None:
    """Unknown direction, negative size and time going backwards are refused."""
    link = LinkModel(LinkSpec())
    with pytest.raises(ValueError, match="direction"):
        link.submit(0.0, "sideways", None, 1, 0.0)
    with pytest.raises(ValueError, match="size_bytes"):
        link.submit(0.0, "up", None, -1, 0.0)
    link.poll(5.0)
    with pytest.raises(ValueError, match="backwards"):
        link.poll(4.0)


def test_link_from_mapping_defaults_and_values() -> None:
    """An empty mapping is a tether; given keys are read."""
    assert link_from_mapping({}, "link", "s.yaml") == LinkSpec()
    spec = link_from_mapping(
        {
            "mode": "acoustic",
            "sound_speed": 1600,
            "loss_probability": 0.1,
            "max_queue": 5,
            "seed": 3,
            "overhead_bytes": 8,
        },
        "link",
        "s.yaml",
    )
    assert spec == LinkSpec(
        mode=LinkMode.ACOUSTIC,
        sound_speed=1600.0,
        bit_rate=30000.0,
        loss_probability=0.1,
        max_queue=5,
        seed=3,
        overhead_bytes=8,
    )


@pytest.mark.parametrize(
    ("data", "pattern"),
    [
        ({"mode": "radio"}, r"link\.mode: must be one of tether, acoustic \(got 'radio'\)"),
        ({"sound_speed": 0}, r"link\.sound_speed: must be > 0 \(got 0\)"),
        ({"bit_rate": "fast"}, r"link\.bit_rate: must be a number \(got 'fast'\)"),
        ({"bit_rate": float("inf")}, r"link\.bit_rate: must be finite"),
        ({"loss_probability": 1.5}, r"link\.loss_probability: must be <= 1 \(got 1\.5\)"),
        ({"max_queue": 0}, r"link\.max_queue: must be >= 1 \(got 0\)"),
        ({"max_queue": 2.5}, r"link\.max_queue: must be an integer \(got 2\.5\)"),
        ({"seed": True}, r"link\.seed: must be an integer \(got True\)"),
        ({"overhead_bytes": -1}, r"link\.overhead_bytes: must be >= 0"),
        ({"delay": 1}, r"link\.delay: unknown field"),
        ({"latency": -0.5}, r"link\.latency: must be >= 0"),
    ],
)
def test_link_from_mapping_bad_fields(data: dict[str, object], pattern: str) -> None:
    """Each bad key is a ConfigError naming the file, the field and the value."""
    with pytest.raises(ConfigError, match=r"s\.yaml: " + pattern):
        link_from_mapping(data, "link", "s.yaml")
