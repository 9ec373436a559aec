"""``scripts/ensemble.sh``: one line and exit 2 for a bad study, the table, summary and
pictures of a small study in this process, SIGTERM and resume."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import pandas as pd

from uv_control_nodes.core import ensemble
from uv_control_nodes.core.ensemble import table_metadata
from uv_control_nodes.core.study import load_study

ROOT = Path(__file__).resolve().parents[3]


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        ["bash", str(ROOT / "scripts" / "ensemble.sh"), *args],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip


def test_a_bad_study_exits_2_with_one_line(tmp_path: Path) -> None:
    study = tmp_path / "bad.yaml"
    study.write_text("scenario: orientation_step\nvary:\n  vehicle.mass: {uniform: [3, 1]}\n")
    done = _run(str(study))
    assert done.returncode == 2
    assert done.stderr.strip() == (
        f"ensemble: error: {study}: vary.vehicle.mass.uniform[1]: must be > low (3) (got 1)"
    )
    assert _run(str(study), "--workers", "-1").returncode == 2


def test_a_small_study_writes_its_table_summary_and_pictures(tmp_path: Path) -> None:
    study = tmp_path / "small.yaml"
    study.write_text(
        "scenario: orientation_step\nsamples: 4\nseed: 9\nset: {duration: 1.0}\n"
        "vary:\n  vehicle.inertia: {relative: 0.3}\n  control.poles.wn: {uniform: [0.5, 0.9]}\n"
        "  vehicle.mass: {relative: 0.1}\n"
    )
    out = tmp_path / "out"
    done = _run(str(study), "--out", str(out), "--workers", "0", "--csv", "--samples", "5")
    assert done.returncode == 0, done.stderr
    table = pd.read_parquet(out / "table.parquet")
    assert list(table["sample"]) == [0, 1, 2, 3, 4]
    assert table_metadata(out / "table.parquet")["study_text"] == study.read_text()
    assert (out / "table.csv").is_file()
    assert "study small: 5 rows, ok 5" in done.stdout
    assert "Spearman rank correlation" in done.stdout
    assert "5/5 rows (100%)" in done.stderr
    assert "vehicle-steps/s" in done.stderr
    assert (out / "hist_rms_error_deg.png").is_file()
    assert (out / "tornado_rms_error_deg.png").is_file()
    assert (out / "failure_region.png").is_file()


def test_sigterm_keeps_the_rows_and_the_same_command_resumes(tmp_path: Path) -> None:
    study = tmp_path / "long.yaml"
    study.write_text(
        "scenario: orientation_step\nsamples: 40\nseed: 4\nset: {duration: 4.0}\n"
        "vary:\n  vehicle.inertia: {relative: 0.3}\n"
    )
    out = tmp_path / "out"
    args = [str(study), "--out", str(out), "--workers", "0", "--chunk-size", "2", "--no-pictures"]
    proc = subprocess.Popen(
        ["bash", str(ROOT / "scripts" / "ensemble.sh"), *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while len(list((out / "parts").glob("*.parquet"))) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted; the rows written are kept" in err
    kept = len(list((out / "parts").glob("*.parquet")))
    assert 2 <= kept < 20
    done = _run(*args)
    assert done.returncode == 0, done.stderr
    assert f"{40 - 2 * kept} rows run" in done.stderr
    resumed = pd.read_parquet(out / "table.parquet")
    fresh = ensemble.run_serial(load_study(study))
    pd.testing.assert_frame_equal(resumed, fresh, check_exact=True)
