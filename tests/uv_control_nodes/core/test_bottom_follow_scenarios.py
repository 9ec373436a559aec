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
from pathlib import Path

import numpy as np
import pytest
import yaml
from effort_cases import check_effort
from hull_clearance import clearance_series, longest_stall

from uv_control_nodes.core.closed_loop import ClosedLoopResult, run_closed_loop
from uv_control_nodes.core.run_summary import closed_loop_summary
from uv_sim_node.core.scenario import load_scenario
from uv_sim_node.core.terrain import load_terrain

DISTANCE = 3.0  # m, the set distance of every scenario
STALL = 10.0  # s
MIN_MOVE = 0.5  # m: a stall is staying within this of a point


@dataclass(frozen=True)
class Case:
    """A scenario and what it must show."""

    name: str
    types: tuple[int, ...]  # the terrain types in the order met, each once: no chattering
    x_end: float  # m: the run must get at least this far north (past its feature)


CASES = (
    Case("bottom_follow_slope", (0, 2), 180.0),
    Case("bottom_follow_wall", (0, 2, 1, 2), 90.0),
    Case("bottom_follow_step_up", (0, 2, 1, 2), 100.0),
    Case("bottom_follow_drop", (0, 2, 3, 2), 90.0),
    Case("bottom_follow_mixed", (0, 2, 1, 2, 3, 2), 230.0),
)


@cache
def _run(name: str) -> tuple[ClosedLoopResult, np.ndarray]:
    scenario = load_scenario(name)
    result = run_closed_loop(scenario)
    clearance = clearance_series(load_terrain(scenario.terrain), result.states, every=10)
    return result, clearance


# Measured 2026-12-17 (effort_cases' margins; port = starboard): integral |T| N s, T^2 N^2 s,
# reversals/min, saturated s.
EFFORT: dict[str, dict[str, tuple[float, float, float, float]]] = {
    "bottom_follow_drop": {
        "port_aft": (12402.2, 1419186, 0.75, 0.0),
        "port_vertrans": (17627.5, 2768697, 0.0, 0.0),
    },
    "bottom_follow_mixed": {
        "port_aft": (225970.8, 87682566, 0.34, 0.0),
        "port_vertrans": (53407.1, 8092604, 1.11, 0.0),
    },
    "bottom_follow_slope": {
        "port_aft": (109283.6, 34989497, 0.0, 0.0),
        "port_vertrans": (20792.9, 1510152, 0.33, 0.0),
    },
    "bottom_follow_step_up": {
        "port_aft": (40739.7, 8340966, 0.5, 0.0),
        "port_vertrans": (9499.0, 556582, 1.5, 0.0),
    },
    "bottom_follow_wall": {
        "port_aft": (10684.9, 1228072, 0.8, 0.0),
        "port_vertrans": (10489.4, 875735, 1.6, 0.0),
    },
}


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_effort_within_the_measured_bounds(case: Case) -> None:
    """What the thrusters spend stays at the measured value plus the stated margins."""
    result, _ = _run(case.name)
    check_effort(closed_loop_summary(load_scenario(case.name), result), EFFORT[case.name])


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
    """No stall longer than 10 s, past the feature at the end, and the terrain types met in
    order, each change once (0 is the first sample, before any echo): no chattering."""
    result, _ = _run(case.name)
    states = result.states[::10]
    t = result.t[::10]
    stall = longest_stall(t, states[:, [0, 2]], MIN_MOVE)
    assert stall <= STALL, f"stalled {stall:.1f} s"
    assert states[-1, 0] >= case.x_end, f"ended at x = {states[-1, 0]:.1f} m"
    kinds = result.log["terrain_type"].astype(int)
    changes = np.flatnonzero(np.diff(kinds)) + 1
    sequence = (int(kinds[0]), *(int(kinds[i]) for i in changes))
    assert sequence == case.types, f"types in order {sequence}"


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


def _flat_scenario(
    tmp_path: Path, control: dict[str, object], z0: float, duration: float, x0: float = 10.0
) -> str:
    data = {
        "name": "bf_flat",
        "vehicle": "rcv150",
        "terrain": "flat",
        "duration": duration,
        "dt": 0.01,
        "seed": 1,
        "initial": {"position": [x0, 0.0, z0]},
        "control": {"mode": "bottom_follow", **control},
    }
    path = tmp_path / "bf_flat.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def test_distance_and_speed_changed_while_running(tmp_path: Path) -> None:
    """The operator's new distance and speed (ch. 6.2: changeable while it runs) are taken:
    3 m at 0.4 m/s, then 5 m at 0.2 m/s from t = 30 s; held within 0.1 m and 0.03 m/s over
    the last 20 s (the fix-based speed estimate and a 0.3 m fix)."""
    path = _flat_scenario(
        tmp_path,
        {"setpoints": [[0.0, 3.0, 0.4], [30.0, 5.0, 0.2]], "yaw_deg": 0.0},
        z0=30.0 - 3.0 - 0.565,
        duration=90.0,
    )
    scenario = load_scenario(path)
    result = run_closed_loop(scenario)
    clearance = clearance_series(load_terrain("flat"), result.states, every=10)
    late = result.sample_t >= 70.0
    n = min(len(clearance), len(late))
    assert np.abs(clearance[:n][late[:n]] - 5.0).max() < 0.1 + 0.015  # hull: 0.565 vs 0.55
    before = (result.sample_t >= 15.0) & (result.sample_t < 30.0)
    assert np.abs(clearance[:n][before[:n]] - 3.0).max() < 0.1 + 0.015
    u = result.states[::10, 6][:n]
    assert abs(float(np.mean(u[late[:n]])) - 0.2) < 0.03
    assert abs(float(np.mean(u[before[:n]])) - 0.4) < 0.03


def test_no_bottom_in_sight_is_trouble(tmp_path: Path) -> None:
    """Past the end of the terrain (flat: x 0..200 m) no beam finds a bottom: type 0, the
    depth held, and trouble with "sonar invalid too long" once no echo came for
    sonar_timeout (2 s here)."""
    path = _flat_scenario(
        tmp_path, {"distance": 3.0, "speed": 0.0, "trouble": {"sonar_timeout": 2.0}}, z0=20.0,
        duration=5.0, x0=210.0,
    )  # fmt: skip
    result = run_closed_loop(load_scenario(path))
    log = result.log
    assert np.all(log["terrain_type"] == 0)
    trouble = result.sample_t[log["trouble"] > 0.0]
    assert trouble.size > 0
    assert trouble[0] == pytest.approx(2.1, abs=0.05)
    assert "sonar invalid too long" in result.status.reason
    assert abs(result.states[-1, 2] - result.states[0, 2]) < 0.05  # the depth held
