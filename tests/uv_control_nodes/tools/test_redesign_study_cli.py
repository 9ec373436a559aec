"""``scripts/redesign_study.sh``: the table of the report's claim, and its exit code."""

from __future__ import annotations

import subprocess
from pathlib import Path

from uv_control_nodes.core.redesign_study import POINTS

ROOT = Path(__file__).resolve().parents[3]


def test_the_study_prints_every_point_and_passes() -> None:
    done = subprocess.run(
        ["bash", str(ROOT / "scripts" / "redesign_study.sh")],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 2 + len(POINTS) + 1
    for point, line in zip(POINTS, lines[2:-1], strict=True):
        assert line.startswith(point.label())
    assert lines[-1].startswith(f"online redesign: {len(POINTS)}/{len(POINTS)} points within 15 %")
    assert f"[{len(POINTS)}/{len(POINTS)}]" in done.stderr  # progress
