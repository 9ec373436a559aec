"""What a surface-side controller knows of the vehicle at one sample, and what it returns.

CONTRACT shared by the controller cores (orientation, position, later bottom following) and
their shells (the ROS nodes, and the closed-loop batch runner): a node fills a
:class:`Measurement` from the messages that came through the link; the batch runner fills it
from the simulated sensors at the same rates, through the same functions below (the attitude's
interpolation to the sample time, a sonar message's reading, the fix a sample takes), so that
the two agree to the bit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import SonarSpec

ImuSample = tuple[int, FloatArray, FloatArray]
"""(stamp ns of sim time, quaternion [x, y, z, w], body rates [p, q, r] rad/s)."""


DEPTH_RANGE = (-100.0, 11_000.0)
"""m, NED z a pressure sensor can report: the deepest ocean (the Challenger Deep, 10.9 km) and
a little above the surface (the model has none: a buoyant hull rises through it)."""


def implausible_depth(depth: float) -> str:
    """Why a finite depth reading cannot be one ("" when it can).

    A non-finite one is the sensor's silence, judged by the supervisor's ``sensor_timeout``.
    A 1e30 m depth reached the position controller's observer, whose online redesign then
    failed (found by the fault campaign): a reading no sea has is refused at the door.
    """
    low, high = DEPTH_RANGE
    if math.isfinite(depth) and not low <= depth <= high:
        return f"depth {depth:g} m is outside {low:g}..{high:g} m"
    return ""


def depth_problem(depth: float) -> str:
    """Why a depth message carries no reading ("" when it does): not finite, or implausible.

    The supervisor judges the sensor by it: such a sample is not fresh (``sensor_timeout``
    runs on), and it says so.
    """
    if not math.isfinite(depth):
        return f"depth {depth!r} is not finite"
    return implausible_depth(depth)


def rotation_problem(q: Sequence[float]) -> str:
    """Why an IMU quaternion ``[x, y, z, w]`` is no attitude ("" when it is one).

    An IMU's quaternion is a unit one; within a factor of 2 (a driver's rounding, a filter's
    drift) it is normalised, beyond (NaN, zero, 1e30) it says nothing of the attitude: teleop
    stopped on a NaN one, and a 1e30 one normalised to any heading (fault campaign).
    """
    norm = math.sqrt(sum(float(v) * float(v) for v in q))
    if not (math.isfinite(norm) and 0.5 < norm < 2.0):
        return f"orientation {[float(v) for v in q]} is not a rotation (norm {norm:g})"
    return ""


RANGE_SLACK = 0.01
"""How far past its ``max_range`` a sonar's finite range may be (a driver's rounding)."""


def ping_problem(spec: SonarSpec, rng: float, angle: float = 0.0) -> str:
    """Why a sonar message is no ping of ``spec`` ("" when it is one).

    +Inf is a Range's "no echo" and a ping; NaN, -Inf and a finite range outside
    0..max_range are none: a NaN reached the ALVIN servo's line fit and stopped the node, and
    a 1e30 m one would be taken as an echo (fault campaign). So is an angle that is not finite.
    """
    if math.isnan(rng) or rng == -math.inf:
        return f"range {rng!r} is not a reading"
    if math.isfinite(rng) and not 0.0 <= rng <= spec.max_range * (1.0 + RANGE_SLACK):
        return f"range {rng:g} m is outside the sonar's 0..{spec.max_range:g} m"
    if not math.isfinite(angle):
        return f"angle {angle!r} is not finite"
    return ""


FIX_RANGE = 1.0e6
"""m, the farthest a ship's tracking fix may place the vehicle from the map's origin in north
or east (1000 km: the map is a local NED frame, ch. 5.4's fix a few hundred metres off)."""


def implausible_fix(x: float, y: float, z: float) -> str:
    """Why a finite position fix cannot be one ("" when it can, or when it is not finite).

    A fix at 1e30 m reached the position observer, whose redesign failed as with the depth
    (found by the fault campaign in position and bottom following).
    """
    if all(math.isfinite(v) for v in (x, y, z)):
        if abs(x) > FIX_RANGE or abs(y) > FIX_RANGE:
            return f"position fix ({x:g}, {y:g}) m is beyond {FIX_RANGE:g} m of the origin"
        return implausible_depth(z).replace("depth", "position fix depth", 1)
    return ""


def fix_problem(x: float, y: float, z: float) -> str:
    """Why a position fix message carries no fix ("" when it does): not finite, or implausible."""
    for name, v in zip("xyz", (x, y, z), strict=True):
        if not math.isfinite(v):
            return f"position fix {name} = {v!r} is not finite"
    return implausible_fix(x, y, z)


@dataclass(frozen=True)
class SonarEcho:
    """One sonar ping as it reached the surface (``sensor_msgs/Range`` / ``uv_msgs/SonarPing``).

    Args:
        t: s, sim time of the ping.
        range: m; ``max_range`` when not valid.
        valid: an echo was detected within [min_range, max_range].
        trusted: valid and within the sonar's trusted range (ALVIN: 40 ft, ch. 7 MATH).
        angle: rad, beam elevation in the body x-z plane, positive nose-up (-pi/2 down).
    """

    t: float
    range: float
    valid: bool
    trusted: bool
    angle: float


@dataclass(frozen=True)
class Measurement:
    """The vehicle as the surface sees it at sim time ``t``.

    Args:
        t: s, sim time of the sample.
        euler: rad, [phi, theta, psi] from the attitude sensor (zyx).
        rates: rad/s, body [p, q, r] from the attitude sensor.
        depth: m, NED z of the body origin (pressure sensor).
        position_fix: m, NED, the ship's tracking fix, or None when no new fix arrived since
            the previous sample (it comes at ~1 Hz, ch. 5.4).
        sonars: per sonar name (the vehicle file's ``sonars[].name``), the pings since the
            previous sample, oldest first; a missing name or an empty tuple: no new ping.
    """

    t: float
    euler: FloatArray
    rates: FloatArray
    depth: float
    position_fix: FloatArray | None = None
    sonars: Mapping[str, tuple[SonarEcho, ...]] = field(default_factory=dict)


@dataclass(frozen=True)
class ControllerStatus:
    """What a controller publishes about itself (for the supervisor and the operator).

    Args:
        name: ``orientation`` / ``position``.
        active_axes: names of the axes it controls.
        setpoint: the set point in use, per active axis (rad or m).
        poles: placed z-plane poles per axis (complex as pairs [re, im]).
        gains: K per axis.
        model: the design model's parameters per axis (K1, T, K2, J, C).
        redesigns: how many times the design was recomputed.
        overruns: updates that took longer than the sample time.
        saturated: the last demand was limited.
        reason: why the last set point was refused ("" if none).
    """

    name: str
    active_axes: tuple[str, ...]
    setpoint: tuple[float, ...]
    poles: dict[str, list[list[float]]] = field(default_factory=dict)
    gains: dict[str, list[float]] = field(default_factory=dict)
    model: dict[str, dict[str, float]] = field(default_factory=dict)
    redesigns: int = 0
    overruns: int = 0
    saturated: bool = False
    reason: str = ""


class BodyController(Protocol):
    """A surface-side controller: one update per sample gives a body wrench demand."""

    @property
    def sample_time(self) -> float:
        """s, at least 0.030 (the report's rule)."""

    def update(self, m: Measurement) -> FloatArray:
        """The body wrench demand [X, Y, Z, K, M, N] (N, N m; zeros on axes it leaves alone)."""

    def status(self) -> ControllerStatus:
        """The current status."""


class SonarSteering(Protocol):
    """A controller that points steerable sonars (ALVIN's sweep and track sonars, ch. 7).

    Read after every update: the batch runner applies the angles from the next physics step,
    the node shell publishes them on ``/surface/sonar_angle/<name>``.
    """

    def sonar_commands(self) -> Mapping[str, float]:
        """rad, commanded beam elevation per steerable sonar name, positive nose-up."""


class Logging(Protocol):
    """A controller with per-sample values worth recording (``ClosedLoopResult.log``)."""

    def log(self) -> Mapping[str, float]:
        """Name -> value at the last update (the same names every sample)."""


def interpolate(
    before: ImuSample | None, after: ImuSample, t_ns: int
) -> tuple[FloatArray, FloatArray]:
    """Attitude (normalised linear quaternion interpolation) and rates at ``t_ns``.

    ``t_ns`` lies in ``(before, after]``; without a usable ``before`` the ``after`` sample is
    returned. Over one IMU period (20 ms) the nlerp's angle error is far below the sensor's.
    """
    t_after, q_after, w_after = after
    if before is None or not before[0] < t_ns < t_after:
        return q_after, w_after
    t_before, q_before, w_before = before
    s = (t_ns - t_before) / (t_after - t_before)
    if float(np.dot(q_before, q_after)) < 0.0:
        q_before = -q_before  # the same attitude: take the short way
    q: FloatArray = (1.0 - s) * q_before + s * q_after
    rates: FloatArray = (1.0 - s) * w_before + s * w_after
    return q, rates


def echo_from_range(spec: SonarSpec, t_ns: int, value: float) -> SonarEcho:
    """A fixed beam's ``sensor_msgs/Range`` reading as the controller takes it.

    ``value`` is the message's float32 ``range`` (m, +Inf for no echo); the echo is valid
    within [min_range, max_range]. ``t_ns``: the message's stamp, ns of sim time.
    """
    valid = math.isfinite(value) and spec.min_range <= value <= spec.max_range
    trusted = valid and (spec.trusted_range is None or value <= spec.trusted_range)
    return SonarEcho(t_ns * 1e-9, value if valid else spec.max_range, valid, trusted, spec.pitch)


def echo_from_ping(
    spec: SonarSpec, t_ns: int, value: float, angle: float, valid: bool, trusted: bool
) -> SonarEcho:
    """A steered beam's ``uv_msgs/SonarPing`` as the controller takes it."""
    ok = valid and math.isfinite(value) and math.isfinite(angle)
    return SonarEcho(
        t=t_ns * 1e-9,
        range=value if ok else spec.max_range,
        valid=ok,
        trusted=ok and trusted,
        angle=angle if math.isfinite(angle) else spec.pitch,
    )


def take_fix(
    fixes: Sequence[tuple[int, FloatArray]], grid_ns: int
) -> tuple[FloatArray | None, list[tuple[int, FloatArray]]]:
    """The newest fix stamped at or before the sample (None: none new), and those left.

    Args:
        fixes: (stamp ns, NED m) not yet handed over.
        grid_ns: the sample's time.
    """
    due = [f for f in fixes if f[0] <= grid_ns]
    left = [f for f in fixes if f[0] > grid_ns]
    if not due:
        return None, left
    return max(due, key=lambda f: f[0])[1], left
