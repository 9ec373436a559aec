"""Tests of the thruster interpreter: acceptance, rejection, watchdog, counters."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

from uv_control_nodes.core.interpreter import (
    SEQ_MODULUS,
    InterpreterConfig,
    InterpreterError,
    InterpreterState,
    ThrusterInterpreter,
    is_newer,
)
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.vehicle import ThrusterSpec, VehicleParams

TIMEOUT = 0.5  # s; binary-exact, so deadline comparisons are exact in the tests


def _thruster(name: str, y: float, limit: float) -> ThrusterSpec:
    # Aft longitudinal thruster at (-0.5, y, 0): X = T, N = -y T.
    return ThrusterSpec(
        name=name,
        position=(-0.5, y, 0.0),
        direction=(1.0, 0.0, 0.0),
        unit_wrench=(1.0, 0.0, 0.0, 0.0, 0.0, -y),
        max_forward=limit,
        max_reverse=limit,
        time_constant=0.3,
    )


def _allocator() -> Allocator:
    """A two-thruster surge/yaw vehicle: max X 200 N, max N 50 N m."""
    zero = np.zeros(3)
    params = VehicleParams(
        name="twin",
        mass=50.0,
        buoyancy=490.0,
        r_g=zero,
        r_b=zero,
        inertia=np.eye(3),
        drag_quadratic=np.ones(6),
        drag_linear=np.zeros(6),
        added_mass=np.zeros(6),
        thrusters=(_thruster("port", -0.25, 100.0), _thruster("starboard", 0.25, 100.0)),
    )
    return Allocator(params)


def _interpreter() -> ThrusterInterpreter:
    return ThrusterInterpreter(_allocator(), InterpreterConfig(watchdog_timeout=TIMEOUT))


GOOD = np.array([100.0, 0.0, 0.0, 0.0, 0.0, 10.0])  # N, N m: feasible
GOOD_THRUST = np.array([70.0, 30.0])  # T_p + T_s = 100, 0.25 (T_p - T_s) = 10


def test_starts_waiting_with_thrusters_stopped() -> None:
    """Before any command the state is WAITING and the output is zero."""
    core = _interpreter()
    status = core.status()
    assert status.state is InterpreterState.WAITING
    assert status.reason
    assert status.last_seq == -1
    assert status.command_age == math.inf
    assert_allclose(core.output().thrust, [0.0, 0.0], atol=0.0)
    core.tick(100.0)
    assert core.status().state is InterpreterState.WAITING


def test_accepts_a_good_command() -> None:
    """A good command becomes the output and the state is ACTIVE."""
    core = _interpreter()
    result = core.on_command(1.0, 7, GOOD)
    assert result.accepted
    assert result.reason == ""
    assert_allclose(core.output().thrust, GOOD_THRUST, rtol=1e-12)
    status = core.status()
    assert status.state is InterpreterState.ACTIVE
    assert (status.last_seq, status.accepted, status.rejected) == (7, 1, 0)
    assert not status.saturated
    assert status.scale == 1.0


def test_watchdog_fires_after_timeout_not_before() -> None:
    """The thrusters keep running up to the deadline and stop just after it."""
    core = _interpreter()
    core.on_command(1.0, 1, GOOD)
    for t in (1.0, 1.25, 1.0 + TIMEOUT):
        core.tick(t)
        assert core.status().state is InterpreterState.ACTIVE, t
        assert_allclose(core.output().thrust, GOOD_THRUST, rtol=1e-12)
    core.tick(1.0 + TIMEOUT + 1e-9)
    status = core.status()
    assert status.state is InterpreterState.WATCHDOG
    assert "no command" in status.reason
    assert_allclose(core.output().thrust, [0.0, 0.0], atol=0.0)
    assert_allclose(status.command_age, TIMEOUT + 1e-9, rtol=1e-9)


def test_watchdog_recovers_when_commands_resume() -> None:
    """After the watchdog a good command drives the thrusters again, even with a reset seq."""
    core = _interpreter()
    core.on_command(0.0, 500, GOOD)
    core.tick(2.0)
    assert core.status().state is InterpreterState.WATCHDOG
    # A restarted sender counts from 0 again: accepted, because the stream was declared lost.
    result = core.on_command(2.5, 0, -GOOD)
    assert result.accepted
    assert core.status().state is InterpreterState.ACTIVE
    assert core.status().reason == ""
    assert_allclose(core.output().thrust, -GOOD_THRUST, rtol=1e-12)
    core.tick(2.5 + TIMEOUT)
    assert core.status().state is InterpreterState.ACTIVE


def test_regular_stream_never_trips() -> None:
    """Commands every 40 ms with ticks in between keep the interpreter ACTIVE."""
    core = _interpreter()
    for k in range(200):
        t = 0.04 * k
        assert core.on_command(t, k, GOOD).accepted
        core.tick(t + 0.02)
        assert core.status().state is InterpreterState.ACTIVE
    assert core.status().accepted == 200


def test_clock_going_back_stops_the_thrusters() -> None:
    """A sim-time reset (clock before the last command) trips the watchdog."""
    core = _interpreter()
    core.on_command(10.0, 1, GOOD)
    core.tick(0.1)
    assert core.status().state is InterpreterState.WATCHDOG
    assert "clock went back" in core.status().reason


@pytest.mark.parametrize(
    ("seq", "match"),
    [(10, "duplicate"), (9, "stale"), (10 - 2**31 + 1, "stale")],
)
def test_rejects_stale_and_duplicate_seq(seq: int, match: str) -> None:
    """A seq not newer than the last accepted is rejected and the output is kept."""
    core = _interpreter()
    core.on_command(0.0, 10, GOOD)
    result = core.on_command(0.1, seq % SEQ_MODULUS, -GOOD)
    assert not result.accepted
    assert match in result.reason
    assert "10" in result.reason
    assert_allclose(core.output().thrust, GOOD_THRUST, rtol=1e-12)
    status = core.status()
    assert (status.accepted, status.rejected, status.last_seq) == (1, 1, 10)
    assert status.last_rejection == result.reason


def test_seq_wraps_around() -> None:
    """After 2^32 - 1 comes 0: accepted; and 2^32 - 2 after 0 is stale."""
    core = _interpreter()
    assert core.on_command(0.0, SEQ_MODULUS - 1, GOOD).accepted
    assert core.on_command(0.1, 0, -GOOD).accepted
    assert core.on_command(0.2, 3, GOOD).accepted
    assert not core.on_command(0.3, SEQ_MODULUS - 2, -GOOD).accepted
    assert core.status().last_seq == 3


@pytest.mark.parametrize(
    ("seq", "last", "newer"),
    [
        (1, 0, True),
        (0, 1, False),
        (5, 5, False),
        (0, 2**32 - 1, True),
        (2**31, 0, False),
        (2**31 - 1, 0, True),
    ],
)
def test_is_newer(seq: int, last: int, newer: bool) -> None:
    """Serial-number comparison modulo 2^32 (half the range ahead is newer)."""
    assert is_newer(seq, last) is newer


@pytest.mark.parametrize(
    ("demand", "match"),
    [
        ([np.nan, 0, 0, 0, 0, 0], r"demand\[0\] \(X\): must be finite"),
        ([0, 0, 0, 0, 0, np.inf], r"demand\[5\] \(N\): must be finite"),
        ([0, 0, 0, -np.inf, 0, 0], r"demand\[3\] \(K\): must be finite"),
        ([1.0, 2.0, 3.0], "must be 6 numbers"),
        ("forward", "must be 6 numbers"),
        ([400.0 + 1e-9, 0, 0, 0, 0, 0], r"demand\[0\] \(X\): out of range"),
        ([0, 0, 0, 0, 0, -1e300], r"demand\[5\] \(N\): out of range"),
    ],
)
def test_rejects_bad_values_keeping_last_output(demand: object, match: str) -> None:
    """NaN, Inf, wrong length and out-of-range demands are rejected; the output is kept."""
    core = _interpreter()
    core.on_command(0.0, 1, GOOD)
    result = core.on_command(0.1, 2, demand)
    assert not result.accepted
    assert result.reason
    assert re.search(match, result.reason), result.reason
    assert_allclose(core.output().thrust, GOOD_THRUST, rtol=1e-12)
    assert np.isfinite(core.output().thrust).all()
    assert (core.status().accepted, core.status().rejected) == (1, 1)
    # The rejected command did not count as a sign of life for the watchdog.
    core.tick(0.0 + TIMEOUT + 1e-9)
    assert core.status().state is InterpreterState.WATCHDOG


def test_saturating_but_in_range_demand_is_accepted_and_scaled() -> None:
    """Between max_wrench and the out-of-range limit a demand is accepted, saturated."""
    core = _interpreter()
    result = core.on_command(0.0, 1, [300.0, 0, 0, 0, 0, 0])
    assert result.accepted
    status = core.status()
    assert status.saturated
    assert_allclose(status.scale, 200.0 / 300.0, rtol=1e-12)
    assert_allclose(core.output().thrust, [100.0, 100.0], rtol=1e-12)


def test_unactuated_axes_are_not_range_checked() -> None:
    """A finite value on an axis the vehicle cannot command is ignored, not rejected."""
    core = _interpreter()
    result = core.on_command(0.0, 1, [100.0, 1e6, 0, 0, 0, 10.0])
    assert result.accepted
    assert_allclose(core.output().thrust, GOOD_THRUST, rtol=1e-12)


@pytest.mark.parametrize("seq", [-1, SEQ_MODULUS, 1.5, "3", True, None])
def test_rejects_seq_that_is_not_uint32(seq: object) -> None:
    """A sequence number outside uint32 (or not an integer) is rejected by name."""
    core = _interpreter()
    result = core.on_command(0.0, seq, GOOD)  # type: ignore[arg-type]
    assert not result.accepted
    assert result.reason.startswith("seq:")
    assert core.status().state is InterpreterState.WAITING


def test_counts_accepted_and_rejected() -> None:
    """The counters add up over a mixed stream."""
    core = _interpreter()
    seqs = [1, 2, 2, 1, 3, 4, 4]
    verdicts = [core.on_command(0.01 * i, s, GOOD).accepted for i, s in enumerate(seqs)]
    assert verdicts == [True, True, False, False, True, True, False]
    status = core.status()
    assert (status.accepted, status.rejected, status.last_seq) == (4, 3, 4)


def test_command_age_follows_the_latest_time() -> None:
    """command_age is the time since the last accepted command, at the latest tick."""
    core = _interpreter()
    core.on_command(2.0, 1, GOOD)
    core.tick(2.25)
    assert_allclose(core.status().command_age, 0.25, rtol=1e-12)


@pytest.mark.parametrize("t", [math.nan, math.inf, "now"])
def test_non_finite_time_is_a_caller_error(t: object) -> None:
    """A NaN/Inf or non-number time is a bug in the shell: InterpreterError."""
    core = _interpreter()
    with pytest.raises(InterpreterError, match="t: must be"):
        core.tick(t)  # type: ignore[arg-type]
    with pytest.raises(InterpreterError, match="t: must be"):
        core.on_command(t, 1, GOOD)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"watchdog_timeout": 0.0}, "watchdog_timeout"),
        ({"watchdog_timeout": -1.0}, "watchdog_timeout"),
        ({"watchdog_timeout": math.nan}, "watchdog_timeout"),
        ({"watchdog_timeout": "1"}, "watchdog_timeout"),
        ({"max_demand_factor": 0.5}, "max_demand_factor"),
        ({"max_demand_factor": math.inf}, "max_demand_factor"),
    ],
)
def test_config_is_validated(kwargs: dict[str, object], field: str) -> None:
    """A bad tunable is a ConfigError naming the field."""
    with pytest.raises(ConfigError, match=field):
        InterpreterConfig(**kwargs)  # type: ignore[arg-type]
