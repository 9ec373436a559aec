"""The closed-loop CSV's columns after the state: held per controller sample, named for the
pictures' reader (uv_sim_node.core.run_data)."""

from __future__ import annotations

import math

import yaml
from numpy.testing import assert_allclose

from uv_control_nodes.core.closed_loop import run_closed_loop
from uv_control_nodes.tools.batch import closed_loop_columns
from uv_sim_node.core.scenario import load_scenario, scenario_from_mapping


def test_orientation_columns_hold_each_sample_to_the_next() -> None:
    sc = scenario_from_mapping(
        {
            "vehicle": "mdl6",
            "duration": 1.0,
            "dt": 0.01,
            "initial": {"position": [0.0, 0.0, 10.0]},
            "control": {
                "mode": "orientation",
                "sample_time": 0.05,
                "setpoints": [[0.0, 0.0, 0.0, 0.0], [0.5, 10.0, 0.0, 0.0]],
            },
        }
    )
    result = run_closed_loop(sc)
    columns = closed_loop_columns(sc, result)
    assert list(columns)[-9:] == [
        "sp_roll", "sp_pitch", "sp_yaw",
        *(f"demand_{a}" for a in "XYZKMN"),
    ]  # fmt: skip
    assert all(len(v) == len(result.t) for v in columns.values())
    roll = columns["sp_roll"]
    assert_allclose(roll[result.t < 0.5 - 1e-9], 0.0)
    assert_allclose(roll[result.t >= 0.5 - 1e-9], math.radians(10.0))
    # Step 7 (t = 0.07) runs on sample 1's demand (t = 0.05).
    assert_allclose(columns["demand_K"][7], result.demands[1, 3])
    assert_allclose(columns["demand_K"][5:10], result.demands[1, 3])
    assert "altitude" not in columns  # no terrain


def test_position_columns_and_the_altitude_over_the_terrain() -> None:
    sc = load_scenario("position_step")
    data = {**_raw(sc.source), "duration": 2.0, "terrain": "flat"}  # level bottom at 30 m
    short = scenario_from_mapping(data, source=sc.source)
    result = run_closed_loop(short)
    columns = closed_loop_columns(short, result)
    assert {"sp_x", "sp_y", "sp_z", "thrust_port_aft"} <= set(columns)
    assert_allclose(columns["sp_x"][-1], result.setpoints[-1, 0])
    assert_allclose(columns["altitude"], 30.0 - result.states[:, 2], atol=1e-12)


def _raw(path: str) -> dict[str, object]:
    with open(path, encoding="utf-8") as stream:
        data = yaml.safe_load(stream)
    assert isinstance(data, dict)
    return data
