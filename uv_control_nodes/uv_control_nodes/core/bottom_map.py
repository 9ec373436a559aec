"""The bottom as seen by sonars A-D, and the hull's clearance to it: the bottom follower's map.

Every valid echo of the bottom-following sonars becomes a bottom point in the vertical plane of
the heading, in the follower's along-track odometry frame (``s``: the integral of the estimated
speed, m; ``z``: depth, m, NED, positive down). Each beam's points, joined in the order they were
seen and broken where the beam jumped, outline the bottom (:class:`BottomMap`); the newest end
of a beam's outline is extended where the bottom surely goes on. :meth:`BottomMap.clearance` is
the shortest distance from the level hull rectangle to that outline and the unit normal from
the bottom to the hull: what the bottom follower (:mod:`~uv_control_nodes.core.bottom_follow`)
holds at the set distance.

No rclpy: pure Python.

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 6 (Fig. 6.1: the sonars A-D; the report
    servos on their raw ranges, the outline is this project's: why, in the module docstring of
    :mod:`~uv_control_nodes.core.bottom_follow`); docs/bottom_follow.md.
"""

from __future__ import annotations

import math

import numpy as np

from uv_sim_node.core.types import FloatArray

__all__ = ["BottomMap"]

_RISE = math.tan(math.radians(5.0))  # a down sonars' front rising more than this is extended
_EXTEND_BASE = 0.5  # m: a track's direction at its newest end is taken over this length


class BottomMap:
    """Bottom points from the echoes, in the along-track odometry frame (s, z), m.

    The map also gives the hull's clearance to the bottom they outline (:meth:`clearance`).

    Each sonar's points are kept in the order they were seen: consecutive echoes of one beam
    lie next to each other on the bottom while the vehicle moves (a track), so joining them in
    time order outlines the bottom without mixing two beams whose points the odometry's drift
    has shifted against each other (sorting every point by ``s`` zigzags on a steep slope seen
    from above: 0.1 m of drift is 0.27 m of depth on a 70 deg face). A track is broken where
    two consecutive points are more than ``gap`` apart (the beam jumped: an edge, a drop).

    Args:
        memory: s, points older than this are dropped.
        window: m, points farther than this (in s) from the vehicle are dropped.
        gap: m, consecutive points of a track farther apart than this are not joined.
        extend: m, the newest end of a track is extended this far where the bottom surely
            goes on (:meth:`_extended`).
        spacing: m, a point closer than this to its sonar's previous one is not stored.
    """

    def __init__(
        self, memory: float, window: float, gap: float, extend: float, spacing: float = 0.1
    ) -> None:
        self.memory = memory
        self.window = window
        self.gap = gap
        self.extend = extend
        self.spacing = spacing
        self._tracks: dict[str, list[tuple[float, float, float]]] = {}  # sonar -> [(s, z, t)]
        self._down: dict[str, bool] = {}

    def __len__(self) -> int:
        return sum(len(v) for v in self._tracks.values())

    def clear(self) -> None:
        """Forget every point."""
        self._tracks.clear()

    def add(self, sonar: str, s: float, z: float, t: float, down: bool) -> None:
        """Add a bottom point seen by ``sonar`` at sim time ``t`` (s).

        ``s``, ``z``: m, the point's along-track distance and depth; ``down``: the sonar looks down
        (C, D), else it looks level (A, B).
        """
        track = self._tracks.setdefault(sonar, [])
        self._down[sonar] = down
        if track and math.hypot(s - track[-1][0], z - track[-1][1]) < self.spacing:
            return
        track.append((s, z, t))

    def prune(self, t: float, s_now: float) -> None:
        """Drop points older than ``memory`` or farther than ``window`` from ``s_now``."""
        for name, track in self._tracks.items():
            self._tracks[name] = [
                p for p in track if t - p[2] <= self.memory and abs(p[0] - s_now) <= self.window
            ]

    def polylines(self) -> list[FloatArray]:
        """The pieces of the bottom as seen: (k, 2) arrays of [s, z] in time order."""
        pieces: list[FloatArray] = []
        for name, track in self._tracks.items():
            if not track:
                continue
            arr = np.array([(p[0], p[1]) for p in track])
            steps = np.hypot(np.diff(arr[:, 0]), np.diff(arr[:, 1]))
            cuts = np.flatnonzero(steps > self.gap) + 1
            split = np.split(arr, cuts)
            if self.extend > 0.0:
                split[-1] = self._extended(split[-1], self._down[name])
            pieces.extend(split)
        return pieces

    def _extended(self, xy: FloatArray, down: bool) -> FloatArray:
        """The newest piece of a track, extended where the bottom surely goes on.

        The extension continues the track's direction over its last ~0.5 m.

        * A down sonar (C, D) moving forward over a bottom that rises ahead: the slope just
          ahead of the beam is not yet sampled, and on an up-slope it is what is nearest; a
          level or falling bottom is not extended (past a drop's edge the bottom is not
          where it was).
        * A level sonar (A, B) whose track goes down a wall: the face below the beam's height
          is not sampled, and going down a drop it is what is nearest to the hull's lower
          corner; a track going up is not extended (past a crest there is no wall above).
        """
        if len(xy) < 2:
            return xy
        end = xy[-1]
        back = np.hypot(xy[:, 0] - end[0], xy[:, 1] - end[1])
        far = np.flatnonzero(back >= _EXTEND_BASE)
        ref = xy[far[-1]] if far.size else xy[0]
        d = end - ref
        norm = math.hypot(float(d[0]), float(d[1]))
        if norm < 1e-6:
            return xy
        ds, dz = float(d[0]), float(d[1])
        ok = ds > 0.0 and -dz > _RISE * ds if down else dz > 0.0
        if not ok:
            return xy
        return np.vstack([xy, end + d / norm * self.extend])

    def clearance(
        self, s: float, z: float, half_length: float, half_height: float
    ) -> tuple[float, float, float]:
        """The level hull rectangle's shortest distance to the bottom as seen.

        Args:
            s: m, the hull centre's along-track (odometry) distance.
            z: m, the hull centre's depth (NED z).
            half_length: m, half the rectangle's length (along s).
            half_height: m, half the rectangle's height (along z).

        Returns:
            ``(clearance m, n_s, n_z)``: ``n`` the unit vector from the bottom's nearest point
            to the hull's (NED: ``n_z < 0`` when the bottom is below); clearance 0 when the
            bottom as seen touches or enters the hull; NaN and zeros with no points.
        """
        pieces = self.polylines()
        if not pieces:
            return math.nan, 0.0, 0.0
        # Every vertex and every segment at once (vectorised over the pieces).
        verts = np.concatenate(pieces)
        segs = [p for p in pieces if len(p) >= 2]
        lo_s, hi_s = s - half_length, s + half_length
        lo_z, hi_z = z - half_height, z + half_height
        cs = np.clip(verts[:, 0], lo_s, hi_s)
        cz = np.clip(verts[:, 1], lo_z, hi_z)
        dv = np.hypot(cs - verts[:, 0], cz - verts[:, 1])
        i = int(np.argmin(dv))
        best = (float(dv[i]), float(cs[i] - verts[i, 0]), float(cz[i] - verts[i, 1]))
        seg_e: FloatArray | None = None
        j_best = -1
        if segs:
            a = np.concatenate([p[:-1] for p in segs])
            seg_e = np.concatenate([np.diff(p, axis=0) for p in segs])
            ee = np.maximum(np.einsum("ij,ij->i", seg_e, seg_e), 1e-18)
            corners = np.array([[lo_s, lo_z], [hi_s, lo_z], [hi_s, hi_z], [lo_s, hi_z]])
            w = corners[:, None, :] - a[None, :, :]  # (4, n, 2)
            u = np.clip(np.einsum("cij,ij->ci", w, seg_e) / ee, 0.0, 1.0)
            diff = w - seg_e[None, :, :] * u[:, :, None]
            dist = np.hypot(diff[..., 0], diff[..., 1])
            k = int(np.argmin(dist))
            ci, j = divmod(k, dist.shape[1])
            if dist[ci, j] < best[0]:
                best = (float(dist[ci, j]), float(diff[ci, j, 0]), float(diff[ci, j, 1]))
                j_best = j
        dist0, ds, dz = best
        if dist0 > 1e-9:
            return dist0, ds / dist0, dz / dist0
        if seg_e is not None and j_best >= 0:
            return (0.0, *_segment_normal(seg_e[j_best]))
        return 0.0, 0.0, -1.0


def _segment_normal(e: FloatArray) -> tuple[float, float]:
    """The unit normal of a bottom segment pointing into the water (up for a level one)."""
    es, ez = float(e[0]), float(e[1])
    n = math.hypot(es, ez)
    if n < 1e-12:
        return 0.0, -1.0
    # Rotate the direction (es, ez) by -90 deg in (s, z-down): (ez, -es) points up for es > 0.
    return ez / n, -es / n
