"""In sync pacing a participant that dies stalls the world only until its timeout; then the
supervisor's fallback comes at a time fixed in sim time, not by the machine.

run.sh's position_step graph in sync; the position controller is killed mid-run. The world
waits ``sync_timeout`` (2 s of wall time here), goes on without it and says so; the supervisor
asks for a round just after its silence deadline, so it falls back ("silent") at the first
physics step after the controller's last demand + ``source_timeout`` (1 s of sim time),
whenever the kill came and however slow the machine.
"""

from __future__ import annotations

import math
import signal

import pytest

from tests.graph.harness import Graph
from uv_control_nodes.core.graph_plan import plan_graph
from uv_msgs.msg import BodyCommand, SupervisorStatus, VehicleState
from uv_sim_node.core.scenario import load_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SOURCE_TIMEOUT = 1.0  # s of sim time: the supervisor's default


def _t(stamp: object) -> float:
    return int(stamp.sec) + int(stamp.nanosec) * 1e-9  # type: ignore[attr-defined]


def test_a_killed_controller_falls_back_at_its_sim_time_deadline(graph: Graph) -> None:
    """Killed at ~3 s: the world drops it after its timeout, the supervisor falls back to manual
    ("silent") within one step after the last demand + source_timeout, and the run goes on."""
    scenario = load_scenario("position_step")
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    demands: list[BodyCommand] = graph.collect(BodyCommand, "/surface/position/body_command")
    status: list[SupervisorStatus] = graph.collect(SupervisorStatus, "/surface/supervisor/status")
    plan = plan_graph(scenario, pacing="sync", realtime_factor=2.0)
    graph.start_plan(plan, {"simulator": ("sync_timeout:=2.0",)})
    graph.open_gate()
    now = lambda: _t(states[-1].header.stamp) if states else 0.0  # noqa: E731
    assert graph.spin_until(lambda: now() >= 3.0, 60.0), "the run did not get going"
    graph.procs["position_controller"].send_signal(signal.SIGKILL)
    fell = lambda: any(s.mode == "manual" and s.last_fallback_reason for s in status)  # noqa: E731
    assert graph.spin_until(fell, 30.0, allow_exit=("position_controller",)), "no fallback"
    back = next(s for s in status if s.mode == "manual" and s.last_fallback_reason)
    assert back.last_fallback_reason.startswith("silent: position"), back.last_fallback_reason
    last_demand = max(_t(d.header.stamp) for d in demands)
    late = back.last_fallback_time - (last_demand + SOURCE_TIMEOUT)
    assert 0.0 < late <= scenario.dt + 1e-9, (
        f"fell back {late:.4f} s after the deadline (last demand {last_demand:.3f} s)"
    )
    assert math.isclose(back.last_fallback_time, round(back.last_fallback_time / scenario.dt)
                        * scenario.dt, abs_tol=1e-9)  # fmt: skip
    t_fallback = back.last_fallback_time
    assert graph.spin_until(lambda: now() >= t_fallback + 2.0, 30.0,
                            allow_exit=("position_controller",)), "the world stopped"  # fmt: skip
    assert "going on without ['position_controller'], which stopped" in graph.log("simulator")
    graph.procs.pop("position_controller")
