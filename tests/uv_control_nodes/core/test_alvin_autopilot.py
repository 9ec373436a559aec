"""The ALVIN autopilot core: its section, set points, the sweep, TANG's fit and aim, the relay's
direction, the open-loop speed and the trouble reasons, on hand-made pings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uv_control_nodes.core.alvin_autopilot import (
    AlvinAutopilot,
    AlvinConfig,
    make_controller,
    parse_control,
)
from uv_control_nodes.core.measurement import Measurement, SonarEcho
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import scenario_from_mapping
from uv_sim_node.core.sonar import sweep_angle
from uv_sim_node.core.vehicle import load_vehicle

VEHICLE = load_vehicle("alvin")
ALLOCATOR = Allocator(VEHICLE)


def _autopilot(**control: object) -> AlvinAutopilot:
    config = parse_control({"mode": "alvin_autopilot", **control}, "test")
    return AlvinAutopilot(VEHICLE, config, ALLOCATOR)


def _m(
    t: float, sonars: dict[str, tuple[SonarEcho, ...]] | None = None, depth: float = 50.0
) -> Measurement:
    return Measurement(t, np.zeros(3), np.zeros(3), depth, None, sonars or {})


def _range_to_line(angle: float, slope: float, offset: float) -> float:
    """Hand geometry: the beam from the sonar to Y = C + X tan(slope)."""
    return offset / (math.sin(angle) - math.tan(slope) * math.cos(angle))


def _echo(t: float, r: float, angle: float, trusted_range: float = 12.192) -> SonarEcho:
    r = round(r / 0.1) * 0.1
    return SonarEcho(t, r, True, r <= trusted_range, angle)


def test_section_defaults_and_refusals() -> None:
    """Defaults as documented; a bad field is one ConfigError naming it and the value."""
    c = parse_control({"mode": "alvin_autopilot"}, "s.yaml")
    d = AlvinConfig()
    assert (c.sample_time, c.grazing, c.sweep, c.band) == (
        d.sample_time,
        d.grazing,
        d.sweep,
        d.band,
    )
    assert c.setpoints.shape == (0, 2)
    assert c.sweep.period == 6.0
    assert math.degrees(c.grazing) == pytest.approx(45.0)
    cases = [
        ({"samp1e_time": 0.1}, "control.samp1e_time: unknown field"),
        ({"sample_time": 0.01}, "control.sample_time: must be >= 0.03"),
        ({"grazing_deg": 95.0}, "control.grazing_deg"),
        ({"sweep": {"period": 0.0}}, "control.sweep.period"),
        ({"band": {"max_dead_zone": 0.1}}, "control.band.max_dead_zone"),
        ({"vertical_thrust": 1.5}, "control.vertical_thrust"),
        ({"predict_stop": "yes"}, "control.predict_stop: must be true or false"),
        ({"aim_offset": "report"}, "control.aim_offset"),
        (
            {"setpoints": [[0.0, 10.0]]},
            r"control.setpoints\[0\]: must be \[t, range_m, speed_m_s\]",
        ),
        ({"setpoints": [[0.0, -1.0, 0.5]]}, r"control.setpoints\[0\]\[1\]"),
        ({"setpoints": [[1.0, 10.0, 0.5], [1.0, 9.0, 0.5]]}, r"control.setpoints\[1\]\[0\]"),
    ]
    for extra, match in cases:
        with pytest.raises(ConfigError, match=match):
            parse_control({"mode": "alvin_autopilot", **extra}, "s.yaml")


def test_scheduled_setpoint_beyond_the_vehicle_is_refused_by_the_factory() -> None:
    """A range beyond the trusted 40 ft or a speed beyond the stern prop's stops the run."""
    for row, match in (([0.0, 13.0, 0.5], "trusted"), ([0.0, 10.0, 1.0], "stern prop")):
        scenario = scenario_from_mapping(
            {"vehicle": "alvin", "duration": 1.0, "control": {"mode": "alvin_autopilot",
             "setpoints": [row]}}
        )  # fmt: skip
        config = parse_control(scenario.control, "s.yaml")
        with pytest.raises(ConfigError, match=rf"control.setpoints\[0\]: .*{match}"):
            make_controller(scenario, config, ALLOCATOR)


def test_set_setpoint_reasons() -> None:
    """'' when taken; a reason naming the value otherwise, the last good one kept."""
    ap = _autopilot()
    assert ap.set_setpoint([10.5, 0.536]) == ""
    assert "finite" in ap.set_setpoint([math.nan, 0.5])
    assert "12.192" in ap.set_setpoint([12.5, 0.5])
    max_speed = math.sqrt(355.858 / 540.358)  # the stern prop against the surge drag
    assert f"{max_speed:.3f}" in ap.set_setpoint([10.0, 0.9])
    assert "needs [range m, speed m/s]" in ap.set_setpoint([10.0])
    assert (ap.wanted_range, ap.speed) == (10.5, 0.536)
    assert ap.status().reason != ""


def test_open_loop_speed_and_heading_hold() -> None:
    """X balances the surge drag at the set speed; a yaw error gives a restoring N."""
    ap = _autopilot()
    ap.set_setpoint([10.5, 0.5])
    d = ap.update(_m(0.0))
    assert d[0] == pytest.approx(540.358 * 0.25)
    assert d[2] == 0.0
    yawed = Measurement(0.1, np.array([0.0, 0.0, 0.1]), np.zeros(3), 50.0, None, {})
    assert ap.update(yawed)[5] == pytest.approx(-2000.0 * 0.1)


def test_sweep_follows_motor7_and_tang_fits_at_the_bottom() -> None:
    """The sweep command advances one MOTOR7 step per ping; at the bottom a fit of a 10 deg
    bottom 7 m below gives 10 deg, and the track is aimed 45 deg below it."""
    ap = _autopilot(predict_stop=False)
    ap.set_setpoint([10.5, 0.0])  # at rest: no motion to compensate
    amp, off = math.radians(70.0), math.radians(55.0)
    slope, offset = math.radians(10.0), -7.0
    assert ap.sonar_commands()["sweep"] == pytest.approx(sweep_angle(0, 12, amp, off))
    assert ap.sonar_commands()["track"] == pytest.approx(-math.radians(45.0))
    t = 0.0
    ap.update(_m(t))
    for j in range(7):  # pings 0..6: the 7th (j = 6) is the bottom of the sweep (-90 deg)
        angle = sweep_angle(j, 12, amp, off)
        t += 0.5
        echo = _echo(t - 0.05, _range_to_line(angle, slope, offset), angle)
        ap.update(_m(t, {"sweep": (echo,)}))
        assert ap.sonar_commands()["sweep"] == pytest.approx(sweep_angle(j + 1, 12, amp, off))
        assert ap.fits == (1 if j == 6 else 0)
    assert ap.fit is not None
    # The six trusted echoes (13.8 m at -20 deg is beyond 40 ft) are quantised to 0.1 m: the fit
    # is off by 0.033 deg and 0.0054 m (measured). Bounds: 3x and 4x that, 0.1 deg and 0.02 m;
    # a fit short of one echo (the window's oldest ping dropped) is 0.27 deg off.
    assert math.degrees(ap.fit.slope) == pytest.approx(10.0, abs=0.1)
    assert ap.fit.offset == pytest.approx(-7.0, abs=0.02)
    assert ap.fit.points == 6
    assert ap.sonar_commands()["track"] == pytest.approx(ap.fit.slope - math.radians(45.0))


def test_relay_direction_from_the_track_range() -> None:
    """Too far: down (+Z); too close: up (-Z); untrusted or no echo: down; inside min range: up."""
    ap = _autopilot(predict_stop=False)
    ap.set_setpoint([10.0, 0.0])
    heave = float(ALLOCATOR.max_wrench[2])
    a = -math.pi / 4
    cases = [
        (SonarEcho(0.4, 11.0, True, True, a), heave),
        (SonarEcho(0.9, 10.0, True, True, a), 0.0),
        (SonarEcho(1.4, 8.5, True, True, a), -heave),
        (SonarEcho(1.9, 12.5, True, False, a), heave),  # beyond 40 ft
        (SonarEcho(2.4, 33.0, False, False, a), heave),  # no echo within reach
        (SonarEcho(2.9, 0.5, False, False, a), -heave),  # inside the minimum range
    ]
    for k, (echo, z) in enumerate(cases):
        d = ap.update(_m(0.5 * (k + 1), {"track": (echo,)}))
        assert d[2] == pytest.approx(z), echo


def test_trouble_track_invalid_too_long() -> None:
    """No valid track echo for more than sonar_timeout: trouble, with the reason."""
    ap = _autopilot(sonar_timeout=2.0)
    ap.set_setpoint([10.0, 0.0])
    lost = SonarEcho(0.0, 33.0, False, False, -0.8)
    for k in range(6):
        ap.update(_m(0.5 * k, {"track": (lost,)}))
    assert ap.trouble
    assert "track sonar invalid for more than 2 s" in ap.status().reason
    assert ap.autopilot_state().trouble


def test_trouble_range_below_margin() -> None:
    """A trusted track range below half the wanted range: trouble, naming both."""
    ap = _autopilot()
    ap.set_setpoint([10.0, 0.0])
    ap.update(_m(0.0))
    ap.update(_m(0.5, {"track": (SonarEcho(0.45, 4.0, True, True, -0.8),)}))
    assert ap.trouble
    assert ap.status().reason == "track range 4.00 m below the margin 5.00 m"


def test_log_names_are_stable() -> None:
    """The same names at every sample, all finite numbers or NaN (before the first fit)."""
    ap = _autopilot()
    ap.set_setpoint([10.0, 0.5])
    ap.update(_m(0.0))
    first = set(ap.log())
    ap.update(_m(0.1))
    assert set(ap.log()) == first
    assert {"slope", "track_angle", "track_range", "vertical_command", "switchings"} <= first


def test_sample_time_below_the_reports_minimum_refused_by_the_core() -> None:
    """The node may override the sample time: the core itself refuses < 30 ms."""
    config = AlvinConfig(sample_time=0.01)
    with pytest.raises(ConfigError, match=r"sample_time: must be >= 0\.03"):
        AlvinAutopilot(VEHICLE, config, ALLOCATOR)
