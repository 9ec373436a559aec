"""``position_step`` (Fig. 5.3) through ``scripts/run.sh``'s supervised graph.

The first 100 s of its 300 s in sync pacing, as fast as the graph goes, recorded with
``--record`` and read back with rosbags' own ``Reader``: simulator, link, thruster interpreter,
supervisor, teleop and position controller, one process each over DDS. Sample by sample the
trajectory is the batch run's to the bit (docs/sync.md), and the mode is still ``position`` at
the end with no fallback; the figure's criterion (within 0.1 m of R = 30 I - 40 J + 50 K ft
over the last 20 % of the 300 s) is the batch test's
(``test_position_scenarios.test_position_step_fig_5_3``), which the graph then meets as the
same trajectory. (The whole 300 s here took 50-90 s of CI's 20 minutes.)

In realtime pacing this run was the one that held the graph to account (3x, 110 s): the slow,
tilt-limited sway overshot by a little more when demands reached the vehicle late (0.083 m over
the last 20 % lightly loaded, 0.110 m in a fresh-clone CI run at 3x, up to 0.13 m at 5x; batch
0.081-0.084 m), and it caught the supervisor zeroing fresh demands as stale against a clock the
pipeline trailed, a starved relay read as a lost link, no fix for 3 s, and a 4.7 s freeze
while numba loaded a kernel. In sync none of that can happen, so it checks the one answer.
"""

from __future__ import annotations

import dataclasses
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from tests.graph.harness import ROOT, isolated_env
from uv_control_nodes.core.closed_loop import run_closed_loop
from uv_sim_node.core.bags import typestore
from uv_sim_node.core.scenario import load_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]
RUN = ROOT / "scripts" / "run.sh"
START = np.array([0.0, 0.0, 10.0])  # m NED, the scenario's initial position
FIG_5_3 = np.array([30.0, -40.0, 50.0]) * 0.3048  # ft -> m
DURATION = 100.0  # s of sim time (the scenario's first third: the sway is still arriving)


def _t(stamp: Any) -> float:
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def test_position_step_through_the_graph_is_batch_to_the_bit(tmp_path: Path) -> None:
    """Fig. 5.3's first 100 s through the graph: batch's trajectory at every sample, moving
    toward R, still in position with no fallback."""
    out = tmp_path / "out"
    proc = subprocess.run(
        ["bash", str(RUN), "position_step", "--record", "--pacing", "sync",
         "--realtime-factor", "0", "--duration", str(DURATION), "--out", str(out)],
        capture_output=True, text=True, env=isolated_env(), timeout=300, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    store = typestore()
    states: list[Any] = []
    supervisor: list[Any] = []
    with Reader(out / "bag") as reader:
        wanted = [c for c in reader.connections
                  if c.topic in ("/sim/state", "/surface/supervisor/status")]  # fmt: skip
        for conn, _t_ns, raw in reader.messages(connections=wanted):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            (states if conn.topic == "/sim/state" else supervisor).append(msg)
    assert states, "no /sim/state in the bag"
    t = np.array([_t(m.header.stamp) for m in states])
    position = np.array([list(m.position) for m in states])
    assert t[-1] == pytest.approx(DURATION, abs=0.05)
    scenario = load_scenario("position_step")
    batch = run_closed_loop(dataclasses.replace(scenario, duration=DURATION))
    steps = np.round(t / scenario.dt).astype(int)
    pose = np.array([[*m.position, *m.euler] for m in states])
    gap = float(np.max(np.abs(pose - batch.states[steps, :6])))
    assert gap <= 1e-9, f"the graph left batch by {gap:.3g}"
    target = START + FIG_5_3
    start, end = (np.linalg.norm(position[k] - target) for k in (0, -1))
    assert end < 0.5 * start, f"{start:.2f} m from R at the start, {end:.2f} m at {t[-1]:.0f} s"
    assert supervisor, "no supervisor status in the bag"
    last = supervisor[-1]
    assert last.mode == "position", f"{last.mode}: {last.last_fallback_reason}"
    assert not last.last_fallback_reason, last.last_fallback_reason
