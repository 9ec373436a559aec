"""The rest manoeuvre against its own physics: the heave model's analytic limits, and the
push-coast-brake on a plant that is that model (rest_manoeuvre; issue 12)."""

from __future__ import annotations

import math

import pytest

from uv_control_nodes.core.alvin_servo import BangBangServo, ServoError
from uv_control_nodes.core.rest_manoeuvre import HeaveModel, Phase, RestManoeuvre

# ALVIN (vehicle file): 15694 kg, heave drag 1900.788 down / 2412.539 up, 2 x 65 lb props.
ALVIN = HeaveModel(
    mass=15694.296,
    drag_down=1900.788,
    drag_up=2412.539,
    net_weight=0.0,
    force=578.268,
    lag=0.3,
    sample_time=0.1,
)


def test_a_brake_without_drag_removes_n_quanta_whatever_the_lag() -> None:
    """A first-order lag keeps the thrust's integral: n samples give n F T / m exactly."""
    model = HeaveModel(1000.0, 0.0, 0.0, 0.0, force=50.0, lag=0.3, sample_time=0.1)
    for n in (1, 3, 10):
        w, z = model.brake(0.2, 0.0, -1, n)
        assert w == pytest.approx(0.2 - n * model.quantum, abs=1e-4 * model.quantum)
        assert z > 0.0


def test_coasting_matches_quadratic_drag_analytically() -> None:
    """m w' = -C w|w|: w(t) = w0 / (1 + k w0 t), x(t) = ln(1 + k w0 t) / k (k = C / m)."""
    w0, t = 0.08, 20.0
    w, _, z = ALVIN.advance(w0, 0.0, 0.0, t)
    k = ALVIN.drag_down / ALVIN.mass
    assert w == pytest.approx(w0 / (1.0 + k * w0 * t), rel=1e-5)
    assert z == pytest.approx(math.log1p(k * w0 * t) / k, rel=1e-5)


def _plant_run(error: float, w: float, seconds: float) -> tuple[RestManoeuvre, float, float]:
    """The manoeuvre on a plant that is its own model (a level bottom, 45 deg beam)."""
    servo = BangBangServo(0.55, 0.40)
    manoeuvre = RestManoeuvre(servo, ALVIN)
    gain = 1.0 / math.sin(math.radians(45.0))
    thrust = 0.0
    first = servo.decide(error)
    assert first != 0
    manoeuvre.start(first)
    for _ in range(round(seconds / ALVIN.sample_time)):
        if manoeuvre.phase is not Phase.REST:
            manoeuvre.step(error, w, 0.0, gain)
        w1, thrust, z = ALVIN.advance(w, thrust, servo.state * ALVIN.force, ALVIN.sample_time)
        error -= gain * z
        w = w1
        manoeuvre.advance_thrust(ALVIN.sample_time)
    return manoeuvre, error, w


@pytest.mark.parametrize("error", [0.56, -0.6, 0.9, -1.4])
def test_a_correction_ends_at_rest_inside_the_window(error: float) -> None:
    """From the relay's threshold or beyond, at rest: one push, one brake (4 switchings), the
    speed left below the tolerance and the range error inside the rest window."""
    manoeuvre, e, w = _plant_run(error, 0.0, 120.0)
    assert manoeuvre.phase is Phase.REST
    assert abs(w) <= manoeuvre.tolerance
    assert abs(e) <= manoeuvre.window
    assert manoeuvre.servo.switchings == 4


@pytest.mark.parametrize("w", [0.003, -0.01, 0.03])
def test_a_drift_near_the_centre_runs_up_first_and_ends_at_rest(w: float) -> None:
    """From the centre there is no room to reach the vernier's speed and stop inside the
    window: the correction first runs up away from the far edge, then ends at rest (one
    more switching: run-up, push, off, brake, off)."""
    servo = BangBangServo(0.55, 0.40)
    manoeuvre = RestManoeuvre(servo, ALVIN)
    gain = 1.0 / math.sin(math.radians(45.0))
    sign = manoeuvre.drifts_out(0.0, w, gain)
    assert sign == (-1 if w > 0 else 1)
    manoeuvre.start(sign)
    error, thrust, phases = 0.0, 0.0, set()
    for _ in range(1200):
        if manoeuvre.phase is not Phase.REST:
            manoeuvre.step(error, w, 0.0, gain)
            phases.add(manoeuvre.phase)
        w1, thrust, z = ALVIN.advance(w, thrust, servo.state * ALVIN.force, ALVIN.sample_time)
        error -= gain * z
        w = w1
        manoeuvre.advance_thrust(ALVIN.sample_time)
    assert Phase.RUNUP in phases
    assert manoeuvre.phase is Phase.REST
    assert abs(w) <= manoeuvre.tolerance
    assert abs(error) <= manoeuvre.window
    assert servo.switchings == 5


def test_a_relay_that_only_switches_off_would_leave_the_push_speed() -> None:
    """The reference the manoeuvre improves on: a push of the same length with no brake
    leaves its whole speed (the limit cycle's cause), here > 10x the tolerance."""
    w, _, _ = ALVIN.advance(0.0, 0.0, ALVIN.force, 3.0)
    w, _ = ALVIN.brake(w, ALVIN.force, 0, 0)
    assert w > 10.0 * 1e-4


def test_a_drift_out_of_the_window_starts_a_correction_toward_the_centre() -> None:
    servo = BangBangServo(0.55, 0.40)
    manoeuvre = RestManoeuvre(servo, ALVIN)
    gain = math.sqrt(2.0)
    assert manoeuvre.drifts_out(0.0, 0.5 * manoeuvre.tolerance, gain) == 0  # a remainder
    assert manoeuvre.drifts_out(0.0, 0.003, gain) == -1  # sinking: the range shrinks, go up
    assert manoeuvre.drifts_out(0.0, -0.003, gain) == 1
    assert manoeuvre.drifts_out(0.5, 0.0, gain) == 0  # at rest: the relay's business


def test_bad_values_are_refused_by_name() -> None:
    with pytest.raises(ServoError, match="mass"):
        HeaveModel(0.0, 1.0, 1.0, 0.0, 1.0, 0.1, 0.1)
    servo = BangBangServo(0.5, 0.3)
    with pytest.raises(ServoError, match="output"):
        servo.force(2)
    manoeuvre = RestManoeuvre(servo, ALVIN)
    manoeuvre.start(1)
    with pytest.raises(ServoError, match="w must be finite"):
        manoeuvre.step(0.1, math.nan, 0.0, 1.0)


def test_decide_does_not_take_the_output() -> None:
    servo = BangBangServo(0.5, 0.3)
    assert servo.decide(0.6) == 1
    assert servo.state == 0
    assert servo.switchings == 0
    servo.force(1)
    servo.force(1)
    assert servo.switchings == 1
