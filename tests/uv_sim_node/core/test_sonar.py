"""Tests of the sonar beam: geometry, range window, trust, quantisation, noise, MOTOR7 sweep."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from uv_sim_node.core.sonar import (
    SonarReading,
    beam_direction_ned,
    measure,
    sweep_angle,
    sweep_samples_per_period,
)
from uv_sim_node.core.terrain import ProfileTerrain
from uv_sim_node.core.vehicle import SonarSpec

TOL = 1e-9
FLAT = ProfileTerrain([[-500.0, 30.0], [500.0, 30.0]])
DOWN = SonarSpec(
    name="C",
    position=(0.0, 0.0, 0.0),
    pitch=-math.pi / 2,
    max_range=50.0,
    min_range=0.3,
    rate=10.0,
    field_of_view=0.1,
)
ZERO = np.zeros(3)


def _spec(**changes: object) -> SonarSpec:
    """The down-looking test sonar with some fields changed."""
    return dataclasses.replace(DOWN, **changes)  # type: ignore[arg-type]


def test_beam_directions_at_zero_attitude() -> None:
    """Body elevations 0, -90, 90 and 180 deg point north, down, up and south (1e-12)."""
    assert_allclose(beam_direction_ned(ZERO, 0.0), [1.0, 0.0, 0.0], atol=1e-12)
    assert_allclose(beam_direction_ned(ZERO, -math.pi / 2), [0.0, 0.0, 1.0], atol=1e-12)
    assert_allclose(beam_direction_ned(ZERO, math.pi / 2), [0.0, 0.0, -1.0], atol=1e-12)
    assert_allclose(beam_direction_ned(ZERO, math.pi), [-1.0, 0.0, 0.0], atol=1e-12)


def test_beam_direction_follows_yaw_and_pitch() -> None:
    """Yaw 90 deg turns a forward beam east; pitch 30 deg nose-up raises it by 30 deg."""
    assert_allclose(
        beam_direction_ned(np.array([0.0, 0.0, math.pi / 2]), 0.0), [0.0, 1.0, 0.0], atol=1e-12
    )
    th = math.radians(30.0)
    assert_allclose(
        beam_direction_ned(np.array([0.0, th, 0.0]), 0.0),
        [math.cos(th), 0.0, -math.sin(th)],
        atol=1e-12,
    )


def test_beam_direction_rolled_down_beam_goes_to_port() -> None:
    """Rolled 90 deg starboard-down, a down-looking beam points west (port side, -y)."""
    d = beam_direction_ned(np.array([math.pi / 2, 0.0, 0.0]), -math.pi / 2)
    assert_allclose(d, [0.0, -1.0, 0.0], atol=1e-12)


def test_down_beam_reads_altitude() -> None:
    """At 12 m depth over the 30 m flat a down beam reads 18 m, valid."""
    r = measure(FLAT, np.array([0.0, 0.0, 12.0]), ZERO, DOWN)
    assert_allclose(r.range, 18.0, atol=TOL)
    assert r.valid
    assert r.trusted
    assert r.angle == DOWN.pitch


@pytest.mark.parametrize("pitch_deg", [-25.0, -10.0, 5.0, 20.0, 35.0])
def test_pitched_down_beam_reads_altitude_over_cos(pitch_deg: float) -> None:
    """Pitched by theta, a down beam over the flat reads altitude / cos(theta) (1e-9 m)."""
    th = math.radians(pitch_deg)
    r = measure(FLAT, np.array([3.0, -7.0, 12.0]), np.array([0.0, th, 0.4]), DOWN)
    assert_allclose(r.range, 18.0 / math.cos(th), atol=TOL)


def test_mounting_position_is_rotated() -> None:
    """A sonar 1 m below the origin reads 1 m less; pitched 90 deg nose-down it points ahead."""
    low = _spec(position=(0.0, 0.0, 1.0))
    assert_allclose(measure(FLAT, np.array([0.0, 0.0, 12.0]), ZERO, low).range, 17.0, atol=TOL)
    # Bow sonar 2 m forward; vehicle pitched 60 deg nose-down moves it 2 sin 60 m deeper and the
    # beam (body down) now leans back by 60 deg from the vertical.
    bow = _spec(position=(2.0, 0.0, 0.0))
    th = math.radians(-60.0)
    r = measure(FLAT, np.array([0.0, 0.0, 12.0]), np.array([0.0, th, 0.0]), bow)
    altitude = 18.0 - 2.0 * math.sin(math.radians(60.0))
    assert_allclose(r.range, altitude / math.cos(th), atol=TOL)


def test_beyond_max_range_is_invalid_at_max_range() -> None:
    """An 18 m echo with a 17 m sonar is invalid, reported as 17 m, untrusted."""
    r = measure(FLAT, np.array([0.0, 0.0, 12.0]), ZERO, _spec(max_range=17.0))
    assert r == SonarReading(range=17.0, valid=False, trusted=False, angle=DOWN.pitch)


def test_nothing_ahead_is_invalid() -> None:
    """A forward beam over the flat bottom finds nothing: invalid at max range."""
    r = measure(FLAT, np.array([0.0, 0.0, 12.0]), ZERO, DOWN, angle=0.0)
    assert not r.valid
    assert r.range == DOWN.max_range
    assert r.angle == 0.0


def test_closer_than_min_range_is_invalid() -> None:
    """An echo at 0.2 m with a 0.3 m minimum is invalid, reported at min range."""
    r = measure(FLAT, np.array([0.0, 0.0, 29.8]), ZERO, DOWN)
    assert not r.valid
    assert r.range == DOWN.min_range


def test_trusted_range() -> None:
    """ALVIN-like: 40 ft (12.192 m) trusted range: 12 m trusted, 18 m valid but not trusted."""
    alvin = _spec(max_range=33.0, trusted_range=12.192)
    near = measure(FLAT, np.array([0.0, 0.0, 18.0]), ZERO, alvin)
    far = measure(FLAT, np.array([0.0, 0.0, 12.0]), ZERO, alvin)
    assert near.valid
    assert near.trusted
    assert far.valid
    assert not far.trusted


def test_commanded_angle_overrides_pitch() -> None:
    """A steerable beam commanded to -45 deg reads 18 m * sqrt(2) from 12 m depth."""
    r = measure(FLAT, np.array([0.0, 0.0, 12.0]), ZERO, DOWN, angle=-math.pi / 4)
    assert_allclose(r.range, 18.0 * math.sqrt(2.0), atol=TOL)
    assert r.angle == -math.pi / 4


def test_quantisation_to_resolution() -> None:
    """With 0.1 m resolution 18.04 m reads 18.0 and 18.06 m reads 18.1 (1e-9 m)."""
    r1 = measure(FLAT, np.array([0.0, 0.0, 11.96]), ZERO, DOWN, resolution=0.1)
    r2 = measure(FLAT, np.array([0.0, 0.0, 11.94]), ZERO, DOWN, resolution=0.1)
    assert_allclose(r1.range, 18.0, atol=TOL)
    assert_allclose(r2.range, 18.1, atol=TOL)


def test_noise_is_seeded_and_has_the_asked_std() -> None:
    """Same seed gives the same pings; 4000 pings have std 0.5 m within 5 % and mean 18 m."""
    pos = np.array([0.0, 0.0, 12.0])
    a = [
        measure(FLAT, pos, ZERO, DOWN, rng=np.random.default_rng(9), noise_std=0.5).range
        for _ in range(3)
    ]
    assert a[0] == a[1] == a[2]
    rng = np.random.default_rng(4)
    ranges = np.array(
        [measure(FLAT, pos, ZERO, DOWN, rng=rng, noise_std=0.5).range for _ in range(4000)]
    )
    assert_allclose(np.std(ranges), 0.5, rtol=0.05)
    # standard error of the mean: 0.5 / sqrt(4000) = 0.008 m; allow 4 of them
    assert_allclose(np.mean(ranges), 18.0, atol=0.032)


def test_noise_needs_rng() -> None:
    """Noise without an injected generator is refused."""
    with pytest.raises(ValueError, match="needs an rng"):
        measure(FLAT, np.array([0.0, 0.0, 12.0]), ZERO, DOWN, noise_std=0.1)


def test_sweep_law_table() -> None:
    """MOTOR7 with N = 8, theta_m = 60 deg, theta_c = 60 deg against a hand-computed table."""
    expected_deg = [-30.0, -38.7868, -60.0, -81.2132, -90.0, -81.2132, -60.0, -38.7868, -30.0]
    got = [
        math.degrees(sweep_angle(n, 8, math.radians(60.0), math.radians(60.0))) for n in range(9)
    ]
    assert_allclose(got, expected_deg, atol=1e-4)


def test_sweep_law_reaches_straight_down_at_half_period() -> None:
    """With offset = pi/2 - amplitude/2 the sweep spans [-pi/2, -pi/2 + amplitude]."""
    amp = math.radians(100.0)
    n_per = sweep_samples_per_period(5.0, 2.0)
    assert n_per == 10
    angles = [sweep_angle(n, n_per, amp, math.pi / 2 - amp / 2) for n in range(n_per)]
    assert_allclose(min(angles), -math.pi / 2, atol=1e-12)
    assert_allclose(max(angles), -math.pi / 2 + amp, atol=1e-12)
    assert angles.index(min(angles)) == n_per // 2


def test_sweep_law_rejects_bad_period() -> None:
    """N < 1 and non-positive periods are refused."""
    with pytest.raises(ValueError, match="samples_per_period"):
        sweep_angle(0, 0, 1.0, 0.0)
    with pytest.raises(ValueError, match="period"):
        sweep_samples_per_period(0.0, 2.0)
