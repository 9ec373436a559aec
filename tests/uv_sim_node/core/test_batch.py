"""Tests of the batch runner: the CSV, terminal speed, command delay, and rest."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose

from uv_sim_node.core.batch import CSV_COLUMNS, run_open_loop, write_csv
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import Scenario, scenario_from_mapping
from uv_sim_node.core.vehicle import load_vehicle

LBF = 4.4482216152605  # N
FT = 0.3048  # m
# The report's RCV-150 drag, F = C V^2 with C = 55 lb/(ft/s)^2 on each axis (ch. 8), in SI.
RCV150_C = 55.0 * LBF / FT**2  # N/(m/s)^2


def _scenario(**fields: Any) -> Scenario:
    data: dict[str, Any] = {
        "vehicle": "rcv150",
        "duration": 2.0,
        "dt": 0.01,
        "initial": {"position": [0.0, 0.0, 50.0]},
    }
    data.update(fields)
    return scenario_from_mapping(data, source="test")


def test_csv_header_rows_and_times(tmp_path: Path) -> None:
    """Exactly the 13-column header, steps + 1 rows, t from 0 in steps of dt."""
    sc = _scenario(duration=1.5, dt=0.02, inputs={"body_wrench": [[0.0, 200, 0, 0, 0, 0, 0]]})
    result = run_open_loop(sc)
    path = tmp_path / "out" / "run.csv"
    write_csv(result, path)
    with path.open(newline="", encoding="utf-8") as stream:
        rows = list(csv.reader(stream))
    assert rows[0][:13] == ["t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"]
    assert tuple(rows[0][:13]) == CSV_COLUMNS
    # Then the actual thrust per thruster (vehicle order), for the pictures.
    names = [f"thrust_{spec.name}" for spec in load_vehicle("rcv150").thrusters]
    assert rows[0][13:] == names
    body = np.array(rows[1:], dtype=np.float64)
    assert sc.steps == 75
    assert body.shape == (sc.steps + 1, 13 + len(names))
    assert_allclose(body[:, 0], np.arange(sc.steps + 1) * 0.02, rtol=0, atol=1e-12)
    assert_allclose(body[:, 1:13], result.states, rtol=1e-8, atol=1e-12)
    assert_allclose(body[:, 13:], result.thrust, rtol=1e-8, atol=1e-9)
    assert_allclose(body[0, 1:4], [0.0, 0.0, 50.0], rtol=0, atol=0)


def test_result_shapes() -> None:
    """States (n+1, 12) and thrust (n+1, 4) for the RCV-150, t from 0."""
    result = run_open_loop(_scenario())
    assert result.t.shape == (201,)
    assert result.states.shape == (201, 12)
    assert result.thrust.shape == (201, 4)
    assert result.t[0] == 0.0
    assert result.t[-1] == pytest.approx(2.0, abs=1e-12)


@pytest.mark.parametrize("force", [200.0, 1000.0, 2000.0])
@pytest.mark.parametrize("current_north", [0.0, 0.3, -0.25])
def test_rcv150_reaches_terminal_speed(force: float, current_north: float) -> None:
    """Under a constant surge demand F the RCV-150 reaches sqrt(F/C) through the water, and
    its ground speed is that plus the current (C from the report's 55 lb/(ft/s)^2)."""
    sc = _scenario(
        duration=30.0,
        current={"velocity_ned": [current_north, 0.0, 0.0]},
        inputs={"body_wrench": [[0.0, force, 0, 0, 0, 0, 0]]},
    )
    result = run_open_loop(sc)
    terminal = math.sqrt(force / RCV150_C)
    # Ground speed north over the last second, from the positions alone.
    x = result.states[:, 0]
    ground = (x[-1] - x[-101]) / 1.0
    assert ground == pytest.approx(terminal + current_north, rel=0.01)
    assert result.states[-1, 6] - current_north == pytest.approx(terminal, rel=0.01)
    # The two aft thrusters together give the demand; the heading holds. Pitch swings a little
    # (the start kicks it through z_g and quadratic drag damps it slowly) but stays near level.
    assert float(result.thrust[-1, :2].sum()) == pytest.approx(force, rel=1e-6)
    assert abs(result.states[-1, 5]) < 1e-9
    assert abs(result.states[-1, 4]) < math.radians(3.0)


@pytest.mark.parametrize("delay", [1, 7, 40])
def test_command_delay_shifts_the_response_by_exactly_that_many_steps(delay: int) -> None:
    """On a neutral vehicle at rest, the delayed run is the undelayed one shifted by the delay."""
    sc = _scenario(
        vehicle="mdl6",
        duration=5.0,
        inputs={
            "body_wrench": [
                [0.0, 40, 0, -10, 0, 0, 5],
                [1.03, 0, 20, 0, 2, -3, 0],
                [3.0, 0, 0, 0, 0, 0, 0],
            ]
        },
    )
    ideal = run_open_loop(sc)
    late = run_open_loop(sc, command_delay_steps=delay)
    assert_allclose(late.states[: delay + 1], np.repeat(late.states[:1], delay + 1, axis=0),
                    rtol=0, atol=0)  # fmt: skip
    assert_allclose(late.states[delay:], ideal.states[: len(ideal.states) - delay],
                    rtol=0, atol=1e-12)  # fmt: skip
    assert_allclose(late.thrust[delay:], ideal.thrust[: len(ideal.thrust) - delay],
                    rtol=0, atol=1e-12)  # fmt: skip
    # The test can fail: a delay of one step less does not line up.
    assert not np.allclose(late.states[delay - 1 :], ideal.states[: len(ideal.states) - delay + 1])


def test_delay_longer_than_the_run_keeps_the_thrusters_off() -> None:
    """A delay beyond the run means no command arrives: zero thrust throughout."""
    sc = _scenario(vehicle="mdl6", duration=0.5, inputs={"body_wrench": [[0.0, 50, 0, 0, 0, 0, 0]]})
    result = run_open_loop(sc, command_delay_steps=1000)
    assert_allclose(result.thrust, 0.0, rtol=0, atol=0)


@pytest.mark.parametrize("bad", [-1, 2.0, True, "3"])
def test_bad_command_delay_is_refused(bad: Any) -> None:
    """command_delay_steps must be an integer >= 0, named with the value."""
    with pytest.raises(ConfigError, match=r"^command_delay_steps: must be an integer >= 0"):
        run_open_loop(_scenario(duration=0.1), command_delay_steps=bad)


@pytest.mark.parametrize("vehicle", ["mdl6", "alvin"])
def test_zero_inputs_keep_a_neutral_vehicle_still(vehicle: str) -> None:
    """No inputs, no current: a neutral vehicle stays where it starts."""
    sc = _scenario(vehicle=vehicle, duration=20.0, initial={"position": [3.0, -4.0, 25.0]})
    result = run_open_loop(sc)
    start = result.states[0]
    assert_allclose(result.states[:, 0:3], np.tile(start[0:3], (len(result.t), 1)),
                    rtol=0, atol=1e-9)  # fmt: skip
    assert_allclose(result.states[:, 3:], 0.0, rtol=0, atol=1e-9)
    assert_allclose(result.thrust, 0.0, rtol=0, atol=0)


def test_current_carries_a_passive_vehicle_as_quadratic_drag_predicts() -> None:
    """MDL6 at rest in a 0.4 m/s current: m v_r' = -C |v_r| v_r gives
    v(t) = c - c / (1 + C c t / m) (m = 6 kg, C = 3.14 from subroutine MDL6)."""
    c = 0.4
    sc = _scenario(vehicle="mdl6", duration=60.0, current={"velocity_ned": [0.0, c, 0.0]})
    result = run_open_loop(sc)
    expected = c - c / (1.0 + 3.14 * c * result.t / 6.0)
    assert_allclose(result.states[:, 7], expected, rtol=1e-6, atol=1e-9)
    assert_allclose(result.states[:, 6], 0.0, rtol=0, atol=1e-12)


def test_body_frame_disturbance_acts_in_the_run() -> None:
    """A body surge disturbance moves MDL6 as a surge thrust of the same size would."""
    pushed = run_open_loop(
        _scenario(vehicle="mdl6", duration=3.0, inputs={"disturbance": [[0.0, 30, 0, 0, 0, 0, 0]]})
    )
    assert pushed.states[-1, 6] > 0.1
    assert_allclose(pushed.thrust, 0.0, rtol=0, atol=0)
    assert_allclose(pushed.states[:, 7:], 0.0, rtol=0, atol=1e-12)
