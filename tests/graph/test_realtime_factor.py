"""The graph at 10x real time runs the same physics as at 1x and as batch.

What "the same" can mean: a command takes effect after the transport latency of the graph
(surface -> link -> interpreter -> simulator, ~1-2 ms wall p50 here). Measured in sim time that
latency grows with the real-time factor, and on the 2-core VM one starved process can hold the
command path for a few hundred ms of wall time, which at 10x is seconds of sim time (a CI run
left a fixed 80 ms envelope by 1.5 rad of yaw). So the test splits the claim in two:

- the physics: each run is compared with a batch run (same core, no transport) driven by the
  commands as the simulator applied them, read from ``applied_body_seq`` of the published
  states. The states come every 4 steps, so when a command took effect within those steps is
  known to 4 steps: the batch is run with each change at the earliest and at the latest step it
  can have happened, and the graph must stay within that spread (plus the rounding of the
  state) of the earliest. A wrong clock, stamps that are not the physics' time, or a world that
  does not apply what it says leave this by far more.
- the transport: the median latency from a command's stamp to the state that first shows it
  applied must stay under ``LATENCY_WALL`` of wall time (a command path that waits on
  something, or a world that runs ahead of its commands, does not), and applied commands never
  go back to an older one. The worst latency is reported, not asserted: it is the machine's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.graph.harness import Graph, graph_fixture
from uv_msgs.msg import BodyCommand, VehicleState
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.scenario import Scenario, load_scenario
from uv_sim_node.core.simulation import simulation_from_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SCENARIO = Path(__file__).parent / "scenarios" / "surge_turn.yaml"
LATENCY_WALL = 0.08  # s: median transport latency allowed, wall clock (see the module docstring)
SLACK = np.array([0.01] * 3 + [0.002] * 3)  # m, rad: rounding of the published state


def _t(stamp: Any) -> float:
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


@dataclass
class Run:
    """What one graph run published."""

    rtf: float
    t: np.ndarray  # s, state stamps
    x: np.ndarray  # pose per state: NED position (m), euler (rad)
    applied: np.ndarray  # applied_body_seq per state
    commands: dict[int, tuple[float, np.ndarray]]  # seq -> (stamp s, body wrench)
    log_tail: str  # the simulator's last lines (stalls)


def _run(graph: Graph, rtf: float) -> Run:
    params = (f"scenario:={SCENARIO}",)
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    sent: list[BodyCommand] = graph.collect(BodyCommand, "/surface/body_command")
    graph.start("uv_sim_node", "link", *params)
    graph.start("uv_control_nodes", "thruster_interpreter", *params)
    # The test must hear every command: the player waits for the link's and the test's match.
    graph.start("uv_control_nodes", "command_player", *params, "min_subscribers:=2")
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
    assert len(t) > 100, f"only {len(t)} states recorded"
    assert t[-1] >= 7.9, f"the run ended at t={t[-1]}"
    commands = {}
    for c in sent:
        f, m = c.wrench.force, c.wrench.torque
        commands[int(c.seq)] = (_t(c.header.stamp), np.array([f.x, f.y, f.z, m.x, m.y, m.z]))
    return Run(
        rtf=rtf,
        t=t,
        x=np.array([list(s.position) + list(s.euler) for s in states]),
        applied=np.array([int(s.applied_body_seq) for s in states]),
        commands=commands,
        log_tail="\n".join(graph.log("simulator").splitlines()[-2:]),
    )


def _in_force(run: Run, steps: int, dt: float, earliest: bool) -> np.ndarray:
    """The command seq held over each physics step, each change at its earliest or latest step.

    State i (after step k_i) shows the command applied last; it is in force from step k_i on
    at the latest and, at the earliest, from the step of the state before it. (While the world
    waits at t = 0 its states show seq 0, which makes the latest start from zero thrust.)
    """
    k = np.rint(run.t / dt).astype(int)
    seq = np.empty(steps, dtype=np.int64)
    seq[:] = run.applied[-1]
    seq[: k[0] + 1] = run.applied[0]  # the world started on a command: in force from step 0
    for i in range(1, len(k)):
        seq[k[i - 1] if earliest else k[i] :] = run.applied[i]
    return seq


def _as_applied(run: Run, scenario: Scenario, earliest: bool) -> np.ndarray:
    """Batch poses at the run's state times, driven by the commands the simulator applied."""
    sim = simulation_from_scenario(scenario)
    allocator = Allocator(sim.vehicle)
    m = len(sim.vehicle.thrusters)
    seq = _in_force(run, scenario.steps, scenario.dt, earliest)
    thrust, angle = np.zeros((scenario.steps, m)), np.zeros((scenario.steps, m))
    for s in np.unique(seq):
        out = allocator.allocate(_wrench(run, scenario, int(s)))
        thrust[seq == s], angle[seq == s] = out.thrust, out.angle
    states, _ = sim.advance(thrust, angle)
    k = np.minimum(np.rint(run.t / scenario.dt).astype(int), scenario.steps)
    return states[k, 0:6]


def _wrench(run: Run, scenario: Scenario, seq: int) -> np.ndarray:
    if seq == 0:  # the interpreter's own output: nothing yet, or its watchdog stopped all
        return np.zeros(6)
    if seq in run.commands:
        return run.commands[seq][1]
    # Sent before the test's subscription matched: all while the world waited at t = 0.
    assert seq < min(run.commands), f"applied command {seq} was never seen on the surface"
    return scenario.body_wrench.at(0.0)


def _latencies(run: Run) -> np.ndarray:
    """s of sim time from each applied command's stamp to the first state that shows it."""
    out = []
    seen: set[int] = set()
    for t, s in zip(run.t, run.applied, strict=True):
        if s in run.commands and s not in seen:
            seen.add(int(s))
            out.append(t - run.commands[int(s)][0])
    return np.array(out)


def _describe(run: Run, lat: np.ndarray) -> str:
    if len(lat) == 0:
        return f"{run.rtf:g}x: no command heard on the surface was seen applied"
    p50, p90, worst = np.percentile(lat, [50, 90, 100]) / run.rtf
    started = np.flatnonzero(run.applied)[0] if np.any(run.applied) else len(run.applied)
    watchdog = int(np.sum(run.applied[started:] == 0))
    return (
        f"{run.rtf:g}x: {len(lat)} commands applied, latency wall p50 {p50 * 1e3:.1f} ms, "
        f"p90 {p90 * 1e3:.1f} ms, max {worst * 1e3:.1f} ms; {watchdog} state(s) under the "
        f"interpreter's watchdog stop; simulator: {run.log_tail}"
    )


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[float, Run]:
    """One graph run at 1x and one at 10x."""
    out = {}
    for rtf in (1.0, 10.0):
        logdir = tmp_path_factory.mktemp(f"rtf{rtf:g}")
        gen = graph_fixture(logdir)
        graph = next(gen)
        try:
            out[rtf] = _run(graph, rtf)
        finally:
            next(gen, None)
    return out


@pytest.mark.parametrize("rtf", [1.0, 10.0])
def test_graph_runs_the_batch_physics_of_what_it_applied(
    runs: dict[float, Run], rtf: float
) -> None:
    """The poses equal batch's for the commands as applied, within when they took effect."""
    run = runs[rtf]
    scenario = load_scenario(SCENARIO)
    early = _as_applied(run, scenario, earliest=True)
    late = _as_applied(run, scenario, earliest=False)
    assert np.linalg.norm(early[-1, :3] - early[0, :3]) > 2.0, "the run should move metres"
    assert abs(early[-1, 5]) > 0.3, "the run should turn the vehicle"
    spread = np.max(np.abs(late - early), axis=0) + SLACK
    err = np.max(np.abs(run.x - early), axis=0)
    assert np.all(err <= spread), (
        f"graph vs batch of its applied commands: {err.round(4)} beyond {spread.round(4)}; "
        + _describe(run, _latencies(run))
    )


@pytest.mark.parametrize("rtf", [1.0, 10.0])
def test_commands_take_effect_in_order_and_soon(runs: dict[float, Run], rtf: float) -> None:
    """Commands are the schedule's, applied in order, with a median latency under LATENCY_WALL."""
    run = runs[rtf]
    schedule = load_scenario(SCENARIO).body_wrench
    for seq, (stamp, wrench) in run.commands.items():
        assert np.array_equal(wrench, schedule.at(stamp)), (
            f"command {seq} at t={stamp} is not the schedule's"
        )
    applied = run.applied[run.applied != 0]
    assert np.all(np.diff(applied) >= 0), f"an older command applied after a newer one: {applied}"
    lat = _latencies(run)
    assert len(lat) >= 20, f"too few commands seen applied for a median; {_describe(run, lat)}"
    # The state period bounds how late a state can show a command (the measurement's own lag).
    state_period = 1.0 / load_scenario(SCENARIO).graph.state_rate
    bound = LATENCY_WALL * rtf + state_period
    assert np.median(lat) <= bound, _describe(run, lat)
