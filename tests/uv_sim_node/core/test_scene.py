"""The view's scene geometry and its Foxglove messages, against independent computations."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
import yaml
from foxglove.messages import FrameTransforms, SceneUpdate
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from tests.foxglove_proto import decode, read_descriptor_set, stamp_ns
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.foxglove_view import ViewModel
from uv_sim_node.core.scene import SceneParams, Track, beam_line, terrain_mesh, thrust_arrow
from uv_sim_node.core.terrain import load_terrain
from uv_sim_node.core.vehicle import load_vehicle

DATA = Path(__file__).resolve().parents[3] / "uv_sim_node" / "uv_sim_node" / "data"


def _file(kind: str, name: str) -> dict[str, Any]:
    data: dict[str, Any] = yaml.safe_load((DATA / kind / f"{name}.yaml").read_text())
    return data


def _stamp(t_ns: int) -> SimpleNamespace:
    return SimpleNamespace(sec=t_ns // 10**9, nanosec=t_ns % 10**9)


def _state(t_ns: int, position: list[float], euler: list[float], thrust: list[float]) -> Any:
    return SimpleNamespace(header=SimpleNamespace(stamp=_stamp(t_ns)), position=position,
                           euler=euler, thrust=thrust, angle=[0.0] * len(thrust))  # fmt: skip


@pytest.mark.parametrize("name", ["step_up", "wall", "alvin_ramps"])
def test_terrain_mesh_vertices_are_the_terrain_files(name: str) -> None:
    """Each profile vertex of the file appears once on each edge of the strip, y = -w and +w."""
    points = np.array(_file("terrains", name)["points"], dtype=float)
    mesh = terrain_mesh(load_terrain(name).points, 7.5)
    assert_allclose(mesh.vertices[0::2][:, [0, 2]], points, rtol=0, atol=1e-12)
    assert_allclose(mesh.vertices[1::2][:, [0, 2]], points, rtol=0, atol=1e-12)
    assert_allclose(mesh.vertices[0::2, 1], -7.5)
    assert_allclose(mesh.vertices[1::2, 1], 7.5)
    # Two triangles per segment, which together cover the segment's quad exactly.
    assert mesh.triangles.shape == (2 * (len(points) - 1), 3)
    for k in range(len(points) - 1):
        quad = {2 * k, 2 * k + 1, 2 * k + 2, 2 * k + 3}
        first, second = set(mesh.triangles[k]), set(mesh.triangles[len(points) - 1 + k])
        assert first | second == quad
        assert len(first & second) == 2


def test_terrain_mesh_refuses_bad_input() -> None:
    """A width <= 0 or a single point is one error naming the field."""
    with pytest.raises(ConfigError, match="terrain_half_width"):
        terrain_mesh(np.array([[0.0, 1.0], [1.0, 1.0]]), 0.0)
    with pytest.raises(ConfigError, match="points"):
        terrain_mesh(np.array([[0.0, 1.0]]), 1.0)
    with pytest.raises(ConfigError, match="track_points"):
        SceneParams(track_points=1)


def test_thrust_arrow_level_sign_and_steering() -> None:
    """Level = thrust / limit of its sign; reverse points back; steering turns the arrow by
    the angle about the thruster's axis (scipy's rotation as the reference)."""
    rcv = load_vehicle("rcv150")
    aft = rcv.thrusters[0]
    fwd = thrust_arrow(aft, 0.5 * aft.max_forward, 0.0, 2.0)
    rev = thrust_arrow(aft, -0.25 * aft.max_reverse, 0.0, 2.0)
    assert fwd is not None
    assert rev is not None
    assert fwd.level == pytest.approx(0.5)
    assert fwd.length == pytest.approx(1.0)
    assert rev.level == pytest.approx(-0.25)
    assert rev.length == pytest.approx(0.5)
    assert_allclose(fwd.direction, aft.direction)
    assert_allclose(rev.direction, -np.array(aft.direction))
    assert fwd.origin == aft.position
    saturated = thrust_arrow(aft, 10 * aft.max_forward, 0.0, 2.0)
    assert saturated is not None
    assert saturated.level == 1.0
    alvin = load_vehicle("alvin")
    steered = next(t for t in alvin.thrusters if t.steering is not None)
    assert steered.steering is not None
    arrow = thrust_arrow(steered, steered.max_forward, 0.3, 1.0)
    assert arrow is not None
    expected = Rotation.from_rotvec(0.3 * np.array(steered.steering.axis)).apply(steered.direction)
    assert_allclose(arrow.direction, expected, atol=1e-12)
    mdl6 = load_vehicle("mdl6")
    assert all(thrust_arrow(t, 1.0, 0.0, 1.0) is None for t in mdl6.thrusters if t.ideal)


def test_beam_ends_on_the_bottom_at_the_reported_range() -> None:
    """A beam drawn for the range the sonar model reports ends on the terrain (world frame:
    the pose's rotation applied by scipy), and runs to max range without an echo."""
    from uv_sim_node.core.sonar import measure  # noqa: PLC0415

    rcv = load_vehicle("rcv150")
    terrain = load_terrain("gentle_slope")
    position = np.array([60.0, 0.0, 20.0])
    euler = np.array([0.02, 0.1, 0.4])
    rot = Rotation.from_euler("ZYX", euler[::-1])
    for spec in rcv.sonars:
        reading = measure(terrain, position, euler, spec)
        reported = reading.range if reading.valid else math.inf
        beam = beam_line(spec, reported)
        start = position + rot.apply(beam.start)
        end = position + rot.apply(beam.end)
        assert_allclose(start, position + rot.apply(spec.position), atol=1e-12)
        if reading.valid:
            assert beam.echo
            assert np.linalg.norm(end - start) == pytest.approx(reading.range, abs=1e-9)
            bottom = terrain.depth_below(float(end[0]))
            assert bottom is not None
            assert end[2] == pytest.approx(bottom, abs=1e-6)
        else:
            assert not beam.echo
            assert np.linalg.norm(end - start) == pytest.approx(spec.max_range)
    down = next(s for s in rcv.sonars if s.pitch < -1.0)
    assert not beam_line(down, math.inf).echo
    assert not beam_line(down, math.nan).echo


def test_track_keeps_spacing_and_stays_bounded() -> None:
    """Points closer than the spacing are skipped; the count never passes the limit; the
    newest point is always the last one kept."""
    track = Track(spacing=1.0, limit=50)
    assert track.add(0.0, 0.0, 0.0)
    assert not track.add(0.5, 0.0, 0.0)
    for i in range(1, 400):
        track.add(float(i), 0.0, 0.0)
        assert len(track.points) <= 50
    assert track.points[0] == (0.0, 0.0, 0.0)
    assert track.points[-1] == (399.0, 0.0, 0.0)
    xs = [p[0] for p in track.points]
    assert xs == sorted(xs)


def _decode(schema_of: Any, message: Any) -> dict[str, Any]:
    schema = schema_of.get_schema()
    return decode(read_descriptor_set(schema.data), schema.name, message.encode())


def test_view_model_messages_decode_to_the_pose_hull_and_beams() -> None:
    """The encoded FrameTransforms carry /sim/state's pose at its stamp (rotation checked
    against scipy's zyx rotation), the hull box is the vehicle file's dimensions, ids persist
    between updates, and map -> map_ned turns NED's down into map's -z."""
    vehicle = load_vehicle("rcv150")
    model = ViewModel(vehicle, load_terrain("gentle_slope"))
    euler = [0.05, -0.2, 1.0]
    model.feed("/sim/state", _state(1_250_000_000, [60.0, 1.0, 20.0], euler, [700.0, 0, 0, 0]))
    sonar = SimpleNamespace(header=SimpleNamespace(stamp=_stamp(1_200_000_000)), range=3.5)
    model.feed("/vehicle/sonar/C", sonar)
    tf = model.transforms()
    assert tf is not None
    fixed, body = _decode(FrameTransforms, tf)["transforms"]
    assert (fixed["parent_frame_id"], fixed["child_frame_id"]) == ("map", "map_ned")
    q = fixed["rotation"]
    down = Rotation.from_quat([q.get("x", 0), q.get("y", 0), q.get("z", 0), q.get("w", 0)])
    assert_allclose(down.apply([0.0, 0.0, 1.0]), [0.0, 0.0, -1.0], atol=1e-12)
    assert_allclose(down.apply([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], atol=1e-12)  # north
    assert (body["parent_frame_id"], body["child_frame_id"]) == ("map_ned", "base_link_frd")
    assert stamp_ns(body) == 1_250_000_000
    t = body["translation"]
    assert (t.get("x", 0.0), t.get("y", 0.0), t.get("z", 0.0)) == (60.0, 1.0, 20.0)
    r = body["rotation"]
    quat = [r.get("x", 0.0), r.get("y", 0.0), r.get("z", 0.0), r.get("w", 0.0)]
    expected = Rotation.from_euler("ZYX", euler[::-1]).as_matrix()
    assert_allclose(Rotation.from_quat(quat).as_matrix(), expected, atol=1e-12)

    update = model.scene()
    assert update is not None
    entities = {e["id"]: e for e in _decode(SceneUpdate, update)["entities"]}
    size = entities["hull"]["cubes"][0]["size"]
    assert [size["x"], size["y"], size["z"]] == _file("vehicles", "rcv150")["dimensions"]
    assert entities["hull"]["frame_id"] == "base_link_frd"
    assert entities["hull"]["frame_locked"]
    beam = entities["beam/C"]
    assert stamp_ns(beam) == 1_200_000_000
    _start, end = beam["lines"][0]["points"]
    c = next(s for s in vehicle.sonars if s.name == "C")
    assert_allclose([end.get("x", 0), end.get("y", 0), end.get("z", 0)],
                    [c.position[0], c.position[1], c.position[2] + 3.5], atol=1e-6)  # fmt: skip
    arrows = entities["thrusters"]["arrows"]
    assert len(arrows) == 1  # only the thruster with thrust
    head, shaft = arrows[0]["head_length"], arrows[0]["shaft_length"]
    assert head + shaft == pytest.approx(700.0 / vehicle.thrusters[0].max_forward)
    model.feed("/sim/state", _state(1_270_000_000, [61.0, 1.0, 20.0], euler, [0.0] * 4))
    again = model.scene()
    assert again is not None
    assert {e["id"] for e in _decode(SceneUpdate, again)["entities"]} == set(entities) | {"track"}
    without = model.scene(track=False)
    assert without is not None
    assert {e["id"] for e in _decode(SceneUpdate, without)["entities"]} == set(entities)


def test_terrain_update_is_the_terrain_file() -> None:
    """The terrain entity's vertices are the terrain file's, extruded across y."""
    model = ViewModel(load_vehicle("rcv150"), load_terrain("step_up"))
    update = model.terrain_update()
    assert update is not None
    (entity,) = _decode(SceneUpdate, update)["entities"]
    assert entity["id"] == "terrain"
    assert entity["frame_id"] == "map_ned"
    pts = entity["triangles"][0]["points"]
    xz = [[p.get("x", 0.0), p.get("z", 0.0)] for p in pts[0::2]]
    assert_allclose(xz, _file("terrains", "step_up")["points"], atol=1e-12)
    assert ViewModel(load_vehicle("rcv150"), None).terrain_update() is None


def test_set_point_markers_sit_where_the_set_points_say() -> None:
    """A position set point is a sphere at the point; a bottom-following distance and an
    ALVIN wanted range are a line that far above the bottom under the vehicle (the terrain
    file's depth there); an attitude set point an arrow at the vehicle along that attitude."""
    model = ViewModel(load_vehicle("rcv150"), load_terrain("gentle_slope"))
    model.feed("/sim/state", _state(2_000_000_000, [60.0, 1.0, 20.0], [0.0, 0.0, 0.0], [0.0] * 4))
    header = SimpleNamespace(stamp=_stamp(2_000_000_000))
    point = SimpleNamespace(x=70.0, y=-2.0, z=15.0)
    model.feed("/surface/position/setpoint", SimpleNamespace(header=header, point=point))
    vector = SimpleNamespace(x=3.0, y=0.5, z=0.0)
    model.feed("/surface/bottom_follow/setpoint", SimpleNamespace(header=header, vector=vector))
    model.feed("/surface/alvin_autopilot/setpoint", SimpleNamespace(data=[10.0, 0.5]))
    attitude = SimpleNamespace(x=0.0, y=0.0, z=0.5)
    model.feed("/surface/orientation/setpoint", SimpleNamespace(header=header, vector=attitude))
    update = model.scene()
    assert update is not None
    entities = {e["id"]: e for e in _decode(SceneUpdate, update)["entities"]}
    sphere = entities["setpoint/position"]["spheres"][0]["pose"]["position"]
    assert [sphere.get(k, 0.0) for k in "xyz"] == [70.0, -2.0, 15.0]
    points = np.array(_file("terrains", "gentle_slope")["points"], dtype=float)
    for kind, wanted in (("bottom_follow", 3.0), ("alvin_autopilot", 10.0)):
        entity = entities[f"setpoint/{kind}"]
        assert entity["frame_id"] == "map_ned"
        for p in entity["lines"][0]["points"]:
            bottom = float(np.interp(p["x"], points[:, 0], points[:, 1]))
            assert p["z"] == pytest.approx(bottom - wanted, abs=1e-9)
            assert p["y"] == 1.0
    arrow = entities["setpoint/orientation"]["arrows"][0]["pose"]
    q = arrow["orientation"]
    heading = Rotation.from_quat([q.get(k, 0.0) for k in "xyzw"]).apply([1.0, 0.0, 0.0])
    assert_allclose(heading, [math.cos(0.5), math.sin(0.5), 0.0], atol=1e-12)
    assert [arrow["position"].get(k, 0.0) for k in "xyz"] == [60.0, 1.0, 20.0]


def test_a_steered_beam_is_drawn_at_its_pings_angle() -> None:
    """ALVIN's steerable sonars: the beam leaves the mount at the ping's angle (nose-up, FRD z
    down) to the reported range when valid, to max range when not."""
    vehicle = load_vehicle("alvin")
    model = ViewModel(vehicle, load_terrain("alvin_flat"))
    model.feed("/sim/state", _state(1_000_000_000, [10.0, 0.0, 30.0], [0.0, 0.0, 0.0], [0.0] * 3))
    sweep = next(s for s in vehicle.sonars if s.steerable)
    header = SimpleNamespace(stamp=_stamp(1_000_000_000))
    for valid, reported, length in ((True, 12.0, 12.0), (False, sweep.max_range, sweep.max_range)):
        ping = SimpleNamespace(header=header, sonar=sweep.name, angle=-1.0, range=reported,
                               max_range=sweep.max_range, valid=valid, trusted=True)  # fmt: skip
        model.feed(f"/vehicle/sonar_ping/{sweep.name}", ping)
        update = model.scene()
        assert update is not None
        entities = {e["id"]: e for e in _decode(SceneUpdate, update)["entities"]}
        start, end = (
            np.array([p.get(k, 0.0) for k in "xyz"])
            for p in entities[f"beam/{sweep.name}"]["lines"][0]["points"]
        )
        assert_allclose(start, sweep.position, atol=1e-12)
        assert_allclose(end - start, length * np.array([math.cos(-1.0), 0.0, math.sin(1.0)]),
                        atol=1e-9)  # fmt: skip


def test_the_supervisors_state_is_a_label_above_the_hull() -> None:
    """The mode, the fallback's reason and a lost link, in a text that follows the hull."""
    model = ViewModel(load_vehicle("rcv150"), None)
    model.feed("/sim/state", _state(0, [0.0, 0.0, 5.0], [0.0, 0.0, 0.0], [0.0] * 4))
    status = SimpleNamespace(mode="manual", last_fallback_reason="link lost", link_ok=False)
    model.feed("/surface/supervisor/status", status)
    update = model.scene()
    assert update is not None
    entities = {e["id"]: e for e in _decode(SceneUpdate, update)["entities"]}
    label = entities["supervisor"]
    assert label["frame_id"] == "base_link_frd"
    assert label["frame_locked"]
    assert label["texts"][0]["text"] == "manual (fallback: link lost) link down"
    assert label["texts"][0]["pose"]["position"]["z"] < 0.0  # above the hull: FRD z is down
