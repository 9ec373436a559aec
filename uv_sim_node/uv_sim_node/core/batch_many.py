"""Many open-loop batch runs at once: the vehicles stepped side by side in one compiled loop.

:func:`run_open_loop_many` gives, for each scenario, what
:func:`~uv_sim_node.core.batch.run_open_loop` gives (the same trajectory bit for bit: the same
commands, the same world, the same step loop through
:func:`~uv_sim_node.core.simulation.advance_many`), for an ensemble study's chunk of rows. The
thruster commands of scenarios that share their schedule and their vehicle's thrusters are made
(and allocated) once.
"""

from __future__ import annotations

import pickle
from collections.abc import Sequence

import numpy as np

from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.batch import BatchResult, extra_columns, open_loop_commands
from uv_sim_node.core.errors import ModelError, UvError
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.core.simulation import Simulation, advance_many, simulation_from_scenario
from uv_sim_node.core.terrain import Terrain
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import VehicleParams

__all__ = ["run_open_loop_many"]


def run_open_loop_many(
    scenarios: Sequence[Scenario],
    *,
    vehicles: Sequence[VehicleParams | None] | None = None,
    terrains: Sequence[Terrain | None] | None = None,
) -> list[BatchResult | UvError]:
    """``run_open_loop(scenario)`` for every scenario, the vehicles stepped side by side.

    Args:
        scenarios: open-loop scenarios.
        vehicles: per scenario, its vehicle file already read (None: read here).
        terrains: per scenario, its terrain file already read (None: read here if it has one).

    Returns:
        Per scenario its result, or the error its run raises (a ModelError, a ConfigError
        for a bad vehicle or terrain file): a run that fails does not stop the others.
    """
    none: list[None] = [None] * len(scenarios)
    out: list[BatchResult | UvError] = []
    worlds: list[Simulation] = []
    commands: list[tuple[FloatArray, FloatArray]] = []
    made: dict[bytes, tuple[FloatArray, FloatArray]] = {}
    for scenario, vehicle, terrain in zip(
        scenarios, vehicles or none, terrains or none, strict=True
    ):
        try:
            world = simulation_from_scenario(scenario, vehicle=vehicle, terrain=terrain)
            # The commands depend on the schedule, the rates and the thrusters (all that
            # Allocator reads): rows that differ elsewhere (mass, drag, current) share them.
            key = pickle.dumps(
                (world.vehicle.thrusters, scenario.body_wrench, scenario.graph.command_rate,
                 scenario.dt, scenario.steps)
            )  # fmt: skip
            if key not in made:
                made[key] = open_loop_commands(scenario, Allocator(world.vehicle))
        except UvError as exc:  # this run's error, not the others'
            out.append(exc)
            continue
        out.append(BatchResult(t=np.empty(0), states=np.empty((0, 12)), thrust=np.empty(0)))
        worlds.append(world)
        commands.append(made[key])
    runs = iter(zip(worlds, advance_many(worlds, commands), strict=True))
    for at, scenario in enumerate(scenarios):
        if isinstance(out[at], UvError):
            continue
        world, run = next(runs)
        if isinstance(run, ModelError):
            out[at] = run
            continue
        states, thrust = run
        t = np.arange(scenario.steps + 1, dtype=np.float64) * scenario.dt
        columns = extra_columns(world.vehicle.thrusters, thrust, states, world.terrain)
        out[at] = BatchResult(t=t, states=states, thrust=thrust, columns=columns)
    return out
