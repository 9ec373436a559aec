"""The drives' failsafe: thrust to zero at the last command + timeout, on at the next one."""

from __future__ import annotations

import pytest

from uv_sim_node.core.drive_failsafe import DriveFailsafe
from uv_sim_node.core.errors import ConfigError

MS = 1_000_000


def test_cuts_at_the_deadline_not_before_and_once() -> None:
    fs = DriveFailsafe.from_seconds(1.0)
    assert fs.check(5000 * MS) is None  # no command yet: nothing to cut
    assert fs.command(2000 * MS) is None
    assert fs.deadline_ns() == 3000 * MS
    assert fs.check(2990 * MS) is None
    assert fs.check(3000 * MS - 1) is None
    line = fs.check(3000 * MS)
    assert line == (
        "thruster drives: no command for 1.00 s: thrust to zero (the drives' failsafe) at t=3.000 s"
    )
    assert fs.tripped
    assert fs.deadline_ns() is None
    assert fs.check(3010 * MS) is None  # said once


def test_a_command_before_the_deadline_moves_it() -> None:
    fs = DriveFailsafe.from_seconds(1.0)
    fs.command(0)
    fs.command(900 * MS)
    assert fs.check(1000 * MS) is None
    assert fs.check(1899 * MS) is None
    assert fs.check(1900 * MS) is not None


def test_back_on_at_the_next_command() -> None:
    fs = DriveFailsafe.from_seconds(0.5)
    fs.command(1000 * MS)
    assert fs.check(1500 * MS) is not None
    line = fs.command(4250 * MS)
    assert line == "thruster drives: a command again after 3.25 s at t=4.250 s: thrust on"
    assert not fs.tripped
    assert fs.deadline_ns() == 4750 * MS
    assert fs.command(4300 * MS) is None  # not cut: nothing to say


def test_zero_is_off() -> None:
    fs = DriveFailsafe.from_seconds(0.0)
    fs.command(0)
    assert fs.deadline_ns() is None
    assert fs.check(10**15) is None


def test_negative_timeout_is_the_parameter_s_error() -> None:
    with pytest.raises(
        ConfigError, match=r"thruster_timeout: must be >= 0 s \(0: off\) \(got -1.0\)"
    ):
        DriveFailsafe.from_seconds(-1.0)
