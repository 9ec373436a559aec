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

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 4 (Figs. 4.6, 4.7) and ch. 5.4 (the
    surface computer, the link and the remote micro).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from uv_control_nodes.core.axis_model import DesignError, FloatArray
from uv_control_nodes.core.design import MIN_SAMPLE_TIME, PoleSpec
from uv_control_nodes.core.measurement import BodyController, ControllerStatus, Measurement
from uv_control_nodes.core.orientation import OrientationController, OrientationSettings
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.config import (
    get_float,
    get_mapping,
    get_str,
    reject_unknown,
    to_float,
)
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.core.simulation import simulation_from_scenario

__all__ = [
    "MODES",
    "ClosedLoopResult",
    "ControlSpec",
    "ControllerFactory",
    "control_from_mapping",
    "orientation_controller",
    "run_closed_loop",
]

MODES = ("orientation", "position")
_CONTROL_KEYS = (
    "mode",
    "sample_time",
    "poles",
    "redesign",
    "redesign_threshold",
    "damping_floor",
    "noise",
    "setpoints",
)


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


ControllerFactory = Callable[[Scenario, ControlSpec, Allocator], BodyController]
"""Makes the controller of a run from the scenario, its control section and the allocator."""


def control_from_mapping(data: Mapping[str, Any], source: str = "") -> ControlSpec:
    """Validate a scenario's ``control`` section (see the module docstring).

    Raises:
        ConfigError: the first bad field, named (``control.poles.wn``) with its value.
    """
    f = "control"
    reject_unknown(data, _CONTROL_KEYS, f, source)
    mode = get_str(data, "mode", f, source, default="orientation", choices=MODES)
    sample_time = get_float(data, "sample_time", f, source, default=0.05)
    if sample_time < MIN_SAMPLE_TIME:
        raise ConfigError(
            "control.sample_time",
            f"must be >= {MIN_SAMPLE_TIME} s (SMALL SAMPLE TIME, the report's rule)",
            sample_time,
            source=source,
        )
    poles_map = get_mapping(data, "poles", f, source, default={})
    reject_unknown(poles_map, ("wn", "zeta", "p3", "observer_speedup"), "control.poles", source)
    pole_values = {
        key: get_float(poles_map, key, "control.poles", source, default=default,
                       minimum=0.0, strict_minimum=True)
        for key, default in (("wn", 1.0), ("zeta", 0.7), ("p3", 2.0), ("observer_speedup", 5.0))
    }  # fmt: skip
    redesign = data.get("redesign", True)
    if not isinstance(redesign, bool):
        raise ConfigError("control.redesign", "must be true or false", redesign, source=source)
    threshold = get_float(
        data, "redesign_threshold", f, source, default=0.05, minimum=0.0, strict_minimum=True
    )
    floor = get_float(data, "damping_floor", f, source, default=5.0, minimum=0.0)
    noise = get_mapping(data, "noise", f, source, default={})
    reject_unknown(noise, ("euler_deg", "rates_deg_s"), "control.noise", source)
    euler_noise = get_float(noise, "euler_deg", "control.noise", source, default=0.0, minimum=0.0)
    rates_noise = get_float(noise, "rates_deg_s", "control.noise", source, default=0.0, minimum=0.0)
    times, values = _setpoints(data.get("setpoints", []), mode, source)
    return ControlSpec(
        mode=mode,
        sample_time=sample_time,
        poles=PoleSpec(**pole_values),
        redesign=redesign,
        redesign_threshold=threshold,
        damping_floor=floor,
        euler_noise=math.radians(euler_noise),
        rates_noise=math.radians(rates_noise),
        setpoint_times=times,
        setpoints=values,
    )


def _setpoints(rows: Any, mode: str, source: str) -> tuple[FloatArray, FloatArray]:
    field = "control.setpoints"
    if rows is None:
        rows = []
    if isinstance(rows, (str, bytes)) or not isinstance(rows, (list, tuple)):
        raise ConfigError(field, "must be a list of [t, a, b, c] rows", rows, source=source)
    times: list[float] = []
    values: list[list[float]] = []
    for i, row in enumerate(rows):
        name = f"{field}[{i}]"
        if isinstance(row, (str, bytes)) or not isinstance(row, (list, tuple)) or len(row) != 4:
            unit = "phi_deg, theta_deg, psi_deg" if mode == "orientation" else "x, y, z"
            raise ConfigError(name, f"must be [t, {unit}]", row, source=source)
        t = to_float(row[0], f"{name}[0]", source, minimum=0.0)
        if times and t <= times[-1]:
            raise ConfigError(
                f"{name}[0]", f"times must increase strictly (previous {times[-1]:g} s)", row[0],
                source=source,
            )  # fmt: skip
        v = [to_float(row[j], f"{name}[{j}]", source) for j in (1, 2, 3)]
        times.append(t)
        values.append([math.radians(x) for x in v] if mode == "orientation" else v)
    return np.array(times, dtype=float), np.array(values, dtype=float).reshape(-1, 3)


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
    """

    t: FloatArray
    states: FloatArray
    thrust: FloatArray
    sample_t: FloatArray
    setpoints: FloatArray
    demands: FloatArray
    status: ControllerStatus
    wall_time: float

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
        controller_factory: makes the controller (default: the built-in one of the mode). A
            controller with a ``set_setpoint(values)`` method receives the schedule's rows.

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
    factory = controller_factory
    if factory is None:
        if spec.mode != "orientation":
            raise ConfigError(
                "control.mode",
                "has no built-in controller here; pass controller_factory",
                spec.mode,
                source=source,
            )
        factory = orientation_controller
    try:
        controller = factory(scenario, spec, allocator)
    except DesignError as exc:
        raise ConfigError("control", str(exc), scenario.control, source=source) from None
    set_setpoint = getattr(controller, "set_setpoint", None)

    n = scenario.steps
    samples = math.ceil(n / every)
    m = len(sim.thruster_names)
    states = np.empty((n + 1, 12))
    thrust = np.empty((n + 1, m))
    states[0] = sim.state
    thrust[0] = sim.thrusters.thrust
    setpoints = np.full((samples, 3), np.nan)
    demands = np.empty((samples, 6))
    open_loop = scenario.body_wrench.per_step(n, scenario.dt)
    rng = np.random.default_rng(scenario.seed)
    euler_noise, rates_noise = spec.euler_noise, spec.rates_noise
    row = -1
    times = spec.setpoint_times
    thrust_block = np.empty((every, m))
    angle_block = np.empty((every, m))
    start = time.perf_counter()
    for k in range(samples):
        step = k * every
        t = step * scenario.dt
        while row + 1 < len(times) and times[row + 1] <= t + 1e-9:
            row += 1
            if set_setpoint is not None:
                set_setpoint(spec.setpoints[row])
        if row >= 0:
            setpoints[k] = spec.setpoints[row]
        x = sim.state
        euler = x[3:6]
        rates = x[9:12]
        if euler_noise > 0.0:
            euler = euler + rng.normal(0.0, euler_noise, 3)
        if rates_noise > 0.0:
            rates = rates + rng.normal(0.0, rates_noise, 3)
        demand = controller.update(Measurement(t, euler, rates, float(x[2])))
        demands[k] = demand
        alloc = allocator.allocate(demand + open_loop[step])
        count = min(every, n - step)
        thrust_block[:count] = alloc.thrust
        angle_block[:count] = alloc.angle
        s, th = sim.advance(thrust_block[:count], angle_block[:count])
        states[step + 1 : step + count + 1] = s[1:]
        thrust[step + 1 : step + count + 1] = th[1:]
    wall = time.perf_counter() - start
    return ClosedLoopResult(
        t=np.arange(n + 1, dtype=float) * scenario.dt,
        states=states,
        thrust=thrust,
        sample_t=np.arange(samples, dtype=float) * spec.sample_time,
        setpoints=setpoints,
        demands=demands,
        status=controller.status(),
        wall_time=wall,
    )
