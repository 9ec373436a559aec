"""The live 3-D scene of a run, as plain geometry: what the Foxglove view draws (issue 11).

Frames: ``map_ned`` (x north, y east, z down, origin at the surface) and ``base_link_frd``
(x forward, y starboard, z down), as the simulator publishes them. Everything here is numbers
in one of those two frames; turning it into Foxglove messages is ``core/foxglove_scene.py``,
and feeding it from the graph's messages ``core/scene_feed.py``. Nothing here knows of ROS or
of Foxglove, so the geometry is tested against independent computations in-process.

What a scene holds: the terrain as a surface (the profile polyline extruded across y, as the
model has it: the same bottom for every y), the hull to scale as a box, each thruster's thrust
as an arrow scaled by its level, each sonar beam from its mount to its echo (or to max range),
the track so far and the set point (or the wanted clearance) as a marker.

References: DESIGN §5 (frames), docs/terrain_file.md (the profile), report ch. 7 (the two
views: a close-up that moves with the vehicle and a fixed far view).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.sonar import beam_direction_body
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import SonarSpec, ThrusterSpec, VehicleParams

__all__ = [
    "BeamLine",
    "Box",
    "Mesh",
    "SceneParams",
    "ThrustArrow",
    "Track",
    "beam_line",
    "hull_box",
    "terrain_mesh",
    "thrust_arrow",
]


@dataclass(frozen=True)
class SceneParams:
    """How the scene is drawn.

    Args:
        terrain_half_width: m, the terrain surface spans y in [-w, w] of ``map_ned``.
        arrow_length: m, an arrow's length at full thrust (level 1).
        track_spacing: m, a new track point once the vehicle has moved this far.
        track_points: the most track points kept (the oldest half is thinned beyond it).
    """

    terrain_half_width: float = 15.0
    arrow_length: float = 1.0
    track_spacing: float = 0.2
    track_points: int = 2000

    def __post_init__(self) -> None:
        """Check every field (one line naming it)."""
        for name in ("terrain_half_width", "arrow_length", "track_spacing"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(name, "must be finite and > 0 m", value)
        if self.track_points < 2:
            raise ConfigError("track_points", "must be >= 2", self.track_points)


@dataclass(frozen=True)
class Mesh:
    """A triangle surface in ``map_ned``.

    Args:
        vertices: (n, 3) m.
        triangles: (m, 3) indices into ``vertices``.
    """

    vertices: FloatArray
    triangles: np.ndarray


def terrain_mesh(points: FloatArray, half_width: float) -> Mesh:
    """The terrain profile extruded across y: two vertices per vertex, two triangles per segment.

    Vertex ``2 i`` is ``(x_i, -w, z_i)`` and ``2 i + 1`` is ``(x_i, +w, z_i)``: each profile
    vertex appears exactly once on each edge of the strip, so the profile is read back from
    the even vertices. A vertical wall (two vertices with the same x) is a vertical quad.

    Args:
        points: (n >= 2, 2) [x, z] m, NED (``ProfileTerrain.points``).
        half_width: m, > 0.

    Raises:
        ConfigError: fewer than two points, or ``half_width`` not > 0.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
        raise ConfigError("points", "must be (n >= 2, 2) [x, z]", pts.shape)
    if not (math.isfinite(half_width) and half_width > 0.0):
        raise ConfigError("terrain_half_width", "must be finite and > 0 m", half_width)
    n = len(pts)
    vertices = np.empty((2 * n, 3), dtype=np.float64)
    vertices[0::2] = np.column_stack([pts[:, 0], np.full(n, -half_width), pts[:, 1]])
    vertices[1::2] = np.column_stack([pts[:, 0], np.full(n, half_width), pts[:, 1]])
    i = 2 * np.arange(n - 1)
    triangles = np.concatenate(
        [np.column_stack([i, i + 1, i + 2]), np.column_stack([i + 1, i + 3, i + 2])]
    )
    return Mesh(vertices=vertices, triangles=triangles)


@dataclass(frozen=True)
class Box:
    """A box in ``base_link_frd``: centred on ``center``, edges along the body axes.

    Args:
        center: (3,) m, body FRD.
        size: (3,) m, (length, width, height).
    """

    center: tuple[float, float, float]
    size: tuple[float, float, float]


def hull_box(vehicle: VehicleParams) -> Box:
    """The hull to scale, centred on the body origin.

    From the vehicle file's ``dimensions`` (length, width, height); a vehicle without them
    (mdl6, an idealised body) gets the span of its mounting points as ``two_view`` draws it,
    as wide as it is high.
    """
    if vehicle.dimensions is not None:
        length, width, height = (float(v) for v in vehicle.dimensions)
    else:
        # Imported here: two_view pulls in the sonar model for its beams, not needed above.
        from uv_sim_node.core.two_view import vehicle_dimensions  # noqa: PLC0415

        length, height = vehicle_dimensions(vehicle)
        width = height
    return Box(center=(0.0, 0.0, 0.0), size=(length, width, height))


@dataclass(frozen=True)
class ThrustArrow:
    """One thruster's thrust, body FRD.

    Args:
        name: the thruster's.
        origin: (3,) m, its mount.
        direction: (3,) unit vector the arrow points along (the thrust's sign and steering in).
        level: thrust / its limit in that direction, in [-1, 1] (0 when the limit is 0).
        length: m, ``|level| * arrow_length``.
    """

    name: str
    origin: tuple[float, float, float]
    direction: tuple[float, float, float]
    level: float
    length: float


def _steered(spec: ThrusterSpec, angle: float) -> FloatArray:
    """The thrust direction turned by the steering ``angle`` about its axis (Rodrigues)."""
    d = np.asarray(spec.direction, dtype=np.float64)
    if spec.steering is None or angle == 0.0:
        return d
    k = np.asarray(spec.steering.axis, dtype=np.float64)
    c, s = math.cos(angle), math.sin(angle)
    return np.asarray(d * c + np.cross(k, d) * s + k * float(k @ d) * (1.0 - c))


def thrust_arrow(
    spec: ThrusterSpec, thrust: float, angle: float, arrow_length: float
) -> ThrustArrow | None:
    """The arrow of one thruster at ``thrust`` N and steering ``angle`` rad.

    None for an idealised actuator (mdl6's: a force or moment with no mount to draw it at).

    The level is the thrust over the limit of its sign (``max_forward`` or ``max_reverse``),
    clipped to [-1, 1]; a reverse thrust points the arrow the other way.
    """
    if spec.ideal:
        return None
    t = float(thrust) if math.isfinite(thrust) else 0.0
    limit = spec.max_forward if t >= 0.0 else spec.max_reverse
    level = max(-1.0, min(1.0, t / limit)) if limit > 0.0 else 0.0
    d = _steered(spec, float(angle) if math.isfinite(angle) else 0.0)
    if level < 0.0:
        d = -d
    o = spec.position
    return ThrustArrow(
        name=spec.name,
        origin=(float(o[0]), float(o[1]), float(o[2])),
        direction=(float(d[0]), float(d[1]), float(d[2])),
        level=level,
        length=abs(level) * arrow_length,
    )


@dataclass(frozen=True)
class BeamLine:
    """A sonar beam as drawn, body FRD: from the transducer to the echo or to max range.

    Args:
        name: the sonar's.
        start: (3,) m, the mount.
        end: (3,) m, ``start + length * direction``.
        echo: True when the sonar reported an echo (the line ends on the bottom).
        length: m, the reported range, or max range without an echo.
        angle: rad, the beam's elevation, nose-up.
    """

    name: str
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    echo: bool
    length: float
    angle: float


def beam_line(spec: SonarSpec, reported: float, angle: float | None = None) -> BeamLine:
    """The beam of ``spec`` for the range it reported.

    Args:
        spec: the sonar.
        reported: m, the reading (``sensor_msgs/Range.range``: +Inf, NaN or beyond max range
            mean no echo; a ``SonarPing`` without ``valid`` passes +Inf).
        angle: rad, the beam's elevation at the ping (a steerable sonar's); None: its pitch.
    """
    a = spec.pitch if angle is None or not math.isfinite(angle) else float(angle)
    echo = math.isfinite(reported) and 0.0 <= reported <= spec.max_range
    length = float(reported) if echo else float(spec.max_range)
    start = np.asarray(spec.position, dtype=np.float64)
    end = start + length * beam_direction_body(a)
    return BeamLine(
        name=spec.name,
        start=(float(start[0]), float(start[1]), float(start[2])),
        end=(float(end[0]), float(end[1]), float(end[2])),
        echo=echo,
        length=length,
        angle=a,
    )


@dataclass
class Track:
    """The vehicle's path so far in ``map_ned``, thinned to stay small.

    A point is kept when the vehicle has moved ``spacing`` m from the last kept one; past
    ``limit`` points every other one of the older half goes (the newest half stays as
    fine as it came), so a long run keeps its shape at a bounded cost per scene.
    """

    spacing: float
    limit: int
    points: list[tuple[float, float, float]] = field(default_factory=list)

    def add(self, x: float, y: float, z: float) -> bool:
        """Add the position if it is far enough from the last kept one; True if kept."""
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            return False
        if self.points:
            lx, ly, lz = self.points[-1]
            if math.dist((x, y, z), (lx, ly, lz)) < self.spacing:
                return False
        self.points.append((float(x), float(y), float(z)))
        if len(self.points) > self.limit:
            half = len(self.points) // 2
            self.points = self.points[:half:2] + self.points[half:]
        return True
