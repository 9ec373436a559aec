"""Closed-loop batch runs: a scenario with its controller in-process, no DDS.

The chain is the one the node graph runs, minus the transport: at every controller sample the
sensors are read from the true state (optionally with seeded noise), the controller's
:meth:`~uv_control_nodes.core.measurement.BodyController.update` gives a body wrench demand, the
scenario's open-loop ``inputs.body_wrench`` is added, the vehicle's allocator turns the sum into
thruster commands (``thruster_interpreter``), and :class:`~uv_sim_node.core.simulation.Simulation`
holds them over the physics steps up to the next sample (``simulator``).

The scenario's ``control`` section::

    control:
      mode: orientation          # the built-in controller; others come with controller_factory
      sample_time: 0.05          # s, >= 0.030, an integer multiple of the scenario's dt
      poles: {wn: 1.0, zeta: 0.7, p3: 2.0, observer_speedup: 5.0}   # rad/s, -, 1/s, -
      redesign: true             # online redesign (false: the fixed design)
      redesign_threshold: 0.05   # relative change of C or K2 that triggers it
      damping_floor: 5.0         # N m s/rad
      noise: {euler_deg: 0.0, rates_deg_s: 0.0}   # standard deviations, seeded by ``seed``
      setpoints: [[t, phi_deg, theta_deg, psi_deg], ...]   # held from t to the next row

``mode: position`` (:class:`~uv_control_nodes.core.position.PositionController`) reads, with the
defaults of :class:`~uv_control_nodes.core.position.PositionConfig`::

    control:
      mode: position
      sample_time: 0.1           # s, >= 0.030, an integer multiple of dt
      poles:                     # per axis group: rad/s, -, 1/s, -
        horizontal: {wn: 0.4, zeta: 0.9, p3: 0.8}   # x and y (a slow loop: a 1 Hz noisy fix)
        vertical: {wn: 0.6, zeta: 0.9, p3: 0.8, observer_speedup: 5.0}   # z (depth each sample)
      redesign: true
      redesign_threshold: 0.2    # relative change of the linearised drag C
      fix_rate: 0.2              # 1/s, the horizontal observers' error decay between fixes
      fix_period: 1.0            # s; default 1 / graph.position_fix_rate (>= sample_time)
      integral_rate: 0.1         # 1/s, integral gain as a fraction of the loop stiffness
      integral_band: 1.0         # m, the integral runs only this close to the set point
      speed_floor: 0.05          # m/s, the drag is linearised at this speed at rest
      max_tilt_deg: 15.0         # deg, in (0, 90): the side tilt a force may cause
      noise: {euler_deg: 0.0, rates_deg_s: 0.0}
      setpoints: [[t, x, y, z], ...]   # m, NED (z depth, >= 0), held from t to the next row

``damping_floor`` is orientation only; ``fix_rate`` to ``max_tilt_deg`` are position only.

**Other modes** live in their own modules, named in :data:`EXTERNAL_MODES` and imported when a
scenario uses them. Such a module defines ``parse_control(data, source)``, which validates the
whole section and returns a config with the fields of :class:`ModeConfig`, and
``make_controller(scenario, config, allocator)``.

**Sonars.** Every sonar of the vehicle pings as the graph's simulator publishes it: at every
``round(1 / (rate dt))`` physics steps from t = 0, against the scenario's terrain, at the angle
then in force (a steerable sonar: the controller's last ``sonar_commands()``, applied from the
step after the update, else the mounting pitch). A sample hands over the pings taken strictly
before it (``Measurement.sonars``): in the graph the simulator sends a step's sonar pings after
its IMU message, so the ping of the sample's own step arrives after the sample.

The ship's tracking fix reaches every controller (``Measurement.position_fix``) as the graph's
simulator publishes it: at every ``graph.position_fix_rate`` physics step (every
``round(1 / (rate dt))`` steps from t = 0) the true NED position plus seeded Gaussian noise of
standard deviation ``graph.position_fix_noise`` per axis (its own stream, seeded from ``seed``);
the newest fix since the previous sample is handed over at the next sample, None when there was
none. Depth is exact at every sample.

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 4 (Figs. 4.6, 4.7) and ch. 5.4 (the
    surface computer, the link and the remote micro).
"""

from __future__ import annotations

import importlib
import itertools
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from uv_control_nodes.core import control_section as section
from uv_control_nodes.core.axis_model import DesignError
from uv_control_nodes.core.command_path import CommandPath
from uv_control_nodes.core.design import PoleSpec
from uv_control_nodes.core.measurement import (
    BodyController,
    ControllerStatus,
    Measurement,
    SonarEcho,
    echo_from_ping,
    echo_from_range,
    take_fix,
)
from uv_control_nodes.core.modes import Mode
from uv_control_nodes.core.orientation import OrientationController, OrientationSettings
from uv_control_nodes.core.position import PositionConfig, PositionController
from uv_sim_node.core import kinematics
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.config import (
    get_float,
    get_mapping,
    get_str,
    reject_unknown,
    to_float,
)
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.position_fix import PositionFix
from uv_sim_node.core.scenario import DEFAULT_CONTROL_MODE, Scenario, publish_every
from uv_sim_node.core.simulation import Simulation, simulation_from_scenario, sonar_reading
from uv_sim_node.core.sonar import range_message_value
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import load_vehicle

__all__ = [
    "EXTERNAL_MODES",
    "MODES",
    "ClosedLoopResult",
    "ControlSpec",
    "ControllerFactory",
    "ModeConfig",
    "control_from_mapping",
    "mode_of",
    "orientation_controller",
    "position_controller",
    "run_closed_loop",
]

BUILT_IN_MODES = ("orientation", "position")
EXTERNAL_MODES: dict[str, str] = {
    "bottom_follow": "uv_control_nodes.core.bottom_follow",
    "alvin_autopilot": "uv_control_nodes.core.alvin_autopilot",
}
"""Mode -> the module that defines its ``parse_control`` and ``make_controller``."""
MODES = (*BUILT_IN_MODES, *EXTERNAL_MODES)
_POSITION_ONLY = (
    "fix_rate",
    "fix_period",
    "integral_rate",
    "integral_band",
    "speed_floor",
    "max_tilt_deg",
)
_CONTROL_KEYS = (
    "mode",
    "sample_time",
    "poles",
    "redesign",
    "redesign_threshold",
    "damping_floor",
    "noise",
    "setpoints",
    *_POSITION_ONLY,
)
_ORIENTATION_ONLY = ("damping_floor",)
_ORIENTATION_POLES = PoleSpec(wn=1.0, zeta=0.7, p3=2.0, observer_speedup=5.0)


@dataclass(frozen=True)
class ControlSpec:
    """A validated ``control`` section.

    Args:
        mode: ``orientation`` or ``position``.
        sample_time: s.
        poles: the pole specification.
        redesign: online redesign on.
        redesign_threshold: relative model change that triggers a redesign.
        damping_floor: N m s/rad (N s/m on a translational axis).
        euler_noise: rad, standard deviation of the attitude sensor's noise.
        rates_noise: rad/s, standard deviation of the rate sensor's noise.
        setpoint_times: s, (k,) increasing.
        setpoints: (k, 3) the set points in SI (rad for orientation: converted from degrees;
            m for position).
        position: mode ``position``: the position controller's tuning (its ``fix_period`` is
            the section's, or 1 s when not given: see ``fix_period``); None otherwise.
            ``poles`` is then its horizontal specification and ``damping_floor`` unused.
        fix_period: s, the section's ``fix_period``, or None: the factory takes
            ``1 / graph.position_fix_rate`` (at least ``sample_time``).
    """

    mode: str
    sample_time: float
    poles: PoleSpec
    redesign: bool
    redesign_threshold: float
    damping_floor: float
    euler_noise: float
    rates_noise: float
    setpoint_times: FloatArray
    setpoints: FloatArray
    position: PositionConfig | None = None
    fix_period: float | None = None


class ModeConfig(Protocol):
    """What the batch runner and the node shell need of any mode's validated section."""

    @property
    def sample_time(self) -> float:
        """s, >= 0.030."""

    @property
    def euler_noise(self) -> float:
        """rad, standard deviation of the attitude sensor's noise."""

    @property
    def rates_noise(self) -> float:
        """rad/s, standard deviation of the rate sensor's noise."""

    @property
    def setpoint_times(self) -> FloatArray:
        """s, (k,) increasing."""

    @property
    def setpoints(self) -> FloatArray:
        """(k, n) the scheduled set points, SI."""


ControllerFactory = Callable[[Scenario, Any, Allocator], BodyController]
"""Makes the controller of a run from the scenario, its validated control section (a
:class:`ControlSpec` for the built-in modes, the mode module's config otherwise) and the
allocator."""


def mode_of(data: Mapping[str, Any], source: str = "") -> str:
    """The ``control.mode`` of a section (default ``DEFAULT_CONTROL_MODE``), checked."""
    return get_str(data, "mode", "control", source, default=DEFAULT_CONTROL_MODE, choices=MODES)


def _external(mode: str) -> Any:
    return importlib.import_module(EXTERNAL_MODES[mode])


def control_from_mapping(data: Mapping[str, Any], source: str = "") -> Any:
    """Validate a scenario's ``control`` section (see the module docstring).

    Returns:
        A :class:`ControlSpec` for the built-in modes; the mode module's config (with the
        fields of :class:`ModeConfig`) for the modes of :data:`EXTERNAL_MODES`.

    Raises:
        ConfigError: the first bad field, named (``control.poles.wn``) with its value.
    """
    f = "control"
    mode = mode_of(data, source)
    if mode in EXTERNAL_MODES:
        return _external(mode).parse_control(data, source)
    reject_unknown(data, _CONTROL_KEYS, f, source)
    other = _POSITION_ONLY if mode == "orientation" else _ORIENTATION_ONLY
    for key in other:
        if key in data:
            raise ConfigError(
                f"control.{key}", f"is not a field of mode {mode}", data[key], source=source
            )
    if mode == "position":
        return _position_spec(data, source)
    sample_time = section.sample_time(data, 0.05, source)
    poles_map = get_mapping(data, "poles", f, source, default={})
    poles = section.pole_values(poles_map, _ORIENTATION_POLES, "control.poles", source)
    redesign = section.flag(data, "redesign", True, source)
    threshold = get_float(
        data, "redesign_threshold", f, source, default=0.05, minimum=0.0, strict_minimum=True
    )
    floor = get_float(data, "damping_floor", f, source, default=5.0, minimum=0.0)
    euler_noise, rates_noise = section.sensor_noise(data, source)
    times, values = _setpoints(data.get("setpoints", []), mode, source)
    return ControlSpec(
        mode=mode,
        sample_time=sample_time,
        poles=PoleSpec(**poles),
        redesign=redesign,
        redesign_threshold=threshold,
        damping_floor=floor,
        euler_noise=euler_noise,
        rates_noise=rates_noise,
        setpoint_times=times,
        setpoints=values,
    )


def _position_spec(data: Mapping[str, Any], source: str) -> ControlSpec:
    """The ``control`` section of mode ``position`` (mode and unknown keys already checked)."""
    f = "control"
    d = PositionConfig()
    sample_time = section.sample_time(data, d.sample_time, source)
    poles_map = get_mapping(data, "poles", f, source, default={})
    reject_unknown(poles_map, ("horizontal", "vertical"), "control.poles", source)
    horizontal = section.pole_spec(poles_map, "horizontal", d.horizontal, source)
    vertical = section.pole_spec(poles_map, "vertical", d.vertical, source)
    redesign = section.flag(data, "redesign", d.redesign, source)

    def positive(key: str, default: float, *, zero_ok: bool = False) -> float:
        return get_float(
            data, key, f, source, default=default, minimum=0.0, strict_minimum=not zero_ok
        )

    threshold = positive("redesign_threshold", d.redesign_threshold)
    fix_rate = positive("fix_rate", d.fix_rate)
    fix_period: float | None = None
    if "fix_period" in data:
        fix_period = get_float(data, "fix_period", f, source, minimum=sample_time)
    integral_rate = positive("integral_rate", d.integral_rate, zero_ok=True)
    integral_band = positive("integral_band", d.integral_band)
    speed_floor = positive("speed_floor", d.speed_floor)
    tilt = positive("max_tilt_deg", math.degrees(d.max_tilt))
    if tilt >= 90.0:
        raise ConfigError("control.max_tilt_deg", "must be < 90", tilt, source=source)
    euler_noise, rates_noise = section.sensor_noise(data, source)
    config = PositionConfig(
        sample_time=sample_time,
        horizontal=horizontal,
        vertical=vertical,
        fix_rate=fix_rate,
        fix_period=max(sample_time, d.fix_period) if fix_period is None else fix_period,
        integral_rate=integral_rate,
        integral_band=integral_band,
        speed_floor=speed_floor,
        redesign=redesign,
        redesign_threshold=threshold,
        max_tilt=math.radians(tilt),
    )
    times, values = _setpoints(data.get("setpoints", []), "position", source)
    for i, v in enumerate(values):
        for j, name in enumerate(("x", "y")):
            if abs(v[j]) > config.max_horizontal:
                raise ConfigError(
                    f"control.setpoints[{i}][{j + 1}]",
                    f"|{name}| must be <= {config.max_horizontal:g} m",
                    float(v[j]),
                    source=source,
                )
        if not 0.0 <= v[2] <= config.max_depth:
            raise ConfigError(
                f"control.setpoints[{i}][3]",
                f"depth z must be in [0, {config.max_depth:g}] m",
                float(v[2]),
                source=source,
            )
    return ControlSpec(
        mode="position",
        sample_time=sample_time,
        poles=horizontal,
        redesign=redesign,
        redesign_threshold=threshold,
        damping_floor=0.0,
        euler_noise=euler_noise,
        rates_noise=rates_noise,
        setpoint_times=times,
        setpoints=values,
        position=config,
        fix_period=fix_period,
    )


def _setpoints(rows: Any, mode: str, source: str) -> tuple[FloatArray, FloatArray]:
    """Read ``control.setpoints`` of the built-in modes: the times (s) and the set points.

    The rows are [t, phi_deg, theta_deg, psi_deg] (converted to rad) or [t, x, y, z] (m, NED).
    """
    degrees = mode == "orientation"

    def values(row: Sequence[Any], name: str) -> list[float]:
        v = [to_float(row[j], f"{name}[{j}]", source) for j in (1, 2, 3)]
        return [math.radians(x) for x in v] if degrees else v

    unit = "phi_deg, theta_deg, psi_deg" if degrees else "x, y, z"
    return section.setpoint_rows(
        rows, (4,), 3, values, source, list_words="t, a, b, c", row_words=f"[t, {unit}]"
    )


def orientation_controller(
    scenario: Scenario, spec: ControlSpec, allocator: Allocator
) -> OrientationController:
    """The built-in factory of the ``orientation`` mode."""
    settings = OrientationSettings(
        sample_time=spec.sample_time,
        poles=spec.poles,
        redesign=spec.redesign,
        redesign_threshold=spec.redesign_threshold,
        damping_floor=spec.damping_floor,
    )
    return OrientationController(allocator, settings)


def position_controller(
    scenario: Scenario, spec: ControlSpec, allocator: Allocator
) -> PositionController:
    """The built-in factory of the ``position`` mode.

    The nominal fix interval is the section's ``fix_period``, else the graph's
    ``1 / position_fix_rate`` (at least one sample).
    """
    config = spec.position if spec.position is not None else PositionConfig(spec.sample_time)
    period = spec.fix_period
    if period is None:
        period = max(spec.sample_time, 1.0 / scenario.graph.position_fix_rate)
    vehicle = load_vehicle(scenario.vehicle)  # the file the simulation reads
    return PositionController(vehicle, replace(config, fix_period=period), allocator)


_FACTORIES: dict[str, ControllerFactory] = {
    "orientation": orientation_controller,
    "position": position_controller,
}


@dataclass(frozen=True)
class ClosedLoopResult:
    """A closed-loop run.

    Args:
        t: s, (n+1,) physics step times from 0.
        states: (n+1, 12) [x y z phi theta psi u v w p q r], SI, NED, rad.
        thrust: (n+1, m) actual thrust per thruster, N (N m for moment actuators).
        sample_t: s, (k,) the controller's sample times.
        setpoints: (k, 3) the set point handed to the controller at each sample (SI), NaN
            before the first row of the schedule.
        demands: (k, 6) the controller's body wrench demand at each sample, N and N m.
        status: the controller's status at the end.
        wall_time: s, wall time of the loop (for the real-time factor).
        log: the controller's per-sample ``log()`` values, name -> (k,), when it has one.
    """

    t: FloatArray
    states: FloatArray
    thrust: FloatArray
    sample_t: FloatArray
    setpoints: FloatArray
    demands: FloatArray
    status: ControllerStatus
    wall_time: float
    log: dict[str, FloatArray] = field(default_factory=dict)

    @property
    def realtime_factor(self) -> float:
        """Sim seconds per wall second."""
        return float(self.t[-1]) / self.wall_time if self.wall_time > 0.0 else math.inf


def run_closed_loop(
    scenario: Scenario, controller_factory: ControllerFactory | None = None
) -> ClosedLoopResult:
    """Simulate a scenario under its ``control`` section's controller.

    Args:
        scenario: the scenario; its ``control`` section is validated here.
        controller_factory: makes the controller (default: the mode's own). A controller with
            a ``set_setpoint(values)`` method receives the schedule's rows; one with
            ``sonar_commands()`` points the steerable sonars; one with ``log()`` fills
            ``ClosedLoopResult.log``.

    Raises:
        ConfigError: a bad ``control`` section, a sample time that is not an integer multiple
            of ``dt``, or a controller that cannot be made (the message names the field).
        ModelError: the state became singular or non-finite.
    """
    source = scenario.source
    spec = control_from_mapping(scenario.control, source)
    ratio = spec.sample_time / scenario.dt
    every = round(ratio)
    if every < 1 or abs(ratio - every) > 1e-9 * max(1.0, ratio):
        raise ConfigError(
            "control.sample_time",
            f"must be an integer multiple of dt = {scenario.dt:g} s",
            spec.sample_time,
            source=source,
        )
    sim = simulation_from_scenario(scenario)
    allocator = Allocator(sim.vehicle)
    mode = mode_of(scenario.control, source)
    factory = controller_factory
    if factory is None:
        factory = _FACTORIES[mode] if mode in _FACTORIES else _external(mode).make_controller
    try:
        controller = factory(scenario, spec, allocator)
    except DesignError as exc:
        raise ConfigError("control", str(exc), scenario.control, source=source) from None
    set_setpoint = getattr(controller, "set_setpoint", None)
    sonar_commands = getattr(controller, "sonar_commands", None)
    log_values = getattr(controller, "log", None)
    log_rows: list[Mapping[str, float]] = []
    path = CommandPath(sim.vehicle, Mode(mode), scenario.graph.watchdog_timeout)
    sensors = _Sensors(scenario, sim)

    n = scenario.steps
    dt_ns = round(scenario.dt * 1e9)
    period_ns = round(spec.sample_time * 1e9)
    m = len(sim.thruster_names)
    states = np.empty((n + 1, 12))
    thrust = np.empty((n + 1, m))
    states[0] = sim.state
    thrust[0] = sim.thrusters.thrust
    width = spec.setpoints.shape[1] if spec.setpoints.ndim == 2 else 3
    sample_grid: list[int] = []
    setpoints: list[FloatArray] = []
    demands: list[FloatArray] = []
    rng = np.random.default_rng(scenario.seed)
    euler_noise, rates_noise = spec.euler_noise, spec.rates_noise
    row = -1
    times = spec.setpoint_times
    # What the thrusters hold: nothing before sample 0; then the interpreter's output
    # (float64 (m,) arrays, advance_held's input).
    command = (np.zeros(m), np.zeros(m))
    step = 0  # the world's step: its sensors are out
    sensors.publish(0, states)
    start = time.perf_counter()
    for k in itertools.count():
        grid_ns = k * period_ns
        at = sensors.sample_step(grid_ns)  # the IMU message that triggers sample k
        if at >= n:
            break
        # The world holds the last command up to that message, publishing its sensors.
        if at > step:
            sim.advance_held(command[0], command[1], states[step : at + 1], thrust[step : at + 1])
            for j in sensors.due_steps(step + 1, at + 1):
                sensors.publish(j, states)
            step = at
        t = grid_ns * 1e-9
        while row + 1 < len(times) and times[row + 1] <= t + 1e-9:
            row += 1
            if set_setpoint is not None:
                set_setpoint(spec.setpoints[row])
        setpoints.append(spec.setpoints[row] if row >= 0 else np.full(width, np.nan))
        measurement = sensors.measurement(grid_ns, at, states)
        # Sensor noise (batch only: the graph's sensors are exact), seeded by the scenario.
        if euler_noise > 0.0:
            measurement = replace(
                measurement, euler=measurement.euler + rng.normal(0.0, euler_noise, 3)
            )
        if rates_noise > 0.0:
            measurement = replace(
                measurement, rates=measurement.rates + rng.normal(0.0, rates_noise, 3)
            )
        demand = controller.update(measurement)
        sample_grid.append(grid_ns)
        demands.append(demand)
        if sonar_commands is not None:
            sensors.point(sonar_commands())  # from the step after this one (the graph's too)
        if log_values is not None:
            log_rows.append(dict(log_values()))
        # The controller adds the open-loop schedule; the supervisor and the interpreter (in
        # the round of this IMU message) make it the thrusters' command from this step on.
        out = path.forward(at * dt_ns * 1e-9, demand + scenario.body_wrench.at(t))
        command = (out.thrust, out.angle)
    if n > step:
        sim.advance_held(command[0], command[1], states[step:], thrust[step:])
    wall = time.perf_counter() - start
    log = {name: np.array([r[name] for r in log_rows]) for name in log_rows[0]} if log_rows else {}
    return ClosedLoopResult(
        t=np.arange(n + 1, dtype=float) * scenario.dt,
        states=states,
        thrust=thrust,
        sample_t=np.array(sample_grid, dtype=float) * 1e-9,
        setpoints=np.array(setpoints).reshape(len(setpoints), width),
        demands=np.array(demands).reshape(len(demands), 6),
        status=controller.status(),
        wall_time=wall,
        log=log,
    )


class _Sensors:
    """The vehicle's sensors as the graph's simulator publishes them (docs/sync.md).

    The controller node takes them as they come: the IMU, the depth, the ship's fix and the
    sonars at their own steps from t = 0, each through the same conversions as the messages.
    """

    def __init__(self, scenario: Scenario, sim: Simulation) -> None:
        g = scenario.graph
        self.dt_ns = round(scenario.dt * 1e9)
        self.every_imu = publish_every(g.imu_rate, scenario.dt)
        self.every_depth = publish_every(g.depth_rate, scenario.dt)
        self.fix = PositionFix.from_scenario(scenario)
        self.sim = sim
        self.specs = tuple(sim.vehicle.sonars)
        self.every_sonar = [publish_every(spec.rate, scenario.dt) for spec in self.specs]
        self.angle = {spec.name: spec.pitch for spec in self.specs}
        self.pings: dict[str, list[tuple[int, SonarEcho]]] = {s.name: [] for s in self.specs}
        self.fixes: list[tuple[int, FloatArray]] = []
        # The fix and the sonars are taken at their steps (the fix's noise is drawn in order);
        # the IMU and the depth a sample needs are read from the states when it comes. Every
        # due step is a multiple of some stream's period, hence of their gcd: the runner visits
        # only those steps instead of every physics step.
        self.stride = math.gcd(self.fix.every, *self.every_sonar)
        self._q = np.empty(4)  # the sample's quaternion, for its norm

    def sample_step(self, grid_ns: int) -> int:
        """The step of the first IMU message stamped at or after the sample time."""
        imu_ns = self.every_imu * self.dt_ns
        return -(-grid_ns // imu_ns) * self.every_imu

    def due_steps(self, start: int, stop: int) -> range:
        """The steps in ``[start, stop)`` at which some sensor may publish, in order."""
        first = -(-start // self.stride) * self.stride
        return range(first, stop, self.stride)

    def publish(self, step: int, states: FloatArray) -> None:
        """What the simulator publishes at ``step`` (``states[step]`` is the state then)."""
        x = states[step]
        t_ns = step * self.dt_ns
        if self.fix.is_due(step):
            self.fixes.append((t_ns, self.fix.measure(step, x)))
        terrain = self.sim.terrain
        for spec, every in zip(self.specs, self.every_sonar, strict=True):
            if step % every:
                continue
            if terrain is None:
                # No bottom: sonar_reading's reading is the constant invalid one (at the angle
                # in force); only the stamp changes.
                if spec.steerable:
                    echo = echo_from_ping(spec, t_ns, float(spec.max_range),
                                          float(self.angle[spec.name]), False, False)  # fmt: skip
                else:
                    echo = echo_from_range(spec, t_ns, math.inf)
                self.pings[spec.name].append((t_ns, echo))
                continue
            r = sonar_reading(terrain, x, spec, self.angle[spec.name] if
                              spec.steerable else None)  # fmt: skip
            if spec.steerable:
                echo = echo_from_ping(spec, t_ns, float(r.range), float(r.angle),
                                      bool(r.valid), bool(r.trusted))  # fmt: skip
            else:
                echo = echo_from_range(spec, t_ns, range_message_value(r.range, r.valid))
            self.pings[spec.name].append((t_ns, echo))

    def _quaternion(self, step: int, states: FloatArray) -> list[float]:
        """The IMU message's quaternion [x, y, z, w] of ``step`` as the node reads it.

        ``kinematics.euler_to_quaternion`` term for term on Python floats (the same IEEE
        operations, so the same bits) without its array round trip, twice a sample.
        """
        phi, theta, psi = states[step, 3:6].tolist()
        cf, sf = math.cos(phi / 2.0), math.sin(phi / 2.0)
        ct, st = math.cos(theta / 2.0), math.sin(theta / 2.0)
        cp, sp = math.cos(psi / 2.0), math.sin(psi / 2.0)
        w = cp * ct * cf + sp * st * sf
        x = cp * ct * sf - sp * st * cf
        y = cp * st * cf + sp * ct * sf
        z = sp * ct * cf - cp * st * sf
        return [x, y, z, w]

    def _attitude(self, at: int, grid_ns: int, states: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Euler angles and rates at the sample, as the node makes them from the IMU messages.

        ``measurement.interpolate`` of the messages either side, then
        ``kinematics.quaternion_to_euler``, on Python floats: the same operations in the same
        order, so the same bits (see ``_quaternion``).
        """
        every = self.every_imu
        q = self._quaternion(at, states)
        rates = states[at, 9:12].tolist()
        t_after = at * self.dt_ns
        if at >= every:
            t_before = (at - every) * self.dt_ns
            if t_before < grid_ns < t_after:
                qb = self._quaternion(at - every, states)
                wb = states[at - every, 9:12].tolist()
                s = (grid_ns - t_before) / (t_after - t_before)
                dot = qb[0] * q[0] + qb[1] * q[1] + qb[2] * q[2] + qb[3] * q[3]
                if abs(dot) < 1e-6:  # the sign of a near-zero sum could depend on its order
                    dot = float(np.dot(np.array(qb), np.array(q)))
                if dot < 0.0:
                    qb = [-v for v in qb]
                r = 1.0 - s
                q = [r * qb[i] + s * q[i] for i in range(4)]
                rates = [r * wb[i] + s * rates[i] for i in range(3)]
        self._q[:] = q
        # np.linalg.norm of a vector is sqrt(x.dot(x)): the same product, the same rounding.
        norm = math.sqrt(float(self._q.dot(self._q)))
        if not math.isfinite(norm) or norm < 1e-12:
            return kinematics.quaternion_to_euler(self._q), np.array(rates)  # raises
        x, y, z, w = (v / norm for v in q)
        phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
        theta = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
        psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        return np.array([phi, theta, psi]), np.array(rates)

    def measurement(self, grid_ns: int, at: int, states: FloatArray) -> Measurement:
        """What the controller node has when the IMU message of step ``at`` triggers a sample.

        The sample is at ``grid_ns`` (ns of sim time): the attitude interpolated to it from the IMU
        messages either side, the newest depth (a depth message of the same step comes before the
        IMU's), the newest fix at or before the sample, the pings strictly before it.
        """
        euler, rates = self._attitude(at, grid_ns, states)
        depth = float(states[at - at % self.every_depth][2])
        fix = None
        if self.fixes:
            fix, self.fixes = take_fix(self.fixes, grid_ns)
        taken: dict[str, tuple[SonarEcho, ...]] = {}
        for name, pings in self.pings.items():
            # Published in step order: the pings before the sample are the list's head.
            due = 0
            while due < len(pings) and pings[due][0] < grid_ns:
                due += 1
            if due:
                taken[name] = tuple(p[1] for p in pings[:due])
                del pings[:due]
        return Measurement(grid_ns * 1e-9, euler, rates, depth, fix, taken)

    def point(self, commands: Mapping[str, float]) -> None:
        """Steer the steerable sonars: ``commands`` maps a sonar's name to its beam angle (rad).

        Unknown or fixed names are ignored (the node shell publishes the same commands, which the
        simulator ignores for fixed beams); a non-finite angle keeps the last one.
        """
        for spec in self.specs:
            if spec.steerable and spec.name in commands:
                value = float(commands[spec.name])
                if math.isfinite(value):
                    self.angle[spec.name] = value
