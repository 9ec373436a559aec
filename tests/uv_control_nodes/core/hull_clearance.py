"""The RCV-150 hull's clearance to the terrain from the TRUE state, independent of the
controller: the shortest x-z distance from the hull rectangle (the report's 58.5 x 44.5 in:
1.486 x 1.130 m, pitched with the vehicle) to the terrain polyline, negative when they overlap.

For a convex rectangle and a polyline the shortest distance is attained at a corner of one of
them; a terrain segment crossing the rectangle leaves a corner in the ground or a vertex inside,
so the corners' signed clearances and the vertices' distances to the rectangle cover contact.
"""

from __future__ import annotations

import math

import numpy as np

from uv_sim_node.core.terrain import ProfileTerrain
from uv_sim_node.core.types import FloatArray

HALF_LENGTH = 0.743  # m, half of 58.5 in
HALF_HEIGHT = 0.565  # m, half of 44.5 in


def hull_clearance(
    terrain: ProfileTerrain,
    x: float,
    z: float,
    theta: float,
    half_length: float = HALF_LENGTH,
    half_height: float = HALF_HEIGHT,
) -> float:
    """m, the hull rectangle's signed clearance at NED (x, z) pitched by theta (rad)."""
    c, s = math.cos(theta), math.sin(theta)
    best = math.inf
    for bx, bz in ((-half_length, -half_height), (half_length, -half_height),
                   (half_length, half_height), (-half_length, half_height)):  # fmt: skip
        # Body x-z to NED with R_y(theta): x = c bx + s bz, z = -s bx + c bz.
        best = min(best, terrain.clearance((x + c * bx + s * bz, 0.0, z - s * bx + c * bz)))
    pts = terrain.points
    near = np.abs(pts[:, 0] - x) <= half_length + half_height + abs(best) + 1.0
    for px, pz in pts[near].tolist():
        dx, dz = px - x, pz - z
        lx, lz = c * dx - s * dz, s * dx + c * dz  # the vertex in body axes
        qx, qz = abs(lx) - half_length, abs(lz) - half_height
        if qx < 0.0 and qz < 0.0:
            best = min(best, max(qx, qz))  # inside the hull: negative
        else:
            best = min(best, math.hypot(max(qx, 0.0), max(qz, 0.0)))
    return best


def clearance_series(terrain: ProfileTerrain, states: FloatArray, every: int = 10) -> FloatArray:
    """The hull clearance (m) at every ``every``-th row of (n, 12) states."""
    rows = states[::every]
    return np.array([hull_clearance(terrain, r[0], r[2], r[4]) for r in rows.tolist()])


def longest_stall(t: FloatArray, xz: FloatArray, min_move: float) -> float:
    """s, the longest time the vehicle took to get ``min_move`` m (x-z) from any point of its
    track (to the end of the run if it never did): its longest stall."""
    longest = 0.0
    for i in range(len(t)):
        d = np.hypot(xz[i:, 0] - xz[i, 0], xz[i:, 1] - xz[i, 1])
        away = np.flatnonzero(d >= min_move)
        end = t[i + away[0]] if away.size else t[-1]
        longest = max(longest, float(end - t[i]))
    return longest
