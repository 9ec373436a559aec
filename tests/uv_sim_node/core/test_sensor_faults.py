"""Sonar faults of the world: parsing, blind and stuck in their windows, the log lines."""

from __future__ import annotations

import math

import pytest

from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.sensor_faults import (
    FaultKind,
    SensorFault,
    SensorFaults,
    parse_sensor_faults,
)
from uv_sim_node.core.sonar import SonarReading, range_message_value

NS = 1_000_000_000
SONARS = ("A", "B", "C", "D")


def _reading(r: float, angle: float = -1.0) -> SonarReading:
    return SonarReading(range=r, valid=True, trusted=r < 10.0, angle=angle)


def test_parse_entries_and_ignore_empty_ones() -> None:
    faults = parse_sensor_faults(["", "blind:C:20:10", " stuck : D : 40.5 : 0.25 "], SONARS)
    assert faults == (
        SensorFault(FaultKind.BLIND, "C", 20 * NS, 10 * NS),
        SensorFault(FaultKind.STUCK, "D", 40_500_000_000, 250_000_000),
    )
    assert faults[0].end_ns == 30 * NS
    assert parse_sensor_faults([""], SONARS) == ()


@pytest.mark.parametrize(
    ("entry", "problem"),
    [
        ("blind:C:20", "entries must look like kind:sonar:start_s:duration_s"),
        ("deaf:C:20:10", "the kind must be one of ['blind', 'stuck']"),
        ("blind:Z:20:10", "no sonar 'Z' on this vehicle (sonars: ['A', 'B', 'C', 'D'])"),
        ("blind:C:-1:10", "the start must be a number of s >= 0"),
        ("blind:C:x:10", "the start must be a number of s >= 0"),
        ("blind:C:20:0", "the duration must be a number of s > 0"),
        ("blind:C:20:nan", "the duration must be a number of s > 0"),
        ("blind:C:20:inf", "the duration must be a number of s > 0"),
    ],
)
def test_bad_entries_name_the_parameter_and_the_entry(entry: str, problem: str) -> None:
    with pytest.raises(ConfigError) as err:
        parse_sensor_faults(["blind:A:1:1", entry], SONARS)
    assert str(err.value) == f"sensor_faults: {problem} (got {entry!r})"


def test_blind_is_no_echo_in_the_window_only() -> None:
    sf = SensorFaults(parse_sensor_faults(["blind:C:20:10"], SONARS))
    good = _reading(3.2)
    assert sf.apply("C", 20 * NS - 1, good, 30.0) == good
    blind = sf.apply("C", 20 * NS, good, 30.0)
    assert blind == SonarReading(range=30.0, valid=False, trusted=False, angle=-1.0)
    assert range_message_value(blind.range, blind.valid) == math.inf  # a Range's "no echo"
    assert sf.apply("C", 30 * NS - 1, good, 30.0).valid is False
    assert sf.apply("C", 30 * NS, good, 30.0) == good
    assert sf.apply("D", 25 * NS, good, 30.0) == good  # another sonar


def test_stuck_repeats_the_reading_at_the_start() -> None:
    sf = SensorFaults(parse_sensor_faults(["stuck:D:40:10"], SONARS))
    assert sf.apply("D", 39 * NS, _reading(5.0), 30.0).range == 5.0
    first = sf.apply("D", 40 * NS, _reading(4.0, angle=-1.2), 30.0)
    assert (first.range, first.valid, first.trusted) == (4.0, True, True)
    later = sf.apply("D", 45 * NS, SonarReading(30.0, False, False, -0.9), 30.0)
    # The range held, the beam's own angle kept (a steered sonar still turns).
    assert later == SonarReading(range=4.0, valid=True, trusted=True, angle=-0.9)
    assert sf.apply("D", 50 * NS, _reading(12.0), 30.0).range == 12.0


def test_start_and_end_are_said_once() -> None:
    sf = SensorFaults(parse_sensor_faults(["blind:C:1:2"], SONARS))
    assert sf.events(990_000_000) == []
    assert sf.events(NS) == ["sensor fault: sonar C blind from t=1.000 s for 2 s (no echo)"]
    assert sf.events(NS + 10_000_000) == []
    assert sf.events(3 * NS) == ["sensor fault over: sonar C blind ended at t=3.000 s"]
    assert sf.events(4 * NS) == []
    assert not SensorFaults(())
