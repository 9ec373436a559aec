"""The bottom-following scenarios (report ch. 6, Figs. 6.3 and 6.4) in batch, with criteria.

Each shipped ``bottom_follow_*`` scenario runs closed loop in-process; the hull's clearance is
computed from the TRUE state and the terrain (hull_clearance.py), never from the controller's
own estimate. Criteria of issue 4: the clearance never below 50 % of the set distance, its RMS
error over the run within 15 % of it, no contact, progress along the path (no stall longer than
10 s), and the terrain types the scenario is about actually visited.

Measured (seed 1, 2026-12-12, see docs/bottom_follow.md), clearance min / RMS error: slope
2.22 m / 4.3 %; wall 2.23 / 6.0 %; step_up 2.27 / 5.0 %; drop 2.02 / 9.4 %; mixed (0.15 m/s
head current) 2.31 / 6.0 %; the longest stall 3.4 s (the start from rest). About 20 s of CPU
for the five runs (1650 s of sim time), hence ``slow``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import pytest
from hull_clearance import clearance_series, longest_stall

from uv_control_nodes.core.closed_loop import ClosedLoopResult, run_closed_loop
from uv_sim_node.core.scenario import load_scenario
from uv_sim_node.core.terrain import load_terrain

DISTANCE = 3.0  # m, the set distance of every scenario
STALL = 10.0  # s
MIN_MOVE = 0.5  # m: a stall is staying within this of a point


@dataclass(frozen=True)
class Case:
    """A scenario and what it must show."""

    name: str
    types: frozenset[int]  # terrain types the run must visit
    x_end: float  # m: the run must get at least this far north (past its feature)


CASES = (
    Case("bottom_follow_slope", frozenset({2}), 180.0),
    Case("bottom_follow_wall", frozenset({1, 2}), 90.0),
    Case("bottom_follow_step_up", frozenset({1, 2}), 100.0),
    Case("bottom_follow_drop", frozenset({2, 3}), 90.0),
    Case("bottom_follow_mixed", frozenset({1, 2, 3}), 230.0),
)


@cache
def _run(name: str) -> tuple[ClosedLoopResult, np.ndarray]:
    scenario = load_scenario(name)
    result = run_closed_loop(scenario)
    clearance = clearance_series(load_terrain(scenario.terrain), result.states, every=10)
    return result, clearance


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_clearance_held(case: Case) -> None:
    """Never below 50 % of the set distance, RMS error within 15 %, never touching."""
    _, clearance = _run(case.name)
    assert clearance.min() > 0.0, "the hull touched the terrain"
    assert clearance.min() >= 0.5 * DISTANCE, f"min clearance {clearance.min():.2f} m"
    rms = float(np.sqrt(np.mean((clearance - DISTANCE) ** 2)))
    assert rms <= 0.15 * DISTANCE, f"RMS clearance error {rms:.3f} m"


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_progress_and_types(case: Case) -> None:
    """No stall longer than 10 s, past the feature at the end, the types of the scenario."""
    result, _ = _run(case.name)
    states = result.states[::10]
    t = result.t[::10]
    stall = longest_stall(t, states[:, [0, 2]], MIN_MOVE)
    assert stall <= STALL, f"stalled {stall:.1f} s"
    assert states[-1, 0] >= case.x_end, f"ended at x = {states[-1, 0]:.1f} m"
    visited = set(np.unique(result.log["terrain_type"]).astype(int).tolist())
    assert case.types <= visited, f"types visited {sorted(visited)}"
    if case.types == {2}:
        assert visited <= {0, 2}, f"type 2 only, visited {sorted(visited)}"


@pytest.mark.slow
def test_log_names_and_trouble() -> None:
    """The log carries type, clearance, assignment and speed; no trouble on a good run."""
    result, clearance = _run("bottom_follow_wall")
    log = result.log
    for key in ("terrain_type", "clearance", "assignment", "speed", "trouble"):
        assert key in log
        assert log[key].shape == result.sample_t.shape
    assert not np.any(log["trouble"] > 0.0)
    # The controller's own clearance estimate follows the true one (after the first echo).
    est = log["clearance"][10:]
    true = clearance[10 : 10 + len(est)]
    assert float(np.sqrt(np.mean((est - true) ** 2))) < 0.3
    # The speed along the path, estimated without a speed sensor, within 0.1 m/s RMS.
    speed_true = np.hypot(result.states[::10, 6], result.states[::10, 8])[: len(log["speed"])]
    err = log["speed"][100:] - speed_true[100:]
    assert float(np.sqrt(np.mean(err**2))) < 0.1
