"""Tests of the side-by-side open-loop runs: each is the single batch run, bit for bit."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numba
import numpy as np
import pytest

from uv_sim_node.core import simulation
from uv_sim_node.core.batch import BatchResult, run_open_loop
from uv_sim_node.core.batch_many import run_open_loop_many
from uv_sim_node.core.errors import ConfigError, ModelError
from uv_sim_node.core.scenario import Scenario, load_scenario, scenario_from_mapping

SURGE = [[0.0, 60.0, 0, 0, 0, 5.0, 0], [1.0, 0, 0, 0, 0, 0, 0]]


def _scenario(vehicle: str, **fields: Any) -> Scenario:
    data: dict[str, Any] = {
        "vehicle": vehicle,
        "duration": 2.0,
        "dt": 0.01,
        "initial": {"position": [0.0, 0.0, 30.0], "velocity": [0.2, 0, 0, 0, 0, 0.05]},
        "inputs": {"body_wrench": SURGE},
    }
    data.update(fields)
    return scenario_from_mapping(data, source="test")


def _scenarios() -> list[Scenario]:
    """Different vehicles (linear and speed-coupled drag, a steered thruster), a turbulent
    current, body and NED disturbances, other commands, a terrain, another length: everything
    a world reads."""
    alvin = load_scenario("alvin_flat")
    turbulent = {"velocity_ned": [0.2, 0, 0], "turbulence_std": 0.05, "seed": 3}
    pulse = [[0.5, 5, 0, 0, 0, 2, 0], [1.5, 0, 0, 0, 0, 0, 0]]
    heave = [[0.0, 0, 20.0, 0, 0, 0, 3.0]]
    ned = {"frame": "ned", "rows": [[0.0, 0, 3, 0, 0, 0, 0]]}
    over_terrain = {
        "vehicle": alvin.vehicle, "terrain": alvin.terrain, "duration": 3.0, "dt": 0.01,
        "initial": {"position": [0.0, 0.0, 20.0]},
        "inputs": {"body_wrench": [[0.0, 300.0, 0, 0, 0, 0, 40.0]]},
    }  # fmt: skip
    return [
        _scenario("rcv150"),
        _scenario("mdl6", current={"velocity_ned": [0.1, -0.05, 0.0]}),
        _scenario("rcv150", current=turbulent),
        _scenario("rcv150", inputs={"body_wrench": heave, "disturbance": pulse}),
        _scenario("mdl6", inputs={"body_wrench": SURGE, "disturbance": ned}),
        _scenario("rcv150", duration=1.0),
        scenario_from_mapping(over_terrain, source="test"),
        _scenario("rcv150"),
        # The same steady current on another vehicle, and a -0.0 one: shared input rows only
        # where they are the same bits.
        _scenario("rcv150", current={"velocity_ned": [0.1, -0.05, 0.0]}),
        _scenario("rcv150", current={"velocity_ned": [-0.0, 0.0, 0.0]}),
    ]


def _assert_same(got: BatchResult, want: BatchResult) -> None:
    assert got.states.tobytes() == want.states.tobytes()
    assert got.thrust.tobytes() == want.thrust.tobytes()
    assert got.t.tobytes() == want.t.tobytes()
    assert list(got.columns) == list(want.columns)
    for name, column in want.columns.items():
        assert np.asarray(got.columns[name]).tobytes() == np.asarray(column).tobytes(), name


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("per_call", [simulation.MANY_STEPS, 250])
def test_each_run_is_the_single_batch_run_bit_for_bit(
    threads: int, per_call: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Any thread count and any split into calls of the batched loop: the single runs' bits."""
    scenarios = _scenarios()
    assert any(s.terrain for s in scenarios)
    want = [run_open_loop(s) for s in scenarios]
    monkeypatch.setattr(simulation, "MANY_STEPS", per_call)
    before = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        got = run_open_loop_many(scenarios)
    finally:
        numba.set_num_threads(before)
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        assert isinstance(g, BatchResult)
        _assert_same(g, w)


def test_a_failing_run_is_its_error_and_the_others_run(tmp_path: Path) -> None:
    """A pitch moment that turns MDL6 through 90 deg: the single run's ModelError, in its
    place; a run with a bad vehicle is its ConfigError; the runs around them are unchanged."""
    pitch = _scenario("mdl6", inputs={"body_wrench": [[0.0, 0, 0, 0, 0, 80.0, 0]]}, duration=6.0)
    (tmp_path / "bad.yaml").write_text("name: bad\nmass: -1.0\n")
    bad = _scenario(str(tmp_path / "bad.yaml"))
    fine = _scenario("rcv150", duration=6.0)
    with pytest.raises(ModelError) as single:
        run_open_loop(pitch)
    got = run_open_loop_many([fine, pitch, bad, fine])
    assert isinstance(got[1], ModelError)
    assert str(got[1]) == str(single.value)
    assert "pitch" in str(got[1])
    assert isinstance(got[2], ConfigError)
    for g in (got[0], got[3]):
        assert isinstance(g, BatchResult)
        _assert_same(g, run_open_loop(fine))


def test_advance_many_advances_each_world_as_advance_does() -> None:
    """After the batched loop each world holds the state, step count, thrusts and held
    commands that ``advance`` leaves, so that it can go on stepping."""
    scenario = _scenario("rcv150", current={"velocity_ned": [0.1, 0, 0], "turbulence_std": 0.05})
    m = 4
    rng = np.random.default_rng(1)
    cmd = (rng.normal(0.0, 50.0, (30, m)), np.zeros((30, m)))
    one = simulation.simulation_from_scenario(scenario)
    many = simulation.simulation_from_scenario(scenario)
    one.advance(*cmd)
    (_,) = simulation.advance_many([many], [cmd])
    one.step()
    many.step()
    assert many.step_count == one.step_count
    assert many.state.tobytes() == one.state.tobytes()
    assert many.thrusters.thrust.tobytes() == one.thrusters.thrust.tobytes()
    assert many.sample().current.tobytes() == one.sample().current.tobytes()
