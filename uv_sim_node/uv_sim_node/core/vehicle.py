"""Vehicle parameters (DESIGN §4): the data a vehicle file resolves to, in SI units.

Frames: body FRD (x forward, y starboard, z down), origin at the geometric centre / centre of
buoyancy. All vectors here are in that frame.

CONTRACT (shared by dynamics, thrusters, allocation, sonar): the dataclass fields below are the
interface other modules code against. The loader (``load_vehicle``) is owned by the physics work.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

STANDARD_GRAVITY = 9.80665  # m/s^2


@dataclass(frozen=True)
class SteeringSpec:
    """A rate-limited steering angle that turns a thruster's direction about a body axis.

    Args:
        axis: unit vector, body FRD, the thrust direction rotates about (right-hand rule).
        max_angle: rad, |angle| limit.
        max_rate: rad/s, slew-rate limit (ALVIN stern: 10 deg/s).
        time_constant: s, first-order lag of the steering motor before the rate limit (0.2 s).
    """

    axis: tuple[float, float, float]
    max_angle: float
    max_rate: float
    time_constant: float


@dataclass(frozen=True)
class ThrusterSpec:
    """One actuator.

    A real thruster has ``position`` and ``direction``; its unit wrench is
    ``[d, r x d]``. An idealised moment/force actuator (the report's MDL6) gives ``unit_wrench``
    directly. ``unit_wrench`` is always filled by the loader (6 numbers, body FRD, per newton of
    thrust at zero steering angle).

    Args:
        name: unique within the vehicle.
        position: m, body FRD (zeros for an idealised actuator).
        direction: unit vector, body FRD, of positive thrust at zero steering.
        unit_wrench: [X, Y, Z, K, M, N] per unit thrust at zero steering (N or N*m per N).
        max_forward: N (or N*m for a moment actuator), thrust at full positive command, > 0.
        max_reverse: N, magnitude of thrust at full negative command, >= 0.
        time_constant: s, first-order lag K1/(T s + 1) of the motor (report ch. 4.6), > 0.
        steering: optional rate-limited steering (ALVIN stern propeller).
    """

    name: str
    position: tuple[float, float, float]
    direction: tuple[float, float, float]
    unit_wrench: tuple[float, float, float, float, float, float]
    max_forward: float
    max_reverse: float
    time_constant: float
    steering: SteeringSpec | None = None


@dataclass(frozen=True)
class SonarSpec:
    """A sonar beam mounted on the body.

    Args:
        name: unique within the vehicle (RCV-150: ``A``, ``B``, ``C``, ``D``).
        position: m, body FRD.
        pitch: rad, beam elevation in the body x-z plane, positive nose-up
            (0 = straight ahead, -pi/2 = straight down, pi = straight back).
        max_range: m; beyond it the reading is invalid (sensor_msgs/Range semantics).
        min_range: m.
        rate: Hz, ping rate.
        field_of_view: rad, full cone angle (reported only; beams are rays).
        steerable: True when the beam angle is commanded (ALVIN sonars).
        trusted_range: m; readings beyond it are flagged untrusted (ALVIN: 40 ft), <= max_range.
    """

    name: str
    position: tuple[float, float, float]
    pitch: float
    max_range: float
    min_range: float
    rate: float
    field_of_view: float
    steerable: bool = False
    trusted_range: float | None = None


@dataclass(frozen=True)
class VehicleParams:
    """Resolved SI parameters of one vehicle (DESIGN §3-4).

    Args:
        name: the vehicle's name (``rcv150``).
        mass: kg, dry mass including entrained water (the report has no added mass).
        buoyancy: N, B.
        r_g: m, centre of gravity, body FRD.
        r_b: m, centre of buoyancy, body FRD (origin by default).
        inertia: kg m^2, 3x3 about the body origin.
        drag_quadratic: 6 coefficients C_i of C_i |nu_r,i| nu_r,i (N/(m/s)^2, N m/(rad/s)^2).
        drag_linear: 6 coefficients of the linear damping term (N/(m/s), N m/(rad/s)).
        added_mass: 6, diagonal added mass (kg, kg m^2); zero if none.
        thrusters: the actuators, in allocation order.
        sonars: the sonar beams.
        gravity: m/s^2.
        description: free text (source, derivations).
    """

    name: str
    mass: float
    buoyancy: float
    r_g: FloatArray
    r_b: FloatArray
    inertia: FloatArray
    drag_quadratic: FloatArray
    drag_linear: FloatArray
    added_mass: FloatArray
    thrusters: tuple[ThrusterSpec, ...]
    sonars: tuple[SonarSpec, ...] = ()
    gravity: float = STANDARD_GRAVITY
    description: str = ""
    extra: dict[str, object] = field(default_factory=dict)

    @property
    def weight(self) -> float:
        """W = m g, N."""
        return self.mass * self.gravity

    def allocation_matrix(self) -> FloatArray:
        """B (6 x n): column j is thruster j's unit wrench at zero steering."""
        return np.array([t.unit_wrench for t in self.thrusters], dtype=np.float64).T.copy()
