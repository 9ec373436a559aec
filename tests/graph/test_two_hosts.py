"""The graph as two computers: scripts/two_hosts.sh in Linux network namespaces.

The vehicle side (link, interpreter) and the surface side (supervisor, teleop, the controller)
each in a namespace of their own, the simulator and the recorder in the world's between them,
DDS discovering across the veths. In sync pacing the answer must still be batch's, bit for
bit (every command went from the surface's namespace to the vehicle's); a partition of the
tether makes the supervisor fall back to manual once with ``link lost`` and the interpreter's
watchdog stop the thrusters, in sim time, while the world's clock goes on. Nothing is left
behind: no namespace after the run.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from tests.graph.harness import ROOT, isolated_env
from uv_control_nodes.core.closed_loop import run_closed_loop
from uv_sim_node.core.bags import typestore
from uv_sim_node.core.scenario import load_scenario

LINK_TIMEOUT = 1.5  # s of sim time: the supervisor's default over a tether
WATCHDOG = 1.0  # s of sim time: the scenario's watchdog_timeout


def _netns_ok() -> str:
    """Why this machine cannot make network namespaces ("" when it can)."""
    if os.geteuid() != 0:
        return "needs root (network namespaces)"
    if shutil.which("ip") is None:
        return "no ip (iproute2)"
    probe = subprocess.run(["ip", "netns", "list"], capture_output=True, check=False)
    return "" if probe.returncode == 0 else "ip netns does not work here"


pytestmark = [
    pytest.mark.ros,
    pytest.mark.skipif(bool(_netns_ok()), reason=_netns_ok() or "-"),
]


def _prefix(tag: str) -> str:
    return f"uvt{os.getpid() % 100000}{tag}"


def _ours(prefix: str) -> list[str]:
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, check=False)
    return [w for w in listed.stdout.split() if w.startswith(f"{prefix}-")]


def _two_hosts(prefix: str, *args: str) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(
        ["bash", str(ROOT / "scripts" / "two_hosts.sh"), *args, "--netns-prefix", prefix],
        env=isolated_env(), capture_output=True, text=True, timeout=180, check=False,
    )  # fmt: skip
    print(proc.stderr[-4000:])
    return proc


def _read(bag: Path, topics: set[str]) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = {t: [] for t in topics}
    with AnyReader([bag], default_typestore=typestore()) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _t, raw in reader.messages(connections=conns):
            out[conn.topic].append(reader.deserialize(raw, conn.msgtype))
    return out


def _t(msg: Any) -> float:
    return int(msg.header.stamp.sec) + int(msg.header.stamp.nanosec) * 1e-9


def test_closed_loop_across_the_namespaces_equals_batch(tmp_path: Path) -> None:
    """yaw_step for 4 s in sync across the namespaces: every state equals batch, the supervisor
    is in orientation throughout, and no namespace is left."""
    prefix, out, duration = _prefix("a"), tmp_path / "run", 4.0
    proc = _two_hosts(prefix, "yaw_step", "--pacing", "sync", "--realtime-factor", "0",
                      "--duration", str(duration), "--record", "--out", str(out))  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert not _ours(prefix), "namespaces left behind"
    assert f"network up: {prefix}-vehicle 10.77.0.1, {prefix}-surface 10.77.0.2" in proc.stderr
    # No participant was given up for lost (a message that never crossed would stall a round).
    simulator = (out / "logs" / "simulator.log").read_text()
    assert "going on without" not in simulator, simulator[-2000:]
    got = _read(out / "bag", {"/sim/state", "/surface/supervisor/status"})
    modes = {s.mode for s in got["/surface/supervisor/status"]}
    assert modes == {"orientation"}, modes
    scenario = dataclasses.replace(load_scenario("yaw_step"), duration=duration)
    batch = run_closed_loop(scenario)
    dt_ns = round(scenario.dt * 1e9)
    states = got["/sim/state"]
    assert len(states) >= 0.99 * duration * scenario.graph.state_rate, "states missing"
    worst = 0.0
    for m in states:
        stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        x = np.r_[m.position, m.euler, m.velocity]
        worst = max(worst, float(np.max(np.abs(x - batch.states[stamp // dt_ns]))))
    assert worst <= 1e-9, f"the two-host graph left batch by {worst:.3g}"
    # The yaw step really happened (a graph with no command from the surface stays at 0).
    assert abs(states[-1].euler[2]) > math.radians(5.0), states[-1].euler


@pytest.mark.skipif(shutil.which("nft") is None, reason="nft missing: scripts/setup.sh installs "
                    "nftables (apt-get), or apt-get install nftables")  # fmt: skip
def test_a_partition_falls_back_once_and_the_watchdog_stops_the_thrusters(
    tmp_path: Path,
) -> None:
    """The tether cut at 2 s for 3 s (realtime, 1x): the interpreter stops the thrusters one
    watchdog timeout after the cut, the supervisor falls back to manual once with ``link
    lost`` one link timeout after it, both before the tether heals, and stays in manual."""
    prefix, out = _prefix("b"), tmp_path / "run"
    proc = _two_hosts(prefix, "yaw_step", "--pacing", "realtime", "--duration", "7",
                      "--partition", "2:3", "--record", "--out", str(out))  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert not _ours(prefix), "namespaces left behind"
    cut = re.search(r"tether cut at t=([0-9.]+) s", proc.stderr)
    healed = re.search(r"tether healed at t=([0-9.]+) s", proc.stderr)
    assert cut, proc.stderr[-2000:]
    assert healed, proc.stderr[-2000:]
    t_cut, t_heal = float(cut.group(1)), float(healed.group(1))
    assert 2.0 <= t_cut < 3.0, t_cut
    assert 5.0 <= t_heal < 6.0, t_heal
    got = _read(out / "bag", {"/surface/supervisor/status", "/vehicle/interpreter/status",
                              "/vehicle/thruster_command"})  # fmt: skip
    # The world's clock went on in both namespaces: the recorder (world) heard the whole run.
    status = got["/surface/supervisor/status"]
    assert status
    assert _t(status[-1]) >= 6.5, "the supervisor's status stopped"
    before = [s for s in status if _t(s) < t_cut]
    assert before
    assert all(s.mode == "orientation" for s in before)
    fallbacks = {(s.last_fallback_time, s.last_fallback_reason) for s in status
                 if s.last_fallback_reason}  # fmt: skip
    assert len(fallbacks) == 1, f"said more than once: {fallbacks}"
    ((t_fb, reason),) = fallbacks
    assert reason.startswith("link lost"), reason
    # The link is judged on the 5 Hz interpreter status and the 50 Hz IMU: the last one heard
    # came up to a status period (0.2 s) before the cut.
    assert t_cut + LINK_TIMEOUT - 0.25 <= t_fb < t_heal, (t_cut, t_fb, t_heal)
    after = [s for s in status if _t(s) >= t_fb]
    assert all(s.mode == "manual" for s in after), "recovery must be the operator's"
    log = (out / "logs" / "supervisor.log").read_text()
    assert log.count("fallback to manual") == 1, log[-2000:]
    # The vehicle's side: the watchdog stopped the thrusters, and they stayed stopped.
    interp = got["/vehicle/interpreter/status"]
    fired = [s for s in interp if s.state == "WATCHDOG"]
    assert fired, "the watchdog never fired"
    t_wd = _t(fired[0])
    assert t_cut + WATCHDOG - 0.25 <= t_wd < t_cut + WATCHDOG + 0.5, (t_cut, t_wd)
    commands = got["/vehicle/thruster_command"]
    stopped = [c for c in commands if t_wd - 1e-9 <= _t(c) < t_heal]
    assert stopped, "no thruster command at the watchdog"
    assert all(max(abs(x) for x in c.thrust) == 0.0 for c in stopped), "thrust on while cut"
    assert any(max(abs(x) for x in c.thrust) > 1.0 for c in commands if _t(c) < t_cut)
