"""Every closed-loop mode at rest when nothing moves (issue 12).

A vehicle on station should be quiet: over the judged window no thruster reverses (no
sign-reversal limit cycle) and the thrusters together spend at most 5 % + 0.5 N more than the
thrust that holding the vehicle where it is needs (``core.effort.holding_thrust``: the
allocator's answer to ``-M nu_dot(tau = 0)`` at the vehicle's pose and speed, i.e. the net
buoyancy, its moments, and the drag of the current or of the set speed). What is left above
that is what the controller spends on its sensors' noise (docs/effort.md).

* orientation: ``orientation_hold`` (MDL6, the report's step held 100 s);
* position: ``position_hold`` (RCV-150, a 4 m step in still water, held 100 s; a 0.05 m fix);
* bottom_follow: ``bottom_follow_slope`` over ``gentle_slope``'s level stretch at x 100-120 m,
  at the set speed (the first flat is the start from rest, an acceleration, not a hold);
* alvin_autopilot: the level stretches of test_alvin_scenarios (zero switchings, and there
  the vertical props spend nothing).
"""

from __future__ import annotations

import numpy as np
import pytest

from uv_control_nodes.core.closed_loop import ClosedLoopResult, run_closed_loop
from uv_sim_node.core.effort import holding_thrust, thruster_effort
from uv_sim_node.core.scenario import Scenario, load_scenario
from uv_sim_node.core.terrain import load_terrain
from uv_sim_node.core.vehicle import load_vehicle

OVER_NEED = (1.05, 0.5)  # spend at most 5 % + 0.5 N above the holding thrust
HOLD_WINDOW = 100.0  # s, the end of a hold scenario that is judged


def _judge(scenario: Scenario, result: ClosedLoopResult, window: tuple[float, float]) -> str:
    vehicle = load_vehicle(scenario.vehicle)
    efforts = thruster_effort(result.t, result.thrust, vehicle.thrusters, window=window)
    k = (result.t >= window[0]) & (result.t <= window[1])
    state = result.states[k].mean(axis=0)
    if scenario.control.get("mode") in ("orientation", "position"):
        state[6:] = 0.0  # on station: the hold is at rest over ground
    need = holding_thrust(vehicle, state, np.asarray(scenario.current.velocity_ned))
    spent = sum(e.mean_abs for e in efforts)
    needed = float(np.abs(need).sum())
    where = f"{scenario.name} t {window[0]:.0f}-{window[1]:.0f} s"
    for e in efforts:
        assert e.reversals == 0, f"{where}: {e.name} reversed {e.reversals} times"
    assert spent <= OVER_NEED[0] * needed + OVER_NEED[1], (
        f"{where}: spends {spent:.2f} N, holding needs {needed:.2f} N"
    )
    return f"{where}: spends {spent:.2f} N, holding needs {needed:.2f} N"


@pytest.mark.parametrize("name", ["orientation_hold", "position_hold"])
def test_a_hold_is_quiet(name: str) -> None:
    scenario = load_scenario(name)
    result = run_closed_loop(scenario)
    end = float(result.t[-1])
    print(_judge(scenario, result, (end - HOLD_WINDOW, end)))


def test_bottom_following_is_quiet_on_the_level_stretch_at_speed() -> None:
    scenario = load_scenario("bottom_follow_slope")
    result = run_closed_loop(scenario)
    points = load_terrain(scenario.terrain).points
    x = result.states[:, 0]
    xa, xb = 100.0, 120.0  # gentle_slope's flat between the +10 and -20 deg ramps
    assert points[2, 0] == xa
    assert points[3, 0] == xb
    assert points[2, 1] == points[3, 1]
    # The hull over the flat, 5 m in and 10 m (its sonars' look-ahead) before its end.
    k = np.nonzero((x >= xa + 5.0) & (x <= xb - 10.0))[0]
    assert k.size > 500
    print(_judge(scenario, result, (float(result.t[k[0]]), float(result.t[k[-1]]))))


def test_the_judge_can_fail() -> None:
    """A hold that spends twice what it needs (the same run judged against a still vehicle
    that needs nothing more than its buoyancy, with the thrust doubled) is refused."""
    scenario = load_scenario("position_hold")
    result = run_closed_loop(scenario)
    doubled = ClosedLoopResult(
        t=result.t,
        states=result.states,
        thrust=2.0 * result.thrust,
        sample_t=result.sample_t,
        setpoints=result.setpoints,
        demands=result.demands,
        status=result.status,
        wall_time=result.wall_time,
    )
    end = float(result.t[-1])
    with pytest.raises(AssertionError, match="holding needs"):
        _judge(scenario, doubled, (end - HOLD_WINDOW, end))
