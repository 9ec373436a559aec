"""two_view geometry against hand-computed cases: windows, hull to scale, beams, clipping."""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.sonar import measure
from uv_sim_node.core.terrain import ProfileTerrain, load_terrain
from uv_sim_node.core.two_view import (
    CLOSE_ASPECT,
    CLOSE_WIDTH,
    FAR_WIDTH,
    Window,
    clip_polyline,
    clip_segment,
    far_window,
    frame_times,
    hull_outline,
    make_frame,
    sonar_beams,
    vehicle_dimensions,
    vehicle_outline,
)
from uv_sim_node.core.vehicle import load_vehicle

ALVIN = load_vehicle("alvin")
FLAT_80 = ProfileTerrain([[0.0, 80.0], [2000.0, 80.0]])


def _state(x: float, z: float, theta: float = 0.0) -> np.ndarray:
    return np.array([x, 0.0, z, 0.0, theta, 0.0, 0, 0, 0, 0, 0, 0], dtype=np.float64)


def test_report_widths() -> None:
    """200 ft close-up and 4000 ft far view (report ch. 7, GRAPHICS)."""
    assert pytest.approx(60.96) == CLOSE_WIDTH
    assert pytest.approx(1219.2) == FAR_WIDTH


def test_close_window_follows_the_vehicle() -> None:
    """Centred on the vehicle in every frame; moving 25 m moves the window 25 m."""
    far = Window(0.0, 1219.2, 0.0, 100.0)
    a = make_frame(0.0, _state(400.0, 68.0), ALVIN, FLAT_80, far)
    b = make_frame(10.0, _state(425.0, 60.0, 0.1), ALVIN, FLAT_80, far)
    for frame, (x, z) in ((a, (400.0, 68.0)), (b, (425.0, 60.0))):
        w = frame.close
        assert 0.5 * (w.x0 + w.x1) == pytest.approx(x)
        assert 0.5 * (w.z0 + w.z1) == pytest.approx(z)
        assert w.width == pytest.approx(CLOSE_WIDTH)
        assert w.height == pytest.approx(CLOSE_WIDTH * CLOSE_ASPECT)
    assert b.close.x0 - a.close.x0 == pytest.approx(25.0)
    assert a.far == b.far == far  # the far camera does not move


def test_far_window_of_an_alvin_terrain_is_fixed_and_holds_the_ridge() -> None:
    """Over alvin_ridge (1220 m) the far view starts at the terrain, 1219.2 m wide, and shows
    the crest (30.655 m) and the flats (80 m) with the track inside."""
    ridge = load_terrain("alvin_ridge")
    track_x = np.array([390.0, 400.0, 520.0])
    track_z = np.array([68.0, 60.0, 20.0])
    w = far_window(ridge, track_x, track_z)
    assert w.x0 == pytest.approx(0.0)
    assert w.width == pytest.approx(FAR_WIDTH)
    assert w.z0 < 20.0
    assert w.z1 > 80.0
    for x, z in zip(track_x, track_z, strict=True):
        assert w.contains(float(x), float(z))


def test_far_window_grows_for_a_long_track() -> None:
    """A track longer than 1219 m still fits, with a margin on both sides."""
    w = far_window(None, np.array([0.0, 2000.0]), np.array([10.0, 10.0]))
    assert w.x0 == pytest.approx(-100.0)  # 5 % of the track's length on each side
    assert w.x1 == pytest.approx(2100.0)
    assert w.z0 < 10.0 < w.z1
    # The shipped ALVIN run's whole track (x 10 -> 1189 m) fits the report's 4000 ft from the
    # terrain's start: the far view stays 1219.2 m wide.
    ridge = load_terrain("alvin_ridge")
    w = far_window(ridge, np.array([10.0, 1189.0]), np.array([71.8, 40.0]))
    assert w.x0 == 0.0
    assert w.width == pytest.approx(FAR_WIDTH)


def test_beam_ends_at_the_sonar_hit_point() -> None:
    """ALVIN level at 68 m over a flat bottom at 80 m: the bow sonar (mount x 3.2 m, z 0.8 m)
    at -45 deg travels 11.2 m down and 11.2 m forward: the echo at (x + 14.4, 80)."""
    x = 400.0
    beams = sonar_beams(FLAT_80, ALVIN, _state(x, 68.0)[:3], np.zeros(3))
    assert [b.name for b in beams] == ["sweep", "track"]
    for beam in beams:
        assert beam.hit
        assert_allclose(beam.start, (x + 3.2, 68.8), atol=1e-9)
        assert_allclose(beam.end, (x + 3.2 + 11.2, 80.0), atol=1e-6)
        assert beam.range == pytest.approx(11.2 * math.sqrt(2.0))


def test_beam_at_a_commanded_angle_and_pitch_agrees_with_measure() -> None:
    """Pitched 10 deg nose-up, beams at -90 and -60 deg: the drawn end lies on the bottom, at the
    range the simulator's own sonar model reads."""
    euler = np.array([0.0, math.radians(10.0), 0.0])
    pos = np.array([400.0, 0.0, 68.0])
    beams = sonar_beams(FLAT_80, ALVIN, pos, euler, angles=[-math.pi / 2, math.radians(-60.0)])
    for beam, spec, angle in zip(
        beams, ALVIN.sonars, (-math.pi / 2, math.radians(-60.0)), strict=True
    ):
        reading = measure(FLAT_80, pos, euler, spec, angle=angle)
        assert beam.hit
        assert beam.range == pytest.approx(reading.range)
        assert beam.end[1] == pytest.approx(80.0)
        assert beam.angle == pytest.approx(angle)
        length = math.hypot(beam.end[0] - beam.start[0], beam.end[1] - beam.start[1])
        assert length == pytest.approx(reading.range)  # the beam lies in the x-z plane
    # Straight down in the body, 10 deg nose-up: the belly faces forward, so the beam leans
    # 10 deg forward of the vertical (R [0, 0, 1] = [sin theta, 0, cos theta]).
    down = beams[0]
    lean = math.atan2(down.end[0] - down.start[0], down.end[1] - down.start[1])
    assert lean == pytest.approx(math.radians(10.0))


def test_beam_without_echo_runs_to_max_range() -> None:
    """70 m above the bottom the 45 deg beam (needs 98 m) finds nothing: 33 m long, no hit."""
    pos = np.array([400.0, 0.0, 10.0])
    (beam, _) = sonar_beams(FLAT_80, ALVIN, pos, np.zeros(3))
    assert not beam.hit
    assert beam.range == pytest.approx(33.0)
    d = 33.0 / math.sqrt(2.0)
    assert_allclose(beam.end, (400.0 + 3.2 + d, 10.8 + d), atol=1e-9)
    (free, _) = sonar_beams(None, ALVIN, pos, np.zeros(3))  # no terrain at all
    assert not free.hit
    assert free.end == pytest.approx(beam.end)


def test_outline_is_to_scale() -> None:
    """ALVIN is drawn 7.01 m long (23 ft) and 2.59 m high; at zero pitch the outline spans
    exactly its length, and a pitch is a rigid rotation that lifts the bow."""
    length, height = vehicle_dimensions(ALVIN)
    assert length == pytest.approx(7.0104)
    assert height == pytest.approx(2.5908)
    body = hull_outline(length, height)
    assert np.ptp(body[:, 0]) == pytest.approx(length)
    assert np.ptp(body[:, 1]) == pytest.approx(height)
    assert_allclose(body[0], body[-1])  # closed
    level = vehicle_outline(np.array([100.0, 0.0, 50.0]), np.zeros(3), length, height)
    assert np.ptp(level[:, 0]) == pytest.approx(length)
    assert level[:-1, 0].mean() == pytest.approx(100.0, abs=1e-9)  # centred on the body origin
    theta = math.radians(30.0)
    pitched = vehicle_outline(
        np.array([100.0, 0.0, 50.0]), np.array([0.0, theta, 0.0]), length, height
    )
    # The bow (body x = L/2, z = 0) rises: x = L/2 cos, depth 50 - L/2 sin.
    assert_allclose(
        pitched[0], (100.0 + 0.5 * length * math.cos(theta), 50.0 - 0.5 * length * math.sin(theta))
    )
    d_level = np.linalg.norm(level[:, None, :] - level[None, :, :], axis=2)
    d_pitched = np.linalg.norm(pitched[:, None, :] - pitched[None, :, :], axis=2)
    assert_allclose(d_pitched, d_level, atol=1e-9)


def test_dimensions_of_a_vehicle_without_them() -> None:
    """Without a known size, the thrusters' and sonars' mounts give it: ALVIN's stern prop at
    x = -3.5 m makes 7.0 m, the control props at y = +-1.6 m make 3.2 m; the file's
    ``dimensions`` (length, width, height) win."""
    assert vehicle_dimensions(ALVIN) == pytest.approx((7.0104, 2.5908))  # alvin.yaml
    other = dataclasses.replace(ALVIN, name="unknown", dimensions=None)
    assert vehicle_dimensions(other) == pytest.approx((7.0, 3.2))
    sized = dataclasses.replace(ALVIN, dimensions=(5.0, 1.0, 2.0))
    assert vehicle_dimensions(sized) == (5.0, 2.0)


def test_clip_polyline_by_hand() -> None:
    """A tent (0,0)-(10,10)-(20,0) in x 5..15: the piece (5,5)-(10,10)-(15,5); a W shape
    that leaves the window in the middle gives two pieces."""
    w = Window(5.0, 15.0, 0.0, 20.0)
    (piece,) = clip_polyline(np.array([[0.0, 0.0], [10.0, 10.0], [20.0, 0.0]]), w)
    assert_allclose(piece, [[5.0, 5.0], [10.0, 10.0], [15.0, 5.0]])
    low = Window(0.0, 40.0, 5.0, 20.0)  # cuts off what is shallower than 5 m
    pieces = clip_polyline(np.array([[0.0, 10.0], [10.0, 0.0], [20.0, 10.0]]), low)
    assert len(pieces) == 2
    assert_allclose(pieces[0], [[0.0, 10.0], [5.0, 5.0]])
    assert_allclose(pieces[1], [[15.0, 5.0], [20.0, 10.0]])
    assert clip_segment((0.0, 30.0), (40.0, 30.0), low) is None
    assert clip_polyline(np.array([[50.0, 0.0], [60.0, 0.0]]), low) == []


def test_frame_clips_the_terrain_to_the_close_window() -> None:
    """The close-up shows exactly the 61 m of bottom under the window (flat: one segment)."""
    far = Window(0.0, 1219.2, 0.0, 100.0)
    frame = make_frame(0.0, _state(400.0, 68.0), ALVIN, FLAT_80, far)
    (piece,) = frame.close_terrain
    assert_allclose(piece, [[frame.close.x0, 80.0], [frame.close.x1, 80.0]])
    deep = make_frame(0.0, _state(400.0, 30.0), ALVIN, FLAT_80, far)
    assert deep.close_terrain == ()  # 50 m above the bottom: out of the close-up


def test_frame_times() -> None:
    """From the start every interval, the last one not past the end."""
    assert_allclose(frame_times(0.0, 10.0, 1.0), np.arange(11.0))
    assert_allclose(frame_times(0.0, 10.0, 3.0), [0.0, 3.0, 6.0, 9.0])
    assert_allclose(frame_times(0.0, 0.5, 3.0), [0.0])
    with pytest.raises(ConfigError, match=r"^every: must be finite and > 0 s \(got 0\.0\)$"):
        frame_times(0.0, 1.0, 0.0)


def test_picture_cores_import_neither_rclpy_nor_matplotlib() -> None:
    """run_data and two_view (and reading a CSV) stay plain: no rclpy, no matplotlib, and no
    rosbags until a bag is read."""
    code = (
        "import sys\n"
        "import uv_sim_node.core.run_data, uv_sim_node.core.two_view\n"
        "bad = [m for m in ('rclpy', 'matplotlib', 'rosbags') if m in sys.modules]\n"
        "sys.exit(', '.join(bad) if bad else 0)\n"
    )
    root = Path(__file__).resolve().parents[3]
    env = {**os.environ, "PYTHONPATH": str(root / "uv_sim_node")}
    done = subprocess.run(
        [sys.executable, "-c", code], env=env, check=False, timeout=120, capture_output=True
    )
    assert done.returncode == 0, done.stderr
