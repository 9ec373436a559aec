"""ALVIN: the bang-bang servo of the vertical thrusters (report ch. 7, Fig. 7.7).

"Because of physical equipment, the hydraulic motor must turn at constant speed ... the
bangbang controller with dead zone and hysteresis was chosen for operating the thrusters."
The input is the range error of the second (track) sonar, ``e = range - wanted`` (m, positive:
the bottom is farther than wanted, so the vehicle must go down); the output is -1 (thrust up),
0 (motors off) or +1 (thrust down), the sign of the NED heave force.

The relay with dead zone ``D`` and hysteresis ``H`` (0 <= H <= D) switches **on** when ``|e|``
reaches ``D`` and back **off** only when ``|e|`` has fallen to ``D - H``; between the two it
keeps its state. A ping of noise smaller than ``H`` peak to peak near a threshold therefore
cannot toggle it, and a level bottom inside ``+-(D - H)`` keeps the motors off (ALVIN is
neutrally buoyant: it holds its depth by itself). ``H = 0`` is the plain dead-zone relay and
``D = H = 0`` the ideal relay (sign of e, 0 at e = 0).

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 7 (ALVIN, Fig. 7.7); the appendix's
    vertical servo (``IF (IUH.GT.I1MAX) UHN=60; IF (IUH.LT.I1MIN) UHN=-60; else UHN=0``);
    Gelb and Vander Velde (1968), ch. 2 (relay with dead zone and hysteresis).
"""

from __future__ import annotations

import math

from uv_sim_node.core.errors import UvError


class ServoError(UvError, ValueError):
    """A bad dead zone, hysteresis or error value."""


def check_band(dead_zone: float, hysteresis: float) -> None:
    """Refuse a band that is not ``0 <= hysteresis <= dead_zone`` (finite)."""
    if not (math.isfinite(dead_zone) and dead_zone >= 0.0):
        raise ServoError(f"dead_zone must be finite and >= 0 m, got {dead_zone!r}")
    if not (math.isfinite(hysteresis) and 0.0 <= hysteresis <= dead_zone):
        raise ServoError(
            f"hysteresis must be in [0, dead_zone = {dead_zone!r}] m, got {hysteresis!r}"
        )


class BangBangServo:
    """The relay with dead zone and hysteresis, counting its switchings.

    Args:
        dead_zone: m, D >= 0, the on threshold of |e|.
        hysteresis: m, H in [0, D]; the off threshold of |e| is D - H.
    """

    def __init__(self, dead_zone: float, hysteresis: float) -> None:
        check_band(dead_zone, hysteresis)
        self._dead_zone = dead_zone
        self._hysteresis = hysteresis
        self._state = 0
        self._switchings = 0

    @property
    def state(self) -> int:
        """-1 up, 0 off, +1 down."""
        return self._state

    @property
    def switchings(self) -> int:
        """How many times the output changed (off->on, on->off, up<->down each count one)."""
        return self._switchings

    @property
    def dead_zone(self) -> float:
        """m."""
        return self._dead_zone

    @property
    def hysteresis(self) -> float:
        """m."""
        return self._hysteresis

    def set_band(self, dead_zone: float, hysteresis: float) -> None:
        """Take a new dead zone and hysteresis (TANG's choice after a sweep); keeps the state."""
        check_band(dead_zone, hysteresis)
        self._dead_zone = dead_zone
        self._hysteresis = hysteresis

    def force(self, state: int) -> None:
        """Set the output (-1, 0, +1) from outside the relay (a switching if it changes).

        The correction that brings the vehicle to rest (``rest_manoeuvre``) drives the output
        once the relay has started it.
        """
        if state not in (-1, 0, 1):
            raise ServoError(f"servo output must be -1, 0 or +1, got {state!r}")
        if state != self._state:
            self._state = state
            self._switchings += 1

    def update(self, error: float) -> int:
        """The output for a new range error.

        Args:
            error: m, range - wanted (positive: too far from the bottom, go down).

        Returns:
            -1 (up), 0 (off) or +1 (down).

        Raises:
            ServoError: a non-finite error (never NaN to a thruster).
        """
        new = self.decide(error)
        if new != self._state:
            self._switchings += 1
            self._state = new
        return new

    def decide(self, error: float) -> int:
        """The output :meth:`update` would give for ``error``, without taking it.

        Raises:
            ServoError: a non-finite error.
        """
        if not math.isfinite(error):
            raise ServoError(f"range error must be finite, got {error!r}")
        on = self._dead_zone
        off = self._dead_zone - self._hysteresis
        if on == 0.0:
            new = (error > 0.0) - (error < 0.0)
        elif error >= on:
            new = 1
        elif error <= -on:
            new = -1
        elif self._state == 1 and error > off:
            new = 1
        elif self._state == -1 and error < -off:
            new = -1
        else:
            new = 0
        return new
