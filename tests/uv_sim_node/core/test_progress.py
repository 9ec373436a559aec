"""The progress line of a long run (core/progress.py)."""

from __future__ import annotations

from pathlib import Path

from uv_sim_node.core.progress import ProgressFile, Snapshot, format_line


def test_a_sync_line_names_the_speed_and_the_slowest_participant() -> None:
    """Sim time of the duration, x real time, the mode and whom the world waited for."""
    line = format_line(Snapshot(30.0, 300.0, 18.25, "sync", "position", 0.0, "link/up", 300))
    assert line.startswith("t=   30.0/300.0 s ( 10%)")
    assert "18.2x real time" in line
    assert "sync  mode position" in line
    assert line.endswith("300 rounds, waited last for link/up")


def test_a_realtime_line_names_the_slip_and_a_run_without_duration_no_fraction() -> None:
    """Realtime: the slip; no duration: no fraction."""
    s = Snapshot(12.0, 0.0, 1.0, "realtime", "", 0.25)
    assert s.fraction == 0.0
    line = format_line(s)
    assert "t=   12.0 s" in line
    assert "mode -" in line
    assert line.endswith("slipped 0.25 s")


def test_the_file_holds_the_fraction_then_the_line(tmp_path: Path) -> None:
    """FRACTION<TAB>LINE, rewritten whole; an empty path writes nothing."""
    path = tmp_path / "progress"
    f = ProgressFile(str(path))
    f.write(Snapshot(150.0, 300.0, 5.0, "sync"))
    fraction, line = path.read_text().rstrip("\n").split("\t")
    assert fraction == "0.5000"
    assert line.startswith("t=  150.0/300.0 s ( 50%)")
    f.write(Snapshot(400.0, 300.0, 5.0, "sync"))
    assert path.read_text().startswith("1.0000\t"), "clamped to the run"
    ProgressFile("").write(Snapshot(1.0, 2.0, 1.0, "sync"))  # no file, no error
