"""The thrusters' drives' own failsafe: no command for a while, thrust to zero.

The interpreter (the vehicle's computer) stops the thrusters when its command stream is lost
(its watchdog); but when the interpreter itself dies, nobody sends the zero, and a drive that
held its last command forever would run the vehicle away. Real drives (COLA2's thruster
timeout, an ESC's signal-loss failsafe) zero their output when no command came for a timeout.
This is that, on sim time only (ns: exact and the same every run in sync), without ROS: the
simulator asks at every physics step, so the cut comes at the step of the deadline whatever
the pacing (in sync nobody acts between two rounds, so no round is needed there).
"""

from __future__ import annotations

from dataclasses import dataclass

from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.stamps import NS

__all__ = ["DriveFailsafe"]


@dataclass
class DriveFailsafe:
    """The drives' timer.

    Args:
        timeout_ns: ns of sim time without a command after which the thrust goes to zero;
            0: off.
    """

    timeout_ns: int
    last_ns: int | None = None  # the newest command's sim time; None: none yet (nothing to cut)
    tripped: bool = False

    def __post_init__(self) -> None:
        if self.timeout_ns < 0:
            raise ConfigError("thruster_timeout", "must be >= 0 s (0: off)", self.timeout_ns / NS)

    @classmethod
    def from_seconds(cls, timeout: float) -> DriveFailsafe:
        """A failsafe of ``timeout`` s (0: off)."""
        return cls(round(timeout * NS))

    def command(self, t_ns: int) -> str | None:
        """A good command came at ``t_ns``; the log line if it ends a cut, else None."""
        was, self.tripped = self.tripped, False
        last, self.last_ns = self.last_ns, t_ns
        if not was or last is None:
            return None
        return (
            f"thruster drives: a command again after {(t_ns - last) / NS:.2f} s at "
            f"t={t_ns / NS:.3f} s: thrust on"
        )

    def deadline_ns(self) -> int | None:
        """When the thrust will be cut if no command comes (None: off, cut, or no command)."""
        if self.timeout_ns == 0 or self.tripped or self.last_ns is None:
            return None
        return self.last_ns + self.timeout_ns

    def check(self, t_ns: int) -> str | None:
        """Before the step from ``t_ns``: the log line if the thrust is to be cut now, else None.

        Cut once; the next command ends it.
        """
        deadline = self.deadline_ns()
        if deadline is None or t_ns < deadline:
            return None
        self.tripped = True
        assert self.last_ns is not None
        return (
            f"thruster drives: no command for {(t_ns - self.last_ns) / NS:.2f} s: thrust to "
            f"zero (the drives' failsafe) at t={t_ns / NS:.3f} s"
        )
