"""Bad input over real DDS and bad parameters on the command line: nothing non-finite gets in."""

from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tests.graph.harness import QOS, Graph, executable, next_domain
from tests.graph.test_vehicle_graph import Commander
from uv_msgs.msg import InterpreterStatus, ThrusterCommand, VehicleState
from uv_sim_node.core.allocation import AXIS_NAMES, Allocator
from uv_sim_node.core.vehicle import load_vehicle

pytestmark = pytest.mark.ros
SCENARIO = Path(__file__).parent / "scenarios" / "hold_tether.yaml"
VEHICLE = load_vehicle("rcv150")  # the vehicle of hold_tether.yaml
GOOD = (500.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def _state_is_finite(msg: VehicleState) -> bool:
    """Every field but altitude (NaN by definition with no terrain) is finite."""
    fields = (msg.position, msg.euler, msg.velocity, msg.thrust_wrench, msg.thrust, msg.angle)
    return all(np.isfinite(np.asarray(f)).all() for f in fields)


def _bad_demands() -> list[tuple[int, float]]:
    """(axis, value): non-finite on every axis, absurdly large on every actuated axis."""
    bad = [(axis, v) for axis in range(6) for v in (math.nan, math.inf, -math.inf)]
    bad += [(axis, 1e12) for axis in Allocator(VEHICLE).actuated_axes]
    return bad


def test_bad_body_commands_are_rejected_and_never_reach_the_thrusters(graph: Graph) -> None:
    """NaN / Inf / huge demands are counted and explained; the thrusters keep the last good one."""
    graph.start("uv_sim_node", "link", f"scenario:={SCENARIO}")
    # A long watchdog: the thrusters must hold the good command through all the bad ones.
    graph.start(
        "uv_control_nodes",
        "thruster_interpreter",
        f"scenario:={SCENARIO}",
        "watchdog_timeout:=30.0",
    )
    graph.start("uv_sim_node", "simulator", f"scenario:={SCENARIO}", sim_time=False)
    statuses: list[InterpreterStatus] = graph.collect(
        InterpreterStatus, "/vehicle/interpreter/status"
    )
    commands: list[ThrusterCommand] = graph.collect(ThrusterCommand, "/vehicle/thruster_command")
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    cmd = Commander(graph)
    cmd.wait_ready()

    # The good command, until the simulator has applied one: a single message can still be
    # lost to discovery (wait_ready counts the test's own thruster_command subscription too,
    # so the simulator's may not be matched yet; seen once in a fresh-clone CI run).
    applied_seen = lambda: bool(states) and states[-1].applied_body_seq == cmd.seq  # noqa: E731
    for _ in range(5):
        cmd.send(GOOD)
        if graph.spin_until(applied_seen, 2.0):
            break
    good_seq = cmd.seq
    assert applied_seen(), f"the simulator applied no good command ({states[-1:]})"
    assert graph.spin_until(lambda: any(c.body_seq == good_seq for c in commands), 10.0)
    good = next(c for c in commands if c.body_seq == good_seq)
    n_before = len(commands)

    bad = _bad_demands()
    seqs = {}
    for axis, value in bad:
        wrench = list(GOOD)
        wrench[axis] = value
        cmd.send(tuple(wrench))
        seqs[cmd.seq] = (axis, value)
    assert graph.spin_until(lambda: bool(statuses) and statuses[-1].rejected >= len(bad), 10.0), (
        f"rejected {statuses[-1].rejected if statuses else None} of {len(bad)}"
    )
    graph.spin_for(0.3)

    assert statuses[-1].rejected == len(bad)
    assert statuses[-1].last_seq == good_seq
    reasons = {
        int(s.reason.split()[2].rstrip(":")): s
        for s in statuses
        if s.reason.startswith("rejected body_command ")
    }
    for seq, (axis, value) in seqs.items():
        assert seq in reasons, f"no status explains the rejection of seq {seq}"
        reason = reasons[seq].reason
        assert f"({AXIS_NAMES[axis]})" in reason, reason
        assert f"(got {value!r})" in reason, reason
        assert reasons[seq].state == "ACTIVE", "the watchdog fired during the test"
    # Rejections publish nothing to the thrusters: what they get is still the good command.
    after = commands[n_before:]
    assert all(c.body_seq == good_seq for c in after), [c.body_seq for c in after]
    for c in commands:
        assert np.isfinite(c.thrust).all(), c
        assert np.isfinite(c.angle).all(), c
    np.testing.assert_array_equal(commands[-1].thrust, good.thrust)
    # The simulator applied the good command and nothing after it (the test's /sim/state
    # stream may trail the commands it heard by a few hundred ms on a loaded machine).
    applied = lambda: any(s.applied_body_seq == good_seq for s in states)  # noqa: E731
    assert graph.spin_until(applied, 5.0), f"never applied: {states[-1].applied_body_seq}"
    first = next(i for i, s in enumerate(states) if s.applied_body_seq == good_seq)
    assert all(s.applied_body_seq == good_seq for s in states[first:])
    assert all(_state_is_finite(s) for s in states)


def _thruster_command(
    seq: int, names: list[str], thrust: list[float], angle: list[float]
) -> ThrusterCommand:
    msg = ThrusterCommand()
    msg.body_seq = seq
    msg.name = names
    msg.thrust = thrust
    msg.angle = angle
    return msg


def test_bad_thruster_commands_never_make_the_state_non_finite(graph: Graph) -> None:
    """Wrong names, wrong lengths, NaN / Inf / huge thrust straight to the simulator."""
    graph.start("uv_sim_node", "simulator", f"scenario:={SCENARIO}", sim_time=False)
    node = graph.observer()
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    pub = node.create_publisher(ThrusterCommand, "/vehicle/thruster_command", QOS)
    assert graph.spin_until(lambda: pub.get_subscription_count() >= 1 and len(states) > 5, 20.0)
    names = [t.name for t in VEHICLE.thrusters]
    n = len(names)
    zeros = [0.0] * n
    rejected = [  # never applied: the simulator ignores the whole message
        _thruster_command(11, names[::-1] if n > 1 else ["other"], [100.0] * n, zeros),
        _thruster_command(12, [*names, "extra"], [100.0] * (n + 1), [0.0] * (n + 1)),
        _thruster_command(13, [], [], []),
        _thruster_command(14, names, [100.0] * (n + 1), zeros),
        _thruster_command(15, names, [100.0] * n, []),
    ]
    non_finite = [  # applied, with the non-finite entries zeroed by the thruster bank
        _thruster_command(21, names, [math.nan] * n, zeros),
        _thruster_command(22, names, [math.inf] * n, [math.nan] * n),
        _thruster_command(23, names, [-math.inf] * n, [math.inf] * n),
        _thruster_command(24, names, [1e300] * n, [1e300] * n),
        _thruster_command(25, names, [-1e300, *([math.nan] * (n - 1))], zeros),
    ]
    for msg in rejected + non_finite:
        pub.publish(msg)
        graph.spin_for(0.3)  # the simulator keeps only the newest command: one at a time
    graph.spin_for(1.0)
    pub.publish(_thruster_command(99, names, zeros, zeros))
    assert graph.spin_until(lambda: states[-1].applied_body_seq == 99, 5.0), (
        "a good command after the bad ones was not applied: the simulator stopped listening"
    )
    applied = {s.applied_body_seq for s in states}
    assert not applied & {m.body_seq for m in rejected}, sorted(applied)
    bad = [s for s in states if not _state_is_finite(s)]
    assert not bad, f"{len(bad)} of {len(states)} states not finite, first: {bad[0]}"


BAD_PARAMETERS: list[tuple[str, str, str, tuple[str, ...]]] = [
    ("uv_sim_node", "simulator", "scenario:=/nonexistent.yaml", ("scenario", "/nonexistent")),
    ("uv_sim_node", "simulator", "realtime_factor:=-1", ("realtime_factor", "-1")),
    ("uv_sim_node", "simulator", "realtime_factor:=.nan", ("realtime_factor", "nan")),
    ("uv_sim_node", "simulator", "duration:=-5.0", ("duration", "-5.0")),
    ("uv_sim_node", "simulator", "wait_for_subscribers:=['clock']", ("wait_for_sub", "'clock'")),
    ("uv_sim_node", "simulator", "wait_for_command:=3", ("wait_for_command", "'3'")),
    ("uv_sim_node", "link", "ship_position:=[1.0]", ("ship_position", "[1.0]")),
    ("uv_sim_node", "link", "ship_position:=north", ("ship_position", "'north'")),
    ("uv_control_nodes", "thruster_interpreter", "watchdog_timeout:=0", ("watchdog", "0")),
    ("uv_control_nodes", "thruster_interpreter", "vehicle:=nautilus", ("vehicle", "nautilus")),
    ("uv_control_nodes", "command_player", "command_rate:=-2.0", ("command_rate", "-2.0")),
    ("uv_control_nodes", "command_player", "min_subscribers:=-1", ("min_subscribers", "-1")),
    ("uv_control_nodes", "supervisor", "wait_for_source:=joystick", ("wait_for_source", "joy")),
    ("uv_control_nodes", "supervisor", "mode:=autopilot", ("mode", "autopilot")),
    ("uv_control_nodes", "supervisor", "source_timeout:=.nan", ("source_timeout", "nan")),
    ("uv_control_nodes", "supervisor", "stall_tolerance:=-1.0", ("stall_tolerance", "-1.0")),
    # Sync pacing's parameters (docs/sync.md).
    ("uv_sim_node", "simulator", "pacing:=lockstep", ("pacing", "lockstep")),
    ("uv_sim_node", "simulator", "sync_timeout:=0", ("sync_timeout", "0")),
    ("uv_sim_node", "simulator", "sync_participants:=3", ("sync_participants",)),
    ("uv_sim_node", "link", "pacing:=fast", ("pacing", "fast")),
    ("uv_control_nodes", "supervisor", "pacing:=1", ("pacing", "1")),
    ("uv_control_nodes", "thruster_interpreter", "sync_timeout:=-2.0", ("sync_timeout", "-2.0")),
]


@pytest.mark.parametrize(
    ("pkg", "exe", "param", "named"),
    BAD_PARAMETERS,
    ids=[f"{e}-{p}" for _, e, p, _ in BAD_PARAMETERS],
)
def test_bad_parameter_exits_2_with_one_line(
    tmp_path: Path, pkg: str, exe: str, param: str, named: tuple[str, ...]
) -> None:
    """A node given a bad parameter exits with code 2 and one line naming field and value."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(next_domain())
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    done = subprocess.run(
        [str(executable(pkg, exe)), "--ros-args", "-p", param],
        capture_output=True,
        text=True,
        env=env,
        timeout=30,
        check=False,
        cwd=tmp_path,
    )
    output = (done.stdout + done.stderr).strip()
    assert done.returncode == 2, output
    lines = output.splitlines()
    assert len(lines) == 1, output
    assert lines[0].startswith(f"{exe}: error: "), output
    for word in named:
        assert word in lines[0], output
