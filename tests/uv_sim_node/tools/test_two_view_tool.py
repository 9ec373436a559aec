"""two_view: frames and the GIF of a real ALVIN batch run; the close-up follows, the far view
stays; options and refusals."""

from __future__ import annotations

import itertools
import math
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tests.uv_sim_node.pictures_data import ALVIN_SCENARIO, alvin_csv, graph_bag
from uv_sim_node.core.run_data import load_run
from uv_sim_node.core.vehicle import load_vehicle
from uv_sim_node.tools import two_view

SIZE = (int(two_view.SIZE[0] * two_view.DPI), int(two_view.SIZE[1] * two_view.DPI))
ORANGE = np.array([255, 165, 0])  # the hull's fill
WATER = np.array([0xDB, 0xE9, 0xF6])  # the views' background


def _pixels(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), dtype=np.int16)


@pytest.fixture(scope="module")
def frames(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[Path], Path]:
    """The ALVIN open-loop run (40 s, batch) drawn every 5 s: 9 PNG frames and the GIF."""
    base = tmp_path_factory.mktemp("two_view")
    csv_path = alvin_csv(base / "alvin.csv")
    out = base / "frames"
    argv = [str(csv_path), "--scenario", str(ALVIN_SCENARIO), "--out", str(out), "--every", "5"]
    assert two_view.main([*argv, "--quiet"]) == 0
    pngs = sorted(out.glob("frame_*.png"))
    return pngs, out / "two_view.gif"


def test_frames_are_drawn_and_change(frames: tuple[list[Path], Path]) -> None:
    """9 frames of 800 x 700 px, none blank; the close-up (upper half) changes a lot between
    frames as the bottom slides under the vehicle, the fixed far view (lower half) hardly."""
    pngs, _ = frames
    assert [p.name for p in pngs] == [f"frame_{k:04d}.png" for k in range(9)]
    images = [_pixels(p) for p in pngs]
    for px in images:
        assert (px.shape[1], px.shape[0]) == SIZE
        assert np.mean(np.any(px < 245, axis=2)) > 0.3  # the views are filled (water, ground)
    half = SIZE[1] // 2
    first, last = images[0], images[-1]
    changed = np.any(first != last, axis=2)
    assert np.mean(changed[:half]) > 0.05
    assert np.mean(changed[half:]) < 0.03
    for a, b in itertools.pairwise(images):
        assert np.any(a != b)


def test_close_up_keeps_the_hull_centred(frames: tuple[list[Path], Path]) -> None:
    """The vehicle moves 22 m north, yet its hull stays at the same place of the close-up
    (the camera moves with it), and it is drawn to scale: 7.0 m of the 61 m window's width."""
    pngs, _ = frames
    centres = []
    ratios = []
    for path in pngs:
        px = _pixels(path)[: SIZE[1] // 2]
        hull = np.all(px == ORANGE, axis=2)
        cols = np.nonzero(hull.any(axis=0))[0]
        assert len(cols) > 10
        centres.append(cols.mean())
        # The close-up's width in px: the columns where its water shows.
        water = np.nonzero(np.all(px == WATER, axis=2).any(axis=0))[0]
        ratios.append((cols.max() - cols.min() + 1) / (water.max() - water.min() + 1))
    assert np.ptp(centres) < 3.0  # px
    # The hull's fill (inside its 1 px edge) spans 7.01 m of the window's 60.96 m.
    assert np.median(ratios) == pytest.approx(7.0104 / 60.96, rel=0.05)


def test_gif_has_every_frame(frames: tuple[list[Path], Path]) -> None:
    """The animation holds the 9 frames at the default 10 fps (100 ms each), looping."""
    _, gif = frames
    with Image.open(gif) as im:
        assert getattr(im, "n_frames", 1) == 9
        assert im.size == SIZE
        assert im.info["duration"] == 100
        assert im.info["loop"] == 0


def test_stride_max_frames_and_gif_only(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--stride takes every N-th state row (801 rows / 200: 5 frames); --max-frames thins to
    fit; --no-png writes the GIF alone; the progress line and the file list are printed."""
    csv_path = alvin_csv(tmp_path / "alvin.csv")
    out = tmp_path / "a"
    args = [str(csv_path), "--scenario", str(ALVIN_SCENARIO), "--out", str(out)]
    assert two_view.main([*args, "--stride", "200", "--no-gif"]) == 0
    captured = capsys.readouterr()
    assert "two_view: frame 5/5 (t = 40.0 s)" in captured.err
    assert [Path(p).name for p in captured.out.split()] == [f"frame_{k:04d}.png" for k in range(5)]
    out_b = tmp_path / "b"
    argv = [*args[:-1], str(out_b), "--every", "0.5", "--max-frames", "4", "--no-png", "--quiet"]
    assert two_view.main(argv) == 0
    assert [Path(p).name for p in capsys.readouterr().out.split()] == ["two_view.gif"]
    with Image.open(out_b / "two_view.gif") as im:
        assert getattr(im, "n_frames", 1) == 4


def test_frames_from_a_bag_use_the_recorded_sonar_angle(tmp_path: Path) -> None:
    """From a bag the steerable sonar's beam is drawn at its last recorded ping's angle; a sonar
    with no pings keeps its own pitch."""
    run = load_run(graph_bag(tmp_path / "bag"))
    alvin = load_vehicle("alvin")
    assert two_view.sonar_angles_at(run, alvin, 0.7) == [-1.0, None]
    assert two_view.sonar_angles_at(run, alvin, 1.2) == [pytest.approx(-0.8), None]
    out = tmp_path / "f"
    argv = [str(tmp_path / "bag"), "--vehicle", "alvin", "--terrain", "alvin_ridge"]
    assert two_view.main([*argv, "--out", str(out), "--every", "0.5", "--quiet"]) == 0
    assert len(list(out.glob("frame_*.png"))) == 4


def test_plan_frames(tmp_path: Path) -> None:
    """--every gives the instants from the start; a limit stretches the interval to fit."""
    run = load_run(graph_bag(tmp_path / "bag"))  # states at 0, 0.5, 1.0, 1.5 s
    plan = two_view.plan_frames(run, every=0.5, stride=None, max_frames=100)
    np.testing.assert_allclose(plan.times, [0.0, 0.5, 1.0, 1.5])
    few = two_view.plan_frames(run, every=0.1, stride=None, max_frames=2)
    assert len(few.times) == 2
    assert math.isclose(few.times[0], 0.0)


def test_refusals(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """No vehicle, a bad interval or fps: one line, exit 2."""
    bag = str(graph_bag(tmp_path / "bag"))
    assert two_view.main([bag]) == 2
    assert "two_view: error: --scenario: needed (or --vehicle)" in capsys.readouterr().err
    assert two_view.main([bag, "--vehicle", "alvin", "--every", "0"]) == 2
    assert "--every: must be > 0 s" in capsys.readouterr().err
    assert two_view.main([bag, "--vehicle", "alvin", "--fps", "-1"]) == 2
    assert "--fps: must be > 0" in capsys.readouterr().err
    assert two_view.main([bag, "--vehicle", "alvin", "--stride", "0"]) == 2
    assert "--stride: must be >= 1" in capsys.readouterr().err


def test_mp4_through_ffmpeg_or_a_note(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """--mp4 pipes every frame's raw RGB into ffmpeg (a stand-in here that writes what it got to
    its output path); without ffmpeg on PATH it says so and still writes the GIF."""
    bag = str(graph_bag(tmp_path / "bag"))
    fake = tmp_path / "bin" / "ffmpeg"
    fake.parent.mkdir()
    fake.write_text('#!/bin/sh\nfor last; do :; done\ncat > "$last"\n', encoding="utf-8")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake.parent}:{os.environ['PATH']}")
    out = tmp_path / "with"
    argv = [bag, "--vehicle", "alvin", "--every", "0.5", "--no-png", "--quiet", "--mp4"]
    assert two_view.main([*argv, "--out", str(out)]) == 0
    assert (out / "two_view.mp4").stat().st_size == 4 * SIZE[0] * SIZE[1] * 3  # 4 RGB frames
    capsys.readouterr()
    monkeypatch.setenv("PATH", str(tmp_path / "nothing"))
    out = tmp_path / "without"
    assert two_view.main([*argv, "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "no ffmpeg on PATH: MP4 skipped" in captured.err
    assert [Path(p).name for p in captured.out.split()] == ["two_view.gif"]
