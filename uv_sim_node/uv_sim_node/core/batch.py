"""Batch runs: a scenario in-process with no DDS (the report's VAX "analysis" mode).

The open-loop run uses the same chain as the node graph, minus the transport: the scenario's
body-wrench demand is sampled at the graph's command rate (what ``command_player`` sends), the
vehicle's allocator turns it into thruster commands (what ``thruster_interpreter`` does), and
:class:`Simulation` steps the thrusters and the rigid body (what ``simulator`` does).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.config import FloatArray
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.core.simulation import simulation_from_scenario

CSV_COLUMNS = ("t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


@dataclass(frozen=True)
class BatchResult:
    """A run's trajectory.

    Args:
        t: s, (n+1,) from 0.
        states: (n+1, 12) [x y z phi theta psi u v w p q r], SI, NED, rad.
        thrust: (n+1, m) actual thrust per thruster, N.
    """

    t: FloatArray
    states: FloatArray
    thrust: FloatArray


def run_open_loop(scenario: Scenario, *, command_delay_steps: int = 0) -> BatchResult:
    """Simulate a scenario's open-loop inputs.

    Args:
        scenario: the scenario.
        command_delay_steps: physics steps between a command leaving the surface and its
            thrust demand reaching the thrusters (0: the ideal graph; > 0 models transport
            latency, e.g. to bound what the graph's latency can change).

    Raises:
        ConfigError: bad vehicle or terrain file.
        ModelError: the state became singular or non-finite.
    """
    sim = simulation_from_scenario(scenario)
    allocator = Allocator(sim.vehicle)
    n = scenario.steps
    every_cmd = max(1, round(1.0 / (scenario.graph.command_rate * scenario.dt)))
    states = np.empty((n + 1, 12))
    thrust = np.empty((n + 1, len(sim.thruster_names)))
    states[0] = sim.state
    thrust[0] = sim.thrusters.thrust
    schedule = scenario.body_wrench
    if command_delay_steps < 0:
        raise ConfigError("command_delay_steps", "must be >= 0", command_delay_steps)
    for k in range(n):
        sent = k - command_delay_steps
        if sent >= 0 and sent % every_cmd == 0:
            out = allocator.allocate(schedule.at(sent * scenario.dt))
            sim.command_thrusters(out.thrust, out.angle)
        sim.step()
        states[k + 1] = sim.state
        thrust[k + 1] = sim.thrusters.thrust
    t = np.arange(n + 1, dtype=np.float64) * scenario.dt
    return BatchResult(t=t, states=states, thrust=thrust)


def write_csv(result: BatchResult, path: Path) -> None:
    """Write ``t,x,y,z,phi,theta,psi,u,v,w,p,q,r``, one row per physics step from t = 0."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(CSV_COLUMNS)
        table = np.column_stack([result.t, result.states])
        writer.writerows([f"{v:.9g}" for v in row] for row in table)
