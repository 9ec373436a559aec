"""Every node of the graph stops within 2 s of SIGINT, loaded or not, running or starting.

The graph is run.sh's (uv_control_nodes.core.graph_plan) for ``position_step`` in sync pacing.
A node that is still being made when the signal comes (imports, files, numba's cache: seconds
on a busy machine) stops at once; a running one sees the stop within one wait of its spin loop,
finishes its work and tears down within its 1 s alarm (nodes/shell.run_node).
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from collections.abc import Iterator

import pytest

from tests.graph.harness import Graph
from uv_control_nodes.core.graph_plan import plan_graph
from uv_msgs.msg import VehicleState
from uv_sim_node.core.scenario import load_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]
LIMIT = 2.0  # s of wall time from SIGINT to exit (issue 15)


@pytest.fixture(params=[False, True], ids=["idle", "loaded"])
def load(request: pytest.FixtureRequest) -> Iterator[bool]:
    """Nothing beside the graph, or two CPU-bound processes (both cores busy)."""
    hogs = []
    if request.param:
        hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        yield request.param
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()


def _stop_all(graph: Graph) -> dict[str, float]:
    """SIGINT to every node at once; s of wall time each took to exit (inf: still running)."""
    sent = time.monotonic()
    for proc in graph.procs.values():
        proc.send_signal(signal.SIGINT)
    took: dict[str, float] = {}
    while time.monotonic() - sent < LIMIT + 3.0 and len(took) < len(graph.procs):
        for name, proc in graph.procs.items():
            if name not in took and proc.poll() is not None:
                took[name] = time.monotonic() - sent
        time.sleep(0.01)
    return {name: took.get(name, float("inf")) for name in graph.procs}


def _plan() -> object:
    return plan_graph(load_scenario("position_step"), pacing="sync", realtime_factor=2.0)


def test_every_node_stops_within_2_s_while_running(graph: Graph, load: bool) -> None:
    """SIGINT mid-run: each node exits 0 (or by its teardown alarm) within 2 s."""
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    graph.start_plan(_plan())  # type: ignore[arg-type]
    running = lambda: bool(states) and states[-1].header.stamp.sec >= 2  # noqa: E731
    assert graph.spin_until(running, 60.0), "the run did not get going"
    took = _stop_all(graph)
    slow = {n: round(t, 2) for n, t in took.items() if t > LIMIT}
    assert not slow, f"nodes slower than {LIMIT} s to stop after SIGINT (loaded: {load}): {slow}"
    print({n: round(t, 2) for n, t in took.items()})


def _has_its_handlers(pid: int) -> bool:
    """The node's own stop handlers are in (nodes/entry.py catches SIGTERM with SIGINT; the
    interpreter itself catches only SIGINT, from its first instant): SigCgt, /proc/PID/status."""
    try:
        with open(f"/proc/{pid}/status") as status:
            for line in status:
                if line.startswith("SigCgt:"):
                    return bool(int(line.split()[1], 16) & (1 << (signal.SIGTERM - 1)))
    except OSError:
        pass
    return False


def test_every_node_stops_within_2_s_while_starting(graph: Graph, load: bool) -> None:
    """SIGINT while the nodes are still being made: as soon as each has its first handler
    (nodes/entry.py, before its imports: rclpy, numpy, numba, the scenario), not after a fixed
    wait. Before that handler the process is the interpreter starting up, whose Ctrl-C is
    Python's own KeyboardInterrupt; how long that takes depends on the machine's load, so a
    fixed 0.5 s raced it on a busy machine."""
    graph.start_plan(_plan())  # type: ignore[arg-type]
    procs = list(graph.procs.values())
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and not all(_has_its_handlers(p.pid) for p in procs):
        time.sleep(0.005)
    assert all(_has_its_handlers(p.pid) for p in procs), "a node never installed its handler"
    took = _stop_all(graph)
    slow = {n: round(t, 2) for n, t in took.items() if t > LIMIT}
    assert not slow, f"nodes slower than {LIMIT} s to stop after SIGINT (loaded: {load}): {slow}"
