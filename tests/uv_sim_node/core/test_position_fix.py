"""The ship's fix (core/position_fix.py): one noise stream, fix i always the i-th draw."""

from __future__ import annotations

import numpy as np
import pytest

from uv_sim_node.core.position_fix import FIX_STREAM, PositionFix
from uv_sim_node.core.scenario import load_scenario


def test_fix_i_gets_the_ith_draw_of_its_own_stream() -> None:
    """The noise is numpy's stream seeded [seed, 7919], three normals per fix, in order."""
    fix = PositionFix(every=100, noise=0.3, seed=5)
    reference = np.random.default_rng([5, FIX_STREAM]).normal(0.0, 0.3, (3, 3))
    position = np.array([1.0, -2.0, 30.0])
    for i in range(3):
        np.testing.assert_array_equal(fix.measure(100 * i, position), position + reference[i])


def test_a_skipped_fix_still_uses_its_draw() -> None:
    """A simulator that never publishes the first fix (it did not hold t = 0) gives fix 1 the
    same noise as one that did: the graph and batch agree whichever starts how."""
    position = np.zeros(3)
    full = PositionFix(10, 0.5, 1)
    full.measure(0, position)
    late = PositionFix(10, 0.5, 1)
    np.testing.assert_array_equal(late.measure(10, position), full.measure(10, position))


def test_the_same_step_again_is_the_same_fix_and_order_is_kept() -> None:
    """The held world repeats its t = 0 sensors: the same fix; a step back or off the grid is
    refused."""
    fix = PositionFix(10, 0.5, 1)
    first = fix.measure(0, np.zeros(3))
    np.testing.assert_array_equal(fix.measure(0, np.zeros(3)), first)
    fix.measure(10, np.zeros(3))
    with pytest.raises(ValueError, match="next fix is at step 20"):
        fix.measure(5, np.zeros(3))
    with pytest.raises(ValueError, match="step 0"):
        fix.measure(0, np.zeros(3))


def test_from_scenario_reads_the_graph_settings() -> None:
    """position_step: a 1 Hz fix at dt 0.01 s is every 100 steps, 0.05 m of noise."""
    fix = PositionFix.from_scenario(load_scenario("position_step"))
    assert (fix.every, fix.noise) == (100, 0.05)
    assert fix.is_due(200)
    assert not fix.is_due(250)
