"""The shipped closed-loop scenarios bounded by what their thrusters spend (issue 12).

Each bound is the value measured on 2026-12-17 (``scripts/batch.sh NAME`` prints them) with a
stated margin: a change that keeps a scenario's error criteria but spends 20 % more effort,
reverses a thruster more often, or sits longer at a limit fails here. The error criteria
themselves are in each mode's scenario tests. ALVIN's and bottom following's runs are bounded
where those tests run them (test_alvin_scenarios.py, test_bottom_follow_scenarios.py).
"""

from __future__ import annotations

import pytest
from effort_cases import check_effort

from uv_control_nodes.core.closed_loop import run_closed_loop
from uv_control_nodes.core.run_summary import closed_loop_summary
from uv_sim_node.core.scenario import load_scenario

# name -> thruster -> (integral |T| N s, integral T^2 N^2 s, reversals/min, saturated s)
MEASURED: dict[str, dict[str, tuple[float, float, float, float]]] = {
    "forward_pitch_coupling": {
        "port_aft": (6299.1, 4864641, 0.5, 0.0),
        "port_vertrans": (5672.9, 276611, 1.0, 0.0),
        "starboard_vertrans": (5662.2, 276176, 1.0, 0.0),
    },
    "orientation_disturbance": {
        "roll_moment": (39.6, 340, 2.4, 0.0),
        "pitch_moment": (26.3, 228, 0.0, 0.0),
        "yaw_moment": (37.5, 291, 2.4, 0.0),
    },
    "orientation_step": {
        "roll_moment": (7.3, 10, 0.0, 0.0),
        "pitch_moment": (14.9, 39, 0.0, 0.0),
        "yaw_moment": (2.3, 1, 0.0, 0.0),
    },
    "position_step": {
        "port_aft": (16988.7, 15091325, 0.2, 0.95),
        "port_vertrans": (38364.2, 7397893, 0.0, 0.0),
        "starboard_vertrans": (15352.3, 1911666, 0.8, 0.0),
    },
    "yaw_step": {
        "port_aft": (155.2, 7125, 3.0, 0.0),
    },
}


@pytest.mark.parametrize("name", list(MEASURED))
def test_effort_within_the_measured_bounds(name: str) -> None:
    scenario = load_scenario(name)
    check_effort(closed_loop_summary(scenario, run_closed_loop(scenario)), MEASURED[name])


def test_the_bounds_can_fail() -> None:
    """Twice the measured effort of a thruster is refused."""
    summary = {
        "scenario": "yaw_step",
        "effort": [
            {
                "name": "port_aft",
                "abs_integral": 2.0 * 155.2,
                "square_integral": 7125.0,
                "reversals_per_minute": 3.0,
                "saturated_time": 0.0,
            }
        ],
    }
    with pytest.raises(AssertionError, match="port_aft"):
        check_effort(summary, MEASURED["yaw_step"])
