"""scripts/pictures.sh as a user runs it: both tools on a batch CSV, the files listed, refusals."""

from __future__ import annotations

import subprocess
from pathlib import Path

from tests.uv_sim_node.pictures_data import ALVIN_SCENARIO, alvin_csv

ROOT = Path(__file__).resolve().parents[3]
SCRIPT = ROOT / "scripts" / "pictures.sh"


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        ["bash", str(SCRIPT), *args], capture_output=True, text=True, check=False, timeout=120
    )


def test_pictures_of_a_batch_csv(tmp_path: Path) -> None:
    """Figures into OUT/plots, the display into OUT/two_view; every file printed and present."""
    csv_path = alvin_csv(tmp_path / "alvin.csv")
    out = tmp_path / "pics"
    proc = _run(
        str(csv_path), "--scenario", str(ALVIN_SCENARIO), "--out", str(out),
        "--every", "20", "--quiet",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    files = [Path(p) for p in proc.stdout.split()]
    assert out / "plots" / "attitude.png" in files
    assert out / "plots" / "clearance.png" in files
    frames = ["frame_0000.png", "frame_0001.png", "frame_0002.png"]  # t = 0, 20, 40 s
    assert [p.name for p in files if p.parent == out / "two_view"] == [*frames, "two_view.gif"]
    assert all(p.is_file() and p.stat().st_size > 1000 for p in files)


def test_pictures_refusals(tmp_path: Path) -> None:
    """No run, an unknown option, a missing file: one line and exit 2."""
    proc = _run()
    assert proc.returncode == 2
    assert "RUN (a batch CSV or a bag directory) is required" in proc.stderr
    assert _run(str(tmp_path / "x.csv"), "--bogus").returncode == 2
    missing = _run(str(tmp_path / "x.csv"))
    assert missing.returncode == 2
    assert "run: no such file or bag directory" in missing.stderr
