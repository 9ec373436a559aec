"""Tests of the simulated world: sonar and altitude, commands, disturbances, the compiled loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from tests.fresh_python import fresh_python
from uv_sim_node.core.current import CurrentModel, CurrentSpec
from uv_sim_node.core.disturbance import WrenchFrame, WrenchSchedule
from uv_sim_node.core.errors import ConfigError, ModelError
from uv_sim_node.core.simulation import Simulation
from uv_sim_node.core.terrain import load_terrain
from uv_sim_node.core.vehicle import SonarSpec, load_vehicle

FLAT_DEPTH = 30.0  # m, the shipped "flat" terrain
DT = 0.01

DOWN = SonarSpec(
    name="down",
    position=(0.0, 0.0, 0.0),
    pitch=-math.pi / 2,
    max_range=50.0,
    min_range=0.1,
    rate=10.0,
    field_of_view=0.1,
)


def _state(position: tuple[float, float, float], euler: tuple[float, float, float]) -> np.ndarray:
    x = np.zeros(12)
    x[0:3] = position
    x[3:6] = euler
    return x


def _sim(
    vehicle: str = "rcv150",
    state: np.ndarray | None = None,
    disturbance: WrenchSchedule | None = None,
    current: CurrentSpec | None = None,
    terrain: str | None = None,
) -> Simulation:
    return Simulation(
        load_vehicle(vehicle),
        DT,
        _state((10.0, 0.0, 10.0), (0.0, 0.0, 0.0)) if state is None else state,
        CurrentModel(CurrentSpec() if current is None else current),
        WrenchSchedule() if disturbance is None else disturbance,
        load_terrain(terrain) if terrain else None,
    )


@pytest.mark.parametrize("depth", [5.0, 12.5, 29.0])
@pytest.mark.parametrize("yaw", [0.0, 1.0, -2.5])
def test_down_beam_reads_the_altitude_over_flat_terrain(depth: float, yaw: float) -> None:
    """A beam straight down from the origin reads the altitude, whatever the heading."""
    sim = _sim(state=_state((50.0, 3.0, depth), (0.0, 0.0, yaw)), terrain="flat")
    reading = sim.sonar(DOWN)
    assert reading.valid
    assert sim.altitude() == pytest.approx(FLAT_DEPTH - depth, abs=1e-12)
    assert reading.range == pytest.approx(sim.altitude(), abs=1e-9)


def test_mounted_down_sonar_reads_altitude_less_its_mount() -> None:
    """RCV-150's sonar C, 0.55 m below the origin, reads the altitude minus 0.55 m when level."""
    sim = _sim(state=_state((50.0, 0.0, 20.0), (0.0, 0.0, 0.0)), terrain="flat")
    sonar_c = next(s for s in sim.vehicle.sonars if s.name == "C")
    assert sim.sonar(sonar_c).range == pytest.approx(FLAT_DEPTH - 20.0 - 0.55, abs=1e-6)


def test_without_terrain_altitude_is_nan_and_sonar_invalid() -> None:
    """No terrain: NaN altitude, and a sonar that reads nothing at max range."""
    sim = _sim()
    assert math.isnan(sim.altitude())
    reading = sim.sonar(DOWN)
    assert not reading.valid
    assert reading.range == DOWN.max_range


@pytest.mark.parametrize(("n_thrust", "n_angle"), [(3, 4), (4, 3), (5, 5), (0, 0)])
def test_thruster_command_of_wrong_length_is_refused(n_thrust: int, n_angle: int) -> None:
    """RCV-150 has 4 thrusters: any other command length raises ConfigError naming it."""
    sim = _sim()
    with pytest.raises(ConfigError, match=r"^thruster command: needs 4 thrusts and 4 angles"):
        sim.command_thrusters(np.zeros(n_thrust), np.zeros(n_angle))


def test_advance_with_commands_of_wrong_shape_is_refused() -> None:
    """advance wants (n, 4) commands for the RCV-150."""
    with pytest.raises(ConfigError, match=r"^thruster commands: need \(n, 4\)"):
        _sim().advance(np.zeros((10, 3)), np.zeros((10, 3)))


def _to_body(w_ned: np.ndarray, euler: np.ndarray) -> np.ndarray:
    """R^T w for force and moment, R = Rz Ry Rx from scipy (independent of the core)."""
    rot = Rotation.from_euler("ZYX", [euler[2], euler[1], euler[0]]).as_matrix()
    return np.concatenate([rot.T @ w_ned[:3], rot.T @ w_ned[3:]])


@pytest.mark.parametrize("euler", [(0.3, -0.2, 1.1), (-0.5, 0.4, -2.0), (0.0, 0.0, math.pi / 2)])
def test_ned_disturbance_equals_the_body_one_rotated(euler: tuple[float, float, float]) -> None:
    """A NED wrench acts as R^T times it in body axes, R at each step's starting attitude."""
    w_ned = np.array([200.0, -150.0, 80.0, 30.0, -20.0, 10.0])
    state = _state((0.0, 0.0, 10.0), euler)
    ned = _sim(state=state, disturbance=WrenchSchedule((0.0,), (tuple(w_ned),), WrenchFrame.NED))
    body = _sim(state=state)
    as_body = _sim(state=state, disturbance=WrenchSchedule((0.0,), (tuple(w_ned),)))
    for _ in range(20):
        body.disturbance = WrenchSchedule((0.0,), (tuple(_to_body(w_ned, body.state[3:6])),))
        ned.step()
        body.step()
        as_body.step()
        assert_allclose(ned.state, body.state, rtol=0, atol=1e-12)
    # The test can fail: taking the NED numbers as body ones gives another motion.
    assert np.max(np.abs(as_body.state[6:] - body.state[6:])) > 1e-4


def test_advance_equals_step_by_step() -> None:
    """One compiled advance equals n command+step pairs, bit for bit, turbulence included."""
    current = CurrentSpec((0.2, -0.1, 0.05), turbulence_std=0.05, correlation_time=3.0, seed=4)
    schedule = WrenchSchedule((0.5, 1.2), ((0, 0, 0, 0, 40, 0), (10, 0, 0, 0, 0, 0)))
    rng = np.random.default_rng(11)
    n = 300
    thrust = rng.uniform(-500.0, 1200.0, (n, 4))
    angle = np.zeros((n, 4))
    a = _sim(disturbance=schedule, current=current)
    b = _sim(disturbance=schedule, current=current)
    states, thrusts = a.advance(thrust, angle)
    for k in range(n):
        b.command_thrusters(thrust[k], angle[k])
        b.step()
        assert_allclose(states[k + 1], b.state, rtol=0, atol=0)
        assert_allclose(thrusts[k + 1], b.thrusters.thrust, rtol=0, atol=0)
    assert a.step_count == b.step_count == n
    assert_allclose(a.sample().current, b.sample().current, rtol=0, atol=0)
    # Both go on identically with the last command held.
    a.step()
    b.step()
    assert_allclose(a.state, b.state, rtol=0, atol=0)


def test_advance_with_ned_disturbance_equals_step_by_step() -> None:
    """With a NED schedule advance goes step by step and gives the same as step()."""
    schedule = WrenchSchedule((0.0,), ((0, 50, 0, 0, 0, 20),), WrenchFrame.NED)
    state = _state((0.0, 0.0, 10.0), (0.1, 0.05, 0.7))
    thrust = np.full((100, 4), 300.0)
    a = _sim(state=state, disturbance=schedule)
    b = _sim(state=state, disturbance=schedule)
    states, _ = a.advance(thrust, np.zeros((100, 4)))
    for _ in range(100):
        b.command_thrusters(thrust[0], np.zeros(4))
        b.step()
    assert_allclose(states[-1], b.state, rtol=0, atol=0)


@pytest.mark.parametrize("frame", [WrenchFrame.BODY, WrenchFrame.NED])
def test_advance_held_equals_advance_of_tiled_commands(frame: WrenchFrame) -> None:
    """advance_held (the closed-loop runner's call) gives advance's steps of the tiled command,
    bit for bit, in blocks of any length, written into the caller's rows."""
    current = CurrentSpec((0.2, -0.1, 0.05), turbulence_std=0.05, correlation_time=3.0, seed=4)
    schedule = WrenchSchedule((0.5, 1.2), ((0, 30, 0, 0, 40, 0), (10, 0, 0, 0, 0, 5)), frame)
    state = _state((0.0, 0.0, 10.0), (0.1, 0.05, 0.7))
    a = _sim(state=state, disturbance=schedule, current=current)
    b = _sim(state=state, disturbance=schedule, current=current)
    rng = np.random.default_rng(5)
    lengths = [3, 1, 10, 0, 25, 7]
    states = np.zeros((sum(lengths) + 1, 12))
    thrusts = np.zeros((sum(lengths) + 1, 4))
    step = 0
    for n in lengths:
        thrust, angle = rng.uniform(-500.0, 1200.0, 4), np.zeros(4)
        a.advance_held(thrust, angle, states[step : step + n + 1], thrusts[step : step + n + 1])
        s, th = b.advance(np.tile(thrust, (n, 1)), np.tile(angle, (n, 1)))
        assert_allclose(states[step : step + n + 1], s, rtol=0, atol=0)
        assert_allclose(thrusts[step : step + n + 1], th, rtol=0, atol=0)
        step += n
    assert a.step_count == b.step_count == step
    assert_allclose(a.state, b.state, rtol=0, atol=0)
    assert_allclose(a.sample().current, b.sample().current, rtol=0, atol=0)
    a.step()  # the last command stays held in both
    b.step()
    assert_allclose(a.state, b.state, rtol=0, atol=0)


def test_non_finite_command_is_stopped_and_counted() -> None:
    """A NaN thrust command is replaced by zero and counted, as the thruster bank does."""
    sim = _sim()
    sim.command_thrusters(np.array([np.nan, 0.0, 0.0, 0.0]), np.zeros(4))
    sim.step()
    assert sim.thrusters.rejected_commands == 1
    assert_allclose(sim.thrusters.thrust, np.zeros(4), rtol=0, atol=0)


def test_pitch_through_90_deg_is_a_model_error_naming_the_step() -> None:
    """A pitch moment that drives MDL6 past 90 deg raises ModelError naming the step."""
    state = _state((0.0, 0.0, 10.0), (0.0, math.radians(89.9), 0.0))
    state[10] = 2.0  # q, rad/s nose up
    sim = _sim("mdl6", state=state)
    with pytest.raises(ModelError, match=r"^step 0 \(t = 0 s\): .*pitch"):
        sim.advance(np.zeros((10, 6)), np.zeros((10, 6)))
    one = _sim("mdl6", state=state)
    with pytest.raises(ModelError, match=r"^step 0 \(t = 0 s\): .*pitch"):
        one.step()
    assert one.step_count == 0
    assert_allclose(one.state, state, rtol=0, atol=0)


def test_bad_dt_is_refused() -> None:
    """dt must be finite and > 0."""
    for dt in (0.0, -0.01, math.inf, math.nan):
        with pytest.raises(ConfigError, match=r"^dt: must be finite and > 0"):
            Simulation(load_vehicle("mdl6"), dt, np.zeros(12), CurrentModel(CurrentSpec()),
                       WrenchSchedule())  # fmt: skip


def test_warm_up_compiles_every_kernel_in_a_fresh_process() -> None:
    """simulation.warm_up leaves every numba kernel of the physics with a compiled signature
    (what setup.sh relies on to fill the cache); a fresh interpreter, so other tests' calls do
    not count. The kernels are found by type, so a new one is covered without editing this;
    ``_cross``, ``_net_force``, ``_rk4_work`` and csv_text's ``_digits``, ``_format_one``,
    ``_put_int`` are only ever called by other kernels (and compiled into them)."""
    code = (
        "from numba.core.registry import CPUDispatcher\n"
        "from uv_sim_node.core import csv_text, dynamics, kinematics, simulation, thrusters\n"
        "mods = (csv_text, dynamics, kinematics, simulation, thrusters)\n"
        "ks = {f'{m.__name__}.{n}': f for m in mods for n, f in vars(m).items()\n"
        "      if isinstance(f, CPUDispatcher)\n"
        "      and n not in ('_cross', '_net_force', '_rk4_work', '_digits', '_format_one',\n"
        "                    '_put_int')}\n"
        "before = sorted(n for n, f in ks.items() if f.signatures)\n"
        "simulation.warm_up()\n"
        "print(len(ks), before, sorted(n for n, f in ks.items() if not f.signatures))\n"
    )
    out = fresh_python(code)
    assert out.endswith("[] []"), out
    assert int(out.split()[0]) >= 10, out
