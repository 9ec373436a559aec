"""nodes/shell.run_node bounds the middleware's teardown after a clean stop.

Fast DDS was seen to hang in ``Node.destroy_node`` after a thruster_interpreter had stopped
cleanly on SIGINT. A node whose teardown hangs must still end, by its alarm, with the status
run.sh and the harness read as "stopped, teardown hung"; one whose teardown is quick ends 0.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.graph.harness import Graph
from uv_sim_node.nodes.shell import TEARDOWN_HUNG, TEARDOWN_TIMEOUT

pytestmark = [pytest.mark.ros]

NODE = """
import sys, time
import rclpy.node
from uv_sim_node.nodes.shell import run_node

class Node(rclpy.node.Node):
    def __init__(self):
        super().__init__("teardown_probe")

    def destroy_node(self):
        time.sleep({sleep})  # stands in for the middleware's hang
        super().destroy_node()

sys.exit(run_node("teardown_probe", Node, run=lambda node: None, args=[]))
"""


def _run(graph: Graph, tmp_path: Path, sleep: float) -> tuple[int, float]:
    script = tmp_path / "probe.py"
    script.write_text(NODE.format(sleep=sleep))
    start = time.monotonic()
    proc = subprocess.run(
        [sys.executable, str(script)], env=graph.env(), capture_output=True, timeout=60, check=False
    )
    return proc.returncode, time.monotonic() - start


def test_a_hung_teardown_ends_by_the_alarm(graph: Graph, tmp_path: Path) -> None:
    code, took = _run(graph, tmp_path, sleep=30.0)
    assert code == -signal.SIGALRM, code
    assert TEARDOWN_HUNG == 128 + signal.SIGALRM  # what run.sh's wait reports for it
    assert TEARDOWN_TIMEOUT <= took < TEARDOWN_TIMEOUT + 5.0, took


def test_a_quick_teardown_ends_cleanly(graph: Graph, tmp_path: Path) -> None:
    code, took = _run(graph, tmp_path, sleep=0.0)
    assert code == 0, code
    assert took < TEARDOWN_TIMEOUT + 5.0, took
