"""Body-mounted sonar beams against the terrain, and ALVIN's sweeping-sonar law (MOTOR7).

A beam is a ray in the body x-z plane at an elevation angle (positive nose-up: 0 straight ahead,
-pi/2 straight down, pi straight back), from the sonar's mounting point. Its reading follows
``sensor_msgs/Range`` semantics: ``range`` is in [min_range, max_range] and ``valid`` is False
when nothing was detected within max_range (then range = max_range) or the echo came from
closer than min_range (then range = min_range).

References: report ch. 6.2-6.3 (sonars A-D, Fig. 6.1), ch. 7 (SONARS, MOTOR and TANG; the
appendix subroutines SONH7 and MOTOR7), DESIGN §5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.kinematics import rotation_entries, rotation_matrix
from uv_sim_node.core.terrain import Terrain, Vec3
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import SonarSpec


@dataclass(frozen=True)
class SonarReading:
    """One ping.

    Args:
        range: m, in [min_range, max_range]; max_range when nothing was detected.
        valid: an echo was detected within [min_range, max_range].
        trusted: valid and range <= the sonar's trusted_range (ALVIN: 40 ft, ch. 7 MATH).
        angle: rad, the beam elevation in the body x-z plane used for this ping, nose-up.
    """

    range: float
    valid: bool
    trusted: bool
    angle: float


def beam_direction_body(beam_pitch_body: float) -> FloatArray:
    """Unit beam direction in body FRD for an elevation in the body x-z plane.

    Args:
        beam_pitch_body: rad, positive nose-up (0 ahead, -pi/2 down, pi back).

    Returns:
        (3,) [cos a, 0, -sin a] (FRD z is down, so up is negative z).
    """
    return np.array([math.cos(beam_pitch_body), 0.0, -math.sin(beam_pitch_body)], dtype=np.float64)


def beam_direction_ned(euler: FloatArray, beam_pitch_body: float) -> FloatArray:
    """Unit beam direction in NED for a body-mounted beam.

    Args:
        euler: (3,) rad, vehicle attitude [phi, theta, psi] (zyx).
        beam_pitch_body: rad, beam elevation in the body x-z plane, positive nose-up.

    Returns:
        (3,) unit vector, NED: R(Theta) @ beam_direction_body(beam_pitch_body).

    References: report ch. 3.3-3.4 (the zyx rotation), DESIGN §2.
    """
    return rotation_matrix(euler) @ beam_direction_body(beam_pitch_body)


def measure(
    terrain: Terrain,
    position_ned: FloatArray,
    euler: FloatArray,
    spec: SonarSpec,
    *,
    angle: float | None = None,
    rng: np.random.Generator | None = None,
    noise_std: float = 0.0,
    resolution: float = 0.0,
) -> SonarReading:
    """One ping of a body-mounted sonar against the terrain.

    The echo range is the distance from the mounting point (``spec.position`` rotated into NED
    and added to the vehicle position) along the beam to the first contact with the bottom; then
    Gaussian noise (if ``noise_std`` > 0), then quantisation to ``resolution`` (if > 0), then the
    range limits.

    Args:
        terrain: the bottom.
        position_ned: (3,) m, NED position of the body origin.
        euler: (3,) rad, attitude [phi, theta, psi] (zyx).
        spec: the sonar (mounting, beam pitch, ranges).
        angle: rad, beam elevation in the body x-z plane (positive nose-up) to use instead of
            ``spec.pitch``: the commanded angle of a steerable sonar (ALVIN's two sonars).
        rng: random source for the noise; required when ``noise_std`` > 0.
        noise_std: m, >= 0, standard deviation of additive range noise.
        resolution: m, >= 0, range quantum (ALVIN: 0.1 m); 0 keeps the exact range.

    Returns:
        The reading (sensor_msgs/Range semantics, see the module docstring).

    Raises:
        ConfigError: negative noise_std or resolution, or noise without an rng.

    References: report ch. 7 (SONARS: "calculates the intersection of the sonar beam with the
    environment and records the length of the beam and the angle"), appendix SONH7.
    """
    for name, value in (("noise_std", noise_std), ("resolution", resolution)):
        if not value >= 0.0:
            raise ConfigError(name, "must be >= 0 m", value)
    if noise_std > 0.0 and rng is None:
        raise ConfigError(
            "noise_std", "> 0 needs an rng (randomness is injected, never global)", noise_std
        )
    beam = spec.pitch if angle is None else float(angle)
    origin, direction = _beam_ray(position_ned, euler, spec.position, beam)
    # Look a little past max_range so that noise can bring a far echo back inside the window.
    reach = spec.max_range + 4.0 * noise_std
    hit = terrain.ray_range(origin, direction, reach)
    if hit is None:
        return SonarReading(range=spec.max_range, valid=False, trusted=False, angle=beam)
    value = hit
    if noise_std > 0.0 and rng is not None:
        value = max(value + float(rng.normal(0.0, noise_std)), 0.0)
    if resolution > 0.0:
        value = round(value / resolution) * resolution
    return _limited(value, spec, beam)


def _beam_ray(
    position_ned: FloatArray, euler: FloatArray, mount: tuple[float, float, float], beam: float
) -> tuple[Vec3, Vec3]:
    """NED origin and unit direction of a body-mounted beam, in plain floats.

    Scalar arithmetic on R's entries instead of numpy 3-vectors: a ping is computed up to a few
    thousand times per second of wall time in batch runs, and small numpy arrays cost ~1 us each.
    """
    phi, theta, psi = (float(v) for v in euler[:3])
    r = rotation_entries(phi, theta, psi)
    mx, my, mz = mount
    origin = (
        float(position_ned[0]) + r[0] * mx + r[1] * my + r[2] * mz,
        float(position_ned[1]) + r[3] * mx + r[4] * my + r[5] * mz,
        float(position_ned[2]) + r[6] * mx + r[7] * my + r[8] * mz,
    )
    cb, sb = math.cos(beam), math.sin(beam)  # body direction (cb, 0, -sb)
    direction = (r[0] * cb - r[2] * sb, r[3] * cb - r[5] * sb, r[6] * cb - r[8] * sb)
    return origin, direction


def _limited(value: float, spec: SonarSpec, beam: float) -> SonarReading:
    """Apply the range window: out of [min_range, max_range] is invalid, at the nearest limit."""
    if value > spec.max_range:
        return SonarReading(range=spec.max_range, valid=False, trusted=False, angle=beam)
    if value < spec.min_range:
        return SonarReading(range=spec.min_range, valid=False, trusted=False, angle=beam)
    trusted = spec.trusted_range is None or value <= spec.trusted_range
    return SonarReading(range=value, valid=True, trusted=trusted, angle=beam)


def sweep_angle(n: int, samples_per_period: int, amplitude: float, offset: float) -> float:
    """ALVIN's first sonar: the beam angle at sample n of its periodic vertical sweep.

    ``angle = (amplitude / 2) * cos(2 pi (n mod N) / N) - offset``, exactly the report's
    MOTOR7 (``TETAD = TETAM*COS(2.*3.1415*NUMER/IS)/2. - TETAC``, with NUMER reset to 0 when it
    reaches IS = N, so n runs 0..N-1; the report's 3.1415 is taken as pi). Each period starts
    (n = 0) at the top of the sweep, ``amplitude/2 - offset``, and reaches the bottom,
    ``-amplitude/2 - offset``, at n = N/2. The angle is the beam elevation in the body x-z plane,
    positive nose-up, as TANG's X = L cos(theta), Y = L sin(theta) with Y up; a sweep from
    straight down (-pi/2) up to ``-pi/2 + amplitude`` uses ``offset = pi/2 - amplitude/2``,
    and then the bottom of the sweep is the report's "theta equals -90 degrees" at which TANG
    fits the slope.

    Args:
        n: sample counter (any integer; taken modulo N).
        samples_per_period: N >= 1, samples per sweep period (the report: IS = SWEPT * 10,
            the sweep period in s times its 10 samples per second).
        amplitude: rad, theta_m, the full peak-to-peak sweep.
        offset: rad, theta_c, subtracted from the cosine.

    Returns:
        rad, the beam elevation, positive nose-up.

    Raises:
        ConfigError: samples_per_period < 1.

    References: report ch. 7 (MOTOR, Fig. 7.4) and appendix subroutine MOTOR7; DESIGN §5.
    """
    if samples_per_period < 1:
        raise ConfigError("samples_per_period", "must be >= 1", samples_per_period)
    k = n % samples_per_period
    return 0.5 * amplitude * math.cos(2.0 * math.pi * k / samples_per_period) - offset


def sweep_samples_per_period(period: float, sample_rate: float) -> int:
    """N for ``sweep_angle``: samples in one sweep period (the report's IS = SWEPT * 10).

    Args:
        period: s, > 0, sweep period.
        sample_rate: Hz, > 0, how often the sweep angle is advanced (the sonar's ping rate).

    Returns:
        round(period * sample_rate), at least 1.

    Raises:
        ConfigError: non-positive or non-finite arguments.
    """
    if not (math.isfinite(period) and period > 0.0):
        raise ConfigError("period", "must be finite and > 0 s", period)
    if not (math.isfinite(sample_rate) and sample_rate > 0.0):
        raise ConfigError("sample_rate", "must be finite and > 0 Hz", sample_rate)
    return max(1, round(period * sample_rate))


def range_message_value(reading_range: float, reading_valid: bool) -> float:
    """What a fixed beam's ``sensor_msgs/Range`` carries for a reading (m; +Inf: no echo).

    The range is rounded to the field's float32, +Inf for no echo (REP 117). The batch runs hand
    the controller this value too, as the graph does.
    """
    return float(np.float32(reading_range)) if reading_valid else math.inf
