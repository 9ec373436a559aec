"""The hull's clearance to the bottom, from the true state and the terrain alone.

The hull is the vehicle file's ``dimensions`` box (length x height in the x-z plane, pitched
with the vehicle; roll ignored: the terrain is extruded along y), or the body origin when the
file gives none. The clearance is the shortest x-z distance from the box to the terrain's
polyline, negative when they overlap. For a convex box and a polyline the shortest distance is
attained at a corner of one of them, and a terrain segment crossing the box leaves a corner in
the ground or a vertex inside it, so the corners' signed clearances and the vertices' distances
to the box cover contact.

Nothing here reads a controller's estimate: an ensemble's "least clearance" and "contact" are
measured, not reported by what is measured.
"""

from __future__ import annotations

import math

import numpy as np

from uv_sim_node.core.terrain import ProfileTerrain
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import VehicleParams

__all__ = ["box_clearance", "hull_clearances"]


def box_clearance(
    terrain: ProfileTerrain, x: float, z: float, theta: float, half_length: float,
    half_height: float,
) -> float:  # fmt: skip
    """m, the signed clearance of a box centred at NED (x, z), pitched by ``theta`` (rad).

    Args:
        terrain: the bottom.
        x: m, NED north of the body origin.
        z: m, NED depth of the body origin.
        theta: rad, pitch.
        half_length: m, half the box's length (0 with ``half_height`` 0: a point).
        half_height: m, half its height.
    """
    c, s = math.cos(theta), math.sin(theta)
    best = math.inf
    for bx, bz in ((-half_length, -half_height), (half_length, -half_height),
                   (half_length, half_height), (-half_length, half_height)):  # fmt: skip
        # Body x-z to NED with R_y(theta): x = c bx + s bz, z = -s bx + c bz.
        best = min(best, terrain.clearance((x + c * bx + s * bz, 0.0, z - s * bx + c * bz)))
    if half_length <= 0.0 or half_height <= 0.0:
        return best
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


def hull_clearances(
    terrain: ProfileTerrain, vehicle: VehicleParams, states: FloatArray, every: int
) -> FloatArray:
    """m, the hull's clearance at every ``every``-th row of (n, 12) true states.

    Rows outside the terrain's x range have no bottom and give +inf.
    """
    half_l, half_h = (0.0, 0.0)
    if vehicle.dimensions is not None:
        half_l, half_h = 0.5 * vehicle.dimensions[0], 0.5 * vehicle.dimensions[2]
    rows = states[:: max(1, every)][:, [0, 2, 4]].tolist()
    out: FloatArray = np.array(
        [box_clearance(terrain, x, z, th, half_l, half_h) for x, z, th in rows]
    )
    return out
