"""Effort, reversals and saturation against signals whose integrals are known (core.effort)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uv_sim_node.core.effort import (
    EffortError,
    cumulative_abs,
    holding_thrust,
    holding_wrench,
    reversals,
    thruster_effort,
)
from uv_sim_node.core.vehicle import ThrusterSpec, load_vehicle

SPEC = ThrusterSpec(
    name="A",
    position=(0.0, 0.0, 0.0),
    direction=(1.0, 0.0, 0.0),
    unit_wrench=(1.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    max_forward=100.0,
    max_reverse=80.0,
    time_constant=0.1,
)


def _t(duration: float, dt: float = 1e-3) -> np.ndarray:
    return np.linspace(0.0, duration, round(duration / dt) + 1)


def test_a_sine_has_its_analytic_integrals_and_reversals() -> None:
    """A sin(w t) over n periods: int |T| = 2 A n T / pi... = (2/pi) A D, int T^2 = A^2 D / 2,
    2n - 1 reversals (n full periods, starting upward)."""
    a, period, n = 50.0, 4.0, 5
    t = _t(n * period)
    x = a * np.sin(2.0 * math.pi * t / period)
    (e,) = thruster_effort(t, x[:, None], [SPEC])
    d = n * period
    assert e.abs_integral == pytest.approx(2.0 / math.pi * a * d, rel=1e-5)
    assert e.square_integral == pytest.approx(a * a * d / 2.0, rel=1e-5)
    assert e.reversals == 2 * n - 1
    assert e.reversals_per_minute == pytest.approx(60.0 * (2 * n - 1) / d)
    assert e.saturated_time == 0.0
    assert e.mean_abs == pytest.approx(2.0 / math.pi * a, rel=1e-5)


def test_a_clipped_signal_is_saturated_for_the_time_it_sits_at_the_limit() -> None:
    """200 sin clipped to +100/-80: at the limit (within 0.1 %) where sin >= 0.4995 or
    sin <= -0.3996."""
    t = _t(10.0)
    x = np.clip(200.0 * np.sin(2.0 * math.pi * t / 10.0), -80.0, 100.0)
    (e,) = thruster_effort(t, x[:, None], [SPEC])
    up = 10.0 * (1.0 - 2.0 * math.asin(0.999 * 100.0 / 200.0) / math.pi) / 2.0
    down = 10.0 * (1.0 - 2.0 * math.asin(0.999 * 80.0 / 200.0) / math.pi) / 2.0
    assert e.saturated_time == pytest.approx(up + down, abs=2e-3)


def test_noise_about_zero_and_a_lag_decaying_through_it_are_not_reversals() -> None:
    """Inside the 1 % dead band nothing reverses; a decay that overshoots by 0.5 % neither."""
    rng = np.random.default_rng(3)
    assert reversals(rng.normal(0.0, 0.2, 1000), band=1.0) == 0
    x = np.concatenate([np.full(100, 60.0), 60.0 * np.exp(-np.arange(200) / 20.0) - 0.5])
    assert reversals(x, band=1.0) == 0
    assert reversals(np.array([5.0, 0.0, -5.0, 0.0, 5.0]), band=1.0) == 2


def test_a_window_judges_only_its_part() -> None:
    t = _t(10.0)
    x = np.where(t < 5.0, 10.0, 0.0)
    (whole,) = thruster_effort(t, x[:, None], [SPEC])
    (late,) = thruster_effort(t, x[:, None], [SPEC], window=(6.0, 10.0))
    assert whole.abs_integral == pytest.approx(50.0, abs=0.01)
    assert late.abs_integral == 0.0
    assert late.duration == pytest.approx(4.0)


def test_cumulative_ends_at_the_integral() -> None:
    t = _t(3.0)
    x = np.column_stack([np.full(t.size, -2.0), 3.0 * t])
    cum = cumulative_abs(t, x)
    assert cum[0].tolist() == [0.0, 0.0]
    assert cum[-1, 0] == pytest.approx(6.0)
    assert cum[-1, 1] == pytest.approx(13.5)


def test_bad_arrays_are_refused_by_what_is_wrong() -> None:
    t = _t(1.0)
    with pytest.raises(EffortError, match="thrust must be"):
        thruster_effort(t, np.zeros((t.size, 2)), [SPEC])
    with pytest.raises(EffortError, match="finite"):
        thruster_effort(t, np.full((t.size, 1), np.nan), [SPEC])
    with pytest.raises(EffortError, match="increasing"):
        thruster_effort(t[::-1], np.zeros((t.size, 1)), [SPEC])
    with pytest.raises(EffortError, match="window"):
        thruster_effort(t, np.zeros((t.size, 1)), [SPEC], window=(5.0, 6.0))


def test_the_holding_wrench_is_the_net_buoyancy_and_the_drag() -> None:
    """RCV-150 level at rest: Z = B - W (it floats up, the thrusters push down), nothing else
    with its CB above its CG; at a steady 0.5 m/s ahead, X is the surge drag C u|u| + D u."""
    rcv = load_vehicle("rcv150")
    still = np.zeros(12)
    still[2] = 10.0
    w = holding_wrench(rcv, still, np.zeros(3))
    assert w[2] == pytest.approx(rcv.buoyancy - rcv.weight, rel=1e-9)
    assert np.allclose(w[[0, 1, 3, 4, 5]], 0.0, atol=1e-9)
    moving = still.copy()
    moving[6] = 0.5
    x = holding_wrench(rcv, moving, np.zeros(3))[0]
    drag = rcv.drag_quadratic[0] * 0.25 + rcv.drag_linear[0] * 0.5
    assert x == pytest.approx(drag, rel=1e-9)
    thrust = holding_thrust(rcv, still, np.zeros(3))
    assert float(thrust @ np.array([t.unit_wrench[2] for t in rcv.thrusters])) == pytest.approx(
        w[2], rel=1e-6
    )
