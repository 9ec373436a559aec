"""The shipped position scenarios in closed-loop batch: Fig. 5.3 (position step) and Fig. 5.2."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from uv_control_nodes.core.closed_loop import ClosedLoopResult, run_closed_loop
from uv_sim_node.core.scenario import GraphSettings, Scenario, load_scenario
from uv_sim_node.core.vehicle import load_vehicle, resolve_vehicle_path

FIG_5_3 = np.array([9.144, -12.192, 15.24])  # m, R = 30 I - 40 J + 50 K ft (report Fig. 5.3)
START = np.array([0.0, 0.0, 10.0])  # m NED, the scenarios' initial position
HOLD = 0.1  # m, the criterion: within 0.1 m of the target, and stays
TAIL = 0.8  # "stays": over the last 20 % of the run
G = 9.80665  # m/s^2


def _with_fix_noise(scenario: Scenario, noise: float, seed: int) -> Scenario:
    graph = dataclasses.replace(scenario.graph, position_fix_noise=noise)
    return dataclasses.replace(scenario, graph=graph, seed=seed)


def _distance(result: ClosedLoopResult, target: np.ndarray) -> np.ndarray:
    """m, |true position - target| at every physics step."""
    d: np.ndarray = np.linalg.norm(result.states[:, :3] - target, axis=1)
    return d


def _tail(result: ClosedLoopResult) -> slice:
    return slice(int(TAIL * len(result.t)), None)


# --------------------------------------------------------------------------------------------
# position_step (Fig. 5.3)


def test_position_step_scenario_is_fig_5_3() -> None:
    """The shipped scenario is the report's move, from rest, in a 0.1-0.2 m/s current."""
    scenario = load_scenario("position_step")
    assert scenario.vehicle == "rcv150"
    np.testing.assert_allclose(scenario.initial.position, START, atol=0.0)
    np.testing.assert_allclose(scenario.initial.velocity, 0.0, atol=0.0)
    np.testing.assert_allclose(
        np.array(scenario.control["setpoints"][0][1:]), START + FIG_5_3, atol=1e-12
    )
    speed = float(np.linalg.norm(scenario.current.velocity_ned))
    assert 0.1 <= speed <= 0.2, speed
    # The fix it ships with (see the scenario's comments): 1 Hz, 0.05 m, not the graph's 0.3 m.
    assert scenario.graph.position_fix_rate == 1.0
    assert scenario.graph.position_fix_noise == 0.05


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_position_step_fig_5_3(seed: int) -> None:
    """With the scenario's 0.05 m / 1 Hz fix the true position reaches within 0.1 m of the
    target before the last 20 % of the run and stays within it over the last 20 %."""
    scenario = load_scenario("position_step")
    scenario = dataclasses.replace(scenario, seed=seed)
    target = START + FIG_5_3
    result = run_closed_loop(scenario)
    d = _distance(result, target)
    tail = _tail(result)
    inside = np.flatnonzero(d < HOLD)
    worst_axis = np.abs(result.states[tail, :3] - target).max(axis=0)
    report = (
        f"position_step seed {seed}: first within {HOLD} m at "
        f"{result.t[inside[0]] if inside.size else math.nan:.1f} s; over the last 20 % "
        f"({result.t[tail][0]:.0f}-{result.t[-1]:.0f} s) max distance {d[tail].max():.3f} m, "
        f"per axis {worst_axis.round(3).tolist()} m; max |roll|, |pitch| "
        f"{np.degrees(np.abs(result.states[:, 3:5]).max(axis=0)).round(1).tolist()} deg; "
        f"redesigns {result.status.redesigns}; {result.realtime_factor:.0f}x real time"
    )
    print(report)
    # measured (seeds 1-3): within 0.1 m from 214-218 s; 0.081-0.084 m over 240-300 s
    assert inside.size, report
    assert result.t[inside[0]] < result.t[tail][0], report
    assert float(d[tail].max()) < HOLD, report
    # The sway force is tilt-limited: roll and pitch stay small (measured 21.9 deg at most).
    assert float(np.abs(result.states[:, 3:5]).max()) < math.radians(25.0), report


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_position_step_default_fix_does_not_hold_0_1_m(seed: int) -> None:
    """What the graph's default fix (0.3 m at 1 Hz) holds: more than 0.1 m, less than 0.3 m."""
    default = GraphSettings().position_fix_noise
    assert default == 0.3
    scenario = _with_fix_noise(load_scenario("position_step"), default, seed)
    target = START + FIG_5_3
    result = run_closed_loop(scenario)
    held = float(_distance(result, target)[_tail(result)].max())
    print(f"position_step with the default {default} m fix, seed {seed}: holds {held:.3f} m")
    # measured (seeds 1-3): 0.144 / 0.155 / 0.179 m: the slow fix observer still lets this much
    # of the noise through, which is why the scenario ships a 0.05 m fix.
    assert HOLD < held < 0.3


# --------------------------------------------------------------------------------------------
# forward_pitch_coupling (Fig. 5.2)


def _pitch_frequency() -> float:
    """rad/s, the RCV-150's gravity-stabilised pitch: sqrt(Z_g W / I) about the CG."""
    v = load_vehicle("rcv150")
    z_g = float(v.r_g[2])
    inertia_cg = float(v.inertia[1, 1]) - v.mass * z_g**2  # v.inertia is about the origin
    return math.sqrt(z_g * v.weight / inertia_cg)


def test_forward_pitch_coupling_fig_5_2() -> None:
    """A forward surge pitches the RCV-150 nose down while it accelerates (CG below the thrust
    line lags behind), and the pitch settles by itself: below 15 % of its peak over the last
    20 % of the run (the scenario's comments derive 15 % from the quadratic pitch drag)."""
    scenario = load_scenario("forward_pitch_coupling")
    result = run_closed_loop(scenario)
    t, theta, u = result.t, result.states[:, 4], result.states[:, 6]
    i_peak = int(np.argmax(np.abs(theta)))
    peak = float(theta[i_peak])
    tail = _tail(result)
    residual = float(np.abs(theta[tail]).max())
    # the oscillation's period in the tail (zero crossings) vs the gravity pendulum's
    late = theta[int(0.2 * len(t)) :]
    crossings = t[int(0.2 * len(t)) :][np.flatnonzero(np.diff(np.sign(late)) != 0)]
    period = 2.0 * float(np.mean(np.diff(crossings)))
    expected = 2.0 * math.pi / _pitch_frequency()
    report = (
        f"forward_pitch_coupling: peak pitch {math.degrees(peak):.2f} deg at {t[i_peak]:.2f} s "
        f"(surge speed peaks at {t[int(np.argmax(u))]:.2f} s); last 20 % max "
        f"{math.degrees(residual):.3f} deg = {100 * residual / abs(peak):.1f} % of the peak; "
        f"period {period:.2f} s (sqrt(Z_g W / I): {expected:.2f} s)"
    )
    print(report)
    # measured: -3.76 deg at 2.13 s, u peaks at ~5 s; 0.23 deg = 6.1 % in the last 24 s
    assert peak < -math.radians(1.0), report  # nose down, and not a trace
    assert t[i_peak] < t[int(np.argmax(u))], report  # during the acceleration
    assert u[i_peak + 10] > u[i_peak - 10], report  # still speeding up there
    assert residual < 0.15 * abs(peak), report
    assert abs(period - expected) < 0.05 * expected, report
    # Only surge (and the depth hold's heave) was demanded: no pitch control on the RCV-150.
    np.testing.assert_allclose(result.demands[:, 3:], 0.0, atol=0.0)


def test_forward_pitch_coupling_needs_z_g(tmp_path: Path) -> None:
    """With Z_g = 0 the same surge does not pitch the vehicle (report ch. 5.3)."""
    text = resolve_vehicle_path("rcv150").read_text(encoding="utf-8")
    line = "r_g: [0.0, 0.0, 0.0762]"
    assert line in text
    path = tmp_path / "rcv150_centred.yaml"
    path.write_text(text.replace(line, "r_g: [0.0, 0.0, 0.0]"), encoding="utf-8")
    scenario = load_scenario("forward_pitch_coupling")
    scenario = dataclasses.replace(scenario, vehicle=str(path), duration=30.0)
    result = run_closed_loop(scenario)
    assert float(np.abs(result.states[:, 4]).max()) < math.radians(1e-3)
