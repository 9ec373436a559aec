"""Scenario files: what a run simulates and how (DESIGN §8).

A scenario names the vehicle, terrain, current, link, initial state, inputs, duration and rates.
Shipped scenarios live in ``uv_sim_node/uv_sim_node/data/scenarios/``; a scenario is named by
its file stem (``orientation_step``) or by a path.

Only the fields of the open-loop foundation are read here; later modes (controllers, bottom
following, the ALVIN autopilot) add their own sections to ``ALLOWED_KEYS`` and to
:class:`Scenario`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uv_sim_node.core.config import (
    get_float,
    get_int,
    get_mapping,
    get_str,
    get_vector,
    load_yaml_mapping,
    reject_unknown,
)
from uv_sim_node.core.current import CurrentSpec, current_from_mapping
from uv_sim_node.core.disturbance import WrenchFrame, WrenchSchedule, wrench_schedule_from_rows
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.link_model import LinkSpec, link_from_mapping
from uv_sim_node.core.sync import Pacing, parse_pacing
from uv_sim_node.core.terrain import terrain_path
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import resolve_vehicle_path

SCENARIO_DIR = Path(__file__).resolve().parent.parent / "data" / "scenarios"

ALLOWED_KEYS = (
    "name",
    "description",
    "vehicle",
    "terrain",
    "duration",
    "dt",
    "seed",
    "initial",
    "current",
    "link",
    "inputs",
    "graph",
    "control",
)
MAX_DT = 0.1  # s; RK4 at larger steps is not accurate for the fastest vehicle modes here
MAX_STEPS = 10_000_000  # physics steps per run: 28 h at 10 ms, ~1 GB of recorded states


@dataclass(frozen=True)
class InitialState:
    """Initial pose and velocity.

    Args:
        position: m, NED (z = depth, positive down).
        euler: rad, [phi, theta, psi].
        velocity: body FRD [u, v, w] m/s and [p, q, r] rad/s.
    """

    position: FloatArray
    euler: FloatArray
    velocity: FloatArray

    def state_vector(self) -> FloatArray:
        """The 12-state vector [x y z phi theta psi u v w p q r] of the dynamics core."""
        return np.concatenate([self.position, self.euler, self.velocity])


@dataclass(frozen=True)
class GraphSettings:
    """How the node graph runs the scenario (ignored by batch runs).

    Args:
        pacing: ``realtime`` (the world follows the wall clock and slips when the machine
            stalls) or ``sync`` (the world waits for every participant of the loop at each
            round: the batch answer under any load); docs/sync.md.
        realtime_factor: sim seconds per wall second (> 0); in ``sync`` a ceiling, and 0
            there means as fast as the graph goes.
        command_rate: Hz, rate of the open-loop body commands from the surface.
        imu_rate: Hz, attitude and body rates.
        depth_rate: Hz.
        position_fix_rate: Hz, the surface tracking fix (ch. 5.4: "roughly").
        position_fix_noise: m, standard deviation of the fix per axis.
        state_rate: Hz, the true state on /sim/state.
        watchdog_timeout: s of sim time without commands before the interpreter stops.
    """

    realtime_factor: float = 1.0
    command_rate: float = 20.0
    imu_rate: float = 50.0
    depth_rate: float = 20.0
    position_fix_rate: float = 1.0
    position_fix_noise: float = 0.3
    state_rate: float = 50.0
    watchdog_timeout: float = 1.0
    pacing: Pacing = Pacing.REALTIME


DEFAULT_CONTROL_MODE = "orientation"
"""The mode of a ``control`` section that names none (the report's first controller, ch. 4)."""


def publish_every(rate: float, dt: float) -> int:
    """Physics steps between two messages of a stream at ``rate`` Hz (at least one; ``dt`` in s).

    The simulator publishes at every such step from t = 0, and every reader that models it (the
    batch runs, the nodes' sync rounds) counts the same way.
    """
    return max(1, round(1.0 / (rate * dt)))


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.

    Args:
        name: the scenario's name (file stem unless given).
        source: the file it came from.
        vehicle: a shipped vehicle name or a path (resolved by ``load_vehicle``).
        terrain: a shipped terrain name or a path, or "" for none.
        duration: s of sim time.
        dt: s, physics step.
        seed: seeds every random process of the run that has no seed of its own (the
            current's turbulence and the link's losses, unless ``current.seed`` or
            ``link.seed`` is given).
        initial: the initial state.
        current: the water current.
        link: the surface-vehicle link (graph only).
        body_wrench: demanded body wrench to the vehicle's thrusters over time.
        disturbance: external body wrench over time (manipulator reaction, ch. 4.5).
        graph: node-graph settings.
        control: the closed-loop controller's section, kept raw here and validated by the
            controller cores (``uv_control_nodes.core.closed_loop``); {} for open loop.
    """

    name: str
    source: str
    vehicle: str
    terrain: str
    duration: float
    dt: float
    seed: int
    initial: InitialState
    current: CurrentSpec
    link: LinkSpec
    body_wrench: WrenchSchedule
    disturbance: WrenchSchedule
    graph: GraphSettings = field(default_factory=GraphSettings)
    description: str = ""
    control: dict[str, Any] = field(default_factory=dict)

    @property
    def control_mode(self) -> str:
        """The ``control`` section's mode ("" for an open-loop scenario).

        :data:`DEFAULT_CONTROL_MODE` when the section names none; the controller cores check
        the name.
        """
        return str(self.control.get("mode", DEFAULT_CONTROL_MODE)) if self.control else ""

    @property
    def steps(self) -> int:
        """Physics steps in the run (the CSV has ``steps + 1`` rows, from t = 0)."""
        return math.floor(self.duration / self.dt + 1e-9)


def shipped_scenarios() -> list[str]:
    """Names of the scenarios that ship with the project."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def resolve_scenario_path(name_or_path: str | Path) -> Path:
    """A shipped name (``orientation_step``) or a path to a scenario file.

    Raises:
        ConfigError: neither a file nor a shipped name.
    """
    text = str(name_or_path)
    path = Path(text)
    if path.is_file():
        return path
    shipped = SCENARIO_DIR / f"{text}.yaml"
    if "/" not in text and not text.endswith((".yaml", ".yml")) and shipped.is_file():
        return shipped
    raise ConfigError(
        "scenario",
        f"no such file or shipped scenario; shipped: {', '.join(shipped_scenarios())}",
        text,
    )


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read and validate a scenario file.

    Raises:
        ConfigError: the first bad field, named with its value.
    """
    path = resolve_scenario_path(name_or_path)
    return scenario_from_mapping(
        load_yaml_mapping(path, what="scenario"), source=str(path), default_name=path.stem
    )


def scenario_from_mapping(
    data: Mapping[str, Any], *, source: str = "", default_name: str = "scenario"
) -> Scenario:
    """Validate a scenario given as a mapping (the parsed YAML).

    The vehicle and terrain are resolved (a shipped name must exist, a path must be a file)
    but not read: :func:`~uv_sim_node.core.simulation.simulation_from_scenario` reads them.

    Raises:
        ConfigError: the first bad field, named with its value.
    """
    reject_unknown(data, ALLOWED_KEYS, "", source)
    vehicle = get_str(data, "vehicle", "", source)
    if not vehicle.strip():
        raise ConfigError("vehicle", "must not be empty", vehicle, source=source)
    vehicle = _beside(vehicle, source)
    _check_file("vehicle", vehicle, resolve_vehicle_path, source)
    terrain = get_str(data, "terrain", "", source, default="")
    if terrain:
        terrain = _beside(terrain, source)
        _check_file("terrain", terrain, terrain_path, source)
    duration = get_float(data, "duration", "", source, minimum=0.0, strict_minimum=True)
    dt = get_float(
        data, "dt", "", source, default=0.01, minimum=0.0, strict_minimum=True, maximum=MAX_DT
    )
    if dt > duration:
        raise ConfigError("dt", f"must not exceed duration ({duration:g} s)", dt, source=source)
    if duration / dt > MAX_STEPS:
        raise ConfigError(
            "duration",
            f"is more than {MAX_STEPS} steps of dt = {dt:g} s; split the run",
            duration,
            source=source,
        )
    seed = get_int(data, "seed", "", source, default=0, minimum=0)
    inputs = get_mapping(data, "inputs", "", source, default={})
    reject_unknown(inputs, ("body_wrench", "disturbance"), "inputs", source)
    body_wrench = wrench_schedule_from_rows(
        inputs.get("body_wrench", []), "inputs.body_wrench", source
    )
    if body_wrench.frame is not WrenchFrame.BODY:
        # The demand goes to the vehicle's allocator, which works in body axes (DESIGN §1).
        raise ConfigError(
            "inputs.body_wrench.frame",
            "must be body: the thrusters' demand is a body wrench",
            body_wrench.frame.value,
            source=source,
        )
    return Scenario(
        name=get_str(data, "name", "", source, default=default_name),
        source=source,
        vehicle=vehicle,
        terrain=terrain,
        duration=duration,
        dt=dt,
        seed=seed,
        initial=_initial(get_mapping(data, "initial", "", source, default={}), source),
        current=current_from_mapping(
            _seeded(get_mapping(data, "current", "", source, default={}), seed),
            "current",
            source,
        ),
        link=link_from_mapping(
            _seeded(get_mapping(data, "link", "", source, default={}), seed), "link", source
        ),
        body_wrench=body_wrench,
        disturbance=wrench_schedule_from_rows(
            inputs.get("disturbance", []), "inputs.disturbance", source
        ),
        graph=_graph(get_mapping(data, "graph", "", source, default={}), source),
        description=get_str(data, "description", "", source, default=""),
        control=get_mapping(data, "control", "", source, default={}),
    )


def _beside(value: str, source: str) -> str:
    """Resolve a relative file path of a scenario file against that file's folder.

    A scenario and its vehicle or terrain can then be moved together and run from anywhere. A
    shipped name, an absolute path, or a path that exists only relative to the current folder
    is kept as written.
    """
    looks_like_path = "/" in value or value.endswith((".yaml", ".yml"))
    if not looks_like_path or Path(value).is_absolute() or not source:
        return value
    scenario_file = Path(source)
    if not scenario_file.is_file():
        return value
    beside = scenario_file.parent / value
    return str(beside) if beside.is_file() or not Path(value).is_file() else value


def _check_file(field_name: str, value: str, resolve: Callable[[str], Path], source: str) -> None:
    """A shipped name or a path that must resolve to an existing file."""
    try:
        path = resolve(value)
    except ConfigError as exc:  # an unknown shipped name: say which scenario named it
        raise ConfigError(field_name, exc.problem, value, source=source) from None
    if not path.is_file():
        raise ConfigError(field_name, "not an existing file", value, source=source)


def _seeded(data: Mapping[str, Any], seed: int) -> dict[str, Any]:
    """``data`` with the scenario's seed as its ``seed`` when it has none of its own."""
    out = dict(data)
    out.setdefault("seed", seed)
    return out


def _initial(data: Mapping[str, Any], source: str) -> InitialState:
    reject_unknown(data, ("position", "euler_deg", "velocity"), "initial", source)
    euler_deg = get_vector(data, "euler_deg", "initial", source, 3, default=[0.0, 0.0, 0.0])
    if abs(euler_deg[1]) >= 89.0:
        # T(Theta) is singular at pitch +-90 deg (DESIGN §3): refuse to start next to it.
        raise ConfigError(
            "initial.euler_deg[1]",
            "pitch must be within +-89 deg",
            float(euler_deg[1]),
            source=source,
        )
    return InitialState(
        position=get_vector(data, "position", "initial", source, 3, default=[0.0, 0.0, 0.0]),
        euler=np.radians(euler_deg),
        velocity=get_vector(data, "velocity", "initial", source, 6, default=[0.0] * 6),
    )


def _graph(data: Mapping[str, Any], source: str) -> GraphSettings:
    defaults = GraphSettings()
    names = tuple(GraphSettings.__dataclass_fields__)
    reject_unknown(data, names, "graph", source)
    pacing = parse_pacing(data.get("pacing", defaults.pacing.value), "graph.pacing", source)
    values: dict[str, Any] = {"pacing": pacing}
    for name in names:
        if name == "pacing":
            continue
        default = getattr(defaults, name)
        # position_fix_noise may be 0; so may a sync run's realtime_factor (no ceiling).
        minimum_zero_ok = name == "position_fix_noise" or (
            name == "realtime_factor" and pacing is Pacing.SYNC
        )
        values[name] = get_float(
            data,
            name,
            "graph",
            source,
            default=default,
            minimum=0.0,
            strict_minimum=not minimum_zero_ok,
        )
    return GraphSettings(**values)
