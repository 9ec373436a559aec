"""The bottom as seen by sonars A-D, and the hull's clearance to it: the bottom follower's map.

Every valid echo of the bottom-following sonars becomes a bottom point in the vertical plane of
the heading, in the follower's along-track odometry frame (``s``: the integral of the estimated
speed, m; ``z``: depth, m, NED, positive down). Each beam's points, joined in the order they were
seen and broken where the beam jumped, outline the bottom (:class:`BottomMap`); the newest end
of a beam's outline is extended where the bottom surely goes on. :meth:`BottomMap.clearance` is
the shortest distance from the level hull rectangle to that outline and the unit normal from
the bottom to the hull: what the bottom follower (:mod:`~uv_control_nodes.core.bottom_follow`)
holds at the set distance.

No rclpy: Python, and a numba walk over the points for :meth:`BottomMap.clearance`.

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 6 (Fig. 6.1: the sonars A-D; the report
    servos on their raw ranges, the outline is this project's: why, in the module docstring of
    :mod:`~uv_control_nodes.core.bottom_follow`); docs/bottom_follow.md.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numba import njit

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
        # The points as clearance's kernels take them, made by prune and kept until the next
        # change: (names of the non-empty tracks, their counts, the (n, 3) [s, z, t] rows).
        self._packed: tuple[list[str], np.ndarray, FloatArray] | None = None
        warm_up()  # at construction (a node's start), not in its first sample

    def __len__(self) -> int:
        return sum(len(v) for v in self._tracks.values())

    def clear(self) -> None:
        """Forget every point."""
        self._tracks.clear()
        self._packed = None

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
        self._packed = None

    def prune(self, t: float, s_now: float) -> None:
        """Drop points older than ``memory`` or farther than ``window`` from ``s_now``."""
        names, lengths, points = self._pack()
        # The same comparisons as on each tuple, on the packed rows at once; the lists are
        # rebuilt only when a point goes (most samples drop none).
        keep = (t - points[:, 2] <= self.memory) & (np.abs(points[:, 0] - s_now) <= self.window)
        if keep.all():
            return
        at = 0
        packed: list[str] = []
        counts: list[int] = []
        for name, n in zip(names, lengths.tolist(), strict=True):
            kept = keep[at : at + n].tolist()
            track = [p for p, k in zip(self._tracks[name], kept, strict=True) if k]
            self._tracks[name] = track
            if track:
                packed.append(name)
                counts.append(len(track))
            at += n
        self._packed = (packed, np.array(counts, dtype=np.int64), points[keep])

    def _pack(self) -> tuple[list[str], np.ndarray, FloatArray]:
        """The non-empty tracks' names, counts and [s, z, t] rows, in the tracks' order."""
        if self._packed is None:
            names = [name for name, track in self._tracks.items() if track]
            lengths = np.array([len(self._tracks[name]) for name in names], dtype=np.int64)
            # fromiter over the flat numbers: ~2x cheaper than np.array of the tuples.
            flat = itertools.chain.from_iterable(
                itertools.chain.from_iterable(self._tracks[name] for name in names)
            )
            rows = np.fromiter(flat, np.float64, count=3 * int(lengths.sum())).reshape(-1, 3)
            self._packed = (names, lengths, rows)
        return self._packed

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

        The distance to every vertex and every segment of :meth:`polylines` (each piece's
        vertices, then its segments, in that order: the first nearest wins), walked by the
        compiled :func:`_pieces` and :func:`_nearest` instead of numpy's small arrays (~0.4 ms
        a sample, most of the bottom follower's update). The same operations on the same
        numbers as :meth:`clearance_reference`, so the same bits (tested); the extension's
        length is taken by Python's ``math.hypot`` here, as ``_extended`` does (numba's and
        numpy's hypot round differently from it in ~0.2 % of cases).
        """
        names, lengths, points = self._pack()
        if not names:
            return math.nan, 0.0, 0.0
        new_piece = np.empty(len(points), dtype=np.bool_)
        ends = np.empty((len(names), 5))
        _pieces(points, lengths, self.gap, _EXTEND_BASE, new_piece, ends)
        extension = np.zeros((len(names), 2))
        extended = np.zeros(len(names), dtype=np.bool_)
        if self.extend > 0.0:
            for k, name in enumerate(names):
                has_two, end_s, end_z, ds, dz = ends[k].tolist()
                if not has_two:
                    continue
                norm = math.hypot(ds, dz)  # as _extended (CPython's hypot)
                if norm < 1e-6:
                    continue
                ok = ds > 0.0 and -dz > _RISE * ds if self._down[name] else dz > 0.0
                if ok:  # end + d / norm * extend, element by element
                    extension[k] = (end_s + ds / norm * self.extend,
                                    end_z + dz / norm * self.extend)  # fmt: skip
                    extended[k] = True
        out = np.empty(6)
        lo_s, hi_s = s - half_length, s + half_length
        lo_z, hi_z = z - half_height, z + half_height
        _nearest(points, lengths, new_piece, extension, extended, lo_s, hi_s, lo_z, hi_z, out)
        dist0, ds, dz, found, es, ez = out.tolist()
        if dist0 > 1e-9:
            return dist0, ds / dist0, dz / dist0
        if found:
            return (0.0, *_segment_normal(np.array([es, ez])))
        return 0.0, 0.0, -1.0

    def clearance_reference(
        self, s: float, z: float, half_length: float, half_height: float
    ) -> tuple[float, float, float]:
        """:meth:`clearance` by numpy over :meth:`polylines` (the reference it is tested against).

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


@njit(cache=True)
def _pieces(
    points: FloatArray,
    lengths: np.ndarray,
    gap: float,
    base: float,
    new_piece: np.ndarray,
    ends: FloatArray,
) -> None:
    """Where the tracks break into pieces, and how each track's newest piece ends.

    ``points`` (n, 3) are the tracks' [s, z, t] one after the other, ``lengths`` their counts.
    Sets ``new_piece[i]`` where point i starts a piece (a track's first point, or a step
    longer than ``gap`` from the one before: ``polylines``), and per track ``ends[k]`` =
    [newest piece has >= 2 points, its end s, end z, d_s, d_z] with ``d`` from the last point
    at least ``base`` back from the end (else the piece's first) to the end: ``_extended``'s.
    """
    at = 0
    for k in range(lengths.shape[0]):
        stop = at + lengths[k]
        last = at
        new_piece[at] = True
        for i in range(at + 1, stop):
            step = np.hypot(points[i, 0] - points[i - 1, 0], points[i, 1] - points[i - 1, 1])
            new_piece[i] = step > gap
            if step > gap:
                last = i
        end = stop - 1
        ends[k, 0] = 1.0 if stop - last >= 2 else 0.0
        ends[k, 1] = points[end, 0]
        ends[k, 2] = points[end, 1]
        ref = last
        for i in range(last, stop):
            if np.hypot(points[i, 0] - points[end, 0], points[i, 1] - points[end, 1]) >= base:
                ref = i
        ends[k, 3] = points[end, 0] - points[ref, 0]
        ends[k, 4] = points[end, 1] - points[ref, 1]
        at = stop


@njit(cache=True)
def _clip(value: float, low: float, high: float) -> float:
    """np.clip of one float as numpy gives it.

    The value itself unless beyond a bound (an equal one is kept: signed zeros as numpy's),
    a NaN kept.
    """
    if np.isnan(value):
        return value
    v = value if value >= low else low
    return v if v <= high else high


@njit(cache=True)
def _nearest(
    points: FloatArray,
    lengths: np.ndarray,
    new_piece: np.ndarray,
    extension: FloatArray,
    extended: np.ndarray,
    lo_s: float,
    hi_s: float,
    lo_z: float,
    hi_z: float,
    out: FloatArray,
) -> None:
    """The rectangle's nearest vertex, then its nearest segment if nearer.

    ``out`` = [distance, d_s, d_z, 1.0 if a segment was nearest else 0.0, its e_s, e_z].

    The vertices are the tracks' points, each track followed by its extension point when
    ``extended[k]``; a segment joins two consecutive vertices of one piece (the extension
    belongs to the track's newest piece). The order and the operations are
    :meth:`BottomMap.clearance_reference`'s: the vertices first (the first nearest), then the
    segments corner by corner (the first nearest, if strictly nearer than the vertex).
    """
    best = np.inf
    best_s = 0.0
    best_z = 0.0
    at = 0
    for k in range(lengths.shape[0]):
        stop = at + lengths[k] + (1 if extended[k] else 0)
        for i in range(at, stop):
            vs, vz = _vertex(points, extension, k, at, lengths[k], i)
            cs = _clip(vs, lo_s, hi_s)
            cz = _clip(vz, lo_z, hi_z)
            dv = np.hypot(cs - vs, cz - vz)
            if dv < best:
                best, best_s, best_z = dv, cs - vs, cz - vz
        at += lengths[k]
    # The segments once (start a, edge e, |e|^2 floored as np.maximum does), then corner by
    # corner over them: the reference's (4, segments) order.
    size = points.shape[0] + lengths.shape[0]
    seg = np.empty((size, 5))
    count = 0
    at = 0
    for k in range(lengths.shape[0]):
        n = lengths[k]
        stop = at + n + (1 if extended[k] else 0)
        for i in range(at + 1, stop):
            if i < at + n and new_piece[i]:
                continue  # i starts a piece: no segment from the point before
            a_s, a_z = _vertex(points, extension, k, at, n, i - 1)
            b_s, b_z = _vertex(points, extension, k, at, n, i)
            e_s = b_s - a_s
            e_z = b_z - a_z
            ee = e_s * e_s + e_z * e_z
            if ee < 1e-18:  # noqa: PLR1730  # np.maximum's rule: a NaN stays
                ee = 1e-18
            seg[count, 0] = a_s
            seg[count, 1] = a_z
            seg[count, 2] = e_s
            seg[count, 3] = e_z
            seg[count, 4] = ee
            count += 1
        at += n
    found = 0.0
    seg_s = 0.0
    seg_z = 0.0
    best_out = best
    best_seg = np.inf
    for corner in range(4):
        c_s = lo_s if corner in (0, 3) else hi_s
        c_z = lo_z if corner <= 1 else hi_z
        for j in range(count):
            e_s = seg[j, 2]
            e_z = seg[j, 3]
            w_s = c_s - seg[j, 0]
            w_z = c_z - seg[j, 1]
            u = _clip((w_s * e_s + w_z * e_z) / seg[j, 4], 0.0, 1.0)
            d_s = w_s - e_s * u
            d_z = w_z - e_z * u
            dist = np.hypot(d_s, d_z)
            if dist < best_seg:
                best_seg = dist
                if dist < best:
                    found, seg_s, seg_z = 1.0, e_s, e_z
                    best_s, best_z = d_s, d_z
                    best_out = dist
    out[0] = best
    if found:
        out[0] = best_out
    out[1] = best_s
    out[2] = best_z
    out[3] = found
    out[4] = seg_s
    out[5] = seg_z


@njit(cache=True)
def _vertex(
    points: FloatArray, extension: FloatArray, k: int, at: int, n: int, i: int
) -> tuple[float, float]:
    """Vertex i of track k (its points from ``at``, then its extension point)."""
    if i < at + n:
        return points[i, 0], points[i, 1]
    return extension[k, 0], extension[k, 1]


def warm_up() -> None:
    """Load (or, the first time on a machine, compile: ~3 s) the map's kernels.

    ``uv_sim_node.core.simulation.warm_up`` (setup.sh) calls it to fill numba's cache.
    """
    if _LOADED:
        return
    points = np.array([[0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
    lengths = np.array([2], dtype=np.int64)
    new_piece = np.empty(2, dtype=np.bool_)
    ends = np.empty((1, 5))
    _pieces(points, lengths, 1.0, _EXTEND_BASE, new_piece, ends)
    _nearest(points, lengths, new_piece, np.zeros((1, 2)), np.zeros(1, dtype=np.bool_),
             0.0, 0.5, 0.0, 0.5, np.empty(6))  # fmt: skip
    _LOADED.append(True)


_LOADED: list[bool] = []
