"""The simulated world of one vehicle: rigid body, thrusters, current, disturbances, terrain.

One class serves the simulator node (a step per wall-clock tick) and the batch runner (a loop
with no DDS), so that both run exactly the same physics (DESIGN §1, "functional core").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uv_sim_node.core.config import FloatArray
from uv_sim_node.core.current import CurrentModel
from uv_sim_node.core.disturbance import WrenchSchedule
from uv_sim_node.core.dynamics import RigidBodyModel
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.core.sonar import SonarReading, measure
from uv_sim_node.core.terrain import Terrain, load_terrain
from uv_sim_node.core.thrusters import ThrusterBank
from uv_sim_node.core.vehicle import SonarSpec, VehicleParams, load_vehicle


@dataclass(frozen=True)
class WorldSample:
    """What the world is at one instant (for recording and sensors).

    Args:
        t: s, sim time.
        state: [x y z phi theta psi u v w p q r], NED pose and body velocities.
        thrust_wrench: body wrench of the thrusters, N and N*m.
        current: NED water velocity at the vehicle, m/s.
    """

    t: float
    state: FloatArray
    thrust_wrench: FloatArray
    current: FloatArray


class Simulation:
    """Fixed-step simulation: thrusters (lag, limits, steering), then RK4 of the rigid body.

    The thruster command and the current are held constant over each step (zero-order hold),
    as a digital vehicle computer does.

    Args:
        vehicle: the vehicle's parameters.
        dt: s, physics step.
        state0: initial 12-state.
        current: the water current model (stepped once per physics step).
        disturbance: external body wrench schedule (e.g. a manipulator's reaction).
        terrain: the bottom, or None.
    """

    def __init__(
        self,
        vehicle: VehicleParams,
        dt: float,
        state0: FloatArray,
        current: CurrentModel,
        disturbance: WrenchSchedule,
        terrain: Terrain | None = None,
    ) -> None:
        if not dt > 0.0:
            raise ConfigError("dt", "must be > 0", dt)
        self.vehicle = vehicle
        self.dt = dt
        self.model = RigidBodyModel(vehicle)
        self.thrusters = ThrusterBank(vehicle.thrusters)
        self.current_model = current
        self.disturbance = disturbance
        self.terrain = terrain
        self.step_count = 0
        self.state = np.array(state0, dtype=np.float64)
        self._thrust_cmd = np.zeros(len(vehicle.thrusters))
        self._angle_cmd = np.zeros(len(vehicle.thrusters))
        self._current = np.array(current.velocity(), dtype=np.float64)
        self._names = tuple(t.name for t in vehicle.thrusters)

    @property
    def t(self) -> float:
        """s, sim time (an integer count of steps, so it never drifts)."""
        return self.step_count * self.dt

    @property
    def thruster_names(self) -> tuple[str, ...]:
        """Thruster names in the vehicle file's order."""
        return self._names

    def command_thrusters(self, thrust: FloatArray, angle: FloatArray) -> None:
        """Set the thrust (N) and steering angle (rad) demands held from the next step on.

        Raises:
            ConfigError: wrong length (non-finite values are zeroed by the thruster bank).
        """
        n = len(self._names)
        if len(thrust) != n or len(angle) != n:
            raise ConfigError(
                "thruster command", f"needs {n} thrusts and angles", (len(thrust), len(angle))
            )
        self._thrust_cmd = np.asarray(thrust, dtype=np.float64)
        self._angle_cmd = np.asarray(angle, dtype=np.float64)

    def step(self) -> None:
        """Advance one physics step."""
        self.thrusters.step(self._thrust_cmd, self._angle_cmd, self.dt)
        tau = self.thrusters.wrench() + self.disturbance.at(self.t)
        self.state = self.model.step(self.state, tau, self._current, self.dt)
        self.step_count += 1
        self._current = np.asarray(self.current_model.step(self.dt), dtype=np.float64)

    def sample(self) -> WorldSample:
        """The world now."""
        return WorldSample(self.t, self.state.copy(), self.thrusters.wrench(), self._current.copy())

    def sonar(
        self,
        spec: SonarSpec,
        angle: float | None = None,
        rng: np.random.Generator | None = None,
        noise_std: float = 0.0,
    ) -> SonarReading:
        """One ping of a body-mounted sonar against the terrain (invalid with no terrain)."""
        if self.terrain is None:
            return SonarReading(
                range=spec.max_range,
                valid=False,
                trusted=False,
                angle=spec.pitch if angle is None else angle,
            )
        return measure(
            self.terrain,
            self.state[0:3],
            self.state[3:6],
            spec,
            angle=angle,
            rng=rng,
            noise_std=noise_std,
        )

    def altitude(self) -> float:
        """m, distance from the body origin to the bottom straight below (NaN if none)."""
        if self.terrain is None:
            return float("nan")
        bottom = self.terrain.depth_below(float(self.state[0]))
        return float("nan") if bottom is None else float(bottom - self.state[2])


def simulation_from_scenario(scenario: Scenario) -> Simulation:
    """Build the world a scenario describes (vehicle and terrain files are read here).

    Raises:
        ConfigError: a bad vehicle or terrain file.
    """
    vehicle = load_vehicle(scenario.vehicle)
    terrain = load_terrain(scenario.terrain) if scenario.terrain else None
    return Simulation(
        vehicle,
        scenario.dt,
        scenario.initial.state_vector(),
        CurrentModel(scenario.current),
        scenario.disturbance,
        terrain,
    )
