"""The sea bottom as a polyline profile in the vertical x-z plane of NED, extruded along y.

A profile is a list of vertices ``[x, z]`` (m; x north, z down = depth, positive) with x never
decreasing, as the report's PATH.DAT / POINT.DAT (subroutine SONH7). Consecutive vertices with
the same x make a vertical wall (type 1 terrain at 90 deg, or a sheer drop, type 3); overhangs
(x going back) are not allowed, so at every x strictly between two vertices there is exactly one
bottom depth. The water is above the profile (smaller z), the ground below it. The profile is the
same for every y: a 3-D ray is intersected in its x-z projection. Outside ``x_range`` there is no
terrain at all (rays find nothing, ``depth_below`` is None); scenarios keep vehicles inside it.

Conventions used by every method (documented once here):

- ``depth_below(x)``: the bottom's z straight below x. Between vertices it interpolates; at the x
  of a vertical wall it is the wall's *top* (the shallowest vertex at that x), i.e. the first
  surface a plumb line dropped from the water meets.
- ``slope_at(x)``: deg, positive when the bottom rises (gets shallower) towards +x; +90 a wall
  climbing in +x, -90 a sheer drop. The report's types (ch. 6.2): 1 is 45..90, 2 is -45..45,
  3 is -90..-45. At a wall's x the wall's slope is returned; at any other vertex the slope of the
  segment that starts there (the last segment at the far end).
- ``ray_range``: the 3-D distance along the unit ray to the first contact with the profile; a ray
  that starts inside the ground (or on the surface) reads 0.0 (the transducer is buried and the
  echo is immediate). A ray sliding along a segment touches it at its first common point; a ray
  touching a vertex counts as a hit (grazing).
- ``clearance(point)``: the shortest distance from the point's x-z projection to the polyline,
  negative inside the ground (below the profile, within ``x_range``).

References: report ch. 6.2 (terrain types, Fig. 6.2), ch. 7 and appendix SONH7 (the polyline
environment and the beam-line intersection).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from uv_sim_node.core.config import load_yaml_mapping, reject_unknown, to_float
from uv_sim_node.core.errors import MISSING, ConfigError
from uv_sim_node.core.types import FloatArray

Vec3 = FloatArray | Sequence[float]
"""A 3-vector: a (3,) array or any sequence of 3 floats (tuples are cheaper per ping)."""

TERRAIN_DIR = Path(__file__).resolve().parent.parent / "data" / "terrains"
"""Where the shipped terrain files live (``<name>.yaml``)."""

_FIELDS = ("points", "description")

# A hit slightly outside a segment's ends (by this fraction of its length) still counts, so a
# ray through a shared vertex is never missed by rounding on both neighbours.
_S_SLACK = 1e-9
# m: a contact this close behind the origin is the origin itself (ray starting on the surface).
_T_SLACK = 1e-9
# m (times |d|): ends this close to the ray's line may touch it; _hit decides exactly.
_SIDE_SLACK = 1e-9
# m: a point this far below the surface is inside the ground.
_INSIDE_SLACK = 1e-9
# Above this many candidate segments the numpy scan beats the early-exit Python loop
# (measured on CPython 3.11: the loop costs ~0.12 us per rejected segment, the numpy scan
# ~16 us flat plus ~0.01 us per segment).
_NUMPY_SCAN_MIN = 160


@runtime_checkable
class Terrain(Protocol):
    """What the sonar, the simulator and the tests need from a bottom model."""

    @property
    def x_range(self) -> tuple[float, float]:
        """m, NED x: the first and last x the terrain covers."""
        ...

    def ray_range(self, origin_ned: Vec3, direction_ned: Vec3, max_range: float) -> float | None:
        """m: distance to the first contact along a unit ray, None if none within max_range."""
        ...

    def depth_below(self, x: float) -> float | None:
        """m, NED z: bottom depth straight below x, None outside the terrain."""
        ...

    def clearance(self, point_ned: Vec3) -> float:
        """m: signed shortest distance to the bottom, negative inside the ground."""
        ...

    def slope_at(self, x: float) -> float | None:
        """deg: bottom slope at x, positive rising towards +x; None outside the terrain."""
        ...


class ProfileTerrain:
    """A polyline bottom profile in the NED x-z plane, extruded along y.

    Args:
        points: (n, 2) vertices ``[x, z]`` in m (x north, z depth, positive down), n >= 2,
            finite, z >= 0, x never decreasing, no repeated vertex, and a vertical wall must
            not double back on itself.
        description: free text (where the profile comes from).
        source: file name for error messages.

    Raises:
        ConfigError: the points break one of the rules above (field ``points[i]``).

    References: report appendix SONH7 (the environment as line segments), ch. 6.2 (types).
    """

    def __init__(
        self,
        points: FloatArray | Sequence[Sequence[float]],
        description: str = "",
        *,
        source: str = "",
    ) -> None:
        pts = _check_points(points, source)
        self._points = pts
        self._points.setflags(write=False)
        self.description = description
        x = pts[:, 0]
        z = pts[:, 1]
        # Per-segment start and edge vector, as arrays (numpy scan) and lists (Python loop:
        # indexing a list is ~10x faster than indexing an array element by element).
        self._px = x[:-1].copy()
        self._pz = z[:-1].copy()
        self._ex = np.diff(x)
        self._ez = np.diff(z)
        self._xl: list[float] = x.tolist()
        self._zl: list[float] = z.tolist()
        self._x_start: list[float] = x[:-1].tolist()
        self._x_end: list[float] = x[1:].tolist()
        self._exl: list[float] = self._ex.tolist()
        self._ezl: list[float] = self._ez.tolist()

    @property
    def points(self) -> FloatArray:
        """(n, 2) vertices [x, z], m (read-only)."""
        return self._points

    @property
    def segment_count(self) -> int:
        """Number of line segments (vertices - 1)."""
        return len(self._x_start)

    @property
    def x_range(self) -> tuple[float, float]:
        """m, NED x: first and last vertex x."""
        return self._xl[0], self._xl[-1]

    def depth_below(self, x: float) -> float | None:
        """Bottom depth straight below ``x``.

        Args:
            x: m, NED x.

        Returns:
            m, NED z of the bottom (the top of a wall at a wall's x); None outside ``x_range``.
        """
        xl = self._xl
        if not xl[0] <= x <= xl[-1]:
            return None
        lo = bisect.bisect_left(xl, x)
        hi = bisect.bisect_right(xl, x)
        if lo < hi:  # x is a vertex (several at a wall): the shallowest one
            return min(self._zl[lo:hi])
        i = lo - 1
        frac = (x - xl[i]) / self._exl[i]
        return self._zl[i] + frac * self._ezl[i]

    def slope_at(self, x: float) -> float | None:
        """Bottom slope at ``x``.

        Args:
            x: m, NED x.

        Returns:
            deg, positive when the bottom rises towards +x (report types: 1 is 45..90,
            2 is -45..45, 3 is -90..-45); None outside ``x_range``.
        """
        xl = self._xl
        if not xl[0] <= x <= xl[-1]:
            return None
        lo = bisect.bisect_left(xl, x)
        hi = bisect.bisect_right(xl, x)
        if hi - lo >= 2:  # a vertical wall at exactly this x
            i = lo
        elif lo < hi:  # an ordinary vertex: the segment that starts here
            i = min(lo, self.segment_count - 1)
        else:
            i = lo - 1
        return math.degrees(math.atan2(-self._ezl[i], self._exl[i]))

    def ray_range(self, origin_ned: Vec3, direction_ned: Vec3, max_range: float) -> float | None:
        """Distance along a ray to the first contact with the bottom.

        Args:
            origin_ned: (3,) m, NED, where the beam starts.
            direction_ned: (3,) unit vector, NED.
            max_range: m, > 0; contacts farther than this are not reported.

        Returns:
            m, 3-D distance (0.0 when the origin is in or on the ground); None if the ray meets
            nothing within ``max_range`` (or runs along y only, never leaving its x-z point).

        References: report appendix SONH7 (beam against every line segment); the segment
        candidates are narrowed to the ray's x-extent, which is valid because x never decreases.
        """
        ox = float(origin_ned[0])
        oz = float(origin_ned[2])
        dx = float(direction_ned[0])
        dz = float(direction_ned[2])
        bottom = self.depth_below(ox)
        if bottom is not None and oz > bottom + _INSIDE_SLACK:
            return 0.0
        if dx == 0.0 and dz == 0.0:
            return None
        x_far = ox + max_range * dx
        x_lo, x_hi = (ox, x_far) if x_far >= ox else (x_far, ox)
        i0 = bisect.bisect_left(self._x_end, x_lo)
        i1 = bisect.bisect_right(self._x_start, x_hi)
        if i0 >= i1:
            return None
        if i1 - i0 >= _NUMPY_SCAN_MIN:
            return self._scan_numpy(i0, i1, ox=ox, oz=oz, dx=dx, dz=dz, max_range=max_range)
        return self._scan_loop(i0, i1, ox=ox, oz=oz, dx=dx, dz=dz, max_range=max_range)

    def clearance(self, point_ned: Vec3) -> float:
        """Signed shortest distance from a point to the bottom profile.

        Args:
            point_ned: (3,) m, NED (y is ignored: the terrain is extruded along y).

        Returns:
            m, distance in the x-z plane to the nearest point of the polyline; negative when the
            point is inside the ground (below the profile, within ``x_range``).
        """
        px = float(point_ned[0])
        pz = float(point_ned[2])
        bottom = self.depth_below(px)
        if bottom is None:
            i0, i1 = 0, self.segment_count
        else:
            # The vertical distance is an upper bound, so only segments within it in x count.
            bound = abs(pz - bottom)
            i0 = bisect.bisect_left(self._x_end, px - bound)
            i1 = max(bisect.bisect_right(self._x_start, px + bound), i0 + 1)
        wx = px - self._px[i0:i1]
        wz = pz - self._pz[i0:i1]
        ex = self._ex[i0:i1]
        ez = self._ez[i0:i1]
        s = np.clip((wx * ex + wz * ez) / (ex * ex + ez * ez), 0.0, 1.0)
        dist = float(np.min(np.hypot(wx - s * ex, wz - s * ez)))
        inside = bottom is not None and pz > bottom
        return -dist if inside else dist

    def _scan_loop(
        self, i0: int, i1: int, *, ox: float, oz: float, dx: float, dz: float, max_range: float
    ) -> float | None:
        """First contact over segments i0..i1-1, walking along the ray, stopping at the first."""
        # Walking in the ray's x direction, a later segment can only be met farther in x, hence
        # farther along the ray; except segments that start at the very x of the contact (a wall
        # under a near-vertical ray), so the walk stops once segments start beyond that x.
        forward = dx >= 0.0
        order = range(i0, i1) if forward else range(i1 - 1, i0 - 1, -1)
        best: float | None = None
        x_stop = 0.0
        xs, xe, zs, exl, ezl = self._x_start, self._x_end, self._zl, self._exl, self._ezl
        for i in order:
            if best is not None and (xs[i] > x_stop if forward else xe[i] < x_stop):
                break
            wx = xs[i] - ox
            wz = zs[i] - oz
            ex = exl[i]
            ez = ezl[i]
            # Cheap rejection first (most candidates): the segment's ends lie on the same side
            # of the ray's line, so they cannot cross it (a touching end gives 0 and passes).
            side0 = wx * dz - wz * dx
            side1 = side0 + ex * dz - ez * dx
            if (side0 > _SIDE_SLACK and side1 > _SIDE_SLACK) or (
                side0 < -_SIDE_SLACK and side1 < -_SIDE_SLACK
            ):
                continue
            t = _hit(wx, wz, ex, ez, dx, dz, max_range)
            if t is not None and (best is None or t < best):
                best = t
                x_stop = ox + t * dx + (_T_SLACK if forward else -_T_SLACK)
        return best

    def _scan_numpy(
        self, i0: int, i1: int, *, ox: float, oz: float, dx: float, dz: float, max_range: float
    ) -> float | None:
        """First contact over segments i0..i1-1, all at once (same rules as ``_hit``)."""
        wx = self._px[i0:i1] - ox
        wz = self._pz[i0:i1] - oz
        ex = self._ex[i0:i1]
        ez = self._ez[i0:i1]
        den = dx * ez - dz * ex
        sign = np.where(den < 0.0, -1.0, 1.0)
        a = den * sign
        tn = (wx * ez - wz * ex) * sign
        sn = (wx * dz - wz * dx) * sign
        not_parallel = a > _parallel_tol(dx, dz, ex, ez)
        crossing = (
            not_parallel
            & (tn >= -_T_SLACK * a)
            & (tn <= max_range * a)
            & (sn >= -_S_SLACK * a)
            & (sn <= (1.0 + _S_SLACK) * a)
        )
        best: float | None = None
        if crossing.any():
            best = max(0.0, float(np.min(tn[crossing] / a[crossing])))
        # Rays parallel to a segment: only a collinear one touches it (rare; one by one).
        for j in np.flatnonzero(~not_parallel).tolist():
            t = _hit(float(wx[j]), float(wz[j]), float(ex[j]), float(ez[j]), dx, dz, max_range)
            if t is not None and (best is None or t < best):
                best = t
        return best


def _parallel_tol(dx: float, dz: float, ex: FloatArray, ez: FloatArray) -> FloatArray:
    """|d x e| below this means the ray and the segment are parallel (relative 1e-12)."""
    return np.asarray(1e-12 * math.hypot(dx, dz) * np.hypot(ex, ez), dtype=np.float64)


def _hit(
    wx: float,
    wz: float,
    ex: float,
    ez: float,
    dx: float,
    dz: float,
    max_range: float,
) -> float | None:
    """Ray o + t d (t in [0, max_range]) against segment P + s e (s in [0, 1]).

    Args:
        wx: m, x of P - o (the segment's start from the ray's origin).
        wz: m, z of P - o.
        ex: m, x of the segment's edge vector e.
        ez: m, z of e.
        dx: x of the ray direction's x-z projection (not unit: t stays the 3-D distance).
        dz: z of that projection.
        max_range: m.

    Returns:
        t of the first common point, or None.
    """
    den = dx * ez - dz * ex
    d_norm = math.hypot(dx, dz)
    e_norm = math.hypot(ex, ez)
    if abs(den) > 1e-12 * d_norm * e_norm:
        t = (wx * ez - wz * ex) / den
        if t < -_T_SLACK or t > max_range:
            return None
        s = (wx * dz - wz * dx) / den
        if -_S_SLACK <= s <= 1.0 + _S_SLACK:
            return max(t, 0.0)
        return None
    # Parallel: a hit only if collinear (the distance of P from the ray's line is ~0).
    if abs(wx * dz - wz * dx) > 1e-9 * d_norm:
        return None
    dd = d_norm * d_norm
    ta = (wx * dx + wz * dz) / dd
    tb = ((wx + ex) * dx + (wz + ez) * dz) / dd
    t_first, t_last = min(ta, tb), max(ta, tb)
    if t_last < -_T_SLACK or t_first > max_range:
        return None
    return max(t_first, 0.0)


MAX_COORDINATE = 1e9
"""m, the largest |x| and z of a vertex."""


def _check_points(points: Any, source: str) -> FloatArray:
    """Validate the vertices (see ProfileTerrain) and return them as an (n, 2) float array."""
    if isinstance(points, np.ndarray):
        points = points.tolist()
    if isinstance(points, (str, bytes)) or not isinstance(points, Sequence):
        raise ConfigError("points", "must be a list of [x, z] pairs", points, source=source)
    if len(points) < 2:
        raise ConfigError("points", "must have at least 2 points", points, source=source)
    rows: list[tuple[float, float]] = []
    for i, row in enumerate(points):
        name = f"points[{i}]"
        if isinstance(row, (str, bytes)) or not isinstance(row, Sequence) or len(row) != 2:
            raise ConfigError(name, "must be a pair [x, z] of numbers (m)", row, source=source)
        # Bounded (1e9 m is beyond any sea): with 1e308 the segments' lengths and the
        # clearance's products overflow to inf and NaN.
        x = to_float(row[0], f"{name}.x", source, minimum=-MAX_COORDINATE, maximum=MAX_COORDINATE)
        z = to_float(row[1], f"{name}.z", source, minimum=0.0, maximum=MAX_COORDINATE)
        rows.append((x, z))
    for i in range(1, len(rows)):
        (x0, z0), (x1, z1) = rows[i - 1], rows[i]
        if x1 < x0:
            raise ConfigError(
                f"points[{i}].x",
                f"must be >= the previous x {x0:g} (x never decreases: no overhangs)",
                x1,
                source=source,
            )
        if x1 == x0 and z1 == z0:
            raise ConfigError(
                f"points[{i}]",
                "repeats the previous point (zero-length segment)",
                [x1, z1],
                source=source,
            )
        if i >= 2 and x1 == x0 == rows[i - 2][0] and (z1 - z0) * (z0 - rows[i - 2][1]) < 0:
            raise ConfigError(
                f"points[{i}]", "a vertical wall must not double back", [x1, z1], source=source
            )
    return np.array(rows, dtype=np.float64)


def shipped_terrains() -> tuple[str, ...]:
    """Names of the terrain files that ship with the package, sorted."""
    return tuple(sorted(p.stem for p in TERRAIN_DIR.glob("*.yaml")))


def terrain_path(name_or_path: str | Path) -> Path:
    """Resolve a shipped terrain name (``wall``) or a path to a YAML file.

    Raises:
        ConfigError: a bare name that is not shipped (the message lists the shipped ones).
    """
    text = str(name_or_path)
    looks_like_path = (
        isinstance(name_or_path, Path) or "/" in text or text.endswith((".yaml", ".yml"))
    )
    if looks_like_path:
        return Path(name_or_path)
    path = TERRAIN_DIR / f"{text}.yaml"
    if not path.is_file():
        raise ConfigError(
            "terrain", f"unknown terrain; shipped: {', '.join(shipped_terrains())}", text
        )
    return path


def load_terrain(name_or_path: str | Path) -> ProfileTerrain:
    """Load a terrain file (format: docs/terrain_file.md).

    Args:
        name_or_path: a shipped name (``flat``, ``wall``, ``alvin_rough``...) or a path.

    Raises:
        ConfigError: unknown name, unreadable or invalid file, or a bad field.
    """
    path = terrain_path(name_or_path)
    source = str(path)
    data = load_yaml_mapping(path, what="terrain file")
    reject_unknown(data, _FIELDS, "", source)
    if "points" not in data:
        raise ConfigError("points", "is required", MISSING, source=source)
    description = data.get("description", "")
    if description is None:
        description = ""
    if not isinstance(description, str):
        raise ConfigError("description", "must be a string", description, source=source)
    return ProfileTerrain(data["points"], description, source=source)


def rough_profile(
    length: float,
    spacing: float,
    base_depth: float,
    height_std: float,
    correlation_length: float,
    *,
    rng: np.random.Generator,
) -> FloatArray:
    """A random, smooth bottom: white noise low-passed by a Gaussian kernel.

    The heights are a stationary Gaussian process with standard deviation ``height_std`` and a
    Gaussian autocorrelation of scale ``correlation_length``, so the slopes have an rms of about
    ``height_std / correlation_length`` rad (gentle enough for ALVIN at the defaults used).

    Args:
        length: m, > 0, x extent (x from 0 to length).
        spacing: m, > 0, vertex spacing.
        base_depth: m, mean bottom depth (NED z).
        height_std: m, >= 0, standard deviation of the bottom about base_depth.
        correlation_length: m, > 0.
        rng: the random source.

    Returns:
        (n, 2) vertices [x, z], m, n = round(length / spacing) + 1; z is clipped at 0.

    Raises:
        ConfigError: a length not > 0, a negative ``height_std``, fewer than 2 vertices.

    References: report ch. 7, Figs. 7.8-7.19 (ALVIN over several environments).
    """
    for name, value in (
        ("length", length),
        ("spacing", spacing),
        ("correlation_length", correlation_length),
    ):
        if not (math.isfinite(value) and value > 0.0):
            raise ConfigError(name, "must be finite and > 0 m", value)
    if not (math.isfinite(height_std) and height_std >= 0.0):
        raise ConfigError("height_std", "must be finite and >= 0 m", height_std)
    n = round(length / spacing) + 1
    if n < 2:
        raise ConfigError(
            "spacing", f"must give at least 2 points over length {length!r} m", spacing
        )
    half = math.ceil(3.0 * correlation_length / spacing)
    lags = np.arange(-half, half + 1) * spacing
    # The kernel exp(-x^2 / l^2) convolved with itself gives a correlation exp(-x^2 / (2 l^2)).
    kernel = np.exp(-((lags / correlation_length) ** 2))
    kernel /= np.sqrt(np.sum(kernel**2))  # unit gain on the noise variance
    noise = rng.standard_normal(n + 2 * half)
    heights = np.convolve(noise, kernel, mode="valid") * height_std
    x = np.linspace(0.0, (n - 1) * spacing, n)
    z = np.maximum(base_depth + heights, 0.0)
    return np.column_stack([x, z])


def dump_terrain(
    points: FloatArray, path: Path, *, description: str, header: str = "", decimals: int = 3
) -> None:
    """Write a terrain file (the inverse of ``load_terrain``), with an optional comment header.

    Args:
        points: (n, 2) vertices [x, z], m.
        path: the file to write.
        description: the file's ``description`` field.
        header: comment text put at the top, one ``#`` line per line.
        decimals: rounding of the coordinates (3 = mm).
    """
    ProfileTerrain(points)  # refuse to write a file that would not load
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    lines.append(f"description: {_yaml_string(description)}")
    lines.append("points:  # [x m north, z m depth (NED, positive down)]")
    lines.extend(f"  - [{x:.{decimals}f}, {z:.{decimals}f}]" for x, z in points.tolist())
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _yaml_string(text: str) -> str:
    """A double-quoted YAML scalar."""
    escaped = text.replace("\\", "\\\\").replace('"', '\\"')
    return f'"{escaped}"'
