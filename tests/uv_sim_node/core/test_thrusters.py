"""Tests of the thruster bank: exact lag, saturation, steering rate limit, bad commands, wrench."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from uv_sim_node.core.thrusters import ThrusterBank
from uv_sim_node.core.vehicle import SteeringSpec, ThrusterSpec, load_vehicle

DT = 0.01


def _spec(
    tau: float = 0.5,
    max_forward: float = 100.0,
    max_reverse: float = 60.0,
    steering: SteeringSpec | None = None,
) -> ThrusterSpec:
    """A thruster at [-1, 0.5, 0.2] m pushing forward."""
    position = (-1.0, 0.5, 0.2)
    direction = (1.0, 0.0, 0.0)
    k, m, n = (float(v) for v in np.cross(position, direction))
    return ThrusterSpec(
        name="t",
        position=position,
        direction=direction,
        unit_wrench=(1.0, 0.0, 0.0, k, m, n),
        max_forward=max_forward,
        max_reverse=max_reverse,
        time_constant=tau,
        steering=steering,
    )


STERN = SteeringSpec(
    axis=(0.0, 0.0, 1.0),
    max_angle=math.radians(25.0),
    max_rate=math.radians(10.0),
    time_constant=0.2,
)


@pytest.mark.parametrize("tau", [0.3, 1.0, 2.0])
def test_lag_step_response_is_one_minus_exp(tau: float) -> None:
    """A step command gives T(t) = c (1 - exp(-t/T)) at every sample (rtol 1e-12)."""
    bank = ThrusterBank([_spec(tau=tau)])
    command = 80.0
    response = []
    for _ in range(500):
        bank.step([command], None, DT)
        response.append(bank.thrust[0])
    t = DT * np.arange(1, 501)
    assert_allclose(response, command * (1.0 - np.exp(-t / tau)), rtol=1e-12)


def test_lag_is_exact_for_any_step_size() -> None:
    """One 0.5 s step equals fifty 0.01 s steps (exact discretisation, rtol 1e-12)."""
    coarse, fine = ThrusterBank([_spec()]), ThrusterBank([_spec()])
    coarse.step([50.0], None, 0.5)
    for _ in range(50):
        fine.step([50.0], None, 0.01)
    assert_allclose(coarse.thrust, fine.thrust, rtol=1e-12)


@pytest.mark.parametrize(("command", "limit"), [(1e6, 100.0), (-1e6, -60.0), (30.0, 30.0)])
def test_thrust_saturates_at_the_limits(command: float, limit: float) -> None:
    """Commands are clamped to [-max_reverse, max_forward]; the thrust settles there (1e-9)."""
    bank = ThrusterBank([_spec()])
    for _ in range(2000):
        bank.step([command], None, DT)
        assert -60.0 <= bank.thrust[0] <= 100.0
    assert bank.thrust[0] == pytest.approx(limit, abs=1e-9)


def test_steering_is_rate_limited_then_clamped() -> None:
    """ALVIN-like stern: |d angle| <= 10 deg/s * dt, ramps at that rate, stops at 25 deg."""
    bank = ThrusterBank([_spec(steering=STERN)])
    angles = [0.0]
    for _ in range(800):  # ramp ~2.3 s, then the 0.2 s lag closes the last ~2 deg
        bank.step([0.0], [math.radians(40.0)], DT)
        angles.append(bank.angle[0])
    steps = np.diff(angles)
    assert np.max(np.abs(steps)) <= STERN.max_rate * DT * (1 + 1e-12)
    # In the middle of the swing the lag asks for far more than the rate: a straight ramp.
    assert_allclose(steps[20:150], STERN.max_rate * DT, rtol=1e-12)
    assert max(angles) <= STERN.max_angle
    assert angles[-1] == pytest.approx(STERN.max_angle, abs=1e-9)


def test_small_steering_command_follows_the_motor_lag() -> None:
    """Below the rate limit the angle follows the 0.2 s first-order lag (rtol 1e-12)."""
    bank = ThrusterBank([_spec(steering=STERN)])
    target = math.radians(1.0)  # 1 deg: the lag's first step 0.049 deg < 0.1 deg allowed
    angles = []
    for _ in range(100):
        bank.step([0.0], [target], DT)
        angles.append(bank.angle[0])
    t = DT * np.arange(1, 101)
    assert_allclose(angles, target * (1 - np.exp(-t / STERN.time_constant)), rtol=1e-12)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_command_means_zero_thrust(bad: float) -> None:
    """NaN/Inf commands are treated as 0 (the thrust decays to 0) and counted."""
    bank = ThrusterBank([_spec(steering=STERN), _spec()])
    for _ in range(300):
        bank.step([50.0, 50.0], [0.2, 0.0], DT)
    assert bank.thrust[0] > 45.0
    for _ in range(2000):  # 20 s = 40 lag time constants: 50 exp(-40) ~ 2e-16
        bank.step([bad, 50.0], [bad, 0.0], DT)
        assert np.all(np.isfinite(bank.thrust))
        assert np.all(np.isfinite(bank.angle))
    assert bank.thrust[0] == pytest.approx(0.0, abs=1e-9)
    assert bank.angle[0] == pytest.approx(0.0, abs=1e-9)
    assert bank.thrust[1] == pytest.approx(50.0, abs=1e-9)
    assert bank.rejected_commands == 4000
    bank.reset()
    assert bank.rejected_commands == 0
    assert np.all(bank.thrust == 0.0)


def test_wrench_at_zero_angle_is_the_allocation_matrix() -> None:
    """With all angles 0, wrench() equals B T with B from the vehicle file (1e-12)."""
    for name in ("rcv150", "alvin", "mdl6"):
        params = load_vehicle(name)
        bank = ThrusterBank(params.thrusters)
        command = np.linspace(10.0, 60.0, len(params.thrusters))
        for _ in range(3000):
            bank.step(command, None, DT)
        assert_allclose(bank.wrench(), params.allocation_matrix() @ bank.thrust, atol=1e-9)
        assert_allclose(bank.allocation_matrix(), params.allocation_matrix(), atol=1e-12)


def test_steered_wrench_rotates_the_thrust() -> None:
    """ALVIN stern at +25 deg: force (cos, sin, 0) T and yaw moment -3.5 sin(25 deg) T (1e-9)."""
    params = load_vehicle("alvin")
    bank = ThrusterBank(params.thrusters)
    for _ in range(1000):
        bank.step([300.0, 0.0, 0.0], [1.0, 0.0, 0.0], DT)
    a = params.thrusters[0].steering.max_angle if params.thrusters[0].steering else math.nan
    assert a == pytest.approx(math.radians(25.0), abs=1e-7)
    thrust = bank.thrust[0]
    assert bank.angle[0] == pytest.approx(a, abs=1e-12)
    expected = [
        math.cos(a) * thrust,
        math.sin(a) * thrust,
        0.0,
        0.0,
        0.0,
        -3.5 * math.sin(a) * thrust,
    ]
    assert_allclose(bank.wrench(), expected, atol=1e-9)


def test_wrong_command_length_is_refused() -> None:
    """A command of the wrong length raises ValueError naming the count."""
    bank = ThrusterBank(load_vehicle("rcv150").thrusters)
    with pytest.raises(ValueError, match="need 4 values"):
        bank.step([1.0, 2.0], None, DT)
