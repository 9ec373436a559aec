"""Independent measures of an ALVIN autopilot run: from the true state and the terrain only.

Nothing here uses the autopilot's own estimates except to compare them with the truth (the
slope estimate) or to read what the relay did (the vertical command, the switchings).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from uv_control_nodes.core.closed_loop import ClosedLoopResult
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.core.terrain import ProfileTerrain, load_terrain
from uv_sim_node.core.vehicle import load_vehicle

# ALVIN's hull as a box around its 23 ft x 8.5 ft body of revolution (alvin.yaml: length
# 7.0104 m, beam 2.5908 m), centred on the CB (the body origin): a conservative outline, the
# real hull is rounder (its keel and skids sit within the box's lower face).
HALF_LENGTH = 7.0104 / 2.0
HALF_HEIGHT = 2.5908 / 2.0
BEAM_REACH = 16.0  # m ahead of the body origin that the track and sweep beams see (3.2 + ~12)
# m, "away from every corner": no vertex within BEAM_REACH + CORNER_MARGIN of the middle of the
# beams' reach, a 2 (BEAM_REACH + CORNER_MARGIN) = 48 m stretch of one segment.
CORNER_MARGIN = 8.0


def hull_outline() -> np.ndarray:
    """(k, 2) body points [x forward, z down] of the box's lower face, bow and stern, ~0.5 m
    apart (the bottom is below: the upper face cannot touch first)."""
    xs = np.linspace(-HALF_LENGTH, HALF_LENGTH, 15)
    zs = np.linspace(-HALF_HEIGHT, HALF_HEIGHT, 6)
    pts = [(x, HALF_HEIGHT) for x in xs]
    pts += [(HALF_LENGTH, z) for z in zs] + [(-HALF_LENGTH, z) for z in zs]
    return np.array(pts)


def hull_clearance(states: np.ndarray, terrain: ProfileTerrain, every: int = 50) -> np.ndarray:
    """m, the least distance from the hull box to the bottom at every ``every``-th state.

    The box is pitched with the true attitude (zyx, roll ignored: ALVIN's roll is ~0 and the
    terrain is extruded along y). Negative: a corner is inside the ground (contact). Between
    two checked states (0.5 s at dt = 0.01) ALVIN moves at most ~0.4 m (0.54 m/s forward,
    0.55 m/s down), less than the criteria's 0.5 m margin.
    """
    pts = hull_outline()
    out = []
    for x, z, theta in states[::every][:, [0, 2, 4]]:
        c, s = math.cos(theta), math.sin(theta)
        # body (bx, bz) -> NED: x = x0 + c bx + s bz, z = z0 - s bx + c bz (pitch about y)
        out.append(
            min(
                terrain.clearance((x + c * bx + s * bz, 0.0, z - s * bx + c * bz)) for bx, bz in pts
            )
        )
    return np.array(out)


@dataclass(frozen=True)
class AlvinMetrics:
    """What the batch criteria look at (SI; slopes in degrees)."""

    min_hull_clearance: float
    band_all: tuple[float, float]  # track range - wanted, trusted echoes, whole run
    band_straight: tuple[float, float]  # the same, away from the terrain's corners
    slope_errors: np.ndarray  # deg, fits whose echoes all lie on one straight segment
    switchings_per_minute: float
    max_dead_zone: float
    trouble: bool
    realtime_factor: float
    end_x: float


def _single_segment(terrain: ProfileTerrain, x0: float, x1: float) -> float | None:
    """deg, the slope when [x0, x1] lies on one segment of the profile, else None."""
    xv = terrain.points[:, 0]
    if np.any((xv > x0) & (xv < x1)):
        return None
    s = terrain.slope_at(0.5 * (x0 + x1))
    return None if s is None else float(s)


def measure_run(scenario: Scenario, result: ClosedLoopResult) -> AlvinMetrics:
    """The run's metrics, from the true state against the terrain (module docstring)."""
    terrain = load_terrain(scenario.terrain)
    vehicle = load_vehicle(scenario.vehicle)
    sweep = next(s for s in vehicle.sonars if s.name == "sweep")
    log = result.log
    every = round(result.sample_t[1] / scenario.dt) if len(result.sample_t) > 1 else 1
    x = result.states[::every][: len(result.sample_t), 0]
    err = log["track_range"] - log["wanted_range"]
    trusted = log["track_trusted"] > 0.5
    xv = terrain.points[:, 0]
    reach = BEAM_REACH + CORNER_MARGIN
    near = np.array([np.any(np.abs(xv - xi - 0.5 * BEAM_REACH) < reach) for xi in x])
    straight = trusted & ~near
    period = float(scenario.control.get("sweep", {}).get("period", 6.0))
    fit_k = np.nonzero(np.diff(log["fits"]) > 0)[0] + 1
    errors = []
    for k in fit_k:
        i = k * every
        back = max(0, i - round((period + 1.0) / scenario.dt))
        x0 = (
            result.states[back, 0] + sweep.position[0] - 1.0
        )  # the period's first echo, under the bow
        x1 = result.states[i, 0] + sweep.position[0] + 13.0  # 12.2 m at -20 deg, plus a margin
        true = _single_segment(terrain, x0, x1)
        if true is not None:
            errors.append(math.degrees(log["slope"][k]) - true)
    minutes = float(result.t[-1]) / 60.0
    return AlvinMetrics(
        min_hull_clearance=float(hull_clearance(result.states, terrain).min()),
        band_all=(float(err[trusted].min()), float(err[trusted].max())),
        band_straight=(float(err[straight].min()), float(err[straight].max()))
        if straight.any()
        else (math.nan, math.nan),
        slope_errors=np.array(errors),
        switchings_per_minute=float(log["switchings"][-1]) / minutes,
        max_dead_zone=float(np.max(log["dead_zone"])),
        trouble=bool(log["trouble"][-1] > 0.5),
        realtime_factor=result.realtime_factor,
        end_x=float(result.states[-1, 0]),
    )


@dataclass(frozen=True)
class LevelStretch:
    """Samples over one level segment once the servo has had ``settle`` sweep periods to settle.

    Args:
        x0, x1: m, the segment.
        t0, t1: s, from when the sonars have seen nothing but this segment for ``settle`` sweep
            periods (the fits look one period back, ``period * u`` behind the bow, and the
            sweep up to its trusted 12.2 m ahead, at -20 deg) to when a beam first reaches
            past its end.
        samples: indices into the run's samples.
    """

    x0: float
    x1: float
    t0: float
    t1: float
    samples: np.ndarray


def level_stretches(
    scenario: Scenario, result: ClosedLoopResult, settle: float = 4.0
) -> list[LevelStretch]:
    """Every level segment of the run's terrain long enough to judge rest on (issue 12).

    Args:
        settle: sweep periods from when the sonars see only the segment to the judging.
    """
    terrain = load_terrain(scenario.terrain)
    vehicle = load_vehicle(scenario.vehicle)
    bow = next(s for s in vehicle.sonars if s.name == "sweep").position[0]
    period = float(scenario.control.get("sweep", {}).get("period", 6.0))
    every = round(result.sample_t[1] / scenario.dt) if len(result.sample_t) > 1 else 1
    t = result.sample_t
    x = result.states[::every][: len(t), 0]
    u = float(np.median(result.states[:, 3]))
    pts = terrain.points
    out = []
    for (xa, za), (xb, zb) in itertools.pairwise(pts):
        if za != zb:
            continue
        seen = (x + bow - (period + 1.0) * u - 1.0 >= xa) & (x + bow + 13.0 <= xb)
        idx = np.nonzero(seen)[0]
        if idx.size == 0:
            continue
        t0, t1 = float(t[idx[0]]) + settle * period, float(t[idx[-1]])
        if t1 - t0 < 20.0:
            continue
        k = idx[(t[idx] >= t0) & (t[idx] <= t1)]
        out.append(LevelStretch(float(xa), float(xb), t0, t1, k))
    return out
