"""In sync pacing the acoustic link's delays are sim time and exact, however slow the machine.

run.sh's closed-loop graph over an acoustic link (the vehicle 750 m below the ship: 0.5 s one
way) in sync pacing, with two CPU-bound processes beside it. Every command the supervisor sends
(``/surface/body_command``, stamped in the round it was sent) reaches the interpreter (its
``/vehicle/thruster_command`` carries the command's seq and the round it took effect in) at
the first physics step at or after: sent + range / c + the command's serialisation at the bit
rate, with the range from the ship's newest fix, as the link model computes it. A link that
released at a wall time, or a world that stepped on before a due command, leaves that by steps.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader

from tests.graph.harness import ROOT, isolated_env
from uv_msgs.msg import BodyCommand
from uv_sim_node.core.scenario import load_scenario
from uv_sim_node.core.sync import ceil_to_step

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SCENARIO = Path(__file__).parent / "scenarios" / "orientation_acoustic.yaml"
DURATION = 5.0  # s of sim time


def _ns(stamp: object) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)  # type: ignore[attr-defined]


def test_every_command_arrives_exactly_its_delay_later_under_load(tmp_path: Path) -> None:
    """Each command's arrival step is the model's, to the step, with both cores busy."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        out = tmp_path / "run"
        proc = subprocess.run(
            ["bash", str(ROOT / "scripts" / "run.sh"), str(SCENARIO), "--pacing", "sync",
             "--realtime-factor", "0", "--duration", str(DURATION), "--record", "--out",
             str(out)],
            env=isolated_env(), capture_output=True, text=True, timeout=300, check=False,
        )  # fmt: skip
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
    assert proc.returncode == 0, proc.stderr[-3000:]
    scenario = load_scenario(SCENARIO)
    link = scenario.link
    dt_ns = round(scenario.dt * 1e9)
    sent: dict[int, tuple[int, int]] = {}  # seq -> (sent ns, serialised size)
    arrived: dict[int, int] = {}  # seq -> ns
    fixes: list[tuple[int, np.ndarray]] = []
    with AnyReader([out / "bag"]) as reader:
        topics = {"/surface/body_command", "/vehicle/thruster_command", "/surface/position_fix"}
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _t, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, conn.msgtype)
            if conn.topic == "/surface/body_command":
                cmd = BodyCommand()
                cmd.header.stamp.sec, cmd.header.stamp.nanosec = (
                    m.header.stamp.sec,
                    m.header.stamp.nanosec,
                )
                cmd.header.frame_id, cmd.seq, cmd.source = m.header.frame_id, m.seq, m.source
                f, t = m.wrench.force, m.wrench.torque
                cmd.wrench.force.x, cmd.wrench.force.y, cmd.wrench.force.z = f.x, f.y, f.z
                cmd.wrench.torque.x, cmd.wrench.torque.y, cmd.wrench.torque.z = t.x, t.y, t.z
                sent[m.seq] = (_ns(m.header.stamp), len(serialize_message(cmd)))
            elif conn.topic == "/vehicle/thruster_command" and m.body_seq:
                arrived.setdefault(m.body_seq, _ns(m.header.stamp))
            else:
                p = m.point
                fixes.append((_ns(m.header.stamp), np.array([p.x, p.y, p.z])))
    assert len(arrived) >= 0.8 * (DURATION - 1.0) / 0.05, f"only {len(arrived)} commands arrived"
    worst = 0
    for seq, t_arr in arrived.items():
        t_sent, size = sent[seq]
        fix = [p for t, p in fixes if t <= t_sent]
        distance = float(np.linalg.norm(fix[-1])) if fix else scenario.initial.position[2]
        delay = distance / link.sound_speed + 8.0 * (size + link.overhead_bytes) / link.bit_rate
        due = ceil_to_step(round(t_sent + delay * 1e9), dt_ns)
        worst = max(worst, abs(t_arr - due))
        assert abs(t_arr - due) <= 1, f"seq {seq}: arrived {t_arr} ns, due {due} ns"
    print(f"{len(arrived)} commands, each at its due step (worst {worst} ns off)")
