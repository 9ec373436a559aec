"""Tests of the polyline bottom profile: intersections, depth, slope, clearance, files."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.terrain import (
    TERRAIN_DIR,
    ProfileTerrain,
    Terrain,
    dump_terrain,
    load_terrain,
    rough_profile,
    shipped_terrains,
)

# Hand-computed cases are exact up to float rounding.
TOL = 1e-9


def _ray(x: float, z: float, elevation_deg: float, y: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Origin and unit direction of a ray in the x-z plane at an elevation (positive up)."""
    a = math.radians(elevation_deg)
    return np.array([x, y, z]), np.array([math.cos(a), 0.0, -math.sin(a)])


def _must(value: float | None) -> float:
    """The value, failing the test if it is None."""
    assert value is not None
    return value


@pytest.fixture
def step() -> ProfileTerrain:
    """Flat at 30 m for x 0..50, a vertical wall up to 10 m at x = 50, flat to x = 100."""
    return ProfileTerrain([[0.0, 30.0], [50.0, 30.0], [50.0, 10.0], [100.0, 10.0]])


@pytest.fixture
def peak() -> ProfileTerrain:
    """A triangular peak: (0, 30) up to the apex (10, 20) and down to (20, 30)."""
    return ProfileTerrain([[0.0, 30.0], [10.0, 20.0], [20.0, 30.0]])


def test_is_a_terrain(step: ProfileTerrain) -> None:
    """ProfileTerrain satisfies the Terrain protocol."""
    assert isinstance(step, Terrain)


def test_down_beam_over_flat_reads_altitude(step: ProfileTerrain) -> None:
    """A straight-down beam at 12 m depth over the 30 m flat reads 18 m."""
    o, d = _ray(20.0, 12.0, -90.0)
    assert_allclose(_must(step.ray_range(o, d, 100.0)), 18.0, atol=TOL)


def test_forward_beam_hits_vertical_wall(step: ProfileTerrain) -> None:
    """A level beam at 20 m from x = 35 hits the wall at x = 50: range 15 m."""
    o, d = _ray(35.0, 20.0, 0.0)
    assert_allclose(_must(step.ray_range(o, d, 100.0)), 15.0, atol=TOL)


def test_backward_beam_from_plateau_misses_wall(step: ProfileTerrain) -> None:
    """On the plateau at 5 m depth, a level beam looking back passes over the wall's top."""
    o, d = _ray(70.0, 5.0, 180.0)
    assert step.ray_range(o, d, 200.0) is None


def test_slanted_beam_hits_wall(step: ProfileTerrain) -> None:
    """A beam 30 deg down from (40, 15) meets the wall at x = 50, z = 15 + 10 tan 30."""
    o, d = _ray(40.0, 15.0, -30.0)
    expected = 10.0 / math.cos(math.radians(30.0))
    assert_allclose(_must(step.ray_range(o, d, 100.0)), expected, atol=TOL)


def test_beam_along_y_is_scaled_to_3d(step: ProfileTerrain) -> None:
    """A beam 45 deg down in the y-z plane reads 18 m / cos 45 deg (3-D, not projected)."""
    o = np.array([20.0, 0.0, 12.0])
    d = np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0)
    assert_allclose(_must(step.ray_range(o, d, 100.0)), 18.0 * math.sqrt(2.0), atol=TOL)


def test_beam_only_along_y_finds_nothing(step: ProfileTerrain) -> None:
    """A level beam pointing east never leaves its x-z point, so it meets no extruded bottom."""
    o = np.array([20.0, 0.0, 12.0])
    assert step.ray_range(o, np.array([0.0, 1.0, 0.0]), 100.0) is None


def test_max_range_gives_none(step: ProfileTerrain) -> None:
    """The 18 m echo is missed with a 17.9 m range and found with 18.0 m."""
    o, d = _ray(20.0, 12.0, -90.0)
    assert step.ray_range(o, d, 17.9) is None
    assert_allclose(_must(step.ray_range(o, d, 18.0)), 18.0, atol=TOL)


def test_grazing_the_apex_counts(peak: ProfileTerrain) -> None:
    """A level beam at the apex depth touches the apex: range 10 m from x = 0."""
    o, d = _ray(0.0, 20.0, 0.0)
    assert_allclose(_must(peak.ray_range(o, d, 50.0)), 10.0, atol=TOL)


def test_passing_just_above_the_apex_misses(peak: ProfileTerrain) -> None:
    """A level beam 1 mm above the apex misses the peak."""
    o, d = _ray(0.0, 19.999, 0.0)
    assert peak.ray_range(o, d, 50.0) is None


def test_beam_along_a_segment_touches_its_first_point(peak: ProfileTerrain) -> None:
    """A beam laid along the rising flank from (-10, 40) first touches it at (0, 30)."""
    o, d = _ray(-10.0, 40.0, 45.0)
    assert_allclose(_must(peak.ray_range(o, d, 50.0)), 10.0 * math.sqrt(2.0), atol=TOL)


def test_vertical_beam_down_a_wall_face(step: ProfileTerrain) -> None:
    """A straight-down beam exactly at the wall's x reads the wall's top, 10 m below 0 m."""
    o, d = _ray(50.0, 0.0, -90.0)
    assert_allclose(_must(step.ray_range(o, d, 100.0)), 10.0, atol=TOL)


def test_ray_starting_below_surface_reads_zero(step: ProfileTerrain) -> None:
    """A beam whose origin is 1 m inside the ground reads 0 m, whichever way it looks."""
    for elevation in (-90.0, 0.0, 90.0, 180.0):
        o, d = _ray(20.0, 31.0, elevation)
        assert step.ray_range(o, d, 100.0) == 0.0


def test_ray_starting_on_surface_reads_zero(step: ProfileTerrain) -> None:
    """A beam from a point on the bottom looking down reads 0 m."""
    o, d = _ray(20.0, 30.0, -45.0)
    assert_allclose(_must(step.ray_range(o, d, 100.0)), 0.0, atol=TOL)


def test_upward_beam_finds_nothing(step: ProfileTerrain) -> None:
    """A beam looking straight up from the water meets no bottom."""
    o, d = _ray(20.0, 12.0, 90.0)
    assert step.ray_range(o, d, 100.0) is None


def test_outside_x_range_no_terrain(step: ProfileTerrain) -> None:
    """Beyond the profile's ends there is no bottom: None for beams and depth."""
    o, d = _ray(-5.0, 12.0, -90.0)
    assert step.ray_range(o, d, 100.0) is None
    assert step.depth_below(-5.0) is None
    assert step.depth_below(100.5) is None
    assert step.slope_at(100.5) is None


def test_ray_from_outside_reaches_profile(step: ProfileTerrain) -> None:
    """A level beam at 20 m from x = -10 runs over nothing, then hits the wall 60 m away."""
    o, d = _ray(-10.0, 20.0, 0.0)
    assert_allclose(_must(step.ray_range(o, d, 100.0)), 60.0, atol=TOL)


def test_depth_below_interpolates_and_takes_wall_top(
    peak: ProfileTerrain, step: ProfileTerrain
) -> None:
    """Depth is linear between vertices, the top at a wall's x."""
    assert_allclose(_must(peak.depth_below(5.0)), 25.0, atol=TOL)
    assert_allclose(_must(peak.depth_below(15.0)), 25.0, atol=TOL)
    assert step.depth_below(50.0) == 10.0
    assert step.depth_below(49.999) == 30.0


def test_slope_at(step: ProfileTerrain, peak: ProfileTerrain) -> None:
    """Slopes: 0 on flats, +90 at a climbing wall, +-45 on the peak's flanks (deg)."""
    assert step.slope_at(25.0) == 0.0
    assert step.slope_at(50.0) == 90.0
    assert step.slope_at(0.0) == 0.0
    assert_allclose(_must(peak.slope_at(5.0)), 45.0, atol=TOL)
    assert_allclose(_must(peak.slope_at(10.0)), -45.0, atol=TOL)  # the segment that starts there
    assert_allclose(_must(peak.slope_at(20.0)), -45.0, atol=TOL)  # the far end: last segment


def test_drop_slope_is_minus_90() -> None:
    """A sheer drop (z growing at one x) has slope -90 deg."""
    drop = ProfileTerrain([[0.0, 10.0], [5.0, 10.0], [5.0, 20.0], [9.0, 20.0]])
    assert drop.slope_at(5.0) == -90.0


def test_clearance_sign_and_value(step: ProfileTerrain) -> None:
    """Clearance is the shortest distance, negative inside the ground."""
    assert_allclose(step.clearance(np.array([20.0, 3.0, 25.0])), 5.0, atol=TOL)
    assert_allclose(step.clearance(np.array([48.0, 0.0, 25.0])), 2.0, atol=TOL)  # the wall
    assert_allclose(step.clearance(np.array([20.0, 0.0, 31.5])), -1.5, atol=TOL)
    assert_allclose(step.clearance(np.array([52.0, 0.0, 20.0])), -2.0, atol=TOL)  # in the step
    assert_allclose(step.clearance(np.array([47.0, 0.0, 6.0])), 5.0, atol=TOL)  # to the corner
    assert_allclose(step.clearance(np.array([-3.0, 0.0, 26.0])), 5.0, atol=TOL)  # off the end


def test_clearance_matches_brute_force() -> None:
    """The windowed clearance equals the minimum over all segments on a rough profile."""
    ter = load_terrain("alvin_rough")
    pts = ter.points
    rng = np.random.default_rng(3)
    for _ in range(200):
        p = np.array([rng.uniform(-20.0, 1220.0), 0.0, rng.uniform(40.0, 70.0)])
        a, e = pts[:-1], np.diff(pts, axis=0)
        w = p[[0, 2]] - a
        s = np.clip(np.sum(w * e, axis=1) / np.sum(e * e, axis=1), 0.0, 1.0)
        dist = float(np.min(np.hypot(*(w - s[:, None] * e).T)))
        assert_allclose(abs(ter.clearance(p)), dist, atol=1e-9)


def _brute_range(ter: ProfileTerrain, o: np.ndarray, d: np.ndarray, r: float) -> float | None:
    """Reference, written here: every segment against the ray, each a 2x2 solve of o + t d =
    P + s e for (t, s); the least t in [0, r] with s in [0, 1]. Rays parallel to a segment are
    left out (random beams are never exactly parallel)."""
    pts = ter.points
    p0, e = pts[:-1], np.diff(pts, axis=0)  # segment starts and edges, [x, z]
    m = np.empty((len(e), 2, 2))
    m[:, :, 0] = [d[0], d[2]]  # columns: d and -e
    m[:, :, 1] = -e
    ok = np.abs(np.linalg.det(m)) > 1e-12 * np.hypot(e[:, 0], e[:, 1])
    ts = np.linalg.solve(m[ok], (p0[ok] - o[[0, 2]])[:, :, None])[:, :, 0]
    eps = 1e-12  # s and t at the ends, as the vertices shared by two segments
    hit = (ts[:, 0] >= -eps) & (ts[:, 0] <= r) & (ts[:, 1] >= -eps) & (ts[:, 1] <= 1.0 + eps)
    return float(max(0.0, ts[hit, 0].min())) if hit.any() else None


@pytest.mark.parametrize("name", ["alvin_rough", "mixed", "step_up", "drop"])
def test_fast_scan_matches_brute_force(name: str) -> None:
    """Windowed early-exit ranges equal a brute force over every segment for 2000 random beams
    (1e-9 m)."""
    ter = load_terrain(name)
    x0, x1 = ter.x_range
    rng = np.random.default_rng(11)
    for _ in range(2000):
        x = rng.uniform(x0, x1)
        depth = ter.depth_below(x)
        assert depth is not None
        o, d = _ray(x, depth - rng.uniform(0.5, 25.0), rng.uniform(-180.0, 180.0))
        r = float(rng.choice([10.0, 33.0, 120.0]))
        fast, slow = ter.ray_range(o, d, r), _brute_range(ter, o, d, r)
        assert (fast is None) == (slow is None)
        if fast is not None and slow is not None:
            assert_allclose(fast, slow, atol=1e-9)
            # the contact point lies on the bottom
            hit = o + fast * d
            assert_allclose(ter.clearance(hit), 0.0, atol=1e-6)


def test_long_beam_uses_numpy_scan_and_agrees() -> None:
    """A 300 m level beam over alvin_rough (250 candidate segments) agrees with the loop and
    with the brute force."""
    ter = load_terrain("alvin_rough")
    o, d = _ray(100.0, 45.0, -5.0)
    via_numpy = ter.ray_range(o, d, 300.0)
    via_loop = ter._scan_loop(
        0, ter.segment_count, ox=100.0, oz=45.0, dx=float(d[0]), dz=float(d[2]), max_range=300.0
    )
    assert via_numpy is not None
    assert via_loop is not None
    assert_allclose(via_numpy, via_loop, atol=1e-9)
    assert_allclose(via_numpy, _must(_brute_range(ter, o, d, 300.0)), atol=1e-9)


@pytest.mark.parametrize(
    "points",
    [
        [[0.0, 1.0]],
        [[0.0, 1.0], [-1.0, 2.0]],
        [[0.0, 1.0], [0.0, 1.0]],
        [[0.0, 1.0], [1.0, float("nan")]],
        [[0.0, 1.0], [1.0, -2.0]],
        [[0.0, 1.0], [1.0]],
        [[0.0, 5.0], [0.0, 1.0], [0.0, 3.0]],
        [[0.0, "a"], [1.0, 2.0]],
    ],
)
def test_bad_points_rejected(points: list[list[float]]) -> None:
    """Too few, overhanging, repeated, non-finite, above-surface or malformed points fail."""
    with pytest.raises(ConfigError, match=r"points"):
        ProfileTerrain(points)


def test_shipped_terrains_load_with_their_lengths() -> None:
    """Every shipped file loads; RCV terrains are 100-300 m, ALVIN ones ~1200 m long."""
    names = shipped_terrains()
    assert set(names) >= {
        "flat",
        "gentle_slope",
        "wall",
        "step_up",
        "drop",
        "mixed",
        "alvin_flat",
        "alvin_ramps",
        "alvin_ridge",
        "alvin_rough",
    }
    for name in names:
        ter = load_terrain(name)
        length = ter.x_range[1] - ter.x_range[0]
        assert ter.description
        if name == "alvin_rough_level":  # 600 m of alvin_rough, then 400 m level
            assert length == pytest.approx(1000.0), name
        elif name.startswith("alvin_"):
            assert 1150.0 <= length <= 1250.0, name
        else:
            assert 100.0 <= length <= 300.0, name


def _slopes(name: str) -> np.ndarray:
    """Segment slopes of a shipped terrain, deg, positive rising."""
    p = load_terrain(name).points
    return np.degrees(np.arctan2(-np.diff(p[:, 1]), np.diff(p[:, 0])))


def test_shipped_terrain_types() -> None:
    """Each shipped terrain has the slope types its name promises (report ch. 6.2)."""
    flat = _slopes("flat")
    assert_allclose(flat, 0.0, atol=TOL)
    gentle = _slopes("gentle_slope")
    assert np.all(np.abs(gentle) <= 30.0 + 0.01)
    assert {10, -20, 30, -15} <= set(np.round(gentle).astype(int).tolist())
    wall = _slopes("wall")
    assert np.any((wall >= 60.0) & (wall <= 80.0))
    step_up = _slopes("step_up")
    assert 90.0 in step_up.tolist()
    assert np.any((step_up > 10.0) & (step_up < 45.0))
    drop = _slopes("drop")
    assert np.all(drop <= 0.0)
    assert np.any(drop < -45.0)
    mixed = _slopes("mixed")
    assert np.any(mixed > 45.0)
    assert np.any(mixed < -45.0)
    assert np.any(np.abs(mixed) < 45.0)
    for name in ("alvin_flat", "alvin_ramps", "alvin_ridge", "alvin_rough"):
        assert np.all(np.abs(_slopes(name)) <= 25.0 + 0.01), name


def test_alvin_rough_file_is_reproducible(tmp_path: Path) -> None:
    """The committed alvin_rough.yaml is what its documented generator call writes."""
    pts = rough_profile(1200.0, 1.2, 60.0, 3.0, 25.0, rng=np.random.default_rng(1982))
    assert pts.shape == (1001, 2)
    out = tmp_path / "rough.yaml"
    dump_terrain(pts, out, description="x")
    assert_allclose(load_terrain(out).points, load_terrain("alvin_rough").points, atol=0.0)


def test_rough_profile_statistics() -> None:
    """Over a long profile the heights have the asked std (10%) and mean (0.3 m)."""
    pts = rough_profile(100000.0, 2.0, 500.0, 4.0, 20.0, rng=np.random.default_rng(5))
    assert_allclose(np.std(pts[:, 1]), 4.0, rtol=0.1)
    assert_allclose(np.mean(pts[:, 1]), 500.0, atol=0.3)


def test_dump_load_roundtrip(tmp_path: Path) -> None:
    """A profile written by dump_terrain loads back equal (to the written mm)."""
    pts = np.array([[0.0, 10.0], [5.5, 12.25], [5.5, 8.0], [20.0, 8.0]])
    out = tmp_path / "t.yaml"
    dump_terrain(pts, out, description='say "hi"', header="line one\nline two")
    back = load_terrain(out)
    assert_allclose(back.points, pts, atol=0.0)
    assert back.description == 'say "hi"'


def test_unknown_name_lists_shipped() -> None:
    """An unknown terrain name fails naming the field, the value and the shipped names."""
    with pytest.raises(ConfigError, match=r"terrain: unknown terrain; shipped: .*wall.*'nowhere'"):
        load_terrain("nowhere")


def test_missing_file_is_config_error(tmp_path: Path) -> None:
    """An unreadable path is a ConfigError naming the terrain file."""
    with pytest.raises(ConfigError, match=r"terrain file: cannot read"):
        load_terrain(tmp_path / "absent.yaml")


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("description: x\n", r"points: is required"),
        ("points: 3\n", r"points: must be a list .*got 3"),
        ("points: [[0, 1]]\n", r"points: must have at least 2 points"),
        ("points: [[0, 1], [1, x]]\n", r"points\[1\]\.z: must be a number \(got 'x'\)"),
        ("points: [[0, 1], [1, .nan]]\n", r"points\[1\]\.z: must be finite"),
        ("points: [[0, 1], [1, 2, 3]]\n", r"points\[1\]: must be a pair"),
        ("points: [[0, 1], [-1, 2]]\n", r"points\[1\]\.x: must be >= the previous x 0 .*got -1"),
        ("points: [[0, 1], [1, 2]]\ncolour: red\n", r"colour: unknown field"),
        ("points: [[0, 1], [1, 2]]\ndescription: [1]\n", r"description: must be a string"),
        ("points: [[0, 1], [1, 2]\n", r"terrain file: .* is not valid YAML"),
        ("- 1\n", r"terrain file: .* must hold a mapping"),
    ],
)
def test_bad_file_fields(tmp_path: Path, text: str, pattern: str) -> None:
    """Each bad field is a ConfigError naming the file, the field and the value."""
    path = tmp_path / "bad.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError, match=pattern) as info:
        load_terrain(path)
    assert str(path) in str(info.value) or info.value.field == "terrain file"


def test_terrain_dir_is_next_to_module() -> None:
    """Shipped names resolve inside the package's data/terrains."""
    assert (TERRAIN_DIR / "flat.yaml").is_file()
    assert TERRAIN_DIR.parts[-3:] == ("uv_sim_node", "data", "terrains")


def test_environment_cores_do_not_import_rclpy() -> None:
    """Importing the environment cores in a fresh interpreter loads no rclpy."""
    modules = ["terrain", "sonar", "current", "disturbance", "link_model"]
    code = (
        "import sys\n"
        + "".join(f"import uv_sim_node.core.{m}\n" for m in modules)
        + "sys.exit(1 if 'rclpy' in sys.modules else 0)\n"
    )
    root = Path(__file__).resolve().parents[3]
    env = {**os.environ, "PYTHONPATH": str(root / "uv_sim_node")}
    done = subprocess.run([sys.executable, "-c", code], env=env, check=False, timeout=120)
    assert done.returncode == 0
