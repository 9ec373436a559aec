"""The supervised vehicle graph, all real processes: manual holding still, a mode change that
does not jump, a set point through the supervisor to the real controller, and the link killed.

simulator + link + thruster_interpreter + supervisor (initial mode manual) + orientation_controller
(remapped to /surface/orientation/body_command, as run.sh does) on yaw_step (the RCV-150).
"""

from __future__ import annotations

import math
import signal
import subprocess
from typing import Any

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from tests.graph.harness import Graph, executable
from uv_msgs.msg import (
    BodyCommand,
    InterpreterStatus,
    SupervisorStatus,
    ThrusterCommand,
    VehicleState,
)
from uv_msgs.srv import SetMode, SetSetpoint

pytestmark = [pytest.mark.ros]
SCENARIO = "yaw_step"
LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


def _t(stamp: Any) -> float:
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def _start_remapped(graph: Graph, exe: str, remap: str, *params: str) -> None:
    """Start a node with a topic remapping (the harness's start() takes parameters only)."""
    args = [str(executable("uv_control_nodes", exe)), "--ros-args", "-r", remap]
    for p in (*params, "use_sim_time:=true"):
        args += ["-p", p]
    with (graph.logdir / f"{exe}.log").open("wb") as log:
        graph.procs[exe] = subprocess.Popen(
            args, stdout=log, stderr=subprocess.STDOUT, env=graph.env()
        )


def _call(graph: Graph, client: Any, request: Any) -> Any:
    assert graph.spin_until(client.service_is_ready, 15.0), "service not up"
    future = client.call_async(request)
    assert graph.spin_until(future.done, 10.0), "no answer"
    return future.result()


def test_manual_hold_mode_change_set_point_and_link_lost(graph: Graph) -> None:
    """Manual: thrusters at zero with the watchdog fed; orientation: holds the heading it found,
    then turns to a set point given through the supervisor; the link killed: manual, link lost."""
    node = graph.observer()
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    thrust: list[ThrusterCommand] = graph.collect(ThrusterCommand, "/vehicle/thruster_command")
    interp: list[InterpreterStatus] = graph.collect(
        InterpreterStatus, "/vehicle/interpreter/status"
    )
    out: list[BodyCommand] = graph.collect(BodyCommand, "/surface/body_command")
    status: list[SupervisorStatus] = []
    node.create_subscription(SupervisorStatus, "/surface/supervisor/status", status.append, LATCHED)
    set_mode = node.create_client(SetMode, "/surface/supervisor/set_mode")
    set_setpoint = node.create_client(SetSetpoint, "/surface/supervisor/set_setpoint")
    p = f"scenario:={SCENARIO}"
    graph.start("uv_sim_node", "link", p)
    graph.start("uv_control_nodes", "thruster_interpreter", p)
    graph.start("uv_control_nodes", "supervisor", p, "mode:=manual", "owner:=test")
    _start_remapped(
        graph, "orientation_controller",
        "/surface/body_command:=/surface/orientation/body_command", p,
    )  # fmt: skip
    graph.start(
        "uv_sim_node", "simulator", p, "realtime_factor:=2.0", "duration:=60.0",
        "wait_for_subscribers:=['/clock=4', '/sim/state=1']", "wait_for_command:=true",
        sim_time=False,
    )  # fmt: skip
    now = lambda: _t(states[-1].header.stamp) if states else 0.0  # noqa: E731
    # 1. Manual, nobody at the sticks: the supervisor's zeros start the run and hold it still.
    # The test's own subscriptions may match after the run started (a fresh-clone CI run had
    # no supervisor status by t = 3 s): the status is latched, the interpreter's comes at 5 Hz.
    assert graph.spin_until(lambda: now() >= 3.0 and bool(status) and bool(interp), 40.0), (
        graph.log("supervisor")
    )
    assert status[-1].mode == "manual"
    assert status[-1].owner == "test"
    late = [c for c in thrust if _t(c.header.stamp) > 0.5]
    assert late, "no thruster commands"
    assert all(max(abs(v) for v in c.thrust) == 0.0 for c in late)
    assert all(c.body_seq > 0 for c in late)  # from commands, not the watchdog's stop
    assert interp[-1].state.upper() == "ACTIVE", interp[-1]
    assert all(s.state.upper() != "WATCHDOG" for s in interp if _t(s.header.stamp) > 0.5)
    # 2. Orientation: accepted; the fresh controller holds the heading it finds (no jump to
    # the scenario's 45 deg row, long past).
    req = SetMode.Request()
    req.mode, req.requester = "orientation", "test"
    # The supervisor refuses a mode whose controller's publisher it has not discovered (right);
    # that process may be the last one up on a busy machine (refused once at t = 3 s here).
    topic = "/surface/orientation/body_command"
    assert graph.spin_until(lambda: node.count_publishers(topic) >= 1, 20.0), "no controller"
    answer = _call(graph, set_mode, req)
    for _ in range(20):
        if answer.accepted or "no controller publishes" not in answer.reason:
            break
        graph.spin_for(0.5)  # the supervisor's discovery may trail the test's
        answer = _call(graph, set_mode, req)
    assert answer.accepted, answer.reason
    t_on = now()
    assert graph.spin_until(lambda: now() >= t_on + 3.0, 20.0)
    mine = [m for m in out if m.source == "orientation" and _t(m.header.stamp) > t_on + 0.2]
    assert mine, "the orientation controller's demands are not forwarded"
    yaw = [_yaw(s) for s in states if _t(s.header.stamp) > t_on]
    assert max(abs(y - yaw[0]) for y in yaw) < math.radians(1.0), "the mode change jumped"
    # 3. A set point through the supervisor, relayed to the real controller's service.
    sp = SetSetpoint.Request()
    sp.mode, sp.values, sp.requester = "orientation", [0.0, 0.0, 0.35], "test"
    answer = _call(graph, set_setpoint, sp)
    assert answer.accepted, answer.reason
    sp.values = [0.0, 0.0, math.nan]
    answer = _call(graph, set_setpoint, sp)
    assert not answer.accepted
    assert "finite" in answer.reason  # the supervisor's own check
    sp.values = [0.0, 0.0, 7.0]
    answer = _call(graph, set_setpoint, sp)
    assert not answer.accepted
    assert "beyond" in answer.reason  # the controller's answer, relayed
    t_sp = now()
    assert graph.spin_until(lambda: _yaw(states[-1]) > 0.2, 30.0), f"yaw {_yaw(states[-1])}"
    assert now() - t_sp < 15.0
    # 4. The link dies: no IMU, no interpreter status at the surface -> manual, link lost.
    link = graph.procs.pop("link")
    link.send_signal(signal.SIGKILL)
    link.wait(timeout=10)
    assert graph.spin_until(lambda: status[-1].mode == "manual", 15.0), graph.log("supervisor")
    assert status[-1].last_fallback_reason.startswith("link lost"), status[-1]
    assert not status[-1].link_ok
    answer = _call(graph, set_mode, req)
    assert not answer.accepted
    assert "link lost" in answer.reason


def _yaw(state: VehicleState) -> float:
    return float(state.euler[2])


def test_rcv150_position_keeps_the_yaw_hold_only(graph: Graph) -> None:
    """position_step with an orientation controller on its defaults next to it: the supervisor
    forwards position's forces and orientation's yaw; a roll set point is refused (ch. 5.1),
    a heading is accepted and reached while the position controller holds."""
    node = graph.observer()
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    status: list[SupervisorStatus] = []
    node.create_subscription(SupervisorStatus, "/surface/supervisor/status", status.append, LATCHED)
    set_setpoint = node.create_client(SetSetpoint, "/surface/supervisor/set_setpoint")
    p = "scenario:=position_step"
    graph.start("uv_sim_node", "link", p)
    graph.start("uv_control_nodes", "thruster_interpreter", p)
    graph.start("uv_control_nodes", "supervisor", p)  # initial mode: the scenario's position
    _start_remapped(
        graph, "position_controller", "/surface/body_command:=/surface/position/body_command", p
    )
    _start_remapped(
        graph, "orientation_controller",
        "/surface/body_command:=/surface/orientation/body_command", p, "default_control:=true",
    )  # fmt: skip
    graph.start(
        "uv_sim_node", "simulator", p, "realtime_factor:=2.0", "duration:=60.0",
        "wait_for_subscribers:=['/clock=5', '/sim/state=1']", "wait_for_command:=true",
        sim_time=False,
    )  # fmt: skip
    now = lambda: _t(states[-1].header.stamp) if states else 0.0  # noqa: E731
    yaw_hold = lambda: bool(status) and list(status[-1].sources) == ["position", "orientation:yaw"]  # noqa: E731
    assert graph.spin_until(lambda: now() >= 1.0 and yaw_hold(), 40.0), (
        status[-1] if status else graph.log("supervisor")
    )
    assert status[-1].mode == "position"
    assert "default control" in graph.log("orientation_controller")
    sp = SetSetpoint.Request()
    sp.mode, sp.values, sp.requester = "orientation", [0.1, 0.0, 0.3], "test"
    answer = _call(graph, set_setpoint, sp)
    assert not answer.accepted
    assert "ch. 5.1" in answer.reason
    sp.values = [0.0, 0.0, 0.3]
    answer = _call(graph, set_setpoint, sp)
    assert answer.accepted, f"{answer.reason}; fallback: {status[-1].last_fallback_reason!r}"
    assert graph.spin_until(lambda: _yaw(states[-1]) > 0.2, 30.0), f"yaw {_yaw(states[-1])}"
    assert status[-1].mode == "position", status[-1].last_fallback_reason
