"""Bringing ALVIN's heave to rest with props that are either on or off (report ch. 7).

Why a relay alone hunts: ALVIN's heave is nearly undamped (15.7 t, quadratic drag only: at
0.02 m/s the drag is 0.8 N against the props' 578 N), and the report's relay with dead zone
and hysteresis (``alvin_servo.BangBangServo``) switches the props **off** when the range is back
inside the band, whatever the vehicle's vertical speed. The vehicle then coasts across the band
at the speed the last push left it, meets the other threshold and is pushed back: a limit
cycle of the dead zone's size that, once started by a terrain feature, never ends (measured
before this module: 5.85 switchings a minute over the level bottom after ``alvin_ridge``'s
ridge, none over the same bottom before it, met from rest).

The relay therefore only *starts* a correction. The correction is a manoeuvre that ends at
rest, the time-optimal bang-off-bang of a double integrator (push toward the band's centre,
coast, brake with the opposite thrust) with two refinements that a fixed force needs:

* **The brake's length is counted in samples and chosen on a model** (:class:`HeaveModel`: the
  vehicle file's mass, heave drag and net weight, the props' force and first-order lag). The
  props are on for whole samples, so each sample of thrust changes the speed by a quantum
  ``q = F T / m`` (0.0037 m/s for ALVIN at 0.1 s); ending a brake on the sign of the speed, as
  a relay would, leaves up to ``q`` of speed, and with quadratic drag only a speed ``w`` drifts
  ``ln(1 + k w t) / k`` in t seconds (k = C / m): 1.2 m in 700 s at ``q / 2``.
* **The coast is the vernier.** While coasting, drag lowers the speed continuously, so the
  remainder of the speed after a brake of n samples sweeps through zero as the coast goes on.
  The brake starts at the first sample where that remainder is within ``tolerance`` (1e-4 m/s
  by default: 0.08 m of drift in 800 s) and the predicted rest point is inside the rest window
  (half-way between the relay's off and on thresholds). The push's target speed is chosen so
  that one quantum of drag loss fits in that window: ``v = (q / k) / window``, times a margin.
  If the window is crossed without such a sample the brake starts at its far edge with the
  best n (at most ``q / 2`` left): a later correction then settles it.

Rest is relative to the bottom line: the target vertical speed is ``w* = -u tan(alpha)`` (the
vehicle's clearance is constant when it rises with the bottom ahead). On a level bottom that
is zero and rest is true rest. On a constant slope the drag slows the vehicle and the props must
push now and then: rest there is the rate of pulses the drag demands (docs/alvin_autopilot.md).

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 7 (the ALVIN servo, Fig. 7.7), ch. 8
    (ALVIN's data); Bryson and Ho (1975), ch. 3.9 (minimum-time control of a double integrator:
    bang-bang on the switching curve ``e + v |v| / (2 a) = 0``).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from uv_control_nodes.core.alvin_servo import BangBangServo, ServoError

#: m/s, the speed left after a brake below which the manoeuvre counts the vehicle at rest.
DEFAULT_TOLERANCE = 1e-4
#: The push's target speed over the one that just fits a quantum of drag loss in the window.
CRUISE_MARGIN = 1.3
#: s, how long a vehicle at rest on a level bottom should stay inside the window: a speed
#: that would drift it out within this horizon starts a correction at once rather than at
#: the band's edge (so the correction a corner needs is made while the corner is near).
REST_HORIZON = 900.0
#: Substeps per sample of the model's integration (the props' lag is 3 samples for ALVIN).
_SUBSTEPS = 4


@dataclass(frozen=True)
class HeaveModel:
    """Vertical motion as the servo predicts it (DESIGN §3, the vehicle file).

    ``m w' = T + (W - B) - c w |w|``, c = ``drag_down`` for w >= 0 (NED: moving down) and
    ``drag_up`` for w < 0; the props' thrust lags the command: ``tau T' = u F - T``
    (``thrusters.py``'s first-order lag).

    Args:
        mass: kg, mass plus heave added mass.
        drag_down: N/(m/s)^2, C for w >= 0.
        drag_up: N/(m/s)^2, C for w < 0.
        net_weight: N, W - B (positive: sinks).
        force: N, F, what the props push with when on.
        lag: s, tau of the props (0: none).
        sample_time: s, T, the command is held over a sample.
    """

    mass: float
    drag_down: float
    drag_up: float
    net_weight: float
    force: float
    lag: float
    sample_time: float

    def __post_init__(self) -> None:
        """Refuse values that make the model meaningless (never a NaN from it)."""
        for name in ("mass", "force", "sample_time"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ServoError(f"heave model {name} must be finite and > 0, got {value!r}")
        for name in ("drag_down", "drag_up", "lag"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ServoError(f"heave model {name} must be finite and >= 0, got {value!r}")
        if not math.isfinite(self.net_weight):
            raise ServoError(f"heave model net_weight must be finite, got {self.net_weight!r}")

    @property
    def quantum(self) -> float:
        """m/s, the speed one sample of full thrust gives (drag aside)."""
        return self.force * self.sample_time / self.mass

    def drag_rate(self, w: float) -> float:
        """1/m, k = C / m for the direction of ``w``: dw/dx = -k w while coasting."""
        return (self.drag_down if w >= 0.0 else self.drag_up) / self.mass

    def acceleration(self, w: float, thrust: float) -> float:
        """m/s^2, w' at speed ``w`` (m/s, NED) under the props' thrust ``thrust`` (N)."""
        drag = self.drag_down if w >= 0.0 else self.drag_up
        return (thrust + self.net_weight - drag * w * abs(w)) / self.mass

    def lagged(self, thrust: float, command: float, dt: float) -> float:
        """N, the thrust ``dt`` later with ``command`` (N) held (exact first-order lag)."""
        if self.lag <= 0.0:
            return command
        return command + (thrust - command) * math.exp(-dt / self.lag)

    def advance(
        self, w: float, thrust: float, command: float, duration: float
    ) -> tuple[float, float, float]:
        """Integrate over ``duration`` with ``command`` (N) held.

        Returns:
            (w m/s, thrust N, distance m travelled down) at the end.
        """
        steps = max(1, math.ceil(_SUBSTEPS * duration / self.sample_time))
        h = duration / steps
        z = 0.0
        for _ in range(steps):
            # Midpoint (RK2) for w; the thrust's lag is integrated exactly.
            t_mid = self.lagged(thrust, command, 0.5 * h)
            w_mid = w + 0.5 * h * self.acceleration(w, thrust)
            z += h * w_mid
            w += h * self.acceleration(w_mid, t_mid)
            thrust = self.lagged(thrust, command, h)
        return w, thrust, z

    def brake(self, w: float, thrust: float, sign: int, samples: int) -> tuple[float, float]:
        """Full thrust ``sign`` for ``samples`` samples, then off until the props have stopped.

        Returns:
            (w m/s, distance m down) once the thrust has decayed (5 lags after the brake).
        """
        w, thrust, z = self.advance(w, thrust, sign * self.force, samples * self.sample_time)
        tail = 5.0 * self.lag
        if tail > 0.0:
            w, thrust, z_tail = self.advance(w, thrust, 0.0, tail)
            # What the lag still holds after 5 lags (e^-5 of it: ~7e-5 m/s for ALVIN, the
            # order of the tolerance) acts later: its impulse is T tau, drag aside.
            w += thrust * self.lag / self.mass
            z += z_tail
        return w, z


class Phase(enum.Enum):
    """Where the manoeuvre is."""

    REST = "rest"
    RUNUP = "runup"
    PUSH = "push"
    COAST = "coast"
    BRAKE = "brake"


@dataclass(frozen=True)
class Plan:
    """A brake considered now.

    Args:
        samples: its length.
        remainder: m/s, the relative speed left after it (toward the centre: positive).
        rest_error: m, the range error where the vehicle then stops.
    """

    samples: int
    remainder: float
    rest_error: float


class RestManoeuvre:
    """Push, coast, brake: the relay's correction ending at rest (module docstring).

    The relay (``servo``) keeps the report's role: at rest it decides, on the range error,
    when a correction starts and which way (:meth:`start`). The manoeuvre then drives
    ``servo``'s output sample by sample (:meth:`step`, once per sample: the relay counts a
    switching only where the output held over a sample changes) until the vehicle is at rest.

    Args:
        servo: the relay; its dead zone D and hysteresis H set the rest window ``D - H / 2``.
        model: the heave model.
        tolerance: m/s, the speed that may remain after the brake.
    """

    def __init__(
        self, servo: BangBangServo, model: HeaveModel, tolerance: float = DEFAULT_TOLERANCE
    ) -> None:
        if not (math.isfinite(tolerance) and tolerance > 0.0):
            raise ServoError(f"tolerance must be finite and > 0 m/s, got {tolerance!r}")
        self.servo = servo
        self.model = model
        self.tolerance = tolerance
        self.phase = Phase.REST
        self._sign = 0
        self._brake_left = 0
        self._thrust = 0.0
        self._output = 0
        self._runup_checked = False

    @property
    def thrust(self) -> float:
        """N, the props' thrust as the model has it now (lagging the commands)."""
        return self._thrust

    @property
    def window(self) -> float:
        """m, half-width of the range errors at which the vehicle may come to rest."""
        return self.servo.dead_zone - 0.5 * self.servo.hysteresis

    def start(self, sign: int) -> None:
        """Start a correction: push toward the centre (+1 down, -1 up) from the next step."""
        if sign not in (-1, 1):
            raise ServoError(f"a correction's sign must be -1 or +1, got {sign!r}")
        self.phase = Phase.PUSH
        self._sign = sign
        self._runup_checked = False

    def abort(self) -> None:
        """Give the output back to the relay (no trusted range): the phase is REST."""
        self.phase = Phase.REST
        self._brake_left = 0

    def advance_thrust(self, dt: float) -> None:
        """Move the model's thrust ``dt`` on under the output held since the last sample."""
        if dt > 0.0:
            self._thrust = self.model.lagged(self._thrust, self.servo.state * self.model.force, dt)

    def drifts_out(self, error: float, w: float, gain: float) -> int:
        """On a level bottom at rest: the correction a drift at ``w`` needs (0: none).

        A speed ``w`` coasts ``ln(1 + k |w| t) / k`` in t (quadratic drag only); a speed
        that would carry the range error beyond the window within :data:`REST_HORIZON`, and
        is more than three tolerances (a vernier's remainder is not chased), starts a push
        toward the centre from the side it drifts to: +1 (down) or -1 (up). Outside the window
        already, the push is toward the centre. Near the centre the correction first runs up
        away from the far edge (:meth:`step`): there a push could not reach the vernier's speed
        and still stop inside the window.
        """
        if self.phase is not Phase.REST:
            return 0
        w, z_tail = self.settled(w)
        error -= gain * z_tail
        if abs(w) <= 3.0 * self.tolerance:
            return 0
        if abs(error) > self.window:  # already out of the window: back toward the centre
            sign = 1 if error > 0.0 else -1
        else:
            k = self.model.drag_rate(w)
            drift = w * REST_HORIZON if k <= 0.0 else math.log1p(k * abs(w) * REST_HORIZON) / k
            future = error - gain * math.copysign(drift, w)
            if abs(future) <= self.window:
                return 0
            sign = 1 if future > 0.0 else -1
        return sign

    def run_length(self, sign: int, gain: float) -> float:
        """m of depth a correction toward ``sign`` needs to end inside the window at rest.

        Push to the vernier's speed v and brake again (``v^2 / a``), and coast one quantum's
        worth of drag loss between (``q / (k v)``).
        """
        m = self.model
        k = m.drag_rate(float(sign))
        width = 2.0 * self.window / max(gain, 1e-6)
        if k <= 0.0 or width <= 0.0:
            return 0.0
        v = CRUISE_MARGIN * m.quantum / (k * width)
        return v * v * m.mass / m.force + m.quantum / (k * v)

    def settled(self, w: float) -> tuple[float, float]:
        """(m/s, m down): the speed once the thrust in the props' lag has acted, and the way.

        After a brake the props are still pushing for a few lags (0.3 s for ALVIN: 0.011 m/s
        more); judging the speed before that would see a motion that is about to stop.
        """
        return self.model.brake(w, self._thrust, 0, 0)

    def cruise_speed(self, error: float, gain: float) -> float:
        """m/s, the push's target speed.

        At least the speed at which one quantum of drag loss fits in the rest window (the
        vernier), and far from the centre half the time-optimal peak speed ``sqrt(a d)`` over
        the distance d, so that a big error is not crossed at the vernier's crawl.

        Args:
            error: m, the range error now.
            gain: d(range error)/d(depth) along the beam, ``cos(alpha) / sin(grazing)``.
        """
        m = self.model
        g = max(gain, 1e-6)
        k = m.drag_rate(float(self._sign))
        width = 2.0 * self.window / g  # m of depth
        vernier = m.quantum if k <= 0.0 or width <= 0.0 else CRUISE_MARGIN * m.quantum / (k * width)
        travel = 0.5 * math.sqrt(m.force / m.mass * abs(error) / g)
        return max(m.quantum, vernier, travel)

    def plan(self, error: float, w: float, w_target: float, gain: float) -> Plan:
        """The best brake now: the n whose remainder is smallest.

        Args:
            error: m, range error now (range - wanted).
            w: m/s, vertical speed (NED).
            w_target: m/s, the speed of rest relative to the bottom line.
            gain: ``cos(alpha) / sin(grazing)``: the range error falls at ``gain (w - w*)``.
        """
        m = self.model
        s = self._sign
        rel = s * (w - w_target)
        n_guess = max(0, round(rel / m.quantum))
        best: Plan | None = None
        for n in range(max(0, n_guess - 1), n_guess + 2):
            w_end, z = m.brake(w, self._thrust, -s, n)
            duration = n * m.sample_time + 5.0 * m.lag
            remainder = s * (w_end - w_target)
            rest = error - gain * (z - w_target * duration)
            if best is None or abs(remainder) < abs(best.remainder):
                best = Plan(n, remainder, rest)
        assert best is not None
        return best

    def step(self, error: float, w: float, w_target: float, gain: float) -> int:
        """One sample: the output (-1 up, 0 off, +1 down) until the next.

        Args: as :meth:`plan`.
        """
        for name, value in (("error", error), ("w", w), ("w_target", w_target), ("gain", gain)):
            if not math.isfinite(value):
                raise ServoError(f"manoeuvre {name} must be finite, got {value!r}")
        self._output = self.servo.state
        if self.phase is Phase.PUSH and not self._runup_checked:
            self._runup_checked = True
            if self._room(error, w, w_target, gain) < self.run_length(self._sign, gain):
                self.phase = Phase.RUNUP
        if self.phase is Phase.RUNUP:
            self._runup(error, w, w_target, gain)
        if self.phase is Phase.PUSH:
            self._push(error, w, w_target, gain)
        if self.phase is Phase.COAST:
            self._coast(error, w, w_target, gain)
        elif self.phase is Phase.BRAKE:
            self._brake()
        self.servo.force(self._output)
        return self._output

    def _room(self, error: float, w: float, w_target: float, gain: float) -> float:
        """m of depth to the window's far edge from where a push toward the centre turns round."""
        s = self._sign
        rel = s * (self.settled(w)[0] - w_target)
        turn = 0.5 * rel * rel * self.model.mass / self.model.force if rel < 0.0 else 0.0
        return (s * error + self.window) / max(gain, 1e-6) + turn

    def _runup(self, error: float, w: float, w_target: float, gain: float) -> None:
        # Too close to the far edge for a whole correction (a drift near the centre): first
        # away from it, until turning round would leave room for the push, coast and brake.
        if self._room(error, w, w_target, gain) >= CRUISE_MARGIN * self.run_length(
            self._sign, gain
        ):
            self.phase = Phase.PUSH
        else:
            self._set(-self._sign)

    def _push(self, error: float, w: float, w_target: float, gain: float) -> None:
        s = self._sign
        rel = s * (self.settled(w)[0] - w_target)
        # Fast enough for the vernier, or braking now would already stop past the centre
        # (the switching curve): stop pushing. Moving away from the centre: push on.
        if rel > 0.0 and (
            rel >= self.cruise_speed(error, gain)
            or s * self.plan(error, w, w_target, gain).rest_error <= 0.0
        ):
            self.phase = Phase.COAST
            self._set(0)
        else:
            self._set(s)

    def _coast(self, error: float, w: float, w_target: float, gain: float) -> None:
        s = self._sign
        rel = s * (self.settled(w)[0] - w_target)
        if rel <= 0.0:  # stopped (or turned) by itself
            self._rest()
            return
        plan = self.plan(error, w, w_target, gain)
        inside = abs(plan.rest_error) <= self.window
        # The rest point moves on by about rel * T per sample: brake now if the next sample's
        # would be past the far edge of the window.
        passing = s * plan.rest_error - gain * rel * self.model.sample_time < -self.window
        if (inside and abs(plan.remainder) <= self.tolerance) or passing:
            if plan.samples == 0:
                self._rest()
                return
            self.phase = Phase.BRAKE
            self._brake_left = plan.samples
            self._brake()

    def _brake(self) -> None:
        if self._brake_left > 0:
            self._brake_left -= 1
            self._set(-self._sign)
        else:
            self._rest()

    def _rest(self) -> None:
        self.phase = Phase.REST
        self._set(0)

    def _set(self, state: int) -> None:
        self._output = state
