"""Geometry of the report's two-view ALVIN display (ch. 7, GRAPHICS; Figs. 7.3 and 7.8-7.19).

The screen has two parts: the upper one "looks like a moving picture taken by a camera which
moves with the submarine", showing two hundred feet (61 m) of the environment; the lower one
"looks like a picture taken by a fixed camera ... far from the submarine", showing four
thousand feet (1219 m). Both show the vehicle and its sonar beams against the bottom profile.

Everything here is in the vertical x-z plane of NED (x north, z down = depth), where the
terrain profile lives (``uv_sim_node.core.terrain``); drawing is left to the tool
(``uv_sim_node.tools.two_view``), which plots z increasing downwards.

References: report ch. 7 (GRAPHICS, SONARS; appendix ALVIN display program), DESIGN §5.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.kinematics import rotation_matrix
from uv_sim_node.core.sonar import beam_direction_body, measure
from uv_sim_node.core.terrain import ProfileTerrain
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import VehicleParams

FOOT = 0.3048  # m
CLOSE_WIDTH = 200.0 * FOOT
"""m, the close-up view's width: the report's two hundred feet of environment (60.96 m)."""
FAR_WIDTH = 4000.0 * FOOT
"""m, the far view's width: the report's four thousand feet (1219.2 m)."""
CLOSE_ASPECT = 0.45
"""Height / width of the close-up window (equal scales on both axes: the hull is to scale)."""


@dataclass(frozen=True)
class Window:
    """A view's rectangle in the x-z plane, m: x from ``x0`` to ``x1``, depth ``z0`` to ``z1``."""

    x0: float
    x1: float
    z0: float
    z1: float

    @property
    def width(self) -> float:
        """m."""
        return self.x1 - self.x0

    @property
    def height(self) -> float:
        """m."""
        return self.z1 - self.z0

    def contains(self, x: float, z: float) -> bool:
        """The point lies inside or on the rectangle."""
        return self.x0 <= x <= self.x1 and self.z0 <= z <= self.z1


@dataclass(frozen=True)
class Beam:
    """A sonar beam as drawn: from the mounting point to the echo, or to max range.

    Args:
        name: the sonar's name.
        start: (x, z) m, NED, the transducer.
        end: (x, z) m, NED, the echo point (``hit``) or the end of the beam at max range.
        hit: an echo was received (the reading was valid).
        range: m, the drawn length in 3-D (the reading, or max range).
        angle: rad, the beam elevation used, nose-up.
    """

    name: str
    start: tuple[float, float]
    end: tuple[float, float]
    hit: bool
    range: float
    angle: float


def vehicle_dimensions(vehicle: VehicleParams) -> tuple[float, float]:
    """(length, height) m of the hull to draw.

    From the vehicle file's ``dimensions`` (length, width, height) when it gives them, else
    the span of its thruster and sonar mounting points (twice
    the farthest |x| for the length, twice the farthest |y| or |z| for the height), at least
    0.5 m.
    """
    if vehicle.dimensions is not None:
        return vehicle.dimensions[0], vehicle.dimensions[2]
    mounts = [t.position for t in vehicle.thrusters if not t.ideal]
    mounts += [s.position for s in vehicle.sonars]
    if not mounts:
        return 1.0, 0.5
    pts = np.abs(np.array(mounts, dtype=np.float64))
    return max(2.0 * float(pts[:, 0].max()), 0.5), max(2.0 * float(pts[:, 1:].max()), 0.5)


def hull_outline(length: float, height: float, points: int = 48) -> FloatArray:
    """The hull's side outline in the body x-z plane (FRD: x forward, z down), closed.

    A blunt body of revolution seen from the side: a superellipse |x/a|^2.5 + |z/b|^2.5 = 1
    (a = L/2, b = H/2, fuller than an ellipse, like ALVIN's), the origin at its centre.

    Args:
        length: m, > 0, bow-to-stern.
        height: m, > 0, keel-to-top.
        points: vertices before closing (the first is repeated at the end).

    Returns:
        (points + 1, 2) [x, z] m, body frame; x spans exactly [-L/2, L/2].

    Raises:
        ConfigError: ``length`` or ``height`` not > 0.
    """
    for name, value in (("length", length), ("height", height)):
        if not value > 0.0:
            raise ConfigError(name, "must be > 0 m", value)
    a, b, n = 0.5 * length, 0.5 * height, 2.5
    s = np.linspace(0.0, 2.0 * math.pi, points, endpoint=False)
    c, si = np.cos(s), np.sin(s)
    x = a * np.sign(c) * np.abs(c) ** (2.0 / n)
    z = b * np.sign(si) * np.abs(si) ** (2.0 / n)
    out = np.column_stack([x, z])
    return np.vstack([out, out[:1]])


def body_to_plane(
    points_body_xz: FloatArray, position: FloatArray, euler: FloatArray
) -> FloatArray:
    """Body x-z points to the NED x-z plane: p = position + R(Theta) [bx, 0, bz], x and z kept.

    With zero roll and yaw this is the pitch rotation x = bx cos(theta) + bz sin(theta),
    z = -bx sin(theta) + bz cos(theta): a nose-up pitch lifts the bow (smaller depth).

    Args:
        points_body_xz: (k, 2) [x, z] m, body FRD.
        position: (3,) m, NED.
        euler: (3,) rad [phi, theta, psi].

    Returns:
        (k, 2) [x, z] m, NED.

    References: report ch. 3.4 (the zyx rotation), DESIGN §2.
    """
    r = rotation_matrix(euler)
    body = np.column_stack(
        [points_body_xz[:, 0], np.zeros(len(points_body_xz)), points_body_xz[:, 1]]
    )
    world = body @ r.T + np.asarray(position, dtype=np.float64)[:3]
    return np.asarray(world[:, [0, 2]], dtype=np.float64)


def vehicle_outline(
    position: FloatArray, euler: FloatArray, length: float, height: float
) -> FloatArray:
    """The hull outline at the vehicle's pose, (k, 2) [x, z] m in NED, closed."""
    return body_to_plane(hull_outline(length, height), position, euler)


def close_window(
    x: float, z: float, width: float = CLOSE_WIDTH, aspect: float = CLOSE_ASPECT
) -> Window:
    """The close-up view: ``width`` m wide, ``width * aspect`` high, centred on the vehicle."""
    half_w, half_h = 0.5 * width, 0.5 * width * aspect
    return Window(x - half_w, x + half_w, z - half_h, z + half_h)


def far_window(
    terrain: ProfileTerrain | None,
    track_x: FloatArray,
    track_z: FloatArray,
    width: float = FAR_WIDTH,
    margin: float = 0.05,
) -> Window:
    """The fixed far view: the same for every frame of a run.

    Horizontally ``width`` m, starting at the terrain's start when the whole track fits from
    there, else a margin before the track; a track longer than ``width`` gets a window of its
    length plus a margin on each side, centred on it. Vertically from a
    little above the shallowest of track and bottom to a little below the deepest, with
    ``margin`` of the span (at least 2 m) to spare.

    Args:
        terrain: the bottom, or None.
        track_x: m, the vehicle's x (NED north) over the run.
        track_z: m, the vehicle's depth (NED z) over the run.
        width: m, > 0.
        margin: fraction of the span left free at the edges.
    """
    tx0, tx1 = float(np.min(track_x)), float(np.max(track_x))
    length = tx1 - tx0
    span = width if length <= width else length * (1.0 + 2.0 * margin)
    x0 = tx0 - 0.5 * (span - length) if length > width else tx0 - margin * span
    if terrain is not None:
        t0 = terrain.x_range[0]
        if t0 <= tx0 and tx1 <= t0 + span:  # the track fits a window from the terrain's start
            x0 = t0
    x1 = x0 + span
    z_values = [float(np.min(track_z)), float(np.max(track_z))]
    if terrain is not None:
        pts = terrain.points
        inside = pts[(pts[:, 0] >= x0) & (pts[:, 0] <= x1)]
        z_values += [float(v) for v in inside[:, 1]]
        for xe in (x0, x1):
            d = terrain.depth_below(xe)
            if d is not None:
                z_values.append(d)
    z_lo, z_hi = min(z_values), max(z_values)
    pad = max(margin * (z_hi - z_lo), 2.0)
    return Window(x0, x1, z_lo - pad, z_hi + pad)


def clip_segment(
    p: tuple[float, float], q: tuple[float, float], w: Window
) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """The part of segment p-q inside the window (Liang-Barsky), or None.

    References: Liang & Barsky (1984), "A new concept and method for line clipping".
    """
    dx, dz = q[0] - p[0], q[1] - p[1]
    t0, t1 = 0.0, 1.0
    for den, num in ((-dx, p[0] - w.x0), (dx, w.x1 - p[0]), (-dz, p[1] - w.z0), (dz, w.z1 - p[1])):
        if den == 0.0:
            if num < 0.0:
                return None
            continue
        r = num / den
        if den < 0.0:
            t0 = max(t0, r)
        else:
            t1 = min(t1, r)
        if t0 > t1:
            return None
    return (p[0] + t0 * dx, p[1] + t0 * dz), (p[0] + t1 * dx, p[1] + t1 * dz)


def clip_polyline(points: FloatArray, w: Window) -> list[FloatArray]:
    """The pieces of a polyline inside the window, each (k >= 2, 2), in order."""
    pieces: list[list[tuple[float, float]]] = []
    current: list[tuple[float, float]] = []
    for i in range(len(points) - 1):
        p = (float(points[i, 0]), float(points[i, 1]))
        q = (float(points[i + 1, 0]), float(points[i + 1, 1]))
        part = clip_segment(p, q, w)
        if part is None:
            if current:
                pieces.append(current)
                current = []
            continue
        a, b = part
        if current and current[-1] == a:
            current.append(b)
        else:
            if current:
                pieces.append(current)
            current = [a, b]
        if b != q:  # left the window inside this segment
            pieces.append(current)
            current = []
    if current:
        pieces.append(current)
    return [np.array(piece, dtype=np.float64) for piece in pieces]


def sonar_beams(
    terrain: ProfileTerrain | None,
    vehicle: VehicleParams,
    position: FloatArray,
    euler: FloatArray,
    angles: Sequence[float | None] | None = None,
) -> list[Beam]:
    """Each sonar's beam at this pose, from its mount to the echo or to max range.

    The echo is the simulator's own (``uv_sim_node.core.sonar.measure``, without noise or
    quantisation), so a beam ends exactly where the sonar's reading puts the bottom.

    Args:
        terrain: the bottom (None: every beam runs to max range).
        vehicle: its ``sonars`` give mounts, angles and ranges.
        position: (3,) m, NED.
        euler: (3,) rad.
        angles: rad per sonar (nose-up), e.g. the recorded angle of a steerable sonar; None (or
            a None / NaN entry) uses the sonar's own ``pitch``.
    """
    r = rotation_matrix(euler)
    pos = np.asarray(position, dtype=np.float64)
    out: list[Beam] = []
    for i, spec in enumerate(vehicle.sonars):
        given = None if angles is None or i >= len(angles) else angles[i]
        angle = spec.pitch if given is None or not math.isfinite(given) else float(given)
        start = pos + r @ np.asarray(spec.position, dtype=np.float64)
        direction = r @ beam_direction_body(angle)
        hit = False
        length = spec.max_range
        if terrain is not None:
            reading = measure(terrain, pos, np.asarray(euler, dtype=np.float64), spec, angle=angle)
            hit = reading.valid
            length = reading.range if reading.valid else spec.max_range
        end = start + length * direction
        out.append(
            Beam(
                name=spec.name,
                start=(float(start[0]), float(start[2])),
                end=(float(end[0]), float(end[2])),
                hit=hit,
                range=float(length),
                angle=angle,
            )
        )
    return out


@dataclass(frozen=True)
class Frame:
    """What one picture of the display shows (all m in the NED x-z plane).

    Args:
        t: s, sim time.
        close: the close-up window (follows the vehicle).
        far: the far window (fixed for the run).
        outline: (k, 2) the hull at its pose, closed.
        beams: the sonar beams.
        close_terrain: the bottom profile clipped to the close-up window.
    """

    t: float
    close: Window
    far: Window
    outline: FloatArray
    beams: tuple[Beam, ...]
    close_terrain: tuple[FloatArray, ...]


def make_frame(
    t: float,
    state: FloatArray,
    vehicle: VehicleParams,
    terrain: ProfileTerrain | None,
    far: Window,
    *,
    angles: Sequence[float | None] | None = None,
    dimensions: tuple[float, float] | None = None,
    close_width: float = CLOSE_WIDTH,
    close_aspect: float = CLOSE_ASPECT,
) -> Frame:
    """The display at one instant.

    Args:
        t: s.
        state: (>= 6,) [x y z phi theta psi ...], SI, NED.
        vehicle: the vehicle (dimensions, sonars).
        terrain: the bottom, or None.
        far: the run's far window (:func:`far_window`).
        angles: rad per sonar (see :func:`sonar_beams`).
        dimensions: (length, height) m; default :func:`vehicle_dimensions`.
        close_width: m, the close-up's width.
        close_aspect: its height / width.
    """
    position = np.asarray(state[:3], dtype=np.float64)
    euler = np.asarray(state[3:6], dtype=np.float64)
    length, height = dimensions or vehicle_dimensions(vehicle)
    close = close_window(float(position[0]), float(position[2]), close_width, close_aspect)
    pieces: tuple[FloatArray, ...] = ()
    if terrain is not None:
        pieces = tuple(clip_polyline(terrain.points, close))
    return Frame(
        t=float(t),
        close=close,
        far=far,
        outline=vehicle_outline(position, euler, length, height),
        beams=tuple(sonar_beams(terrain, vehicle, position, euler, angles)),
        close_terrain=pieces,
    )


def frame_times(t_start: float, t_end: float, every: float) -> FloatArray:
    """s, the frame instants: from ``t_start`` every ``every`` s, the last at or before ``t_end``.

    One frame when the run is shorter than ``every``.

    Raises:
        ConfigError: ``every`` not finite and > 0.
    """
    if not (math.isfinite(every) and every > 0.0):
        raise ConfigError("every", "must be finite and > 0 s", every)
    count = math.floor((t_end - t_start) / every + 1e-9) + 1
    return t_start + every * np.arange(max(count, 1), dtype=np.float64)
