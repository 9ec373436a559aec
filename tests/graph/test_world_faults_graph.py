"""Faults of the world over real DDS, in sync pacing (the answer does not depend on the load).

* The drives' failsafe: run.sh's ``surge_open_loop`` graph (100 N of surge for 5 s, then 0);
  the thruster_interpreter is killed (SIGKILL) at ~2.5 s. Nobody sends the thrusters a zero
  any more; the simulator's drives cut the thrust at the last command + ``thruster_timeout``
  (1 s of sim time), to the step, and turn it on again at the first command of a restarted
  interpreter.
* The sonars' faults: ``bottom_follow_step_up`` with sonar C blinded and sonar D stuck for a
  few seconds: ``/vehicle/sonar/C`` carries +Inf (no echo) in the window, D the range it had
  at the window's start, and both their normal ranges after.
"""

from __future__ import annotations

import itertools
import math
import signal
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sensor_msgs.msg import Range

from tests.graph.harness import Graph, executable, isolated_env
from uv_control_nodes.core.graph_plan import plan_graph
from uv_msgs.msg import ThrusterCommand, VehicleState
from uv_sim_node.core.scenario import load_scenario, publish_every
from uv_sim_node.core.vehicle import load_vehicle

pytestmark = [pytest.mark.ros, pytest.mark.slow]
THRUSTER_TIMEOUT = 1.0  # s of sim time: the simulator's default


def _t(stamp: Any) -> float:
    return int(stamp.sec) + int(stamp.nanosec) * 1e-9


def _lacking(msgs: list[Range], period: float, until: float) -> list[float]:
    """The ping times from 0 through ``until`` (one every ``period`` s) of which no message came."""
    have = {round(_t(m.header.stamp) / period) for m in msgs}
    return [k * period for k in range(int(until / period + 1e-9) + 1) if k not in have]


def test_the_drives_cut_the_thrust_when_the_interpreter_dies(graph: Graph) -> None:
    """SIGKILL of the interpreter at ~2.5 s: the thrust, held at 100 N of surge until then,
    decays from the step at its last command + 1 s, and nowhere before."""
    scenario = load_scenario("surge_open_loop")
    dt = scenario.dt
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    commands: list[ThrusterCommand] = graph.collect(ThrusterCommand, "/vehicle/thruster_command")
    plan = plan_graph(scenario, pacing="sync", realtime_factor=1.0)
    graph.start_plan(plan, {"simulator": ("sync_timeout:=2.0",)})
    graph.open_gate()
    now = lambda: _t(states[-1].header.stamp) if states else 0.0  # noqa: E731
    assert graph.spin_until(lambda: now() >= 2.5, 60.0), "the run did not get going"
    graph.procs["thruster_interpreter"].send_signal(signal.SIGKILL)
    dead = ("thruster_interpreter",)
    cut = "thruster drives: no command for 1.00 s: thrust to zero (the drives' failsafe) at t="
    assert graph.spin_until(lambda: cut in graph.log("simulator"), 30.0, allow_exit=dead), (
        graph.log("simulator")[-2000:]
    )
    graph.procs["thruster_interpreter"].wait(5.0)
    graph.procs.pop("thruster_interpreter")
    log = graph.log("simulator")
    t_cut = float(log.split(cut, 1)[1].split(" s", 1)[0])
    t_last = max(_t(c.header.stamp) for c in commands)
    last = next(c for c in commands if _t(c.header.stamp) == t_last)
    assert t_last < 5.0, "killed after the open-loop schedule went to zero"
    # In sync the drives judge every step on sim time: the cut is at last + timeout, exactly.
    assert abs(t_cut - (t_last + THRUSTER_TIMEOUT)) <= dt + 1e-9, (t_cut, t_last)
    assert graph.spin_until(lambda: now() >= t_cut + 2.0, 30.0), "the world stopped"

    i = int(np.argmax(np.abs(last.thrust)))
    c_i = float(last.thrust[i])
    assert abs(c_i) > 10.0, last.thrust
    series = [(_t(s.header.stamp), float(s.thrust[i])) for s in states]
    # Until the cut the thrust closes in on the last command (from 0: its size never drops);
    # from the step after the cut on, it only drops.
    before = [(t, f) for t, f in series if t_last - 1.0 <= t <= t_cut + 1e-9]
    after = [(t, f) for t, f in series if t_cut + dt - 1e-9 <= t <= t_cut + 2.0]
    assert before, "no state before the cut"
    assert after, "no state after the cut"
    assert all(abs(b[1]) >= abs(a[1]) - 1e-9 for a, b in itertools.pairwise(before))
    assert abs(before[-1][1] - c_i) < 0.01 * abs(c_i), (before[-1], c_i)
    drops = [abs(b[1]) < abs(a[1]) for a, b in itertools.pairwise(after)]
    assert all(drops), after[:10]
    assert abs(after[0][1]) < abs(c_i)  # already down at the first state after the cut
    assert abs(after[-1][1]) < 0.01 * abs(c_i), after[-1]  # ~6 time constants (0.3 s) on

    # A new interpreter joins at the next round; its first command turns the drives on again.
    graph.start("uv_control_nodes", "thruster_interpreter", *plan_params(plan))
    on = "thruster drives: a command again after"
    assert graph.spin_until(lambda: on in graph.log("simulator"), 60.0), graph.log("simulator")[
        -2000:
    ]
    assert graph.log("simulator").count(cut) == 1


def plan_params(plan: Any) -> tuple[str, ...]:
    """The ``-p`` parameters the plan starts the interpreter with."""
    node = next(n for n in plan.nodes if n.executable == "thruster_interpreter")
    return tuple(f"{k}:={v}" for k, v in node.params)


def test_sonar_blind_and_stuck_in_their_windows_only(graph: Graph) -> None:
    """C blind over [4, 6) s, D stuck over [5, 7) s: +Inf and one repeated range in the windows,
    their own finite, changing ranges before and after."""
    scenario = load_scenario("bottom_follow_step_up")
    faults = "['blind:C:4:2', 'stuck:D:5:2', '']"
    c_msgs: list[Range] = graph.collect(Range, "/vehicle/sonar/C")
    d_msgs: list[Range] = graph.collect(Range, "/vehicle/sonar/D")
    plan = plan_graph(scenario, pacing="sync", realtime_factor=0.0, duration=9.0)
    graph.start_plan(plan, {"simulator": (f"sensor_faults:={faults}",)})
    graph.open_gate()
    # Every ping through 8.5 s, of both: a reliable sample lost on the way is repaired at the
    # writer's next heartbeat, seconds later, after newer ones of the other sonar (a CI run
    # judged C's window before its pings came).
    vehicle = load_vehicle(scenario.vehicle)
    period = {s.name: publish_every(s.rate, scenario.dt) * scenario.dt for s in vehicle.sonars}
    lacking = lambda: {  # noqa: E731
        name: _lacking(msgs, period[name], 8.5) for name, msgs in (("C", c_msgs), ("D", d_msgs))
    }
    assert graph.spin_until(lambda: not any(lacking().values()), 120.0), (
        f"pings through 8.5 s never came: {lacking()}"
    )
    c = [(_t(m.header.stamp), float(m.range)) for m in c_msgs]
    d = [(_t(m.header.stamp), float(m.range)) for m in d_msgs]
    c_in = [r for t, r in c if 4.0 <= t < 6.0 - 1e-9]
    c_out = [r for t, r in c if t < 4.0 - 1e-9 or t >= 6.0]
    assert c_in, "no ping of C in its window"
    assert all(math.isinf(r) and r > 0 for r in c_in), c_in
    assert c_out, "no ping of C outside its window"
    assert all(math.isfinite(r) for r in c_out), c_out
    d_in = [r for t, r in d if 5.0 <= t < 7.0 - 1e-9]
    d_after = [r for t, r in d if t >= 7.0]
    d_before = [r for t, r in d if 4.0 <= t < 5.0 - 1e-9]
    assert len(d_in) > 2, d_in
    assert len(set(d_in)) == 1, d_in  # one range, repeated
    assert math.isfinite(d_in[0])
    assert d_after, "no ping of D after its window"
    assert all(math.isfinite(r) for r in d_after)
    # The world moved on meanwhile (0.4 m/s over a ramp): the ranges after differ.
    assert len(set(d_before)) > 1 or len(set(d_after)) > 1, (d_before, d_after)
    assert d_after[-1] != d_in[0], (d_after[-1], d_in[0])
    log = graph.log("simulator")
    for line in (
        "sensor fault: sonar C blind from t=4.000 s for 2 s (no echo)",
        "sensor fault over: sonar C blind ended at t=6.000 s",
        "sensor fault: sonar D stuck from t=5.000 s for 2 s (range held)",
        "sensor fault over: sonar D stuck ended at t=7.000 s",
    ):
        assert line in log, log[-2000:]


BAD_PARAMETERS = [
    ("thruster_timeout:=-1.0", ("thruster_timeout", "-1.0")),
    ("thruster_timeout:=nan", ("thruster_timeout", "nan")),
    ("sensor_faults:=['blind:Z:1:1']", ("sensor_faults", "no sonar 'Z'", "'blind:Z:1:1'")),
    ("sensor_faults:=['deaf:A:1:1']", ("sensor_faults", "'deaf:A:1:1'")),
    ("sensor_faults:=['blind:A:1:0']", ("sensor_faults", "duration", "'blind:A:1:0'")),
    ("sensor_faults:=['blind:A:1']", ("sensor_faults", "'blind:A:1'")),
    ("sensor_faults:=7", ("sensor_faults",)),
]


@pytest.mark.parametrize(("param", "named"), BAD_PARAMETERS, ids=[p for p, _ in BAD_PARAMETERS])
def test_bad_world_fault_parameter_exits_2_with_one_line(
    tmp_path: Path, param: str, named: tuple[str, ...]
) -> None:
    """The simulator given a bad fault parameter exits 2 with one line naming it and the value."""
    done = subprocess.run(
        [
            str(executable("uv_sim_node", "simulator")), "--ros-args",
            "-p", "scenario:=bottom_follow_step_up", "-p", param,
        ],
        capture_output=True, text=True, env=isolated_env(), timeout=60, check=False,
        cwd=tmp_path,
    )  # fmt: skip
    output = (done.stdout + done.stderr).strip()
    assert done.returncode == 2, output
    lines = output.splitlines()
    assert len(lines) == 1, output
    assert lines[0].startswith("simulator: error: "), output
    for word in named:
        assert word in lines[0], output
