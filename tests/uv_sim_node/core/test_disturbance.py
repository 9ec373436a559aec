"""Tests of wrench schedules: hold semantics, vectorised steps, frames, pulse, parsing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from uv_sim_node.core.disturbance import (
    WrenchFrame,
    WrenchSchedule,
    manipulator_pulse,
    wrench_schedule_from_rows,
)
from uv_sim_node.core.errors import ConfigError

ROWS = [[1.0, 10, 0, 0, 0, 0, 0], [2.5, 0, 0, 0, 0, 5, 0], [4.0, 0, 0, 0, 0, 0, 0]]


def test_piecewise_constant_hold() -> None:
    """Zero before the first row; each row holds from its t (inclusive) to the next."""
    s = WrenchSchedule.from_rows(ROWS)
    assert_array_equal(s.at(0.0), np.zeros(6))
    assert_array_equal(s.at(0.999), np.zeros(6))
    assert_array_equal(s.at(1.0), [10, 0, 0, 0, 0, 0])
    assert_array_equal(s.at(2.4999), [10, 0, 0, 0, 0, 0])
    assert_array_equal(s.at(2.5), [0, 0, 0, 0, 5, 0])
    assert_array_equal(s.at(100.0), np.zeros(6))


def test_at_returns_a_copy() -> None:
    """Changing a returned wrench does not change the schedule."""
    s = WrenchSchedule.from_rows(ROWS)
    w = s.at(1.0)
    w[0] = -1.0
    assert s.at(1.0)[0] == 10.0


def test_per_step_matches_at() -> None:
    """per_step(n, dt) row k equals at(k dt), exactly, across all switching times."""
    s = WrenchSchedule.from_rows(ROWS)
    dt = 0.01
    steps = s.per_step(600, dt)
    assert steps.shape == (600, 6)
    assert_array_equal(steps, np.array([s.at(k * dt) for k in range(600)]))
    assert steps[99, 0] == 0.0
    assert steps[100, 0] == 10.0


def test_per_step_from_a_start_index_is_the_tail_of_the_whole() -> None:
    """per_step(n, dt, start) equals rows start..start+n-1 of the whole series."""
    sched = WrenchSchedule.from_rows([[0.0, 1, 0, 0, 0, 0, 0], [0.35, 2, 0, 0, 0, 0, 7]])
    whole = sched.per_step(100, 0.01)
    assert_array_equal(sched.per_step(40, 0.01, 30), whole[30:70])
    with pytest.raises(ValueError, match="start"):
        sched.per_step(3, 0.01, -1)


def test_empty_schedule_is_zero() -> None:
    """An empty schedule is zero everywhere, and says so."""
    s = wrench_schedule_from_rows([], "inputs.disturbance", "s.yaml")
    assert s.is_zero
    assert_array_equal(s.at(3.0), np.zeros(6))
    assert_array_equal(s.per_step(3, 0.1), np.zeros((3, 6)))
    assert not WrenchSchedule.from_rows(ROWS).is_zero


def test_manipulator_pulse() -> None:
    """A 2 s pitch-moment pulse from t = 5 s: zero, then M = 3 N m, then zero again."""
    s = manipulator_pulse(5.0, 2.0, [0, 0, 0, 0, 3.0, 0])
    assert_array_equal(s.at(4.99), np.zeros(6))
    assert_array_equal(s.at(5.0), [0, 0, 0, 0, 3.0, 0])
    assert_array_equal(s.at(6.99), [0, 0, 0, 0, 3.0, 0])
    assert_array_equal(s.at(7.0), np.zeros(6))
    # impulse = amplitude x duration, integrated over 10 ms steps (1e-9 N m s)
    assert_allclose(np.sum(s.per_step(1000, 0.01)[:, 4]) * 0.01, 6.0, atol=1e-9)


def test_ned_frame_rotated_into_body() -> None:
    """A north force in NED is, for a vehicle yawed 90 deg (heading east), a port force."""
    s = WrenchSchedule.from_rows([[0.0, 10, 0, 0, 0, 0, 1]], frame=WrenchFrame.NED)
    w = s.at_body(1.0, np.array([0.0, 0.0, math.pi / 2]))
    assert_allclose(w, [0, -10, 0, 0, 0, 1], atol=1e-12)
    body = WrenchSchedule.from_rows([[0.0, 10, 0, 0, 0, 0, 1]])
    assert_array_equal(body.at_body(1.0, np.array([0.0, 0.0, math.pi / 2])), [10, 0, 0, 0, 0, 1])


def test_mapping_form_with_frame() -> None:
    """The mapping form reads the frame and the rows."""
    s = wrench_schedule_from_rows({"frame": "ned", "rows": ROWS}, "inputs.disturbance", "s")
    assert s.frame is WrenchFrame.NED
    assert s == WrenchSchedule.from_rows(ROWS, frame=WrenchFrame.NED)


def test_constructor_refuses_unsorted_times() -> None:
    """Programmatic construction checks the times too."""
    with pytest.raises(ValueError, match="strictly increasing"):
        WrenchSchedule((1.0, 1.0), ((0.0,) * 6, (0.0,) * 6))
    with pytest.raises(ValueError, match=">= 0"):
        manipulator_pulse(-1.0, 1.0, [0] * 6)


@pytest.mark.parametrize(
    ("rows", "pattern"),
    [
        ("push", r"d: must be a list of \[t, X, Y, Z, K, M, N\] rows \(got 'push'\)"),
        ([[0, 1, 2]], r"d\[0\]: must be \[t, X, Y, Z, K, M, N\] .*\(got \[0, 1, 2\]\)"),
        ([[0, 1, 2, 3, 4, 5, "x"]], r"d\[0\]\[6\]: must be a number \(got 'x'\)"),
        ([[0, 1, 2, 3, 4, 5, float("inf")]], r"d\[0\]\[6\]: must be finite"),
        ([[-1, 0, 0, 0, 0, 0, 0]], r"d\[0\]\[0\]: the first time must be >= 0 s \(got -1\)"),
        (
            [[1, 0, 0, 0, 0, 0, 0], [1, 0, 0, 0, 0, 0, 0]],
            r"d\[1\]\[0\]: times must increase strictly \(previous 1 s\) \(got 1\)",
        ),
        ({"frame": "world", "rows": []}, r"d\.frame: must be one of body, ned \(got 'world'\)"),
        ({"frame": "ned"}, r"d\.rows: is required"),
        ({"rows": [], "scale": 2}, r"d\.scale: unknown field"),
    ],
)
def test_bad_rows(rows: object, pattern: str) -> None:
    """Each bad schedule is a ConfigError naming the file, the field and the value."""
    with pytest.raises(ConfigError, match=r"s\.yaml: " + pattern):
        wrench_schedule_from_rows(rows, "d", "s.yaml")
