"""The Foxglove view's core: the graph's messages in, Foxglove's scene and transforms out.

:class:`ViewModel` keeps what the scene shows (the newest ground-truth pose and thrust, each
sonar's newest beam, the track, the set points) from the graph's messages, by topic, and
builds Foxglove's own messages from it: ``foxglove.FrameTransforms`` (``map`` -> ``map_ned``
-> ``base_link_frd``), a ``foxglove.SceneUpdate`` of the vehicle and a ``foxglove.SceneUpdate``
of the terrain. The live node (``nodes/foxglove_view.py``) and the bag exporter
(``tools/foxglove_export.py``) both feed it, with rclpy's messages or rosbags' (the same field
names), so the two show the same scene.

Frames and stamps: every message carries the sim time of the graph message it came from
(``/sim/state`` for the pose and the vehicle, the ping for a beam). ``map`` is a z-up frame
(ENU, REP 105) for Foxglove's 3-D panel, whose camera assumes z up; ``map_ned`` hangs under it
by the fixed ENU -> NED rotation. Entity ids are fixed ("hull", "thrusters", "beam/<sonar>",
"track", "setpoint/<kind>", "terrain"), so the app replaces entities instead of adding ones.

References: DESIGN §5 (frames), REP 105 (map), REP 103 (ENU), Foxglove's schemas
(https://docs.foxglove.dev/docs/visualization/message-schemas).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from foxglove import Schema
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CubePrimitive,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Timestamp,
    TriangleListPrimitive,
    Vector3,
)

from uv_sim_node.core.kinematics import euler_to_quaternion
from uv_sim_node.core.scene import (
    BeamLine,
    SceneParams,
    Track,
    beam_line,
    hull_box,
    terrain_mesh,
    thrust_arrow,
)
from uv_sim_node.core.stamps import stamp_ns
from uv_sim_node.core.terrain import ProfileTerrain
from uv_sim_node.core.vehicle import SonarSpec, VehicleParams

__all__ = [
    "BASE",
    "MAP",
    "MAP_NED",
    "SCENE_TOPIC",
    "TERRAIN_TOPIC",
    "TF_TOPIC",
    "ViewModel",
    "ros2_schema",
    "scene_inputs",
    "supervisor_label",
]

MAP, MAP_NED, BASE = "map", "map_ned", "base_link_frd"
SCENE_TOPIC = "/view/scene"
"""foxglove.SceneUpdate: hull, thrusters, beams, track, set points."""
TERRAIN_TOPIC = "/view/terrain"
"""foxglove.SceneUpdate: the terrain surface (sent again to every new subscriber)."""
TF_TOPIC = "/view/tf"
"""foxglove.FrameTransforms: map -> map_ned (fixed) and map_ned -> base_link_frd (per state)."""

STATE = "/sim/state"
SUPERVISOR = "/surface/supervisor/status"
SETPOINTS = {
    "/surface/position/setpoint": "geometry_msgs/msg/PointStamped",
    "/surface/orientation/setpoint": "geometry_msgs/msg/Vector3Stamped",
    "/surface/bottom_follow/setpoint": "geometry_msgs/msg/Vector3Stamped",
    "/surface/alvin_autopilot/setpoint": "std_msgs/msg/Float64MultiArray",
}
# ENU -> NED: NED x (north) is ENU y, NED y (east) is ENU x, NED z (down) is -ENU z: a half
# turn about (1, 1, 0) / sqrt 2.
_ENU_NED = Quaternion(x=math.sqrt(0.5), y=math.sqrt(0.5), z=0.0, w=0.0)

TERRAIN_COLOR = Color(r=0.55, g=0.45, b=0.3, a=0.85)
HULL_COLOR = Color(r=0.95, g=0.85, b=0.2, a=0.6)
THRUST_COLOR = Color(r=1.0, g=0.45, b=0.0, a=1.0)
ECHO_COLOR = Color(r=0.1, g=0.9, b=0.2, a=1.0)
NO_ECHO_COLOR = Color(r=0.9, g=0.1, b=0.1, a=1.0)
TRACK_COLOR = Color(r=0.2, g=0.8, b=1.0, a=1.0)
SETPOINT_COLOR = Color(r=1.0, g=0.2, b=1.0, a=0.9)
LABEL_COLOR = Color(r=1.0, g=1.0, b=1.0, a=1.0)


def scene_inputs(vehicle: VehicleParams) -> dict[str, str]:
    """The graph topics the scene is made from, with their types (``pkg/msg/Name``)."""
    topics = {
        STATE: "uv_msgs/msg/VehicleState",
        SUPERVISOR: "uv_msgs/msg/SupervisorStatus",
        **SETPOINTS,
    }
    for spec in vehicle.sonars:
        if spec.steerable:
            topics[f"/vehicle/sonar_ping/{spec.name}"] = "uv_msgs/msg/SonarPing"
        else:
            topics[f"/vehicle/sonar/{spec.name}"] = "sensor_msgs/msg/Range"
    return topics


def ros2_schema(store: Any, msgtype: str) -> Schema:
    """The ``ros2msg`` schema of a ROS message type, as Foxglove reads a ``cdr`` channel.

    The full definition with its dependencies (rosbags' ``generate_msgdef``: the same text a
    rosbag2 MCAP file carries), so the app decodes the graph's own bytes, relayed untouched.

    Args:
        store: a rosbags typestore that knows ``msgtype`` (``bags.typestore``, ``ensure_type``).
        msgtype: ``pkg/msg/Name``.
    """
    text, _digest = store.generate_msgdef(msgtype, ros_version=2)
    return Schema(name=msgtype, encoding="ros2msg", data=text.encode())


def supervisor_label(mode: str, fallback: str, link_ok: bool) -> str:
    """The supervisor's state as the scene's label.

    The mode, the last fallback's reason and the link when it is down, e.g. ``position`` or
    ``manual (fallback: link lost) link down``.
    """
    label = str(mode)
    if fallback:
        label += f" (fallback: {fallback})"
    if not link_ok:
        label += " link down"
    return label


def timestamp(t_ns: int) -> Timestamp:
    """Foxglove's timestamp of a sim time in ns."""
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return Timestamp(sec, nsec)


def _point(p: tuple[float, float, float] | np.ndarray) -> Point3:
    return Point3(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _quaternion(euler: tuple[float, float, float] | np.ndarray) -> Quaternion:
    q = euler_to_quaternion(euler)
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def _pose(
    position: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0),
    orientation: Quaternion | None = None,
) -> Pose:
    return Pose(
        position=Vector3(x=float(position[0]), y=float(position[1]), z=float(position[2])),
        orientation=orientation or Quaternion(w=1.0),
    )


def _arrow_orientation(direction: tuple[float, float, float]) -> Quaternion:
    """The rotation that turns +x onto the unit ``direction`` (Foxglove arrows point along +x)."""
    d = np.asarray(direction, dtype=np.float64)
    x = np.array([1.0, 0.0, 0.0])
    c = float(x @ d)
    if c < -1.0 + 1e-12:  # exactly backwards: half a turn about z
        return Quaternion(x=0.0, y=0.0, z=1.0, w=0.0)
    axis = np.cross(x, d)
    w = 1.0 + c
    norm = math.sqrt(w * w + float(axis @ axis))
    return Quaternion(
        x=float(axis[0]) / norm, y=float(axis[1]) / norm, z=float(axis[2]) / norm, w=w / norm
    )


@dataclass
class _Pose:
    t_ns: int
    position: tuple[float, float, float]
    euler: tuple[float, float, float]
    thrust: tuple[float, ...]
    angle: tuple[float, ...]


class ViewModel:
    """What the scene shows, kept from the graph's messages.

    Args:
        vehicle: the run's vehicle (hull, thrusters, sonars).
        terrain: the run's bottom, or None.
        params: how the scene is drawn.
    """

    def __init__(
        self,
        vehicle: VehicleParams,
        terrain: ProfileTerrain | None,
        params: SceneParams | None = None,
    ) -> None:
        self.vehicle = vehicle
        self.terrain = terrain
        self.params = params or SceneParams()
        self.hull = hull_box(vehicle)
        self.track = Track(self.params.track_spacing, self.params.track_points)
        self.pose: _Pose | None = None
        self.beams: dict[str, tuple[int, BeamLine]] = {}
        self.setpoints: dict[str, tuple[int, SceneEntity]] = {}
        self.label = ""
        self._sonars: dict[str, SonarSpec] = {}
        for spec in vehicle.sonars:
            kind = "sonar_ping" if spec.steerable else "sonar"
            self._sonars[f"/vehicle/{kind}/{spec.name}"] = spec
        self.inputs = scene_inputs(vehicle)

    # -- input ----------------------------------------------------------------------------

    def feed(self, topic: str, msg: Any) -> bool:
        """Take one message of a scene input (``scene_inputs``); True for a new pose."""
        if topic == STATE:
            self._on_state(msg)
            return True
        spec = self._sonars.get(topic)
        if spec is not None:
            self._on_sonar(spec, msg)
        elif topic == SUPERVISOR:
            self.label = supervisor_label(msg.mode, msg.last_fallback_reason, msg.link_ok)
        elif topic in SETPOINTS:
            self._on_setpoint(topic, msg)
        return False

    def _on_state(self, msg: Any) -> None:
        p = tuple(float(v) for v in msg.position)
        e = tuple(float(v) for v in msg.euler)
        self.pose = _Pose(
            stamp_ns(msg.header.stamp),
            (p[0], p[1], p[2]),
            (e[0], e[1], e[2]),
            tuple(float(v) for v in msg.thrust),
            tuple(float(v) for v in msg.angle),
        )
        self.track.add(*p)

    def _on_sonar(self, spec: SonarSpec, msg: Any) -> None:
        t = stamp_ns(msg.header.stamp)
        if spec.steerable:  # uv_msgs/SonarPing
            reported = float(msg.range) if msg.valid else math.inf
            self.beams[spec.name] = (t, beam_line(spec, reported, float(msg.angle)))
        else:  # sensor_msgs/Range: +Inf is no echo
            self.beams[spec.name] = (t, beam_line(spec, float(msg.range)))

    def _on_setpoint(self, topic: str, msg: Any) -> None:
        kind = topic.split("/")[2]
        t = stamp_ns(msg.header.stamp) if hasattr(msg, "header") else self._now()
        entity = self._setpoint_entity(kind, msg, t)
        if entity is not None:
            self.setpoints[kind] = (t, entity)

    def _now(self) -> int:
        return self.pose.t_ns if self.pose is not None else 0

    def _setpoint_entity(self, kind: str, msg: Any, t: int) -> SceneEntity | None:
        """The set point's marker, or None when it cannot be placed yet.

        A sphere at a position set point, an arrow along the wanted attitude at the vehicle, a
        line at the wanted clearance above the bottom under the vehicle.
        """
        ident = f"setpoint/{kind}"
        if kind == "position":
            p = (float(msg.point.x), float(msg.point.y), float(msg.point.z))
            size = Vector3(x=0.4, y=0.4, z=0.4)
            sphere = SpherePrimitive(pose=_pose(p), size=size, color=SETPOINT_COLOR)
            return SceneEntity(timestamp=timestamp(t), frame_id=MAP_NED, id=ident, spheres=[sphere])
        if kind == "orientation":
            wanted = (float(msg.vector.x), float(msg.vector.y), float(msg.vector.z))
            at = self.pose.position if self.pose is not None else (0.0, 0.0, 0.0)
            arrow = ArrowPrimitive(
                pose=_pose(at, _quaternion(wanted)),
                shaft_length=1.5,
                shaft_diameter=0.05,
                head_length=0.3,
                head_diameter=0.15,
                color=SETPOINT_COLOR,
            )
            return SceneEntity(timestamp=timestamp(t), frame_id=MAP_NED, id=ident, arrows=[arrow])
        # bottom_follow (x: distance, m) and alvin_autopilot (data[0]: wanted range, m): the
        # wanted clearance, a line that far above the bottom under the vehicle.
        clearance = float(msg.vector.x) if kind == "bottom_follow" else float(msg.data[0])
        if self.pose is None or self.terrain is None or not math.isfinite(clearance):
            return None
        x, y, _ = self.pose.position
        half = 0.5 * self.hull.size[0] + 2.0
        points = []
        for xe in (x - half, x + half):
            bottom = self.terrain.depth_below(xe)
            if bottom is None:
                return None
            points.append(Point3(x=xe, y=y, z=bottom - clearance))
        line = LinePrimitive(
            type=LinePrimitiveLineType.LineStrip,
            pose=_pose(),
            thickness=0.05,
            points=points,
            color=SETPOINT_COLOR,
        )
        return SceneEntity(timestamp=timestamp(t), frame_id=MAP_NED, id=ident, lines=[line])

    # -- output ---------------------------------------------------------------------------

    def transforms(self) -> FrameTransforms | None:
        """The frames at the newest pose's stamp (None before the first state).

        ``map`` -> ``map_ned`` is fixed; ``map_ned`` -> ``base_link_frd`` has the position as
        its translation and the body's attitude in NED as its rotation.
        """
        if self.pose is None:
            return None
        stamp = timestamp(self.pose.t_ns)
        fixed = FrameTransform(
            timestamp=stamp,
            parent_frame_id=MAP,
            child_frame_id=MAP_NED,
            translation=Vector3(),
            rotation=_ENU_NED,
        )
        p = self.pose.position
        body = FrameTransform(
            timestamp=stamp,
            parent_frame_id=MAP_NED,
            child_frame_id=BASE,
            translation=Vector3(x=p[0], y=p[1], z=p[2]),
            rotation=_quaternion(self.pose.euler),
        )
        return FrameTransforms(transforms=[fixed, body])

    def scene(self, *, track: bool = True) -> SceneUpdate | None:
        """The vehicle's entities at the newest pose (None before the first state).

        Args:
            track: include the track. It is the one entity that grows (up to
                ``track_points`` points, ~30 B each), so callers send it less often; the app
                keeps an entity until a new one of its id comes.
        """
        if self.pose is None:
            return None
        stamp = timestamp(self.pose.t_ns)
        box = CubePrimitive(
            pose=_pose(self.hull.center),
            color=HULL_COLOR,
            size=Vector3(x=self.hull.size[0], y=self.hull.size[1], z=self.hull.size[2]),
        )
        entities = [
            SceneEntity(timestamp=stamp, frame_id=BASE, id="hull", frame_locked=True, cubes=[box]),
            SceneEntity(
                timestamp=stamp,
                frame_id=BASE,
                id="thrusters",
                frame_locked=True,
                arrows=self._arrows(),
            ),
        ]
        for name, (t, beam) in sorted(self.beams.items()):
            line = LinePrimitive(
                type=LinePrimitiveLineType.LineStrip,
                pose=_pose(),
                thickness=0.04,
                points=[_point(beam.start), _point(beam.end)],
                color=ECHO_COLOR if beam.echo else NO_ECHO_COLOR,
            )
            # Not frame-locked: drawn where the beam was at its ping (the transform at its stamp).
            entities.append(
                SceneEntity(timestamp=timestamp(t), frame_id=BASE, id=f"beam/{name}", lines=[line])
            )
        if track and len(self.track.points) >= 2:
            path = LinePrimitive(
                type=LinePrimitiveLineType.LineStrip,
                pose=_pose(),
                thickness=0.05,
                points=[_point(p) for p in self.track.points],
                color=TRACK_COLOR,
            )
            entities.append(
                SceneEntity(timestamp=stamp, frame_id=MAP_NED, id="track", lines=[path])
            )
        entities += [entity for _t, entity in self.setpoints.values()]
        if self.label:
            # Above the hull (FRD z is down), facing the camera, the size of the hull's height.
            above = (0.0, 0.0, -self.hull.size[2])
            size = 0.4 * self.hull.size[2]
            text = TextPrimitive(pose=_pose(above), billboard=True, font_size=size,
                                 color=LABEL_COLOR, text=self.label)  # fmt: skip
            entities.append(SceneEntity(timestamp=stamp, frame_id=BASE, id="supervisor",
                                        frame_locked=True, texts=[text]))  # fmt: skip
        return SceneUpdate(entities=entities)

    def _arrows(self) -> list[ArrowPrimitive]:
        assert self.pose is not None
        out = []
        for j, spec in enumerate(self.vehicle.thrusters):
            thrust = self.pose.thrust[j] if j < len(self.pose.thrust) else 0.0
            angle = self.pose.angle[j] if j < len(self.pose.angle) else 0.0
            arrow = thrust_arrow(spec, thrust, angle, self.params.arrow_length)
            if arrow is None or arrow.length <= 0.0:
                continue
            head = min(0.25 * arrow.length, 0.2)
            out.append(
                ArrowPrimitive(
                    pose=_pose(arrow.origin, _arrow_orientation(arrow.direction)),
                    shaft_length=arrow.length - head,
                    shaft_diameter=0.04,
                    head_length=head,
                    head_diameter=0.1,
                    color=THRUST_COLOR,
                )
            )
        return out

    def terrain_update(self, t_ns: int = 0) -> SceneUpdate | None:
        """The terrain surface in ``map_ned`` (None without a terrain)."""
        if self.terrain is None:
            return None
        mesh = terrain_mesh(self.terrain.points, self.params.terrain_half_width)
        triangles = TriangleListPrimitive(
            pose=_pose(),
            points=[_point(v) for v in mesh.vertices],
            indices=[int(i) for i in mesh.triangles.ravel()],
            color=TERRAIN_COLOR,
        )
        entity = SceneEntity(
            timestamp=timestamp(t_ns), frame_id=MAP_NED, id="terrain", triangles=[triangles]
        )
        return SceneUpdate(entities=[entity])
