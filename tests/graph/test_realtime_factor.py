"""The graph at 10x real time follows the same trajectory as at 1x."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.graph.harness import Graph
from uv_msgs.msg import VehicleState
from uv_sim_node.core.batch import run_open_loop
from uv_sim_node.core.scenario import load_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SCENARIO = Path(__file__).parent / "scenarios" / "surge_turn.yaml"
# Transport latency, counted in physics steps, that the tolerance allows: a command leaving the
# surface side reaches the simulator in ~1 ms wall (p99 <= 3 ms measured here), i.e. <= 1 step of
# 10 ms sim at 1x and up to 3 steps at 10x; 5 steps leaves room for this VM's freezes.
LATENCY_STEPS = 5


def _run(graph: Graph, rtf: float) -> tuple[np.ndarray, np.ndarray]:
    params = (f"scenario:={SCENARIO}",)
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    graph.start("uv_sim_node", "link", *params)
    graph.start("uv_control_nodes", "thruster_interpreter", *params)
    graph.start("uv_control_nodes", "command_player", *params)
    graph.spin_for(1.5)  # discovery, so that the first command is not lost
    graph.start("uv_sim_node", "simulator", *params, f"realtime_factor:={rtf}",
                sim_time=False)
    sim = graph.procs["simulator"]
    graph.spin_until(lambda: sim.poll() is not None, 8.0 / rtf + 30.0)
    graph.spin_for(0.5)
    assert sim.returncode == 0, graph.log("simulator")
    t = np.array([_t(s.header.stamp) for s in states])
    x = np.array([list(s.position) + list(s.euler) for s in states])
    return t, x


def _t(stamp: Any) -> float:
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def _batch_with_delay(steps: int) -> tuple[np.ndarray, np.ndarray]:
    result = run_open_loop(load_scenario(SCENARIO), command_delay_steps=steps)
    return result.t, np.column_stack([result.states[:, 0:6]])


@pytest.mark.parametrize("rtf", [1.0, 10.0])
def test_graph_matches_batch_within_latency_bound(graph: Graph, rtf: float) -> None:
    """Graph pose stays within what LATENCY_STEPS of transport delay explain, at 1x and 10x."""
    t_ref, x_ref = _batch_with_delay(0)
    _, x_late = _batch_with_delay(LATENCY_STEPS)
    # The bound: how far a LATENCY_STEPS-late command stream moves the pose (an independent
    # batch run), plus 1 cm / 1 mrad of slack for the published rounding.
    bound = np.max(np.abs(x_late - x_ref), axis=0) + np.array([0.01] * 3 + [0.001] * 3)
    t, x = _run(graph, rtf)
    assert len(t) > 300, f"only {len(t)} states recorded"
    assert t[-1] >= 7.9
    ref = np.column_stack([np.interp(t, t_ref, x_ref[:, i]) for i in range(6)])
    err = np.max(np.abs(x - ref), axis=0)
    assert np.all(err <= bound), f"rtf {rtf}: max error {err} exceeds bound {bound}"
    travelled = np.linalg.norm(x_ref[-1, :3] - x_ref[0, :3])
    assert travelled > 2.0, "the scenario should move the vehicle metres"
