"""The batch runner's sonars: the simulator node's ping schedule, handed over strictly before
each sample, steered by the controller's ``sonar_commands()`` from the step after an update."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pytest

from uv_control_nodes.core.closed_loop import control_from_mapping, run_closed_loop
from uv_control_nodes.core.measurement import ControllerStatus, Measurement, SonarEcho
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import Scenario, scenario_from_mapping
from uv_sim_node.core.terrain import load_terrain
from uv_sim_node.core.types import FloatArray


class Recorder:
    """A controller that does nothing but record what it is handed (and steer on request)."""

    def __init__(self, commands: Mapping[str, float] | None = None) -> None:
        self.seen: list[tuple[float, Mapping[str, tuple[SonarEcho, ...]]]] = []
        self.commands = dict(commands or {})

    @property
    def sample_time(self) -> float:
        return 0.1

    def update(self, m: Measurement) -> FloatArray:
        self.seen.append((m.t, m.sonars))
        return np.zeros(6)

    def status(self) -> ControllerStatus:
        return ControllerStatus(name="recorder", active_axes=(), setpoint=())

    def sonar_commands(self) -> Mapping[str, float]:
        return self.commands

    def log(self) -> Mapping[str, float]:
        return {"pings": float(sum(len(v) for v in self.seen[-1][1].values()))}


def _scenario(vehicle: str, terrain: str, depth: float, duration: float = 2.0) -> Scenario:
    return scenario_from_mapping(
        {
            "vehicle": vehicle,
            "terrain": terrain,
            "duration": duration,
            "dt": 0.01,
            "initial": {"position": [10.0, 0.0, depth]},
            "control": {"mode": "orientation", "sample_time": 0.1},
        }
    )


def _run(scenario: Scenario, controller: Recorder) -> Any:
    def factory(_s: Scenario, _spec: Any, _a: Allocator) -> Recorder:
        return controller

    return run_closed_loop(scenario, factory)


def test_fixed_sonars_ping_at_their_rate_strictly_before_each_sample() -> None:
    scenario = _scenario("rcv150", "flat", depth=20.0)
    rec = Recorder()
    result = _run(scenario, rec)
    previous = -math.inf
    counts = {name: 0 for name in "ABCD"}
    for t, sonars in rec.seen:
        for name, echoes in sonars.items():
            counts[name] += len(echoes)
            for echo in echoes:
                assert previous <= echo.t < t - 1e-9, (name, echo.t, t)
        previous = t
    # 10 Hz over the 2 s run, the pings of the last block (after the last sample) not handed.
    samples = len(rec.seen)
    assert counts == {name: samples - 1 for name in "ABCD"}
    # C and D look straight down at a level bottom 30 m deep, 0.55 m below the body origin.
    for _, sonars in rec.seen[1:]:
        for name in "CD":
            (echo,) = sonars[name]
            z = result.states[round(echo.t / scenario.dt), 2]
            assert echo.valid
            assert echo.range == pytest.approx(30.0 - z - 0.55, abs=2e-3)
        assert not sonars["A"][0].valid  # level: nothing ahead within 30 m
    assert result.log["pings"][0] == 0.0
    assert result.log["pings"][-1] == 4.0


def test_a_steered_sonar_takes_its_command_from_the_step_after_the_update() -> None:
    scenario = _scenario("alvin", "alvin_flat", depth=50.0, duration=3.0)
    down = -math.pi / 2
    rec = Recorder({"sweep": down, "track": math.nan, "A": 0.3})  # NaN and unknown: ignored
    result = _run(scenario, rec)
    pings = [e for _, s in rec.seen for e in s.get("sweep", ())]
    assert [round(e.t, 6) for e in pings] == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5]  # 2 Hz from t = 0
    assert pings[0].angle == pytest.approx(-math.pi / 4)  # at t = 0, before the first command
    assert all(e.angle == down for e in pings[1:])
    track = [e for _, s in rec.seen for e in s.get("track", ())]
    assert all(e.angle == pytest.approx(-math.pi / 4) for e in track)  # NaN kept the angle
    for e in pings[1:]:
        x = result.states[round(e.t / scenario.dt)]
        assert e.valid
        # Straight down from 0.8 m below the origin, quantised to the sonar's 0.1 m.
        assert abs(e.range - (_alvin_flat_depth() - x[2] - 0.8)) <= 0.05 + 1e-9


def _alvin_flat_depth() -> float:
    bottom = load_terrain("alvin_flat").depth_below(10.0)
    assert bottom is not None
    return float(bottom)


def test_an_unknown_mode_is_refused_naming_the_modes() -> None:
    with pytest.raises(ConfigError, match=r"control\.mode") as info:
        control_from_mapping({"mode": "hover"})
    assert "bottom_follow" in str(info.value)
    assert "alvin_autopilot" in str(info.value)
