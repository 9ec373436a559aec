"""The whole ``position_step`` (Fig. 5.3) through ``scripts/run.sh``'s supervised graph.

300 s of sim time at 3x real time (about 110 s of wall time), recorded with ``--record`` and
read back with rosbags' own ``Reader``: simulator, link, thruster interpreter, supervisor,
teleop and position controller, one process each over DDS. The criterion is the batch test's
(``test_position_scenarios.test_position_step_fig_5_3``: the true position, ``/sim/state``,
within 0.1 m of R = 30 I - 40 J + 50 K ft from the start) with a looser timing, as the issue
allows: held over the last 10 % of the run (the batch test: the last 20 %), and over the last
20 % within 0.15 m; the mode still ``position`` at the end with no fallback.

Why looser: the slow, tilt-limited sway (0.4 rad/s, arriving at ~190-235 s) overshoots by a
little more when demands reach the vehicle late, i.e. the more the 2-core VM starves the graph.
Measured 2026-12-17, over the last 20 % / 10 %: 0.083 / 0.058 m at 3x lightly loaded (11 stalls
of the simulator), 0.110 / 0.077 m in a fresh-clone CI run at 3x (61 stalls), 0.07-0.13 /
0.05-0.12 m at 5x (300-370 stalls). The batch run holds 0.081-0.084 m over the last 20 %.

What the run caught on the way: the supervisor zeroing fresh demands as stale against a clock
the pipeline trailed (the vehicle ended 47 m off), reading a starved relay as a lost link,
hearing no fix for 3 s because the simulator did not wait for the fix's listeners, and freezing
~4.7 s at its first fallback while numba loaded a kernel.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from tests.graph.harness import ROOT, next_domain
from uv_sim_node.core.bags import typestore

pytestmark = [pytest.mark.ros, pytest.mark.slow]
RUN = ROOT / "scripts" / "run.sh"
START = np.array([0.0, 0.0, 10.0])  # m NED, the scenario's initial position
FIG_5_3 = np.array([30.0, -40.0, 50.0]) * 0.3048  # ft -> m
HOLD = 0.1  # m
RTF = 3.0
DURATION = 300.0  # s of sim time


def _t(stamp: Any) -> float:
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def test_position_step_holds_0_1_m_through_the_graph(tmp_path: Path) -> None:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(next_domain())
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    out = tmp_path / "out"
    proc = subprocess.run(
        ["bash", str(RUN), "position_step", "--record", "--realtime-factor", str(RTF),
         "--out", str(out)],
        capture_output=True, text=True, env=env, timeout=400, check=False,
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
    target = START + FIG_5_3
    distance = np.linalg.norm(position - target, axis=1)
    tail = t >= 0.9 * DURATION
    last_20 = t >= 0.8 * DURATION
    inside = np.flatnonzero(distance < HOLD)
    report = (
        f"first within {HOLD} m at {t[inside[0]] if inside.size else float('nan'):.1f} s; "
        f"max over the last 20 % {distance[last_20].max():.3f} m, the last 10 % "
        f"{distance[tail].max():.3f} m; end {position[-1].round(3).tolist()} m"
    )
    assert supervisor, "no supervisor status in the bag"
    last = supervisor[-1]
    assert last.mode == "position", f"{last.mode}: {last.last_fallback_reason}; {report}"
    assert not last.last_fallback_reason, f"{last.last_fallback_reason}; {report}"
    assert inside.size, report
    assert t[inside[0]] < 0.9 * DURATION, report
    assert float(distance[tail].max()) < HOLD, report
    assert float(distance[last_20].max()) < 1.5 * HOLD, report
