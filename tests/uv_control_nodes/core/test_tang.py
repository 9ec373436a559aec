"""TANG: the least-squares bottom line, MATH's second-sonar angle, the dead zone and hysteresis."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from uv_control_nodes.core.alvin_servo import BangBangServo
from uv_control_nodes.core.tang import (
    BandSettings,
    TangError,
    choose_band,
    fit_line,
    range_noise,
    report_track_angle,
    sweep_points,
    track_angle,
)


def _ranges_to_line(angles: np.ndarray, slope: float, offset: float) -> np.ndarray:
    """Hand geometry: the range along each beam to the line Y = C + X tan(alpha)."""
    t = math.tan(slope)
    # L sin(a) = C + L cos(a) t  ->  L = C / (sin(a) - t cos(a))
    return offset / (np.sin(angles) - t * np.cos(angles))


def test_flat_bottom_hand_case() -> None:
    """Beams at -90 and -30 deg to a bottom 6 m below: ranges 6 and 12, slope 0, C = -6."""
    x, y = sweep_points(
        [-math.pi / 2, -math.pi / 6, -math.pi / 3], [6.0, 12.0, 6.0 / math.sin(math.pi / 3)]
    )
    assert_allclose(x, [0.0, 12.0 * math.cos(math.pi / 6), 6.0 / math.tan(math.pi / 3)], atol=1e-12)
    assert_allclose(y, [-6.0, -6.0, -6.0], atol=1e-12)
    fit = fit_line(x, y)
    assert fit is not None
    assert fit.slope == pytest.approx(0.0, abs=1e-12)
    assert fit.offset == pytest.approx(-6.0, abs=1e-12)
    assert fit.normal_offset == pytest.approx(-6.0, abs=1e-12)
    assert fit.clearance == pytest.approx(6.0, abs=1e-12)
    assert fit.residual == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("slope_deg", [-25.0, -8.0, 0.0, 5.0, 20.0, 45.0])
def test_fit_recovers_a_sloped_bottom(slope_deg: float) -> None:
    """Echoes of a sweep from -90 to -20 deg off a line of known slope give that slope and C."""
    slope = math.radians(slope_deg)
    angles = np.radians(np.linspace(-90.0, -20.0, 12))
    r = _ranges_to_line(angles, slope, -7.0)
    keep = r > 0
    fit = fit_line(*sweep_points(angles[keep], r[keep]))
    assert fit is not None
    assert fit.slope == pytest.approx(slope, abs=1e-12)
    assert fit.offset == pytest.approx(-7.0, abs=1e-10)
    assert fit.normal_offset == pytest.approx(-7.0 * math.cos(slope), abs=1e-10)
    assert fit.points == int(keep.sum())


def test_fit_is_the_reports_formula() -> None:
    """tan(alpha) equals the report's uncentred sums, C the mean line through the centroid."""
    rng = np.random.default_rng(3)
    x = rng.uniform(0.0, 10.0, 15)
    y = -6.0 + 0.3 * x + rng.normal(0.0, 0.2, 15)
    n = x.size
    tan_report = (np.sum(x * y) - np.sum(x) * np.sum(y) / n) / (np.sum(x**2) - np.sum(x) ** 2 / n)
    fit = fit_line(x, y)
    assert fit is not None
    assert fit.tan_slope == pytest.approx(tan_report, rel=1e-12)
    assert fit.offset == pytest.approx(np.mean(y) - tan_report * np.mean(x), rel=1e-12)
    d = (-x * math.sin(fit.slope) + y * math.cos(fit.slope)) - fit.normal_offset
    assert fit.residual == pytest.approx(math.sqrt(np.mean(d**2)), rel=1e-12)
    assert 0.1 < fit.residual < 0.3  # the 0.2 m noise, seen perpendicular to the line


def test_vertical_walls() -> None:
    """All X equal: the report's ratio is 0/0; a wall ahead is +90 deg, behind -90 deg, h finite."""
    ahead = fit_line([5.0, 5.0, 5.0, 5.0], [-4.0, -2.0, 0.0, 3.0])
    assert ahead is not None
    assert ahead.vertical
    assert ahead.slope == pytest.approx(math.pi / 2)
    assert ahead.normal_offset == pytest.approx(-5.0)
    assert math.isinf(ahead.tan_slope)
    assert math.isinf(ahead.offset)
    behind = fit_line([-5.0, -5.0, -5.0], [-4.0, -2.0, 0.0])
    assert behind is not None
    assert behind.vertical
    assert behind.slope == pytest.approx(-math.pi / 2)
    assert behind.normal_offset == pytest.approx(-5.0)


def test_fit_refusals() -> None:
    """Too few or coincident points give no fit; bad input is a TangError naming the problem."""
    assert fit_line([1.0, 2.0], [0.0, 1.0]) is None
    assert fit_line([1.0, 1.0, 1.0], [2.0, 2.0, 2.0]) is None
    with pytest.raises(TangError, match="equal-length"):
        fit_line([1.0, 2.0, 3.0], [1.0, 2.0])
    with pytest.raises(TangError, match="finite"):
        fit_line([1.0, 2.0, math.nan], [1.0, 2.0, 3.0])
    with pytest.raises(TangError, match="ranges must be > 0"):
        sweep_points([-1.0], [0.0])


def _meets(theta: float, slope: float, h: float, L: float) -> float:
    """Residual of the DESIGN's equation L sin(theta) = C + L cos(theta) tan(alpha), C = h/cos."""
    # written in the normal form so that it holds for walls too: L sin(theta - alpha) = h
    return L * math.sin(theta - slope) - h


@pytest.mark.parametrize(
    ("slope_deg", "h", "L", "theta_deg"),
    [
        (0.0, -5.0, 10.0, -30.0),  # flat, 5 m below, 10 m beam: asin(1/2) below the horizon
        (20.0, -5.0, 10.0, -10.0),  # rising 20 deg: 30 deg below the line
        (-15.0, -5.0, 10.0, -45.0),  # falling
        (90.0, -6.0, 10.0, 90.0 - math.degrees(math.asin(0.6))),  # wall 6 m ahead: 53.13 deg up
        (-90.0, -6.0, 10.0, -90.0 - math.degrees(math.asin(0.6))),  # wall 6 m behind, below
        (0.0, 0.0, 10.0, 0.0),  # on the line: along it
    ],
)
def test_track_angle_hand_cases(slope_deg: float, h: float, L: float, theta_deg: float) -> None:
    """MATH's angle: hand-computed cases, and the beam's end is on the line."""
    slope = math.radians(slope_deg)
    aim = track_angle(slope, h, L)
    assert aim.reachable
    assert math.degrees(aim.angle) == pytest.approx(theta_deg, abs=1e-9)
    assert _meets(aim.angle, slope, h, L) == pytest.approx(0.0, abs=1e-9)
    if abs(slope_deg) < 90.0:  # the explicit form Y = C + X tan(alpha) at the beam's end
        c = h / math.cos(slope)
        x, y = L * math.cos(aim.angle), L * math.sin(aim.angle)
        assert y == pytest.approx(c + x * math.tan(slope), abs=1e-9)


def test_track_angle_hand_check_20_deg() -> None:
    """Slope 20 deg, clearance 5 m, L = 10 m: (9.848, -1.736) lies on Y = -5.321 + 0.364 X."""
    aim = track_angle(math.radians(20.0), -5.0, 10.0)
    x, y = 10.0 * math.cos(aim.angle), 10.0 * math.sin(aim.angle)
    assert (x, y) == pytest.approx((9.8481, -1.7365), abs=1e-4)
    assert -5.0 / math.cos(math.radians(20.0)) == pytest.approx(-5.3209, abs=1e-4)
    assert y == pytest.approx(-5.3209 + 9.8481 * math.tan(math.radians(20.0)), abs=1e-3)


def test_track_angle_without_solution_points_at_the_line() -> None:
    """The line farther than L: no beam of length L meets it; the beam points normal to it."""
    aim = track_angle(math.radians(10.0), -12.0, 10.0)
    assert not aim.reachable
    assert math.degrees(aim.angle) == pytest.approx(10.0 - 90.0)
    assert (
        report_track_angle(
            -12.0 / math.cos(math.radians(10.0)) / 10.0, math.tan(math.radians(10.0))
        )
        is None
    )
    with pytest.raises(TangError, match="wanted range"):
        track_angle(0.0, -5.0, 0.0)
    with pytest.raises(TangError, match="finite"):
        track_angle(math.nan, -5.0, 10.0)


def test_reports_closed_form_matches_the_direct_solve() -> None:
    """Fig. 7.6's tan(theta) = (B + A sqrt(1+B^2-A^2)) / (1-A^2) is our solution where defined."""
    L = 12.192
    checked = 0
    for slope_deg in np.linspace(-60.0, 60.0, 25):
        slope = math.radians(slope_deg)
        for h in np.linspace(-0.99 * L, -0.05 * L, 20):
            aim = track_angle(slope, h, L)
            c = h / math.cos(slope)
            a, b = c / L, math.tan(slope)
            closed = report_track_angle(a, b)
            inside = abs(aim.angle) < math.radians(89.0) and abs(a) < 0.999
            if not inside:
                continue
            assert closed is not None
            assert closed == pytest.approx(aim.angle, abs=1e-9), (slope_deg, h)
            # it solves sin(theta) - B cos(theta) = A (the DESIGN's equation) ...
            assert math.sin(closed) - b * math.cos(closed) == pytest.approx(a, abs=1e-9)
            checked += 1
    assert checked > 300
    # ... and not the sign printed in Fig. 7.6, sin(theta) + B cos(theta) = A:
    a, b = -0.5 / math.cos(math.radians(20.0)), math.tan(math.radians(20.0))
    closed = report_track_angle(a, b)
    assert closed is not None
    assert abs(math.sin(closed) + b * math.cos(closed) - a) > 0.1


def test_band_on_a_smooth_bottom_is_the_minimum() -> None:
    """No roughness: only the 0.1 m quantisation, sigma = 0.1/sqrt(12)/... (hand numbers)."""
    fit = fit_line([0.0, 1.0, 2.0, 3.0], [-6.0, -6.0, -6.0, -6.0])
    s = BandSettings()
    sigma = 0.1 / math.sqrt(12.0)
    assert range_noise(0.0, 0.1, math.radians(45.0)) == pytest.approx(sigma)
    dead, hyst = choose_band(fit, math.radians(45.0), 0.1, s)
    assert hyst == pytest.approx(s.min_hysteresis + s.hysteresis_per_noise * sigma)
    assert dead == pytest.approx(s.min_dead_zone + s.dead_zone_per_noise * sigma)
    assert choose_band(None, math.radians(45.0), 0.1, s) == (dead, hyst)


def test_band_grows_with_roughness_and_is_capped() -> None:
    """Rougher reconstructed bottom: wider dead zone and hysteresis; H <= D <= the cap."""
    s = BandSettings()
    last = (0.0, 0.0)
    for residual in (0.0, 0.05, 0.1, 0.2, 0.5, 2.0):
        x = np.linspace(0.0, 8.0, 10)
        y = -6.0 + residual * np.where(np.arange(10) % 2 == 0, 1.0, -1.0)
        fit = fit_line(x, y)
        dead, hyst = choose_band(fit, math.radians(45.0), 0.1, s)
        assert 0.0 < hyst <= dead <= s.max_dead_zone
        assert dead >= last[0]
        assert hyst >= last[1]
        last = (dead, hyst)
    assert last[0] == s.max_dead_zone


def test_chosen_hysteresis_stops_chatter_on_range_noise() -> None:
    """The defining property: at the threshold, noise of the estimated sigma rarely toggles it."""
    rng = np.random.default_rng(11)
    x = np.linspace(0.0, 8.0, 12)
    fit = fit_line(x, -6.0 + rng.normal(0.0, 0.1, 12))
    assert fit is not None
    grazing = math.radians(45.0)
    dead, hyst = choose_band(fit, grazing, 0.1)
    sigma = range_noise(fit.residual, 0.1, grazing)
    errors = dead + rng.normal(0.0, sigma, 2000)  # sitting right at the on threshold
    with_h = BangBangServo(dead, hyst)
    without = BangBangServo(dead, 0.0)
    for e in errors:
        with_h.update(float(e))
        without.update(float(e))
    assert without.switchings > 500  # a plain dead zone toggles on about every other ping
    assert with_h.switchings <= 20  # 1 %: only the rare > 3 sigma excursions
