"""The simulated world of one vehicle: rigid body, thrusters, current, disturbances, terrain.

One class serves the simulator node (a step per wall-clock tick) and the batch runner (a loop
with no DDS), so that both run exactly the same physics (DESIGN §1, "functional core"): both go
through one compiled loop, :func:`_world_steps`, which only strings together the kernels of
``thrusters.py`` (lag, limits, steering, wrench) and ``dynamics.py`` (RK4); it has no equation
of its own.
"""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numba import njit, prange

from uv_sim_node.core import kinematics
from uv_sim_node.core.current import CurrentModel
from uv_sim_node.core.disturbance import WrenchFrame, WrenchSchedule
from uv_sim_node.core.dynamics import OK, RigidBodyModel, _rk4_work
from uv_sim_node.core.errors import ConfigError, ModelError
from uv_sim_node.core.scenario import Scenario, load_scenario
from uv_sim_node.core.sonar import SonarReading, measure
from uv_sim_node.core.terrain import Terrain, load_terrain
from uv_sim_node.core.thrusters import ThrusterBank, _step_kernel, _wrench_kernel
from uv_sim_node.core.types import FloatArray, IntArray
from uv_sim_node.core.vehicle import SonarSpec, VehicleParams, load_vehicle


@njit(cache=True)
def _world_steps(
    traj: FloatArray,
    thrust_rec: FloatArray,
    thrust: FloatArray,
    angle: FloatArray,
    thrust_cmd: FloatArray,
    angle_cmd: FloatArray,
    limits: FloatArray,
    unit_wrench: FloatArray,
    geometry: FloatArray,
    steered: FloatArray,
    disturbance: FloatArray,
    currents: FloatArray,
    dt: float,
    P: FloatArray,
    tau: FloatArray,
) -> tuple[int, int, int]:
    """Run n physics steps in one compiled loop; each input is held over its step.

    Step k: the thrusters (lag, limits) with command k, their wrench plus the body disturbance
    k, then RK4 with current k.

    Args:
        traj: (n+1, 12) states; row 0 is the start, rows 1..n are written.
        thrust_rec: (n+1, m) thrusts; rows 1..n are written.
        thrust: (m,) N, the bank's thrusts, advanced in place.
        angle: (m,) rad, the bank's steering angles, advanced in place.
        thrust_cmd: (n, m) N, thrust commands per step.
        angle_cmd: (n, m) rad, steering commands per step.
        limits: (m, columns) the bank's limits and time constants (``ThrusterBank``).
        unit_wrench: (m, 6) body wrench per N of each unsteered thruster.
        geometry: (m, 9) each thruster's [position (m), direction, steering axis], body FRD.
        steered: (m,) 1.0 for a steered thruster, else 0.0.
        disturbance: (n, 6) body wrench per step, N and N m.
        currents: (n, 3) NED current per step, m/s.
        dt: s.
        P: packed rigid-body parameters (``dynamics.pack_params``).
        tau: (6,) scratch; holds the last step's body wrench.

    Returns:
        (status, failing step or -1, count of non-finite commands the bank replaced by 0).
    """
    rejected = 0
    work = np.empty((5, 12))  # RK4's stages, once per loop rather than per step
    for k in range(thrust_cmd.shape[0]):
        rejected += _step_kernel(thrust, angle, thrust_cmd[k], angle_cmd[k], limits, dt)
        _wrench_kernel(thrust, angle, unit_wrench, geometry, steered, tau)
        for i in range(6):
            tau[i] += disturbance[k, i]
        for j in range(thrust.shape[0]):
            thrust_rec[k + 1, j] = thrust[j]
        status = _rk4_work(traj[k], tau, currents[k], dt, P, traj[k + 1], work)
        if status != OK:
            return status, k, rejected
    return OK, -1, rejected


@njit(cache=True, parallel=True)
def _world_steps_many(
    traj: FloatArray,
    thrust_rec: FloatArray,
    thrust: FloatArray,
    angle: FloatArray,
    thrust_cmd: FloatArray,
    angle_cmd: FloatArray,
    which: IntArray,
    limits: FloatArray,
    unit_wrench: FloatArray,
    geometry: FloatArray,
    steered: FloatArray,
    disturbance: FloatArray,
    currents: FloatArray,
    inputs: IntArray,
    dt: float,
    P: FloatArray,
    tau: FloatArray,
    result: IntArray,
) -> None:
    """:func:`_world_steps` for B vehicles, in parallel over the vehicles (numba's threads).

    Vehicle b is exactly ``_world_steps`` on the b-th slice of every array (its commands
    ``thrust_cmd[which[b]]``, its disturbance ``disturbance[inputs[b, 0]]`` and currents
    ``currents[inputs[b, 1]]``, each shared by the vehicles with the same ones): the one step
    loop, so the same bits as a single run. Arrays carry a leading vehicle axis of length B
    (the shared ones a length of their distinct sets); ``result[b]`` gets (status, failing
    step, rejected commands).
    """
    for b in prange(traj.shape[0]):
        c = which[b]
        status, k, rejected = _world_steps(
            traj[b], thrust_rec[b], thrust[b], angle[b], thrust_cmd[c], angle_cmd[c],
            limits[b], unit_wrench[b], geometry[b], steered[b], disturbance[inputs[b, 0]],
            currents[inputs[b, 1]], dt, P[b], tau[b],
        )  # fmt: skip
        result[b, 0] = status
        result[b, 1] = k
        result[b, 2] = rejected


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
        if not (math.isfinite(dt) and dt > 0.0):
            raise ConfigError("dt", "must be finite and > 0", dt)
        self.vehicle = vehicle
        self.dt = float(dt)
        self.model = RigidBodyModel(vehicle)
        self.thrusters = ThrusterBank(vehicle.thrusters)
        self.current_model = current
        self.disturbance = disturbance
        self.terrain = terrain
        self.step_count = 0
        self.state = np.array(state0, dtype=np.float64)
        if self.state.shape != (12,):
            raise ConfigError("state0", "must have 12 numbers", self.state.shape)
        n = len(vehicle.thrusters)
        self._names = tuple(t.name for t in vehicle.thrusters)
        self._current = np.array(current.velocity(), dtype=np.float64)
        # What the compiled loop needs, made once: the packed rigid-body parameters and the
        # thruster bank's tables (the bank's own arrays, so that its state advances in place).
        self._packed = self.model.packed
        bank = self.thrusters
        self._tables = (bank._limits, bank._unit, bank._geometry, bank._steered)
        # One-step buffers of step(): (1, m) commands held from command_thrusters on.
        self._thrust_cmd = np.zeros((1, n))
        self._angle_cmd = np.zeros((1, n))
        self._traj1 = np.empty((2, 12))
        self._thrust1 = np.empty((2, n))
        self._dist1 = np.empty((1, 6))
        self._cur1 = np.empty((1, 3))
        self._tau = np.empty(6)
        # Inputs of advance() that are the same for every block, made once and sliced to the
        # block's length: a schedule that is zero at all times, a current without turbulence
        # (the model built here: its current stays self._current for ever). Private and never
        # written (the compiled loop only reads them).
        self._steady_model = current if current.is_steady else None
        self._zeros6 = np.zeros((0, 6))
        self._steady_rows = np.zeros((0, 3))
        self._held_thrust = np.zeros((0, n))  # advance_held's commands, grown as needed
        self._held_angle = np.zeros((0, n))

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
        thrust_a = np.asarray(thrust, dtype=np.float64)
        angle_a = np.asarray(angle, dtype=np.float64)
        if thrust_a.shape != (n,) or angle_a.shape != (n,):
            raise ConfigError(
                "thruster command",
                f"needs {n} thrusts and {n} angles",
                (thrust_a.shape, angle_a.shape),
            )
        self._thrust_cmd[0] = thrust_a
        self._angle_cmd[0] = angle_a

    def step(self) -> None:
        """Advance one physics step.

        The disturbance is the schedule's wrench at the step's start in body axes (rotated with
        the attitude at the start when the schedule is in NED axes).

        Raises:
            ModelError: the step failed (pitch at +-90 deg, non-finite state); the state,
                the step count and the current stay where they were.
        """
        self._dist1[0] = self.disturbance.at_body(self.t, self.state[3:6])
        self._cur1[0] = self._current
        self._traj1[0] = self.state
        self._run(
            self._traj1, self._thrust1, self._thrust_cmd, self._angle_cmd, self._dist1, self._cur1
        )
        self.state = self._traj1[1].copy()
        self.step_count += 1
        self._current = np.asarray(self.current_model.step(self.dt), dtype=np.float64)

    def advance(
        self, thrust_cmds: npt.ArrayLike, angle_cmds: npt.ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """Advance ``n`` steps with per-step commands, in one compiled loop when it can.

        The result is the same as ``n`` pairs of :meth:`command_thrusters` and :meth:`step`.

        The current is taken as one series (``CurrentModel.series``); a body-frame (or zero)
        disturbance schedule is sampled once for all steps. A NED-frame schedule depends on the
        attitude at each step, so it goes step by step through :meth:`step`.

        Args:
            thrust_cmds: (n, m) N, thrust demand per step and thruster (vehicle order).
            angle_cmds: (n, m) rad, steering demand per step and thruster.

        Returns:
            (states (n+1, 12), thrusts (n+1, m)); row 0 is the state before, row k the state
            after k steps. The last row's commands stay held for later steps.

        Raises:
            ConfigError: commands of the wrong shape.
            ModelError: a step failed; the message names it. The world is then not consistent
                (the current has been advanced for all n steps): build a new one.
        """
        thrust_a = np.ascontiguousarray(thrust_cmds, dtype=np.float64)
        angle_a = np.ascontiguousarray(angle_cmds, dtype=np.float64)
        m = len(self._names)
        if thrust_a.ndim != 2 or thrust_a.shape[1:] != (m,) or angle_a.shape != thrust_a.shape:
            raise ConfigError(
                "thruster commands",
                f"need (n, {m}) thrusts and angles",
                (thrust_a.shape, angle_a.shape),
            )
        n = thrust_a.shape[0]
        states = np.empty((n + 1, 12))
        thrust = np.empty((n + 1, m))
        states[0] = self.state
        thrust[0] = self.thrusters.thrust
        if n == 0:
            return states, thrust
        zero_disturbance = self.disturbance.is_zero
        if self.disturbance.frame is WrenchFrame.NED and not zero_disturbance:
            for k in range(n):
                self.command_thrusters(thrust_a[k], angle_a[k])
                self.step()
                states[k + 1] = self.state
                thrust[k + 1] = self.thrusters.thrust
            return states, thrust
        disturbance, currents, after = self._block_inputs(n)
        try:
            self._run(states, thrust, thrust_a, angle_a, disturbance, currents)
        finally:
            self._thrust_cmd[0] = thrust_a[-1]
            self._angle_cmd[0] = angle_a[-1]
        self._block_done(states[-1], n, after)
        return states, thrust

    def advance_held(
        self, thrust_cmd: FloatArray, angle_cmd: FloatArray, states: FloatArray, thrusts: FloatArray
    ) -> None:
        """``advance`` with one command held over ``n`` steps, written into the caller's arrays.

        The same steps, to the bit, as ``advance(np.tile(thrust_cmd, (n, 1)), ...)``: the
        closed-loop runner's call, once a sample, without the tiled commands, the result arrays
        and their copy into its record (which cost more than the physics of a 10-step sample).

        Args:
            thrust_cmd: (m,) float64 N, held over the block.
            angle_cmd: (m,) float64 rad.
            states: (n+1, 12) C-contiguous, e.g. rows of the run's record; row 0 is set to the
                state now, rows 1..n get the states after each step.
            thrusts: (n+1, m) C-contiguous; likewise the actual thrusts.

        Raises:
            ModelError: as ``advance``.
        """
        n = states.shape[0] - 1
        states[0] = self.state
        thrusts[0] = self.thrusters.thrust
        if n <= 0:
            return
        if self.disturbance.frame is WrenchFrame.NED and not self.disturbance.is_zero:
            self.command_thrusters(thrust_cmd, angle_cmd)
            for k in range(n):  # as advance(): step by step, the attitude at each step
                self.step()
                states[k + 1] = self.state
                thrusts[k + 1] = self.thrusters.thrust
            return
        if len(self._held_thrust) < n:
            m = len(self._names)
            self._held_thrust = np.empty((n, m))
            self._held_angle = np.empty((n, m))
        held_thrust = self._held_thrust[:n]
        held_angle = self._held_angle[:n]
        held_thrust[:] = thrust_cmd
        held_angle[:] = angle_cmd
        disturbance, currents, after = self._block_inputs(n)
        try:
            self._run(states, thrusts, held_thrust, held_angle, disturbance, currents)
        finally:
            self._thrust_cmd[0] = thrust_cmd
            self._angle_cmd[0] = angle_cmd
        self._block_done(states[-1], n, after)

    def _block_inputs(self, n: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(disturbance (n, 6), currents (n, 3), the current after) of the next ``n`` steps.

        For a body-frame or zero schedule only; the current model is advanced by ``n`` steps.
        """
        if self.disturbance.is_zero:
            if len(self._zeros6) < n:
                self._zeros6 = np.zeros((n, 6))
            disturbance = self._zeros6[:n]
        else:
            disturbance = self.disturbance.per_step(n, self.dt, self.step_count)
        if self.current_model is self._steady_model:
            # No turbulence: series() would be n copies of the current now, which stays.
            if len(self._steady_rows) < n:
                self._steady_rows = np.tile(self._current, (n, 1))
            return disturbance, self._steady_rows[:n], self._current
        later = self.current_model.series(n, self.dt)  # row k: the current after k + 1 steps
        currents = np.empty((n, 3))
        currents[0] = self._current
        currents[1:] = later[:-1]
        return disturbance, currents, np.array(later[-1], dtype=np.float64)

    def _block_keys(self) -> tuple[bytes | None, bytes | None]:
        """Keys of the next block's disturbance and current rows (None: this world's own).

        Worlds with equal keys have the same rows for a block of the same length: a zero
        schedule's rows are zeros, a steady current's its current now (``_block_inputs``).
        """
        disturbance = b"zero" if self.disturbance.is_zero else None
        current = self._current.tobytes() if self.current_model is self._steady_model else None
        return disturbance, current

    def _block_done(self, state: FloatArray, n: int, after: FloatArray) -> None:
        """The world after a block of ``n`` steps that ended in ``state``."""
        self.state = state.copy()
        self.step_count += n
        self._current = after

    def _run(
        self,
        traj: FloatArray,
        thrust_rec: FloatArray,
        thrust_cmd: FloatArray,
        angle_cmd: FloatArray,
        disturbance: FloatArray,
        currents: FloatArray,
    ) -> None:
        """The compiled loop over ``len(thrust_cmd)`` steps; a failure becomes a ModelError."""
        limits, unit, geometry, steered = self._tables
        bank = self.thrusters
        status, k, rejected = _world_steps(
            traj,
            thrust_rec,
            bank.thrust,
            bank.angle,
            thrust_cmd,
            angle_cmd,
            limits,
            unit,
            geometry,
            steered,
            disturbance,
            currents,
            self.dt,
            self._packed,
            self._tau,
        )
        bank.rejected_commands += rejected
        if status != OK:
            raise self._failure(status, k, traj, currents)

    def _failure(self, status: int, k: int, traj: FloatArray, currents: FloatArray) -> ModelError:
        """The error of a block whose step ``k`` (from the block's start) failed."""
        # Re-run the failing step through the checked API: it raises the ModelError that names
        # the quantity (one step, so it costs nothing next to the run).
        t = (self.step_count + k) * self.dt
        try:
            self.model.step(traj[k], self._tau, currents[k], self.dt)
        except ModelError as exc:
            return ModelError(f"step {self.step_count + k} (t = {t:.6g} s): {exc}")
        return ModelError(f"step {self.step_count + k} (t = {t:.6g} s) failed (status {status})")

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
        """One ping of a body-mounted sonar against the terrain now (see :func:`sonar_reading`)."""
        return sonar_reading(self.terrain, self.state, spec, angle, rng, noise_std)

    def altitude(self) -> float:
        """m, distance from the body origin to the bottom straight below (NaN if none)."""
        if self.terrain is None:
            return float("nan")
        bottom = self.terrain.depth_below(float(self.state[0]))
        return float("nan") if bottom is None else float(bottom - self.state[2])


MANY_STEPS = 500_000
"""Vehicle-steps per call of the batched loop in :func:`advance_many`: ~100 MB of inputs and
trajectories at 16 numbers a step plus the commands, and still several vehicles a thread."""


def advance_many(
    worlds: Sequence[Simulation], commands: Sequence[tuple[FloatArray, FloatArray]]
) -> list[tuple[FloatArray, FloatArray] | ModelError]:
    """``worlds[b].advance(*commands[b])`` for every b, the vehicles stepped side by side.

    Worlds with the same step count and thruster count go through :func:`_world_steps_many`
    together (numba's threads over the vehicles, at most :data:`MANY_STEPS` vehicle-steps a
    call); each one's trajectory is the one ``advance`` gives, bit for bit (the same step
    loop). A world with a NED-frame disturbance schedule (which needs the attitude at each
    step) runs alone through ``advance``. Commands given as the same array objects are passed
    once.

    Args:
        worlds: the worlds, each advanced in place as ``advance`` does.
        commands: per world, (thrust (n, m) N, angle (n, m) rad), C-contiguous float64.

    Returns:
        Per world: (states (n+1, 12), thrusts (n+1, m)), or the ModelError ``advance``
        raises (that world is then not consistent: build a new one).

    Raises:
        ConfigError: commands of the wrong shape (before any world moves).
    """
    if len(commands) != len(worlds):
        raise ConfigError("commands", "need one (thrust, angle) pair per world", len(commands))
    out: list[tuple[FloatArray, FloatArray] | ModelError] = [ModelError("not run")] * len(worlds)
    groups: dict[tuple[int, int], list[int]] = {}
    for b, (world, (thrust, angle)) in enumerate(zip(worlds, commands, strict=True)):
        m = len(world.thruster_names)
        if thrust.ndim != 2 or thrust.shape[1:] != (m,) or angle.shape != thrust.shape:
            raise ConfigError("thruster commands", f"need (n, {m}) thrusts and angles",
                              (thrust.shape, angle.shape))  # fmt: skip
        alone = world.disturbance.frame is WrenchFrame.NED and not world.disturbance.is_zero
        if alone or len(thrust) == 0:
            try:
                out[b] = world.advance(thrust, angle)
            except ModelError as exc:
                out[b] = exc
            continue
        groups.setdefault((len(thrust), m), []).append(b)
    for (n, _), members in groups.items():
        per_call = max(1, MANY_STEPS // n)
        for start in range(0, len(members), per_call):
            part = members[start : start + per_call]
            results = _advance_group([worlds[b] for b in part], [commands[b] for b in part], n)
            for b, result in zip(part, results, strict=True):
                out[b] = result
    return out


def _advance_group(
    worlds: list[Simulation], commands: list[tuple[FloatArray, FloatArray]], n: int
) -> list[tuple[FloatArray, FloatArray] | ModelError]:
    """One call of the batched loop for worlds of ``n`` steps and one thruster count."""
    first: dict[tuple[int, int], int] = {}  # the command arrays by identity -> their index
    which = np.empty(len(worlds), dtype=np.int64)
    for b, (thrust, angle) in enumerate(commands):
        which[b] = first.setdefault((id(thrust), id(angle)), len(first))
    unique = [commands[int(np.flatnonzero(which == c)[0])] for c in range(len(first))]
    inputs = [w._block_inputs(n) for w in worlds]
    # The disturbance and current blocks, each stacked once however many worlds have it: a
    # zero schedule, and a steady current of the same value, are the same n rows for every
    # world (stacking a copy per world cost ~7 % of an open-loop study's time).
    shared: list[dict[bytes, int]] = [{}, {}]
    blocks: list[list[FloatArray]] = [[], []]
    index = np.empty((len(worlds), 2), dtype=np.int64)
    for b, (w, block) in enumerate(zip(worlds, inputs, strict=True)):
        for j, key in enumerate(w._block_keys()):
            if key is None or key not in shared[j]:
                if key is not None:
                    shared[j][key] = len(blocks[j])
                index[b, j] = len(blocks[j])
                blocks[j].append(block[j])
            else:
                index[b, j] = shared[j][key]
    m = len(worlds[0].thruster_names)
    traj = np.empty((len(worlds), n + 1, 12))
    rec = np.empty((len(worlds), n + 1, m))
    for b, w in enumerate(worlds):
        traj[b, 0] = w.state
        rec[b, 0] = w.thrusters.thrust
    banks = [w.thrusters for w in worlds]
    thrust = np.stack([bank.thrust for bank in banks])
    angle = np.stack([bank.angle for bank in banks])
    limits, unit, geometry, steered = (np.stack([w._tables[i] for w in worlds]) for i in range(4))
    result = np.zeros((len(worlds), 3), dtype=np.int64)
    _world_steps_many(
        traj, rec, thrust, angle,
        np.stack([c[0] for c in unique]), np.stack([c[1] for c in unique]), which,
        limits, unit, geometry, steered,
        np.stack(blocks[0]), np.stack(blocks[1]), index,
        worlds[0].dt, np.stack([w._packed for w in worlds]), np.zeros((len(worlds), 6)), result,
    )  # fmt: skip
    out: list[tuple[FloatArray, FloatArray] | ModelError] = []
    for b, w in enumerate(worlds):
        status, k, rejected = (int(v) for v in result[b])
        w.thrusters.thrust[:] = thrust[b]
        w.thrusters.angle[:] = angle[b]
        w.thrusters.rejected_commands += rejected
        w._thrust_cmd[0] = commands[b][0][-1]
        w._angle_cmd[0] = commands[b][1][-1]
        if status != OK:
            out.append(w._failure(status, k, traj[b], inputs[b][1]))
            continue
        w._block_done(traj[b, -1], n, inputs[b][2])
        out.append((traj[b], rec[b]))
    return out


def sonar_reading(
    terrain: Terrain | None,
    state: FloatArray,
    spec: SonarSpec,
    angle: float | None = None,
    rng: np.random.Generator | None = None,
    noise_std: float = 0.0,
) -> SonarReading:
    """One ping of a body-mounted sonar from the vehicle at ``state`` against the terrain.

    The reading is invalid with no terrain, and quantised to the sonar's ``resolution``: what
    the simulator publishes and the batch runs hand the controller.
    """
    if terrain is None:
        return SonarReading(
            range=spec.max_range,
            valid=False,
            trusted=False,
            angle=spec.pitch if angle is None else angle,
        )
    return measure(
        terrain,
        state[0:3],
        state[3:6],
        spec,
        angle=angle,
        rng=rng,
        noise_std=noise_std,
        resolution=spec.resolution,
    )


def simulation_from_scenario(
    scenario: Scenario, *, vehicle: VehicleParams | None = None, terrain: Terrain | None = None
) -> Simulation:
    """Build the world a scenario describes (vehicle and terrain files are read here).

    Args:
        scenario: the scenario.
        vehicle: its vehicle file, already read (None: read here).
        terrain: its terrain file, already read (None: read here when it names one).

    Raises:
        ConfigError: a bad vehicle or terrain file.
    """
    if vehicle is None:
        vehicle = load_vehicle(scenario.vehicle)
    if terrain is None and scenario.terrain:
        terrain = load_terrain(scenario.terrain)
    return Simulation(
        vehicle,
        scenario.dt,
        scenario.initial.state_vector(),
        CurrentModel(scenario.current),
        scenario.disturbance,
        terrain,
    )


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel the simulator and batch runs use.

    ``scripts/setup.sh`` calls it once, so that the cache is filled before the first node runs:
    cold, the kernels take ~3.5 s of CPU to compile, and the first graph of a fresh machine
    would spend them in its first physics step (the world slips) while the other nodes starve.
    From the cache it takes ~0.5 s.
    """
    # Every kernel that Python calls: a kernel's cached code includes what it calls, so a
    # callee compiled into _world_steps is still compiled again for a direct call.
    sim = simulation_from_scenario(load_scenario("default"))
    m = len(sim.vehicle.thrusters)
    sim.step()
    sim.advance(np.zeros((2, m)), np.zeros((2, m)))
    advance_many([sim], [(np.zeros((2, m)), np.zeros((2, m)))])
    body = RigidBodyModel(sim.vehicle)
    body.derivatives(sim.state, np.zeros(6), np.zeros(3))
    body.step(sim.state, np.zeros(6), np.zeros(3), sim.dt)
    body.simulate(sim.state, np.zeros((1, 6)), np.zeros((1, 3)), sim.dt)
    bank = ThrusterBank(sim.vehicle.thrusters)
    bank.step(np.zeros(m), np.zeros(m), sim.dt)
    bank.wrench()
    kinematics.warm_up()
    # The batch CSV's formatter (imported here: the simulator node never writes a CSV).
    from uv_sim_node.core.csv_text import format_rows  # noqa: PLC0415

    format_rows(np.array([[0.5, -1e-40, math.nan]]))
    # The control side's kernels (the bottom follower's map: its batch runs and its node),
    # when that package is installed beside this one.
    if importlib.util.find_spec("uv_control_nodes") is not None:
        from uv_control_nodes.core import bottom_map  # noqa: PLC0415

        bottom_map.warm_up()
