"""The graph at 10x real time follows the same trajectory as at 1x.

What "the same" can mean: a command takes effect after the transport latency of the graph
(surface -> link -> interpreter -> simulator, ~1-2 ms wall p50 here, tens of ms when the 2-core
VM starves one of the five Python processes; a freeze of the whole VM makes the simulator slip,
not race ahead). Measured in sim time that latency grows with the real-time factor: we allow
80 ms wall, i.e. 8 steps of 10 ms at 1x and 80 steps at 10x. So each run must stay
within the envelope that a batch run (no transport, same physics) with its commands delayed by
that many steps moves away from the undelayed batch run, and the 1x and 10x runs must agree
within the sum of their envelopes. A broken graph (lost commands, a wrong clock, a world that
runs away from its commands) leaves these envelopes by metres or radians.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.graph.harness import Graph, graph_fixture
from uv_msgs.msg import VehicleState
from uv_sim_node.core.batch import run_open_loop
from uv_sim_node.core.scenario import load_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SCENARIO = Path(__file__).parent / "scenarios" / "surge_turn.yaml"
LATENCY_WALL = 0.08  # s: worst transport latency allowed, wall clock (see the module docstring)
SLACK = np.array([0.01] * 3 + [0.002] * 3)  # m, rad: rounding of the published state


def _t(stamp: Any) -> float:
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def _run(graph: Graph, rtf: float) -> tuple[np.ndarray, np.ndarray]:
    params = (f"scenario:={SCENARIO}",)
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    graph.start("uv_sim_node", "link", *params)
    graph.start("uv_control_nodes", "thruster_interpreter", *params)
    graph.start("uv_control_nodes", "command_player", *params)
    graph.start(
        "uv_sim_node",
        "simulator",
        *params,
        f"realtime_factor:={rtf}",
        "wait_for_subscribers:=['/clock=3', '/sim/state=1']",
        "wait_for_command:=true",
        sim_time=False,
    )
    sim = graph.procs["simulator"]
    graph.spin_until(lambda: sim.poll() is not None, 8.0 / rtf + 30.0, ("simulator",))
    graph.spin_for(0.5, ("simulator",))
    assert sim.returncode == 0, graph.log("simulator")
    t = np.array([_t(s.header.stamp) for s in states])
    x = np.array([list(s.position) + list(s.euler) for s in states])
    assert len(t) > 100, f"only {len(t)} states recorded"
    assert t[-1] >= 7.9, f"the run ended at t={t[-1]}"
    return t, x


def _pose(delay_steps: int) -> tuple[np.ndarray, np.ndarray]:
    result = run_open_loop(load_scenario(SCENARIO), command_delay_steps=delay_steps)
    return result.t, result.states[:, 0:6]


def _envelope(rtf: float, t_ref: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
    """Max pose change (per component) that LATENCY_WALL of command delay causes at ``rtf``."""
    steps = math.ceil(LATENCY_WALL * rtf / load_scenario(SCENARIO).dt)
    _, x_late = _pose(steps)
    return np.max(np.abs(x_late - x_ref), axis=0) + SLACK


def _at(t: np.ndarray, t_src: np.ndarray, x_src: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(t, t_src, x_src[:, i]) for i in range(6)])


def test_10x_run_matches_1x_run(tmp_path: Path) -> None:
    """1x and 10x runs stay within their latency envelopes of batch and of each other."""
    t_ref, x_ref = _pose(0)
    assert np.linalg.norm(x_ref[-1, :3] - x_ref[0, :3]) > 2.0, "scenario should move metres"
    assert abs(x_ref[-1, 5]) > 0.3, "scenario should turn the vehicle"
    runs = {}
    for rtf in (1.0, 10.0):
        gen = graph_fixture(tmp_path / f"rtf{rtf:g}")
        (tmp_path / f"rtf{rtf:g}").mkdir()
        graph = next(gen)
        try:
            runs[rtf] = _run(graph, rtf)
        finally:
            next(gen, None)
    envelopes = {rtf: _envelope(rtf, t_ref, x_ref) for rtf in runs}
    for rtf, (t, x) in runs.items():
        err = np.max(np.abs(x - _at(t, t_ref, x_ref)), axis=0)
        assert np.all(err <= envelopes[rtf]), (
            f"{rtf:g}x vs batch: error {err.round(4)} beyond envelope {envelopes[rtf].round(4)}"
        )
    (t1, x1), (t10, x10) = runs[1.0], runs[10.0]
    common = t10[(t10 >= max(t1[0], t10[0])) & (t10 <= min(t1[-1], t10[-1]))]
    diff = np.max(np.abs(_at(common, t10, x10) - _at(common, t1, x1)), axis=0)
    bound = envelopes[1.0] + envelopes[10.0]
    assert np.all(diff <= bound), f"10x vs 1x: {diff.round(4)} beyond {bound.round(4)}"
