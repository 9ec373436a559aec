"""Batch runs: a scenario in-process with no DDS (the report's VAX "analysis" mode).

The open-loop run uses the same chain as the node graph, minus the transport: the scenario's
body-wrench demand is sampled at the graph's command rate (what ``command_player`` sends), the
vehicle's allocator turns it into thruster commands (what ``thruster_interpreter`` does), and
:class:`Simulation` steps the thrusters and the rigid body (what ``simulator`` does).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.csv_text import format_rows
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.core.simulation import simulation_from_scenario
from uv_sim_node.core.terrain import Terrain
from uv_sim_node.core.types import FloatArray

CSV_COLUMNS = ("t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


@dataclass(frozen=True)
class BatchResult:
    """A run's trajectory.

    Args:
        t: s, (n+1,) from 0.
        states: (n+1, 12) [x y z phi theta psi u v w p q r], SI, NED, rad.
        thrust: (n+1, m) actual thrust per thruster, N.
        columns: further CSV columns after the state, name -> (n+1,), in order (the thrust
            per thruster ``thrust_<name>``, set points ``sp_<axis>``, ``altitude``, the
            controller's logged values: see :func:`extra_columns`).
        summary: the run's figures for ``batch``'s summary and ``OUT.summary.json`` (errors by
            mode, effort per thruster); empty: batch makes the effort part itself.
    """

    t: FloatArray
    states: FloatArray
    thrust: FloatArray
    columns: Mapping[str, FloatArray] = field(default_factory=dict)
    summary: Mapping[str, Any] = field(default_factory=dict)


def run_open_loop(scenario: Scenario, *, command_delay_steps: int = 0) -> BatchResult:
    """Simulate a scenario's open-loop inputs.

    Args:
        scenario: the scenario.
        command_delay_steps: physics steps between a command leaving the surface and its
            thrust demand reaching the thrusters (0: the ideal graph; > 0 models transport
            latency, e.g. to bound what the graph's latency can change).

    Raises:
        ConfigError: bad ``command_delay_steps``, or a bad vehicle or terrain file.
        ModelError: the state became singular or non-finite.
    """
    if (
        isinstance(command_delay_steps, bool)
        or not isinstance(command_delay_steps, (int, np.integer))
        or command_delay_steps < 0
    ):
        raise ConfigError("command_delay_steps", "must be an integer >= 0", command_delay_steps)
    sim = simulation_from_scenario(scenario)
    thrust_cmds, angle_cmds = open_loop_commands(
        scenario, Allocator(sim.vehicle), command_delay_steps=int(command_delay_steps)
    )
    states, thrust = sim.advance(thrust_cmds, angle_cmds)
    t = np.arange(scenario.steps + 1, dtype=np.float64) * scenario.dt
    columns = extra_columns(sim.vehicle.thrusters, thrust, states, sim.terrain)
    return BatchResult(t=t, states=states, thrust=thrust, columns=columns)


def extra_columns(
    thrusters: Any, thrust: FloatArray, states: FloatArray, terrain: Terrain | None
) -> dict[str, FloatArray]:
    """The CSV columns after the state, by the names ``uv_sim_node.core.run_data`` reads.

    ``thrust_<name>`` (N) per thruster and, over a terrain, ``altitude`` (m, bottom straight
    below the body origin minus its depth; NaN where there is no bottom).
    """
    columns = {f"thrust_{spec.name}": thrust[:, i] for i, spec in enumerate(thrusters)}
    if terrain is not None:
        bottom = [terrain.depth_below(float(x)) for x in states[:, 0]]
        below = np.array([math.nan if b is None else b for b in bottom], dtype=np.float64)
        columns["altitude"] = below - states[:, 2]
    return columns


def open_loop_commands(
    scenario: Scenario, allocator: Allocator, *, command_delay_steps: int = 0
) -> tuple[FloatArray, FloatArray]:
    """The thruster commands held over each physics step of an open-loop run.

    The surface sends ``body_wrench`` at its time every ``1 / (command_rate dt)`` steps
    (what ``command_player`` does); each command is allocated (what ``thruster_interpreter``
    does) and reaches the thrusters ``command_delay_steps`` steps later, where it holds until
    the next one. Before the first arrives the thrusters are commanded to zero. Open loop, the
    commands do not depend on the state, so they are made before the run; each distinct
    demand is allocated once.

    Args:
        scenario: the scenario.
        allocator: the vehicle's allocator.
        command_delay_steps: >= 0, physics steps of transport delay.

    Returns:
        (thrust (n, m) N, angle (n, m) rad) for the n = ``scenario.steps`` steps.
    """
    n = scenario.steps
    dt = scenario.dt
    m = len(allocator.params.thrusters)
    every = max(1, round(1.0 / (scenario.graph.command_rate * dt)))
    thrust = np.zeros((n, m))
    angle = np.zeros((n, m))
    first = min(command_delay_steps, n)  # the step at which the first command arrives
    sent = np.arange(n - first) // every  # index of the command in force, per step from first
    demands = scenario.body_wrench.per_step(n, dt)[::every]  # command c is sent at c * every
    used = int(sent[-1]) + 1 if len(sent) else 0
    demands = np.ascontiguousarray(demands[:used])
    # A schedule holds each demand over many commands: allocate where the demand's bits change
    # (an equal demand allocates to the same bits, so nothing else needs a call) and hold the
    # result up to the next change, without a Python step per command.
    bits = demands.view(np.uint64)
    change = np.concatenate([[used > 0], (bits[1:] != bits[:-1]).any(axis=1)])
    starts = np.flatnonzero(change)
    table_t = np.empty((len(starts), m))
    table_a = np.empty((len(starts), m))
    for row, c in enumerate(starts):
        out = allocator.allocate(np.array(demands[c]))
        table_t[row], table_a[row] = out.thrust, out.angle
    held = np.cumsum(change) - 1  # command c -> the row of its demand
    thrust[first:] = table_t[held[sent]]
    angle[first:] = table_a[held[sent]]
    return thrust, angle


def write_csv(result: BatchResult, path: Path) -> None:
    """Write the run as CSV, one row per physics step from t = 0.

    The columns are ``t,x,y,z,phi,theta,psi,u,v,w,p,q,r`` and then ``result.columns``.
    The numbers are ``f"{v:.9g}"``, written by the compiled
    :func:`~uv_sim_node.core.csv_text.format_rows` (the bytes ``csv.writer`` writes for those
    strings, ~15x faster).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    header = io.StringIO(newline="")
    csv.writer(header).writerow([*CSV_COLUMNS, *result.columns])  # quotes a name if it must
    extra = [np.asarray(v, dtype=np.float64) for v in result.columns.values()]
    table = np.column_stack([result.t, result.states, *extra])
    with path.open("wb") as stream:
        stream.write(header.getvalue().encode("utf-8"))
        for start in range(0, len(table), 16384):  # in blocks: the text is never all in memory
            stream.write(format_rows(table[start : start + 16384]))
