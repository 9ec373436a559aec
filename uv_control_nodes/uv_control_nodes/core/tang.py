"""TANG: the ALVIN autopilot's bottom reconstruction (report ch. 7, Figs. 7.1 and 7.6).

Three pure functions of one sweep of the first sonar:

* :func:`fit_line`, the report's least-squares tangent: with ``X = L cos(theta)`` and
  ``Y = L sin(theta)`` the sweep's echoes in the vehicle's vertical plane (X forward, Y up,
  from the sonar; theta the beam elevation, positive nose-up), ::

      tan(alpha) = (sum XY - sum X sum Y / n) / (sum X^2 - (sum X)^2 / n)

  (the OCR of the report drops the minus sign of the denominator), and the line's offset
  ``C = mean(Y) - tan(alpha) mean(X)``: the fitted bottom is ``Y = C + X tan(alpha)``, alpha
  positive when the bottom rises ahead, C negative when the bottom is below the sonar. Only
  trusted ranges enter (the report: "any measurement greater than forty feet cannot be
  trusted"). A vertical wall (all X equal) makes the report's ratio 0/0: it is returned as
  alpha = +-pi/2 (the sign of mean X: a wall ahead rises ahead) with C infinite; the signed
  normal offset ``h = C cos(alpha) = -X sin(alpha) + Y cos(alpha)`` stays finite in every case
  and is what the aiming uses.

* :func:`track_angle`, the report's MATH: the angle theta of the second sonar at which a beam of
  length L meets the line, ``L sin(theta) = C + L cos(theta) tan(alpha)``. With ``h`` the
  normal offset this is ``sin(theta - alpha) = h / L``; the solution taken is
  ``theta = alpha + asin(h / L)``, the one that looks *forward along the bottom* from the foot
  of the perpendicular (the other, ``alpha + pi - asin(h / L)``, looks back along it). When
  ``|h| > L`` no beam of length L reaches the line: the beam is then pointed straight at it
  (``theta = alpha - pi/2`` for a bottom below), the shortest reading there is. The report's
  closed form (:func:`report_track_angle`) ``tan(theta) = (B + A sqrt(1 + B^2 - A^2)) /
  (1 - A^2)``, ``A = C/L``, ``B = tan(alpha)``, solves ``sin(theta) - B cos(theta) = A``, i.e.
  exactly the equation above (Fig. 7.6 prints ``sin(theta) + B cos(theta) = A``, whose
  solution would have ``-B``): with our convention (theta nose-up, Y up, alpha positive
  rising) it agrees with the direct solve wherever the direct solution lies in
  (-pi/2, pi/2) and ``1 - A^2 > 0``; it has no answer for vertical walls (B infinite) and beyond
  -90 deg (tan is pi-periodic), so the autopilot uses the direct solve (the tests compare
  the two).

* :func:`choose_band`, the servo's dead zone and hysteresis from the reconstructed terrain
  ("the value of the dead zone and hysteresis are assigned from TANG"): see its docstring.

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 7 (TANG, MATH, Fig. 7.6, Fig. 7.7);
    DESIGN §6 (ALVIN autopilot).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uv_sim_node.core.errors import UvError
from uv_sim_node.core.types import FloatArray

MIN_FIT_POINTS = 3
"""Fewer trusted echoes than this give no fit (two points always fit a line exactly)."""

# Relative size of sum (X - mean X)^2 to sum (Y - mean Y)^2 below which the points are a
# vertical line (the report's denominator vanishes).
_VERTICAL_RTOL = 1e-12


class TangError(UvError, ValueError):
    """Bad input to TANG: mismatched lengths, non-finite values, a non-positive range."""


@dataclass(frozen=True)
class LineFit:
    """The bottom line fitted to one sweep, in the vehicle's vertical plane at the sonar.

    Args:
        slope: rad, alpha, in [-pi/2, pi/2]; positive when the bottom rises ahead.
        tan_slope: tan(alpha) (the report's TAN); +-inf for a vertical wall.
        offset: m, C, the line's Y at X = 0 (negative: the bottom is below); +-inf for a wall.
        normal_offset: m, h = C cos(alpha), the signed distance of the sonar from the line
            along the line's upward normal (-sin(alpha), cos(alpha)), negated: negative when
            the sonar is above the line. Finite for every line.
        points: the number of echoes fitted.
        residual: m, RMS perpendicular distance of the echoes from the line.
        vertical: the points lie on a vertical line.
        slope_error: rad, the standard error of ``slope`` (least squares: the residuals'
            scatter over the echoes' spread along the line); 0 for a wall or a perfect fit.
    """

    slope: float
    tan_slope: float
    offset: float
    normal_offset: float
    points: int
    residual: float
    vertical: bool
    slope_error: float = 0.0

    @property
    def clearance(self) -> float:
        """m, the perpendicular distance from the sonar to the line (|h|)."""
        return abs(self.normal_offset)


@dataclass(frozen=True)
class TrackAim:
    """The second sonar's aim.

    Args:
        angle: rad, beam elevation, positive nose-up.
        reachable: a beam of the wanted length meets the line (else it points straight at it).
    """

    angle: float
    reachable: bool


def sweep_points(
    angles: Sequence[float] | FloatArray,
    ranges: Sequence[float] | FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """The report's ``X = L cos(theta)``, ``Y = L sin(theta)`` of (angle, range) pairs.

    Args:
        angles: rad, beam elevations, positive nose-up (-pi/2 straight down).
        ranges: m, > 0, the echoes' ranges (the caller keeps the trusted ones only).

    Returns:
        X (m, forward) and Y (m, up), from the sonar.

    Raises:
        TangError: lengths differ, a value is not finite, a range is not positive.
    """
    a = np.asarray(angles, dtype=np.float64)
    r = np.asarray(ranges, dtype=np.float64)
    if a.shape != r.shape or a.ndim != 1:
        raise TangError(f"angles and ranges must be equal-length 1-D, got {a.shape}, {r.shape}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(r))):
        raise TangError("angles and ranges must be finite")
    if np.any(r <= 0.0):
        raise TangError(f"ranges must be > 0 m, got min {float(r.min())!r}")
    return r * np.cos(a), r * np.sin(a)


def fit_line(x: Sequence[float] | FloatArray, y: Sequence[float] | FloatArray) -> LineFit | None:
    """The report's least-squares bottom line through the echo points.

    Args:
        x: m, forward coordinates of the echoes (X = L cos(theta)).
        y: m, upward coordinates (Y = L sin(theta)).

    Returns:
        The fit, or None with fewer than :data:`MIN_FIT_POINTS` points or all points equal.

    Raises:
        TangError: lengths differ or a value is not finite.

    References: report ch. 7 (TANG: "TAN(alpha) = (sum XY - sum X sum Y / n) / (sum X^2 -
    (sum X)^2 / n)"), DESIGN §6.
    """
    X = np.asarray(x, dtype=np.float64)
    Y = np.asarray(y, dtype=np.float64)
    if X.shape != Y.shape or X.ndim != 1:
        raise TangError(f"x and y must be equal-length 1-D, got {X.shape}, {Y.shape}")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Y))):
        raise TangError("x and y must be finite")
    n = X.size
    if n < MIN_FIT_POINTS:
        return None
    # The report's sums, centred (the same numbers, without the cancellation of sum X^2 -
    # (sum X)^2 / n when the points are far from the sonar).
    mx, my = float(X.mean()), float(Y.mean())
    dx, dy = X - mx, Y - my
    sxx = float(dx @ dx)
    sxy = float(dx @ dy)
    syy = float(dy @ dy)
    if sxx + syy == 0.0:
        return None
    if sxx <= _VERTICAL_RTOL * syy:
        slope = math.copysign(math.pi / 2.0, mx) if mx != 0.0 else math.pi / 2.0
        normal = -mx * math.sin(slope)  # h = -X sin(alpha) + Y cos(alpha), cos(alpha) = 0
        tan_slope = math.copysign(math.inf, slope)
        # The limit of C = -D tan(alpha) of a line through (D, 0) steepening to the wall.
        offset = -math.inf
        residual = math.sqrt(sxx / n)
        return LineFit(slope, tan_slope, offset, normal, n, residual, True)
    tan_slope = sxy / sxx
    slope = math.atan(tan_slope)
    offset = my - tan_slope * mx
    c, s = math.cos(slope), math.sin(slope)
    normal = offset * c
    dist = -X * s + Y * c - normal  # perpendicular distances of the points from the line
    residual = math.sqrt(float(dist @ dist) / n)
    # Standard error of the least-squares slope (e.g. Draper and Smith, ch. 1.4): var(tan) =
    # s_y^2 / Sxx with the vertical residuals dist / cos(alpha), and d(alpha) = cos^2 d(tan).
    dof = max(n - 2, 1)
    slope_error = math.sqrt(float(dist @ dist) / dof / sxx) * c
    return LineFit(slope, tan_slope, offset, normal, n, residual, False, slope_error)


def track_angle(slope: float, normal_offset: float, wanted_range: float) -> TrackAim:
    """MATH: the beam elevation at which a beam of ``wanted_range`` meets the bottom line.

    Solves ``L sin(theta) = C + L cos(theta) tan(alpha)`` as ``sin(theta - alpha) = h / L``
    (``h = C cos(alpha)``), taking the solution forward along the line (module docstring).

    Args:
        slope: rad, alpha in [-pi/2, pi/2], positive when the bottom rises ahead.
        normal_offset: m, h (negative: the line is below the sonar; see :class:`LineFit`).
        wanted_range: m, L > 0.

    Returns:
        The aim; ``reachable`` False (and the beam normal to the line) when ``|h| > L``.

    Raises:
        TangError: a non-finite argument, L <= 0, |alpha| > pi/2.

    References: report ch. 7 (MATH, Fig. 7.6).
    """
    for name, v in (("slope", slope), ("normal_offset", normal_offset), ("range", wanted_range)):
        if not math.isfinite(v):
            raise TangError(f"{name} must be finite, got {v!r}")
    if wanted_range <= 0.0:
        raise TangError(f"wanted range must be > 0 m, got {wanted_range!r}")
    if abs(slope) > math.pi / 2.0 + 1e-12:
        raise TangError(f"slope must be in [-pi/2, pi/2] rad, got {slope!r}")
    ratio = normal_offset / wanted_range
    if abs(ratio) > 1.0:
        return TrackAim(slope + math.copysign(math.pi / 2.0, ratio), False)
    return TrackAim(slope + math.asin(ratio), True)


def report_track_angle(a: float, b: float) -> float | None:
    """The report's closed form of Fig. 7.6: ``atan((B + A sqrt(1 + B^2 - A^2)) / (1 - A^2))``.

    Args:
        a: A = C / L.
        b: B = tan(alpha).

    Returns:
        rad, in (-pi/2, pi/2); None when ``1 + B^2 - A^2 < 0`` (no solution: the line is
        farther than L) or ``1 - A^2 == 0`` (theta = -+90 deg, tan infinite).

    References: report ch. 7, Fig. 7.6 ("SOLUTION FOR theta").
    """
    disc = 1.0 + b * b - a * a
    den = 1.0 - a * a
    if disc < 0.0 or den == 0.0 or not (math.isfinite(a) and math.isfinite(b)):
        return None
    return math.atan((b + a * math.sqrt(disc)) / den)


def clearance_normal_offset(clearance: float) -> float:
    """h of a bottom line ``clearance`` m below the sonar (perpendicular): ``-clearance``.

    With the fitted slope alpha, the report's offset of that line is ``C = h / cos(alpha)``.
    """
    return -clearance


@dataclass(frozen=True)
class BandSettings:
    """How TANG picks the servo's dead zone and hysteresis (ranges along the track beam).

    Args:
        min_dead_zone: m, the dead zone on a smooth bottom.
        min_hysteresis: m, the hysteresis on a smooth bottom (>= 2 sonar resolution steps).
        dead_zone_per_noise: dead zone added per m of range noise (standard deviation).
        hysteresis_per_noise: hysteresis added per m of range noise.
        max_dead_zone: m, the cap (the band must stay inside the clearance margin).
    """

    min_dead_zone: float = 0.4
    min_hysteresis: float = 0.25
    dead_zone_per_noise: float = 3.0
    hysteresis_per_noise: float = 3.0
    max_dead_zone: float = 1.5


def range_noise(residual: float, resolution: float, grazing: float) -> float:
    """m, the range noise the track beam sees from the bottom's roughness and quantisation.

    The fit's perpendicular residual ``r`` is the roughness the beam meets; a beam at grazing
    angle ``g`` to the line turns a perpendicular displacement ``dn`` into ``dn / sin(g)`` of
    range; quantisation to ``q`` adds ``q / sqrt(12)`` (uniform).

    Args:
        residual: m, >= 0, the fit's RMS perpendicular residual.
        resolution: m, >= 0, the sonar's range quantum.
        grazing: rad, in (0, pi/2], the track beam's angle to the fitted line.
    """
    s = max(math.sin(grazing), 1e-3)
    return math.hypot(residual / s, resolution / math.sqrt(12.0))


def choose_band(
    fit: LineFit | None,
    grazing: float,
    resolution: float,
    settings: BandSettings = BandSettings(),
) -> tuple[float, float]:
    """The servo's dead zone and hysteresis from the reconstructed terrain.

    A relay with hysteresis ``H`` does not toggle on input noise whose peak-to-peak stays
    below ``H``: with the range noise ``sigma`` (:func:`range_noise`: the fitted bottom's
    roughness seen along the track beam, plus quantisation) about 3 sigma of peak-to-peak
    covers 99 % of pings, so ``H = min_hysteresis + hysteresis_per_noise * sigma``. The dead
    zone is what the vehicle may drift, motors off, before the servo acts: wider on a rough
    bottom (so the servo reacts to the bottom's trend, not to each bump), narrow on a smooth
    one (so it holds the range tightly), ``D = min_dead_zone + dead_zone_per_noise * sigma``,
    capped at ``max_dead_zone`` (the band must stay within the clearance margin) and never
    less than ``H`` (the relay's off threshold ``D - H`` must be >= 0). Without a fit (too few
    trusted echoes) the smooth-bottom values are kept.

    Args:
        fit: the last sweep's fit, or None.
        grazing: rad, the track beam's angle to the fitted line.
        resolution: m, the sonar's range quantum (ALVIN: 0.1 m).
        settings: the constants.

    Returns:
        (dead_zone, hysteresis), m of range along the track beam.

    References: report ch. 7 (ALVIN: "the value of the dead zone and hysteresis are assigned
    from TANG ... based on the reconstruction of the environment"); Gelb and Vander Velde,
    Multiple-Input Describing Functions and Nonlinear System Design (1968), ch. 2 (the relay
    with dead zone and hysteresis).
    """
    sigma = range_noise(0.0 if fit is None else fit.residual, resolution, grazing)
    hysteresis = settings.min_hysteresis + settings.hysteresis_per_noise * sigma
    dead = settings.min_dead_zone + settings.dead_zone_per_noise * sigma
    dead = min(max(dead, hysteresis), settings.max_dead_zone)
    hysteresis = min(hysteresis, dead)
    return dead, hysteresis
