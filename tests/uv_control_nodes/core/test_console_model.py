"""The console's pure parts: request words to SI set points, rates, thruster fractions, altitude."""

from __future__ import annotations

import math

import pytest

from uv_control_nodes.core.console_model import (
    SET_MODE_SERVICE,
    SET_SETPOINT_SERVICE,
    RateWindow,
    RequestError,
    altitude,
    identify_vehicle,
    message_rate,
    mode_name,
    mode_request,
    setpoint_request,
    stale_threshold,
    thruster_fraction,
)
from uv_sim_node.core.vehicle import load_vehicle, shipped_vehicles


@pytest.mark.parametrize(
    ("word", "mode"),
    [("manual", "manual"), ("bottom-follow", "bottom_follow"), ("ALVIN", "alvin_autopilot"),
     ("alvin_autopilot", "alvin_autopilot"), (" position ", "position")],
)  # fmt: skip
def test_mode_names(word: str, mode: str) -> None:
    """Operators' spellings map to the supervisor's mode names."""
    assert mode_name(word) == mode
    assert mode_request(word) == mode_request(mode)
    assert mode_request(word).service == SET_MODE_SERVICE


def test_unknown_mode_names_the_word() -> None:
    """An unknown mode is refused here, naming the word and the modes."""
    with pytest.raises(RequestError, match=r"unknown mode 'hover'.*manual, orientation"):
        mode_name("hover")


def test_orientation_degrees_become_radians() -> None:
    """set orientation takes degrees; the service gets radians."""
    req = setpoint_request("orientation", ["10", "-5", "180"])
    assert req.service == SET_SETPOINT_SERVICE
    assert req.mode == "orientation"
    assert req.values == pytest.approx((math.pi / 18.0, -math.pi / 36.0, math.pi), abs=1e-15)


def test_position_metres_pass_through() -> None:
    """set position takes metres, NED, unchanged."""
    assert setpoint_request("position", ["1.5", "-2", "10"]).values == (1.5, -2.0, 10.0)


def test_bottom_follow_two_or_four_values() -> None:
    """bottom-follow: distance and speed, or with depth and a yaw in degrees."""
    assert setpoint_request("bottom-follow", ["2", "0.5"]).values == (2.0, 0.5)
    values = setpoint_request("bottom-follow", ["2", "0.5", "30", "90"]).values
    assert values == pytest.approx((2.0, 0.5, 30.0, math.pi / 2.0))
    assert setpoint_request("bottom-follow", ["2", "0.5"]).mode == "bottom_follow"


def test_alvin_range_and_speed() -> None:
    """alvin: the track sonar's wanted range and the stern prop speed."""
    req = setpoint_request("alvin", ["10", "0.8"])
    assert (req.mode, req.values) == ("alvin_autopilot", (10.0, 0.8))


@pytest.mark.parametrize(
    ("target", "words", "match"),
    [
        ("orientation", ["1", "2"], r"needs 3 numbers \(PHI THETA PSI\), got 2"),
        ("orientation", ["1", "x", "3"], r"THETA must be a number \(got 'x'\)"),
        ("position", ["1", "2", "nan"], r"Z must be finite \(got 'nan'\)"),
        ("position", ["inf", "2", "3"], r"X must be finite"),
        ("bottom-follow", ["1", "2", "3"], r"needs 2 numbers"),
        ("manual", [], r"manual takes no set point"),
        ("hover", ["1"], r"unknown mode 'hover'"),
    ],
)
def test_bad_set_points_name_the_value(target: str, words: list[str], match: str) -> None:
    """A bad set point is refused before it leaves, naming the field and the value."""
    with pytest.raises(RequestError, match=match):
        setpoint_request(target, words)


def test_rate_window_is_the_slope_over_the_window() -> None:
    """Sim time advancing 2 s per wall s reads 2x; samples older than the window drop out."""
    window = RateWindow(window=1.0)
    assert window.rate() is None
    for i in range(50):
        window.add(0.1 * i, 0.0 if i < 20 else 0.2 * (i - 20))  # paused, then 2x from 2.0 s
    assert window.rate() == pytest.approx(2.0, rel=1e-12)


def test_message_rate_counts_intervals() -> None:
    """101 messages 10 ms apart are 100 Hz, however late the first one came."""
    assert message_rate([5.0 + 0.01 * i for i in range(101)]) == pytest.approx(100.0)
    assert message_rate([1.0]) is None
    assert message_rate([]) is None


def test_thruster_fraction_uses_the_limit_of_the_direction() -> None:
    """Forward thrust over max_forward, reverse over max_reverse; unknown limit gives None."""
    spec = load_vehicle("rcv150").thrusters[0]
    assert thruster_fraction(0.5 * spec.max_forward, spec) == pytest.approx(0.5)
    assert thruster_fraction(-spec.max_reverse, spec) == pytest.approx(-1.0)
    assert thruster_fraction(100.0, None) is None
    assert thruster_fraction(math.nan, spec) is None


def test_identify_vehicle_by_its_thruster_names() -> None:
    """The shipped vehicle whose thrusters are named so, in order; none for another order."""
    vehicles = [(v.name, v.thrusters) for v in map(load_vehicle, shipped_vehicles())]
    names = [t.name for t in load_vehicle("rcv150").thrusters]
    assert identify_vehicle(names, vehicles) == "rcv150"
    assert identify_vehicle(list(reversed(names)), vehicles) is None


def test_altitude_from_the_downward_sonars() -> None:
    """The shortest valid downward range plus the sonar's mounting depth; forward beams ignored."""
    sonars = load_vehicle("rcv150").sonars
    c = next(s for s in sonars if s.name == "C")
    ranges = {"A": (1.0, True), "C": (4.0, True), "D": (3.9, False)}
    assert altitude(ranges, sonars) == pytest.approx(4.0 + c.position[2])
    assert altitude({"A": (1.0, True), "C": (4.0, False)}, sonars) is None
    assert altitude({}, load_vehicle("mdl6").sonars) is None


def test_stale_threshold_grows_below_real_time() -> None:
    """At 0.5x statuses come half as often by the wall clock: twice the threshold."""
    assert stale_threshold(3.0, None) == 3.0
    assert stale_threshold(3.0, 4.0) == 3.0
    assert stale_threshold(3.0, 0.5) == pytest.approx(6.0)
    assert stale_threshold(3.0, 0.0) == pytest.approx(60.0)
