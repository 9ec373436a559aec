"""scripts/run.sh as a user runs it: the whole graph, its exit codes, and how it stops."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

from tests.graph.harness import ROOT, isolated_env

pytestmark = [pytest.mark.ros, pytest.mark.slow]
RUN = ROOT / "scripts" / "run.sh"
SHIPPED = ROOT / "uv_sim_node" / "uv_sim_node" / "data" / "scenarios"
NODES = ("link", "thruster_interpreter", "supervisor", "command_player", "simulator")


def _start(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        ["bash", str(RUN), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=isolated_env(),
    )


def _finish(proc: subprocess.Popen[str], timeout: float) -> tuple[int, str]:
    """Exit code and stderr of run.sh (killed, and the test failed, after ``timeout`` s)."""
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        pytest.fail(f"run.sh still running after {timeout} s:\n{err}")
    return proc.returncode, err


def _pids(pattern: str) -> list[int]:
    out = subprocess.run(["pgrep", "-f", pattern], capture_output=True, text=True, check=False)
    return [int(p) for p in out.stdout.split()]


def _private_scenario(tmp_path: Path) -> Path:
    """The default scenario under a path of this test's own: every node's command line names
    it, so pgrep finds this run's processes and no one else's."""
    path = tmp_path / "scenario" / "run_sh_default.yaml"
    path.parent.mkdir()
    shutil.copy(SHIPPED / "default.yaml", path)
    return path


def _wait_running(out: Path, proc: subprocess.Popen[str], extra: float = 2.0) -> None:
    """Wait until the simulator has announced its run, then ``extra`` s more (wall)."""
    log = out / "logs" / "simulator.log"
    end = time.monotonic() + 30.0
    while time.monotonic() < end:
        assert proc.poll() is None, f"run.sh ended early: {proc.communicate()[1]}"
        if log.exists() and "simulating" in log.read_text(errors="replace"):
            time.sleep(extra)
            return
        time.sleep(0.1)
    pytest.fail("the simulator never started")


def _assert_no_leftovers(scenario: Path) -> None:
    left = _pids(str(scenario))
    if left:
        for pid in left:
            os.kill(pid, signal.SIGKILL)
        pytest.fail(f"processes left after run.sh ended: {left}")


def test_shipped_scenario_runs_to_its_duration(tmp_path: Path) -> None:
    """A shipped scenario by name: exit 0, a log per node, the simulator ends at t=3."""
    out = tmp_path / "out"
    code, err = _finish(_start("default", "--duration", "3", "--out", str(out)), 60.0)
    assert code == 0, err
    for node in NODES:
        assert (out / "logs" / f"{node}.log").is_file(), f"no log of {node}"
    sim_log = (out / "logs" / "simulator.log").read_text()
    assert "scenario finished at t=3.000 s" in sim_log, sim_log
    assert "every node stopped cleanly" in err
    for node in NODES:
        assert "Traceback" not in (out / "logs" / f"{node}.log").read_text(), node


def test_unknown_scenario_is_one_error_line(tmp_path: Path) -> None:
    """A scenario name that is neither shipped nor a file: exit 2, one line naming it."""
    out = tmp_path / "out"
    code, err = _finish(_start("no_such_scenario", "--duration", "3", "--out", str(out)), 30.0)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "error" in lines[0], err
    assert "no_such_scenario" in lines[0], err
    assert not out.exists(), "nothing should start for a bad scenario"


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (("--duration",), "--duration"),
        (("--no-such-option",), "--no-such-option"),
        (("--duration", "-1"), "duration: must be >= 0 (got -1)"),
        (("--realtime-factor", "0"), "realtime_factor: must be > 0 (got 0)"),
    ],
)
def test_bad_argument_exits_2(tmp_path: Path, args: tuple[str, ...], named: str) -> None:
    """A missing, unknown or out-of-range argument: exit 2, an error naming it, no traceback."""
    code, err = _finish(_start("default", "--out", str(tmp_path / "out"), *args), 30.0)
    assert code == 2, err
    assert named in err, err
    assert "Traceback" not in err


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_a_node_that_dies_stops_the_run(tmp_path: Path, sig: signal.Signals) -> None:
    """The link killed mid-run: run.sh stops the rest and exits 1 naming it.

    SIGTERM makes the link exit cleanly (code 0), which still ends the run early: a failure.
    """
    scenario = _private_scenario(tmp_path)
    out = tmp_path / "out"
    proc = _start(str(scenario), "--duration", "30", "--out", str(out))
    _wait_running(out, proc)
    link = _pids(f"lib/uv_sim_node/link --ros-args -p scenario:={scenario}")
    assert len(link) == 1, f"link processes: {link}"
    os.kill(link[0], sig)
    t0 = time.monotonic()
    code, err = _finish(proc, 20.0)
    assert code == 1, err
    assert "error: link stopped unexpectedly" in err, err
    assert "did not stop" not in err, err  # the others stopped on SIGINT, none was killed
    assert time.monotonic() - t0 < 10.0
    _assert_no_leftovers(scenario)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupt_stops_every_node_cleanly(tmp_path: Path, sig: signal.Signals) -> None:
    """SIGINT or SIGTERM to run.sh mid-run: every node stops on SIGINT, run.sh exits 0.

    Exit 0 is the documented contract (an interrupted run is a stopped run, as at the end of
    the scenario); a node that fails to stop cleanly makes it 1.
    """
    scenario = _private_scenario(tmp_path)
    out = tmp_path / "out"
    proc = _start(str(scenario), "--duration", "30", "--out", str(out))
    _wait_running(out, proc)
    assert len(_pids(f"ros_ws/install/uv_.*{scenario}")) == len(NODES)
    proc.send_signal(sig)
    code, err = _finish(proc, 20.0)
    assert code == 0, err
    assert "interrupted: stopping the graph" in err, err
    assert "every node stopped cleanly" in err, err
    assert "did not stop" not in err, err
    _assert_no_leftovers(scenario)
    for node in NODES:
        log = (out / "logs" / f"{node}.log").read_text()
        assert "Traceback" not in log, f"{node}:\n{log}"
    assert "scenario finished" not in (out / "logs" / "simulator.log").read_text()


def test_a_vehicle_above_the_surface_is_said_once(tmp_path: Path) -> None:
    """The model has no free surface: the positively buoyant RCV-150, left at 0.3 m without
    thrust, rises through z = 0 at ~2.7 s (batch); the simulator says so once, with the time."""
    scenario = tmp_path / "surfacing.yaml"
    scenario.write_text(
        "name: surfacing\nvehicle: rcv150\nduration: 4.0\ndt: 0.01\n"
        "initial: {position: [0.0, 0.0, 0.3], euler_deg: [0, 0, 0], velocity: [0, 0, 0, 0, 0, 0]}\n"
    )
    out = tmp_path / "out"
    code, err = _finish(_start(str(scenario), "--realtime-factor", "4", "--out", str(out)), 60.0)
    assert code == 0, err
    log = (out / "logs" / "simulator.log").read_text()
    lines = [line for line in log.splitlines() if "above the sea surface" in line]
    assert len(lines) == 1, log
    t = float(lines[0].split("at t=")[1].split(" s")[0])
    assert 2.4 < t < 3.0, lines[0]
    assert "no free surface" in lines[0]


def test_progress_in_a_pipe_every_tenth(tmp_path: Path) -> None:
    """Not on a terminal, run.sh prints the progress line at every tenth of the run: sim time
    of the duration, speed, pacing, mode and the sync's slowest participant, the last at 100 %."""
    out = tmp_path / "out"
    args = ("orientation_step", "--pacing", "sync", "--realtime-factor", "4", "--duration", "12")
    code, err = _finish(_start(*args, "--out", str(out)), 90.0)
    assert code == 0, err
    lines = [line for line in err.splitlines() if line.startswith("[run.sh] t=")]
    percents = [int(line.split("(")[1].split("%")[0]) for line in lines]
    assert percents == sorted(percents), lines
    assert len(set(percents)) >= 5, f"one line per tenth expected: {lines}"
    assert percents[-1] == 100, lines
    assert all("sync  mode orientation" in line for line in lines), lines
    assert "waited last for" in lines[-1]
