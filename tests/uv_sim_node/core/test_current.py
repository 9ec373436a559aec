"""Tests of the water current: constant part, Gauss-Markov statistics, series == steps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from uv_sim_node.core.current import CurrentModel, CurrentSpec, current_from_mapping
from uv_sim_node.core.errors import ConfigError

TURB = CurrentSpec(velocity_ned=(0.5, -0.2, 0.0), turbulence_std=0.1, correlation_time=5.0, seed=12)


def test_constant_current_without_turbulence() -> None:
    """With zero turbulence the current is the mean, exactly, at every step and in a series."""
    model = CurrentModel(CurrentSpec(velocity_ned=(0.3, 0.1, -0.05)))
    assert_array_equal(model.velocity(), [0.3, 0.1, -0.05])
    assert_array_equal(model.step(0.01), [0.3, 0.1, -0.05])
    assert_array_equal(model.series(4, 0.01), np.tile([0.3, 0.1, -0.05], (4, 1)))


def test_series_equals_repeated_step() -> None:
    """For one seed, series(n, dt) equals n calls of step(dt), and the states end equal."""
    a, b = CurrentModel(TURB), CurrentModel(TURB)
    stepped = np.array([a.step(0.05) for _ in range(500)])
    batched = b.series(500, 0.05)
    assert_allclose(batched, stepped, rtol=0.0, atol=1e-15)
    assert_allclose(b.step(0.05), a.step(0.05), rtol=0.0, atol=1e-15)


def test_injected_generator_is_used() -> None:
    """An injected generator replaces the seed: same generator state, same currents."""
    a = CurrentModel(TURB, rng=np.random.default_rng(99))
    b = CurrentModel(
        CurrentSpec(turbulence_std=0.1, correlation_time=5.0, seed=1), rng=np.random.default_rng(99)
    )
    assert_allclose(a.series(10, 0.1) - a.spec.velocity_ned, b.series(10, 0.1), atol=1e-15)


def test_stationary_std_and_autocorrelation() -> None:
    """Std is sigma and the autocorrelation at lag T is exp(-1), within sampling tolerance."""
    dt, tau, sigma = 0.1, 2.0, 0.2
    model = CurrentModel(CurrentSpec(turbulence_std=sigma, correlation_time=tau, seed=5))
    n = 400_000  # 40 000 s = 20 000 correlation times
    b = model.series(n, dt)
    # AR(1) with phi = exp(-dt/T): var of the sample variance ~ (2 sigma^4 / n)(1 + phi^2) /
    # (1 - phi^2), a relative std error of ~0.5 %; allow 3 %.
    assert_allclose(np.std(b, axis=0), sigma, rtol=0.03)
    lag = round(tau / dt)
    x = b - b.mean(axis=0)
    rho = np.sum(x[:-lag] * x[lag:], axis=0) / np.sum(x * x, axis=0)
    # Bartlett's formula gives this estimate a std of ~0.006 at n = 4e5, lag 20; allow 0.03.
    assert_allclose(rho, math.exp(-1.0), atol=0.03)


def test_starts_stationary() -> None:
    """Across 4000 seeds the first value already has the stationary std (5 %)."""
    first = np.array(
        [CurrentModel(CurrentSpec(turbulence_std=0.3, seed=s)).velocity() for s in range(4000)]
    )
    assert_allclose(np.std(first, axis=0), 0.3, rtol=0.05)


def test_bad_dt_and_n() -> None:
    """Non-positive dt and negative n are refused."""
    model = CurrentModel(TURB)
    with pytest.raises(ConfigError, match=r"^dt: must be finite and > 0 s \(got 0\.0\)$"):
        model.step(0.0)
    with pytest.raises(ConfigError, match=r"^n: must be >= 0 \(got -1\)$"):
        model.series(-1, 0.1)


def test_current_from_mapping() -> None:
    """An empty mapping is no current; given keys are read."""
    assert current_from_mapping({}, "current", "s.yaml") == CurrentSpec()
    spec = current_from_mapping(
        {"velocity_ned": [0.5, 0, 0], "turbulence_std": 0.05, "correlation_time": 3, "seed": 4},
        "current",
        "s.yaml",
    )
    assert spec == CurrentSpec((0.5, 0.0, 0.0), 0.05, 3.0, 4)


@pytest.mark.parametrize(
    ("data", "pattern"),
    [
        ({"velocity_ned": [1, 2]}, r"current\.velocity_ned: must have 3 numbers \(got \[1, 2\]\)"),
        ({"velocity_ned": [1, "x", 0]}, r"current\.velocity_ned\[1\]: must be a number"),
        ({"velocity_ned": [1, float("nan"), 0]}, r"current\.velocity_ned\[1\]: must be finite"),
        ({"turbulence_std": -0.1}, r"current\.turbulence_std: must be >= 0 \(got -0\.1\)"),
        ({"correlation_time": 0}, r"current\.correlation_time: must be > 0 \(got 0\)"),
        ({"seed": -3}, r"current\.seed: must be >= 0 \(got -3\)"),
        ({"seed": 1.5}, r"current\.seed: must be an integer \(got 1\.5\)"),
        ({"speed": 1}, r"current\.speed: unknown field"),
    ],
)
def test_current_from_mapping_bad_fields(data: dict[str, object], pattern: str) -> None:
    """Each bad key is a ConfigError naming the file, the field and the value."""
    with pytest.raises(ConfigError, match=r"s\.yaml: " + pattern):
        current_from_mapping(data, "current", "s.yaml")
