"""scripts/run.sh --pictures: the pictures made from the run's own bag, named in its summary."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest
from PIL import Image

from tests.graph.harness import ROOT, next_domain

pytestmark = [pytest.mark.ros, pytest.mark.slow]
RUN = ROOT / "scripts" / "run.sh"


def _run(*args: str, timeout: float) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(next_domain())
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return subprocess.run(
        ["bash", str(RUN), *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
        check=False,
    )


def test_run_makes_and_names_the_pictures(tmp_path: Path) -> None:
    """A 3 s run recorded and drawn: the figures (the supervisor's modes among them) and the
    two-view GIF with one frame per second of sim time (t = 0, 1, 2, 3), all in the summary."""
    out = tmp_path / "run"
    proc = _run(
        "default", "--record", "--pictures", "--duration", "3", "--realtime-factor", "3",
        "--out", str(out), timeout=240,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    plots = out / "pictures" / "plots"
    for name in ("attitude", "position", "track", "clearance", "thrusters", "demand", "modes"):
        path = plots / f"{name}.png"
        assert path.is_file()
        assert str(path.relative_to(out / "pictures")) in proc.stderr  # named in the summary
    gif = out / "pictures" / "two_view" / "two_view.gif"
    assert "two_view/two_view.gif (4 frames: two_view/frame_*.png)" in proc.stderr
    with Image.open(gif) as im:
        assert getattr(im, "n_frames", 1) == 4
    assert len(list(gif.parent.glob("frame_*.png"))) == 4


def test_pictures_need_a_bag(tmp_path: Path) -> None:
    """--pictures without --bag or --record is refused before any node starts: exit 2."""
    proc = _run("default", "--pictures", "--out", str(tmp_path / "run"), timeout=60)
    assert proc.returncode == 2
    assert "--pictures needs --bag DIR or --record" in proc.stderr
    assert not (tmp_path / "run" / "logs").exists()
