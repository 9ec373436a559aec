"""The thruster interpreter: the vehicle computer's command state machine.

The surface sends body-axis demands down the tether or the acoustic link; the vehicle's micro
"interprets the commands and then activates the thrusters" (report ch. 5.4). This core decides
what to send to the thrusters at every moment:

* a command is accepted only if it is fresh (its uint32 sequence number is newer than the last
  accepted one, modulo wrap-around), finite, six numbers, and within ``max_demand_factor`` times
  what the vehicle can do on each actuated axis; a rejected command changes nothing, so the
  thrusters keep the last good output;
* if no command has been accepted for longer than ``watchdog_timeout`` the thrusters stop
  (state ``WATCHDOG``); the next good command resumes (state ``ACTIVE``). Once the stream has
  been declared lost any sequence number is accepted, so a restarted sender is not locked out.

All times are sim time in seconds, as given by the caller (the node's clock, the time of
receipt, not the sender's stamp: the link delay must not count as command age).

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 1 (Fig. 1.1, the two computers and the
    fallback when an automatic mode fails) and ch. 5.4 (the remote micro).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from uv_sim_node.core.allocation import AXIS_NAMES, Allocation, AllocationError, Allocator
from uv_sim_node.core.errors import ConfigError, UvError

SEQ_MODULUS = 2**32
"""Sequence numbers are uint32 and wrap around."""

_SEQ_HALF = 2**31  # a difference below this (mod 2^32) is "newer"; RFC 1982 serial arithmetic


class InterpreterError(UvError, ValueError):
    """The caller passed a time that is not a finite number (a bug in the shell, not a command)."""


@dataclass(frozen=True)
class InterpreterConfig:
    """Tunables of the interpreter.

    Args:
        watchdog_timeout: s of sim time without an accepted command after which the thrusters
            are stopped, > 0.
        max_demand_factor: a demand beyond this many times ``Allocator.max_wrench`` on an
            actuated axis is out of range and rejected (it is a corrupted or runaway command,
            not a saturating one), >= 1.

    Raises:
        ConfigError: a field out of range, naming it and its value.
    """

    watchdog_timeout: float = 1.0
    max_demand_factor: float = 2.0

    def __post_init__(self) -> None:
        _check_number("watchdog_timeout", self.watchdog_timeout, minimum=0.0, strict=True)
        _check_number("max_demand_factor", self.max_demand_factor, minimum=1.0, strict=False)


def _check_number(field: str, value: Any, *, minimum: float, strict: bool) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(field, "must be a number", value)
    if not math.isfinite(value):
        raise ConfigError(field, "must be finite", value)
    if strict and value <= minimum:
        raise ConfigError(field, f"must be > {minimum:g}", value)
    if not strict and value < minimum:
        raise ConfigError(field, f"must be >= {minimum:g}", value)


class InterpreterState(Enum):
    """What the interpreter is sending."""

    WAITING = "waiting"
    """No command accepted yet: thrusters stopped."""
    ACTIVE = "active"
    """Sending the allocation of the last accepted command."""
    WATCHDOG = "watchdog"
    """The command stream was lost (or the clock went back): thrusters stopped."""


@dataclass(frozen=True)
class CommandResult:
    """The verdict on one command.

    Args:
        accepted: True if the command now drives the thrusters.
        reason: empty when accepted; else what was wrong, naming the field and the value.
        seq: the command's sequence number, as given.
    """

    accepted: bool
    reason: str
    seq: int


@dataclass(frozen=True)
class InterpreterStatus:
    """A snapshot for the status topic.

    Args:
        state: see :class:`InterpreterState`.
        reason: why the state is what it is (empty when ACTIVE).
        last_seq: sequence number of the last accepted command, -1 before the first.
        accepted: commands accepted so far.
        rejected: commands rejected so far.
        command_age: s from the last accepted command to the latest time the interpreter was
            given (by ``tick`` or ``on_command``); ``inf`` before the first.
        saturated: the current output was scaled down to respect the thruster limits.
        scale: the common factor of the current output (1.0 unless saturated).
        last_rejection: reason of the most recent rejection, empty if none.
    """

    state: InterpreterState
    reason: str
    last_seq: int
    accepted: int
    rejected: int
    command_age: float
    saturated: bool
    scale: float
    last_rejection: str = ""


def is_newer(seq: int, last: int) -> bool:
    """True if uint32 ``seq`` comes after ``last``, allowing wrap-around (RFC 1982).

    Args:
        seq: candidate, 0 <= seq < 2^32.
        last: the last accepted, 0 <= last < 2^32.
    """
    return 0 < (seq - last) % SEQ_MODULUS < _SEQ_HALF


class ThrusterInterpreter:
    """The remote micro's state machine around an :class:`Allocator`.

    Args:
        allocator: the vehicle's allocator.
        config: timeouts and ranges.

    References:
        MITSG 82-19, ch. 1 and ch. 5.4.
    """

    def __init__(self, allocator: Allocator, config: InterpreterConfig | None = None) -> None:
        self._allocator = allocator
        self._config = config if config is not None else InterpreterConfig()
        # Out-of-range limit per axis; unactuated axes are ignored by the allocator, so any
        # finite value there is harmless and is not checked.
        limits = np.full(6, np.inf)
        axes = list(allocator.actuated_axes)
        limits[axes] = self._config.max_demand_factor * allocator.max_wrench[axes]
        self._limits = limits
        self._zero = allocator.zero()
        self._output = self._zero
        self._state = InterpreterState.WAITING
        self._reason = "no command yet"
        self._last_seq = -1
        self._last_time = -math.inf
        self._now = -math.inf
        self._accepted = 0
        self._rejected = 0
        self._last_rejection = ""

    @property
    def config(self) -> InterpreterConfig:
        """The tunables in force."""
        return self._config

    def on_command(self, t: float, seq: int, demand: Any) -> CommandResult:
        """Judge one command and, if good, make it the output.

        Args:
            t: s, sim time at which the command was received.
            seq: uint32 sequence number of the command.
            demand: [X, Y, Z, K, M, N], body FRD, N and N*m.

        Returns:
            Accepted, or rejected with the reason; a rejection keeps the previous output.

        Raises:
            InterpreterError: ``t`` is not a finite number.
        """
        now = _checked_time(t)
        self._now = max(self._now, now)
        reason = self._check_seq(seq)
        allocation: Allocation | None = None
        if not reason:
            try:
                allocation = self._allocate(demand)
            except AllocationError as exc:
                reason = str(exc)
        if allocation is None:
            self._rejected += 1
            self._last_rejection = reason
            return CommandResult(False, reason, seq)
        self._output = allocation
        self._last_seq = int(seq)
        self._last_time = now
        self._accepted += 1
        self._state = InterpreterState.ACTIVE
        self._reason = ""
        return CommandResult(True, "", seq)

    def refuse(self, reason: str) -> CommandResult:
        """Count a command refused before it was judged (by its header).

        A wrong frame, a stale or a future stamp: like any rejection it changes nothing and
        does not feed the watchdog.
        """
        self._rejected += 1
        self._last_rejection = reason
        return CommandResult(False, reason, -1)

    def tick(self, t: float) -> None:
        """Run the watchdog at sim time ``t`` (s): stop the thrusters if the stream is lost.

        Fires when ``t > t_last + watchdog_timeout``; not at or before the deadline. A clock
        that goes back past the last command (a simulation reset) also stops the thrusters.

        Raises:
            InterpreterError: ``t`` is not a finite number.
        """
        now = _checked_time(t)
        self._now = now
        if self._state is not InterpreterState.ACTIVE:
            return
        timeout = self._config.watchdog_timeout
        if now < self._last_time:
            self._trip(
                f"clock went back to {now:.3f} s, before the last command at "
                f"{self._last_time:.3f} s"
            )
        elif now > self._last_time + timeout:
            self._trip(
                f"no command for {now - self._last_time:.3f} s (watchdog_timeout "
                f"{timeout:g} s), last seq {self._last_seq}"
            )

    def watchdog_deadline(self) -> float | None:
        """s of sim time after which :meth:`tick` stops the thrusters if no command comes.

        The watchdog fires at the first tick strictly later; None unless ACTIVE.
        """
        if self._state is not InterpreterState.ACTIVE:
            return None
        return self._last_time + self._config.watchdog_timeout

    def output(self) -> Allocation:
        """What to send to the thrusters now."""
        return self._output

    def status(self) -> InterpreterStatus:
        """A snapshot of the state, counters and current output."""
        age = self._now - self._last_time if self._accepted else math.inf
        return InterpreterStatus(
            state=self._state,
            reason=self._reason,
            last_seq=self._last_seq,
            accepted=self._accepted,
            rejected=self._rejected,
            command_age=age,
            saturated=self._output.saturated,
            scale=self._output.scale,
            last_rejection=self._last_rejection,
        )

    def _trip(self, reason: str) -> None:
        self._state = InterpreterState.WATCHDOG
        self._reason = reason
        self._output = self._zero

    def _check_seq(self, seq: Any) -> str:
        """Empty if ``seq`` is a fresh uint32, else the reason."""
        if isinstance(seq, bool) or not isinstance(seq, (int, np.integer)):
            return f"seq: must be an integer (got {seq!r})"
        if not 0 <= seq < SEQ_MODULUS:
            return f"seq: must be a uint32 in [0, 2^32) (got {seq})"
        # After a loss (or before the first command) the sender may have restarted: resync.
        if self._state is InterpreterState.ACTIVE and not is_newer(int(seq), self._last_seq):
            what = "duplicate" if seq == self._last_seq else "stale"
            return f"seq: {what}, not newer than the last accepted {self._last_seq} (got {seq})"
        return ""

    def _allocate(self, demand: Any) -> Allocation:
        """Validate the demand's shape, finiteness and range, then allocate it."""
        d = self._allocator.check_demand(demand)
        over = np.abs(d) > self._limits
        if over.any():
            axis = int(np.flatnonzero(over)[0])
            raise AllocationError(
                f"demand[{axis}] ({AXIS_NAMES[axis]})",
                f"out of range: |value| > {self._limits[axis]:g} (max_demand_factor x max_wrench)",
                float(d[axis]),
            )
        return self._allocator.allocate(d)


def _checked_time(t: Any) -> float:
    if isinstance(t, bool) or not isinstance(t, (int, float, np.integer, np.floating)):
        raise InterpreterError(f"t: must be a number of seconds (got {t!r})")
    value = float(t)
    if not math.isfinite(value):
        raise InterpreterError(f"t: must be finite (got {value!r})")
    return value
