"""Thruster dynamics outside the RK4 state: first-order motor lag, limits, rate-limited steering.

Each physics step the simulator calls :meth:`ThrusterBank.step` with the commands (held over the
step, as a digital vehicle computer holds its outputs) and then :meth:`ThrusterBank.wrench` for
the body wrench the rigid body sees during its RK4 step. The lag is discretised exactly,
``T(k+1) = c + (T(k) - c) exp(-dt/T_m)``, which is the report's own discretisation of
K1/(T s + 1) (subroutine MDL6: ``PO = EXP(-T/TAU)``).

The per-step work is in two small numba kernels (it runs every 10 ms in the simulator and every
step of a batch run).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from numba import njit

from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import ThrusterSpec

# Columns of the per-thruster limits table handed to the kernels.
_MAX_FORWARD = 0
_MAX_REVERSE = 1
_TAU = 2
_STEERED = 3
_MAX_ANGLE = 4
_MAX_RATE = 5
_TAU_STEER = 6
_N_COLUMNS = 7


@njit(cache=True)
def _step_kernel(
    thrust: FloatArray,
    angle: FloatArray,
    thrust_cmd: FloatArray,
    angle_cmd: FloatArray,
    limits: FloatArray,
    dt: float,
) -> int:
    """Advance thrusts and angles in place by ``dt``; returns the count of non-finite commands."""
    rejected = 0
    for j in range(thrust.shape[0]):
        cmd = thrust_cmd[j]
        if not math.isfinite(cmd):
            cmd = 0.0  # a NaN/Inf demand must not reach the motor: treat it as "stop"
            rejected += 1
        cmd = min(max(cmd, -limits[j, _MAX_REVERSE]), limits[j, _MAX_FORWARD])
        decay = math.exp(-dt / limits[j, _TAU])
        thrust[j] = cmd + (thrust[j] - cmd) * decay

        if limits[j, _STEERED] == 0.0:
            continue
        max_angle = limits[j, _MAX_ANGLE]
        target = angle_cmd[j]
        if not math.isfinite(target):
            target = 0.0
            rejected += 1
        target = min(max(target, -max_angle), max_angle)
        # Steering motor: first-order lag, then the slew-rate limit, then the end stops.
        lagged = target + (angle[j] - target) * math.exp(-dt / limits[j, _TAU_STEER])
        max_delta = limits[j, _MAX_RATE] * dt
        delta = min(max(lagged - angle[j], -max_delta), max_delta)
        angle[j] = min(max(angle[j] + delta, -max_angle), max_angle)
    return rejected


@njit(cache=True)
def _wrench_kernel(
    thrust: FloatArray,
    angle: FloatArray,
    unit_wrench: FloatArray,
    geometry: FloatArray,
    steered: FloatArray,
    out: FloatArray,
) -> None:
    """Body wrench sum_j [d_j T_j, r_j x d_j T_j], d_j turned by angle_j about its axis.

    ``geometry`` rows are [r (3), d (3), axis (3)]. Unsteered actuators use their unit wrench
    (also the idealised ones, which have no position/direction).
    """
    for i in range(6):
        out[i] = 0.0
    for j in range(thrust.shape[0]):
        t = thrust[j]
        if steered[j] == 0.0:
            for i in range(6):
                out[i] += unit_wrench[j, i] * t
            continue
        rx, ry, rz = geometry[j, 0], geometry[j, 1], geometry[j, 2]
        dx, dy, dz = geometry[j, 3], geometry[j, 4], geometry[j, 5]
        kx, ky, kz = geometry[j, 6], geometry[j, 7], geometry[j, 8]
        # Rodrigues: d' = d cos a + (k x d) sin a + k (k . d)(1 - cos a).
        c, s = math.cos(angle[j]), math.sin(angle[j])
        kd = kx * dx + ky * dy + kz * dz
        ex = dx * c + (ky * dz - kz * dy) * s + kx * kd * (1.0 - c)
        ey = dy * c + (kz * dx - kx * dz) * s + ky * kd * (1.0 - c)
        ez = dz * c + (kx * dy - ky * dx) * s + kz * kd * (1.0 - c)
        out[0] += ex * t
        out[1] += ey * t
        out[2] += ez * t
        out[3] += (ry * ez - rz * ey) * t
        out[4] += (rz * ex - rx * ez) * t
        out[5] += (rx * ey - ry * ex) * t


class ThrusterBank:
    """The actuators of one vehicle: thrust lag and limits, steering lag, rate and end stops.

    Attributes:
        thrust: N (N m for a moment actuator), current thrust per thruster, allocation order.
        angle: rad, current steering angle per thruster (0 for unsteered ones).
        rejected_commands: number of non-finite thrust or steering commands replaced by 0.

    Args:
        specs: the vehicle's thrusters (``VehicleParams.thrusters``).

    References:
        Kazerooni & Sheridan (1982), ch. 4.6 (motor K1/(T s + 1)), ch. 8 (ALVIN's steered stern
        propeller: 0.2 s motor, 10 deg/s, +-25 deg), subroutine MDL6 (exact discretisation).
    """

    def __init__(self, specs: Sequence[ThrusterSpec]) -> None:
        self.specs = tuple(specs)
        n = len(self.specs)
        self._limits = np.zeros((n, _N_COLUMNS))
        self._unit = np.zeros((n, 6))
        self._geometry = np.zeros((n, 9))
        self._steered = np.zeros(n)
        for j, spec in enumerate(self.specs):
            row = self._limits[j]
            row[_MAX_FORWARD] = spec.max_forward
            row[_MAX_REVERSE] = spec.max_reverse
            row[_TAU] = spec.time_constant
            self._unit[j] = spec.unit_wrench
            self._geometry[j, 0:3] = spec.position
            self._geometry[j, 3:6] = spec.direction
            if spec.steering is not None:
                row[_STEERED] = 1.0
                row[_MAX_ANGLE] = spec.steering.max_angle
                row[_MAX_RATE] = spec.steering.max_rate
                row[_TAU_STEER] = spec.steering.time_constant
                self._geometry[j, 6:9] = spec.steering.axis
                self._steered[j] = 1.0
        self._zeros = np.zeros(n)
        self.thrust = np.zeros(n)
        self.angle = np.zeros(n)
        self.rejected_commands = 0

    @property
    def names(self) -> tuple[str, ...]:
        """Thruster names, allocation order."""
        return tuple(s.name for s in self.specs)

    def reset(self) -> None:
        """All thrusts and angles back to zero, the rejected-command count too."""
        self.thrust[:] = 0.0
        self.angle[:] = 0.0
        self.rejected_commands = 0

    def step(self, thrust_cmd: npt.ArrayLike, angle_cmd: npt.ArrayLike | None, dt: float) -> None:
        """Advance the actuators by ``dt`` with the commands held over the step.

        Args:
            thrust_cmd: N per thruster; clamped to [-max_reverse, max_forward]; NaN/Inf -> 0.
            angle_cmd: rad per thruster (ignored for unsteered ones), or None for all zeros;
                clamped to +-max_angle; NaN/Inf -> 0.
            dt: s, > 0.

        Raises:
            ConfigError: wrong command length or a bad ``dt``.
        """
        n = self.thrust.shape[0]
        cmd = np.asarray(thrust_cmd, dtype=np.float64)
        ang = self._zeros if angle_cmd is None else np.asarray(angle_cmd, dtype=np.float64)
        if cmd.shape != (n,) or ang.shape != (n,):
            raise ConfigError(
                "thruster commands",
                f"need {n} values each (thrusts, angles)",
                (cmd.shape, ang.shape),
            )
        if not 0.0 < dt < math.inf:
            raise ConfigError("dt", "must be a finite number > 0 s", dt)
        self.rejected_commands += _step_kernel(
            self.thrust, self.angle, cmd, ang, self._limits, float(dt)
        )

    def wrench(self) -> FloatArray:
        """Body wrench [X, Y, Z, K, M, N] (N, N m) of the current thrusts and angles.

        Each thruster's direction is turned by its steering angle about its steering axis, then
        contributes [d T, r x d T]; idealised actuators contribute unit_wrench * T.
        """
        out = np.empty(6)
        _wrench_kernel(self.thrust, self.angle, self._unit, self._geometry, self._steered, out)
        return out

    def allocation_matrix(self) -> FloatArray:
        """6 x n: column j is thruster j's unit wrench at its current steering angle."""
        n = self.thrust.shape[0]
        columns = np.zeros((6, n))
        out = np.empty(6)
        for j in range(n):
            unit = np.zeros(n)
            unit[j] = 1.0
            _wrench_kernel(unit, self.angle, self._unit, self._geometry, self._steered, out)
            columns[:, j] = out
        return columns
