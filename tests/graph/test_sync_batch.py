"""In sync pacing the graph's answer is the batch answer, whatever the machine's load.

Each scenario runs through ``scripts/run.sh --pacing sync`` (every node its own process over
DDS, the bag recorder on) while two CPU-bound processes take both cores, and its recorded
``/sim/state`` is compared, sample by sample, with ``run_closed_loop`` of the same scenario in
this process. The graph's pipeline (the link, the supervisor's routing, the interpreter, the
sensor messages) is what the batch run models (core/command_path.py, core/measurement.py), so
the two must agree to 1e-9 m and rad; measured: to the bit. A graph that let one command land a
step late, or sampled a sensor before its message came, leaves that at once (a command one
step late moves the pose by ~1e-6 within a second).
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from tests.graph.harness import ROOT, isolated_env
from uv_control_nodes.core.closed_loop import run_closed_loop
from uv_sim_node.core.scenario import load_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]

# (scenario, seconds of sim time): each shortened to keep CI short, long enough to exercise
# the mode (the position step's first fixes and the heave, Fig. 4.6's step to its peak, the
# ramp up to the wall at x = 50 m, ALVIN's sweeps and servo on the first ramp). The whole
# position_step is test_position_step_run.py's, unloaded.
CASES = [  # s of sim time: enough for each mode's loop to have acted for many samples
    ("position_step", 12.0),
    ("orientation_step", 8.0),
    ("bottom_follow_step_up", 30.0),
    ("alvin_ramps", 15.0),
]


@pytest.fixture(scope="module")
def load() -> Iterator[None]:
    """Two CPU-bound processes beside the graph, one per core, for the whole module."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        yield
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()


def _states(bag: Path) -> list[tuple[int, np.ndarray]]:
    rows = []
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/sim/state"]
        for conn, _t, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, conn.msgtype)
            stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
            rows.append((stamp, np.r_[m.position, m.euler, m.velocity]))
    return rows


@pytest.mark.parametrize(("name", "duration"), CASES, ids=[c[0] for c in CASES])
def test_sync_graph_under_load_equals_batch(
    load: None, tmp_path: Path, name: str, duration: float
) -> None:
    """The recorded trajectory equals batch at every state sample, with both cores busy."""
    out = tmp_path / "run"
    proc = subprocess.run(
        ["bash", str(ROOT / "scripts" / "run.sh"), name, "--pacing", "sync",
         "--realtime-factor", "0", "--duration", str(duration), "--record", "--out", str(out)],
        env=isolated_env(), capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    supervisor = (out / "logs" / "supervisor.log").read_text()
    assert "fallback" not in supervisor, supervisor[-2000:]
    rows = _states(out / "bag")
    scenario = dataclasses.replace(load_scenario(name), duration=duration)
    batch = run_closed_loop(scenario)
    dt_ns = round(scenario.dt * 1e9)
    assert len(rows) >= 0.99 * duration * scenario.graph.state_rate, "states missing"
    worst = 0.0
    for stamp, x in rows:
        assert stamp % dt_ns == 0
        worst = max(worst, float(np.max(np.abs(x - batch.states[stamp // dt_ns]))))
    assert worst <= 1e-9, f"{name}: the graph left batch by {worst:.3g} (m, rad, m/s, rad/s)"
    print(f"{name}: {len(rows)} states, max |graph - batch| = {worst:.3g}")
