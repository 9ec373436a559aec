"""keyboard_teleop as a real process on a pseudo-terminal: keys in, the gamepad's Joy out."""

from __future__ import annotations

import os
import pty
import subprocess

import pytest
from sensor_msgs.msg import Joy

from tests.graph.harness import Graph, executable

pytestmark = [pytest.mark.ros]


def test_keys_on_a_terminal_become_joy_and_q_quits(graph: Graph) -> None:
    """'w w d' on the terminal: left stick 0.5 up, right stick 0.25 right (-0.25), LB held;
    'q': the node ends with code 0 and gives the terminal back."""
    joys: list[Joy] = graph.collect(Joy, "/joy")
    master, slave = pty.openpty()
    with (graph.logdir / "keyboard_teleop.log").open("wb") as log:
        proc = subprocess.Popen(
            [str(executable("uv_control_nodes", "keyboard_teleop"))],
            stdin=slave, stdout=log, stderr=subprocess.STDOUT, env=graph.env(),
        )  # fmt: skip
    os.close(slave)
    try:
        assert graph.spin_until(lambda: len(joys) > 0, 15.0), graph.log("keyboard_teleop")
        assert joys[-1].axes[1] == 0.0
        os.write(master, b"wwd")
        assert graph.spin_until(lambda: joys[-1].axes[1] == 0.5, 5.0), list(joys[-1].axes)
        last = joys[-1]
        assert last.axes[3] == pytest.approx(-0.25)  # yaw right: right stick x negative
        assert last.buttons[4] == 1  # the deadman held
        os.write(master, b"q")
        assert proc.wait(timeout=10) == 0, graph.log("keyboard_teleop")
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
