"""Tests of the supervisor's mode machine: transitions, forwarding, refusals, every fallback."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from uv_control_nodes.core.modes import Mode
from uv_control_nodes.core.supervisor import (
    Capabilities,
    Supervisor,
    SupervisorConfig,
    control_section,
    mode_availability,
    routes,
)
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.vehicle import load_vehicle

ALL = ("teleop", "orientation", "position", "bottom_follow", "alvin_autopilot")
W = [10.0, 20.0, 30.0, 40.0, 50.0, 60.0]  # a demand whose components are told apart


@pytest.fixture(scope="module")
def rcv150() -> Capabilities:
    return Capabilities.from_vehicle(load_vehicle("rcv150"))


@pytest.fixture(scope="module")
def mdl6() -> Capabilities:
    return Capabilities.from_vehicle(load_vehicle("mdl6"))


@pytest.fixture(scope="module")
def alvin() -> Capabilities:
    return Capabilities.from_vehicle(load_vehicle("alvin"))


def _alive(sup: Supervisor, t: float, *, fix: bool = True) -> None:
    """The link and every sensor heard at ``t``, valid."""
    sup.on_link("imu", t)
    sup.on_link("interpreter", t)
    for name in ("imu", "depth") + (("position_fix",) if fix else ()):
        sup.on_sensor(name, t, True)


def _in(mode: Mode, caps: Capabilities, t: float = 0.0) -> Supervisor:
    sup = Supervisor(caps)
    _alive(sup, t)
    answer = sup.request_mode(mode.value, "console", ALL)
    assert answer.accepted, answer.reason
    return sup


def test_capabilities_from_the_vehicle_files(
    rcv150: Capabilities, mdl6: Capabilities, alvin: Capabilities
) -> None:
    """RCV-150: surge/sway/heave/yaw, exclusive; mdl6: all six, not exclusive; ALVIN: sonars."""
    assert rcv150.actuated_axes == (0, 1, 2, 5)
    assert rcv150.exclusive
    assert mdl6.actuated_axes == (0, 1, 2, 3, 4, 5)
    assert not mdl6.exclusive
    assert alvin.sonars == ("sweep", "track")
    assert mode_availability(rcv150)[Mode.ALVIN_AUTOPILOT]  # not ALVIN
    assert not mode_availability(alvin)[Mode.ALVIN_AUTOPILOT]
    assert "no sonar" in mode_availability(mdl6)[Mode.BOTTOM_FOLLOW]
    assert not mode_availability(rcv150)[Mode.BOTTOM_FOLLOW]


def test_rcv150_position_keeps_only_yaw_hold(rcv150: Capabilities, mdl6: Capabilities) -> None:
    """The report's rule (ch. 5.1): on the RCV-150 position forwards orientation's N only."""
    assert [(r.source, r.axes, r.label) for r in routes(Mode.POSITION, rcv150)] == [
        ("position", (0, 1, 2), "position"),
        ("orientation", (5,), "orientation:yaw"),
    ]
    assert [(r.source, r.axes) for r in routes(Mode.POSITION, mdl6)] == [
        ("position", (0, 1, 2)),
        ("orientation", (3, 4, 5)),
    ]
    assert [(r.source, r.axes) for r in routes(Mode.BOTTOM_FOLLOW, rcv150)] == [
        ("bottom_follow", (0, 1, 2, 5))
    ]


def test_forwarding_per_mode(rcv150: Capabilities, alvin: Capabilities) -> None:
    """Each mode forwards exactly its table's components; other sources are dropped."""
    sup = _in(Mode.MANUAL, rcv150)
    assert_array_equal(sup.on_demand("teleop", 0.1, W), W)
    assert sup.on_demand("orientation", 0.1, W) is None
    sup = _in(Mode.ORIENTATION, rcv150)
    assert_array_equal(sup.on_demand("orientation", 0.1, W), [0, 0, 0, 40, 50, 60])
    assert sup.on_demand("teleop", 0.1, W) is None
    sup = _in(Mode.POSITION, rcv150)
    assert_array_equal(sup.on_demand("position", 0.1, W), [10, 20, 30, 0, 0, 0])
    # The orientation demand adds its yaw to the newest position demand, nothing else.
    assert_array_equal(
        sup.on_demand("orientation", 0.12, [1, 2, 3, 4, 5, 6]), [10, 20, 30, 0, 0, 6]
    )
    sup = _in(Mode.BOTTOM_FOLLOW, rcv150)
    assert_array_equal(sup.on_demand("bottom_follow", 0.1, W), [10, 20, 30, 0, 0, 60])
    assert sup.on_demand("orientation", 0.1, W) is None
    sup = Supervisor(alvin)
    _alive(sup, 0.0)
    assert sup.request_mode("alvin_autopilot", "console", ALL).accepted
    assert_array_equal(sup.on_demand("alvin_autopilot", 0.1, W), W)


def test_a_demand_is_forwarded_even_when_the_clock_runs_ahead(rcv150: Capabilities) -> None:
    """Above real time the link and the controller may trail /clock: a demand stamped 1.5 s
    before the newest clock is still the newest there is, forwarded as it is; a routed source
    older than source_timeout *relative to it* contributes nothing."""
    sup = Supervisor(rcv150, SupervisorConfig(stall_tolerance=0.0))
    _alive(sup, 0.0, fix=True)
    assert sup.request_mode("position", "console", ALL).accepted
    for t in (0.5, 1.0, 1.5, 2.0):
        _alive(sup, t)
        sup.on_demand("position", t - 0.5, W)
    sup.tick(3.5)  # the clock, 1.5 s ahead of the sensors that reached the controllers
    sup.on_demand("orientation", 0.5, W)  # the yaw hold's last word, 1.5 s before
    out = sup.on_demand("position", 2.0, W)
    assert out is not None
    assert_array_equal(out, [W[0], W[1], W[2], 0.0, 0.0, 0.0])  # yaw: too old for 2.0 s
    out = sup.on_demand("orientation", 2.1, W)
    assert out is not None
    assert_array_equal(out, [W[0], W[1], W[2], 0.0, 0.0, W[5]])


def test_a_nan_demand_is_dropped(rcv150: Capabilities) -> None:
    """Never NaN to a thruster: a non-finite demand is not forwarded (and not kept)."""
    sup = _in(Mode.POSITION, rcv150)
    assert sup.on_demand("position", 0.1, [math.nan, 0, 0, 0, 0, 0]) is None
    assert_array_equal(sup.on_demand("orientation", 0.2, W), [0, 0, 0, 0, 0, 60])


def test_a_late_demand_does_not_take_the_newest_ones_place(rcv150: Capabilities) -> None:
    """A demand stamped before the source's newest is dropped: kept, it would make the source
    look silent since its stamp (the fault campaign's 60 s old one: a fallback at once)."""
    sup = _in(Mode.POSITION, rcv150)
    for k in range(1, 31):
        _alive(sup, 0.1 * k, fix=True)
        assert sup.on_demand("position", 0.1 * k, W) is not None
    assert "older than position's newest demand (3.000 s)" in sup.late_demand("position", 0.0)
    assert sup.late_demand("position", 3.0) == ""
    assert sup.on_demand("position", 0.0, [2 * w for w in W]) is None
    sup.tick(3.5)
    assert sup.state().mode is Mode.POSITION  # 0.5 s since the newest: not silent
    assert_array_equal(sup.on_demand("position", 3.6, W)[:3], W[:3])


def test_every_transition_is_accepted(alvin: Capabilities) -> None:
    """From every mode to every mode (ALVIN allows all five): accepted, owner the requester,
    the forwarding table of the new mode in force."""
    for a in Mode:
        for b in Mode:
            sup = _in(a, alvin)
            answer = sup.request_mode(b.value, "console", ALL)
            assert answer.accepted, (a, b, answer)
            assert answer.mode is b
            state = sup.state()
            assert state.owner == "console"
            assert state.mode is b
            assert state.sources == tuple(r.label for r in routes(b, alvin))
            assert state.last_fallback_reason == ""


def test_refusals_name_the_reason(rcv150: Capabilities, mdl6: Capabilities) -> None:
    """Unknown mode, not on this vehicle, no controller, bad sensor, link down: refused."""
    sup = _in(Mode.MANUAL, rcv150)
    answer = sup.request_mode("hover", "console", ALL)
    assert not answer.accepted
    assert "unknown mode 'hover'" in answer.reason
    answer = sup.request_mode("alvin_autopilot", "console", ALL)
    assert not answer.accepted
    assert "ALVIN" in answer.reason
    assert answer.mode is Mode.MANUAL
    answer = sup.request_mode("position", "console", ("teleop", "orientation"))
    assert not answer.accepted
    assert "/surface/position/body_command" in answer.reason
    sup.on_sensor("depth", 0.2, False)
    answer = sup.request_mode("position", "console", ALL)
    assert not answer.accepted
    assert "depth" in answer.reason
    sup = Supervisor(mdl6)
    answer = sup.request_mode("bottom_follow", "console", ALL)
    assert not answer.accepted
    assert "no sonar" in answer.reason
    sup.tick(2.0)  # nothing heard for 2 s > link_timeout
    answer = sup.request_mode("orientation", "console", ALL)
    assert not answer.accepted
    assert "link lost" in answer.reason
    assert "refused" in sup.state().last_request


def test_the_yaw_hold_follows_the_orientation_controller(rcv150: Capabilities) -> None:
    """Position runs without an orientation controller; the yaw hold joins when one comes."""
    sup = Supervisor(rcv150)
    _alive(sup, 0.0)
    answer = sup.request_mode("position", "console", ("teleop", "position"))
    assert answer.accepted, answer.reason
    assert sup.state().sources == ("position",)
    v = sup.version
    sup.set_present(("teleop", "position", "orientation"))
    assert sup.state().sources == ("position", "orientation:yaw")
    assert sup.version > v
    for k in range(1, 30):  # the yaw hold never sends: no silent fallback for it
        _alive(sup, 0.1 * k)
        sup.on_demand("position", 0.1 * k, W)
    assert sup.mode is Mode.POSITION


def test_a_set_point_needs_its_mode_and_the_rcv150_rule(rcv150: Capabilities) -> None:
    """Set points go only to a routed controller; yaw hold under position takes yaw only."""
    sup = _in(Mode.MANUAL, rcv150)
    assert "not in force" in sup.check_setpoint("position", [1.0, 2.0, 3.0])
    sup = _in(Mode.POSITION, rcv150)
    assert sup.check_setpoint("position", [1.0, 2.0, 3.0]) == ""
    assert "3 values" in sup.check_setpoint("position", [1.0, 2.0])
    assert "finite" in sup.check_setpoint("position", [1.0, math.nan, 3.0])
    assert sup.check_setpoint("orientation", [0.0, 0.0, 1.0]) == ""
    reason = sup.check_setpoint("orientation", [0.1, 0.0, 1.0])
    assert "roll" in reason
    assert "ch. 5.1" in reason
    assert "pitch" in sup.check_setpoint("orientation", [0.0, 0.2, 1.0])
    assert "not in force" in sup.check_setpoint("bottom_follow", [3.0, 0.5])
    sup = _in(Mode.ORIENTATION, rcv150)
    assert sup.check_setpoint("orientation", [0.1, 0.0, 1.0]) == ""  # the controller checks


def test_fallback_operator_lets_the_sticks_through(rcv150: Capabilities) -> None:
    """An intervention: manual at once, reason operator, the stick demand forwarded."""
    sup = _in(Mode.ORIENTATION, rcv150)
    answer = sup.request_mode("manual", "operator")
    assert answer.accepted
    assert answer.mode is Mode.MANUAL
    s = sup.state()
    assert s.last_fallback_reason == "operator"
    assert s.last_fallback_time == 0.0
    assert not s.holding_zero
    assert_array_equal(sup.on_demand("teleop", 0.1, W), W)


def _fallen(sup: Supervisor) -> str:
    assert sup.mode is Mode.MANUAL
    s = sup.state()
    assert s.holding_zero
    assert s.owner == "fallback"
    return s.last_fallback_reason


def test_fallback_trouble_quotes_the_reason(rcv150: Capabilities) -> None:
    """The active mode's status says trouble: manual, its reason quoted."""
    sup = _in(Mode.POSITION, rcv150)
    sup.on_status("position", 0.1, False, "")
    assert sup.mode is Mode.POSITION
    sup.on_status("orientation", 0.2, True, "estimate diverging")  # the yaw hold's trouble
    assert _fallen(sup) == "trouble: orientation: estimate diverging"


def test_fallback_trouble_of_an_inactive_mode_is_ignored(rcv150: Capabilities) -> None:
    """A controller that is not forwarded may be in trouble: nothing happens."""
    sup = _in(Mode.ORIENTATION, rcv150)
    sup.on_status("position", 0.1, True, "no fix")
    assert sup.mode is Mode.ORIENTATION


def test_a_lost_link_is_not_read_as_a_silent_controller(rcv150: Capabilities) -> None:
    """The IMU stops, so the controller (paced by it) stops too: the reason is the link's."""
    sup = _in(Mode.ORIENTATION, rcv150)
    sup.on_demand("orientation", 0.0, W)
    for k in range(1, 17):
        sup.on_link("interpreter", 0.1 * k)
    assert sup.state().last_fallback_reason.startswith("link lost: no /surface/imu")


@pytest.mark.parametrize("quiet", ["imu", "interpreter"])
def test_fallback_link_lost(rcv150: Capabilities, quiet: str) -> None:
    """No IMU (or no interpreter status) for more than link_timeout: manual, link lost."""
    sup = _in(Mode.ORIENTATION, rcv150)
    other = "interpreter" if quiet == "imu" else "imu"
    for k in range(1, 16):  # 0.1 s steps to 1.5 s: at the timeout, not past it
        t = 0.1 * k
        sup.on_link(other, t)
        sup.on_demand("orientation", t, W)
    assert sup.mode is Mode.ORIENTATION
    assert sup.link_ok()
    sup.on_link(other, 1.51)
    assert "link lost" in _fallen(sup)
    assert ("/surface/imu" if quiet == "imu" else "/surface/interpreter/status") in (
        sup.state().last_fallback_reason
    )
    assert not sup.state().link_ok


def _imu_stalls(sup: Supervisor, wall_per_sim: float) -> None:
    """5x real time: IMU and controller at 0.1 s until 1 s, then only the clock (the link's
    relay starved) to 3 s of sim time, the wall clock moving ``wall_per_sim`` s per sim s."""
    for k in range(0, 31):
        t = 0.1 * k
        sup.set_wall(100.0 + wall_per_sim * t)
        if t <= 1.0:
            sup.on_link("imu", t)
            sup.on_link("interpreter", t)
            sup.on_demand("orientation", t, W)
        else:
            sup.tick(t)


def test_a_stall_shorter_than_the_tolerance_is_not_a_lost_link(rcv150: Capabilities) -> None:
    """2 s of sim time without the IMU in 0.4 s of wall time (5x, starved relay): the link is
    not lost while the wall clock has moved less than stall_tolerance (1 s)."""
    sup = _in(Mode.ORIENTATION, rcv150)
    _imu_stalls(sup, 0.2)
    assert sup.mode is Mode.ORIENTATION, sup.state().last_fallback_reason
    assert sup.link_ok()
    sup.set_wall(100.0 + 0.2 * 1.0 + 1.01)  # the wall clock has now moved past the tolerance
    sup.tick(3.1)
    assert _fallen(sup).startswith("link lost: no /surface/imu for 2.10 s")


def test_a_lost_link_at_2x_is_not_read_as_silence(rcv150: Capabilities) -> None:
    """2x real time, the link killed: the controller's last demand reached the supervisor 0.1 s
    (wall) before the last IMU and interpreter messages (the controller lagging). When the
    demand's wall second of tolerance has passed, the IMU's has not quite: the reason must
    still be the link's."""
    sup = _in(Mode.ORIENTATION, rcv150)
    for k in range(0, 21):  # 0 .. 2 s of sim time, the wall clock at half speed
        t = 0.1 * k
        sup.set_wall(100.0 + 0.5 * t)
        sup.on_demand("orientation", t, W)
        sup.set_wall(100.0 + 0.5 * t + 0.1)
        sup.on_link("imu", t)
        sup.on_link("interpreter", t)
    for k in range(1, 60):  # only the clock now, 1.5 s of wall time
        t = 2.0 + 0.05 * k
        sup.set_wall(101.0 + 0.1 + 0.5 * (t - 2.0))
        sup.tick(t)
    assert _fallen(sup).startswith("link lost"), sup.state().last_fallback_reason


def test_without_the_tolerance_the_same_stall_is_a_lost_link(rcv150: Capabilities) -> None:
    """The same 2 s gap with stall_tolerance 0 (or at real time: 2 s of wall time) falls
    back at 1.5 s of sim time: the tolerance only hides a gap the wall clock did not see."""
    for config, wall_per_sim in ((SupervisorConfig(stall_tolerance=0.0), 0.2), (None, 1.0)):
        sup = Supervisor(rcv150, config or SupervisorConfig())
        _alive(sup, 0.0)
        assert sup.request_mode("orientation", "console", ALL).accepted
        _imu_stalls(sup, wall_per_sim)
        assert _fallen(sup).startswith("link lost: no /surface/imu for 1.60 s")
        assert sup.state().last_fallback_time == pytest.approx(2.6)


def test_fallback_sensor_invalid_too_long(rcv150: Capabilities) -> None:
    """Depth non-finite for more than sensor_timeout (3 s) in position mode: manual."""
    sup = _in(Mode.POSITION, rcv150)
    t = 0.0
    while t < 3.0:
        t = round(t + 0.1, 6)
        sup.on_link("imu", t)
        sup.on_link("interpreter", t)
        sup.on_sensor("position_fix", t, True)
        sup.on_sensor("depth", t, t < 0.5)  # invalid from 0.5 s
        sup.on_demand("position", t, W)
        sup.on_demand("orientation", t, W)
    assert sup.mode is Mode.POSITION  # 2.5 s invalid: not yet
    for t in (3.3, 3.6):
        sup.on_link("imu", t)
        sup.on_link("interpreter", t)
        sup.on_sensor("depth", t, False)
    assert "sensor invalid: depth" in _fallen(sup)


def test_fallback_sensor_silent(rcv150: Capabilities) -> None:
    """The position fix stops for more than sensor_timeout: manual."""
    sup = _in(Mode.POSITION, rcv150)
    for k in range(1, 40):
        t = 0.1 * k
        sup.on_link("imu", t)
        sup.on_link("interpreter", t)
        sup.on_sensor("depth", t, True)
        sup.on_demand("position", t, W)
        sup.on_demand("orientation", t, W)
    assert "no position_fix" in _fallen(sup)


def test_an_old_sample_neither_silences_nor_invalidates_a_sensor(rcv150: Capabilities) -> None:
    """A depth sample 10 s old (late, or replayed) in the middle of a good stream: position
    stays; had its time been taken as the newest, the depth would be 10 s silent at once."""
    sup = _in(Mode.POSITION, rcv150)
    for k in range(1, 200):
        t = 0.1 * k
        sup.on_link("imu", t)
        sup.on_link("interpreter", t)
        sup.on_sensor("position_fix", t, True)
        sup.on_sensor("depth", t, True)
        if k == 150:
            sup.on_sensor("depth", t - 10.0, False)
        sup.on_demand("position", t, W)
        sup.on_demand("orientation", t, W)
    assert sup.mode is Mode.POSITION, sup.state().last_fallback_reason


def test_fallback_clearance_below_margin(rcv150: Capabilities) -> None:
    """Bottom following reports a clearance below the margin: manual, reason clearance."""
    sup = _in(Mode.BOTTOM_FOLLOW, rcv150)
    sup.on_status("bottom_follow", 0.1, False, "", clearance=1.2)
    assert sup.mode is Mode.BOTTOM_FOLLOW
    sup.on_status("bottom_follow", 0.2, False, "", clearance=0.8)
    assert _fallen(sup).startswith("clearance: 0.80 m below the margin 1 m")


def test_fallback_silent_controller(rcv150: Capabilities) -> None:
    """The active controller stops sending: manual after source_timeout."""
    sup = _in(Mode.ORIENTATION, rcv150)
    sup.on_demand("orientation", 0.1, W)
    _alive(sup, 1.1)
    assert sup.mode is Mode.ORIENTATION
    _alive(sup, 1.2)
    assert _fallen(sup).startswith("silent: orientation")


def test_after_a_fallback_manual_holds_zero_until_the_operator_acts(
    rcv150: Capabilities,
) -> None:
    """Deflected sticks at the fallback do not go through (the hold does); neutral then moved
    does."""
    sup = _in(Mode.ORIENTATION, rcv150)
    sup.on_status("orientation", 0.1, True, "saturated too long")
    hold = sup.hold_wrench()
    assert_array_equal(sup.on_demand("teleop", 0.2, W), hold)
    assert_array_equal(sup.keepalive(1.0), hold)  # stale teleop: the hold
    assert_array_equal(sup.on_demand("teleop", 1.1, np.zeros(6)), hold)  # neutral
    assert sup.state().holding_zero
    assert_array_equal(sup.on_demand("teleop", 1.2, W), W)
    assert not sup.state().holding_zero
    # A mode request is the operator acting too.
    sup = _in(Mode.ORIENTATION, rcv150)
    sup.on_status("orientation", 0.1, True, "x")
    assert sup.request_mode("manual", "console", ALL).accepted
    assert_array_equal(sup.on_demand("teleop", 0.2, W), W)


def test_the_hold_cancels_the_net_buoyancy(rcv150: Capabilities, alvin: Capabilities) -> None:
    """The hold is the NED force [0, 0, B - W] in body axes: level, the RCV-150's 66.72 N
    (1060 + 15 lbf of buoyancy against 1060 lb) straight down; pitched 30 deg nose up, the same
    force has body components (-sin 30, 0, cos 30) x 66.72 N, of which the RCV-150 makes X and Z.
    No torque. Before a fallback, manual's keep-alive is zero."""
    b_minus_w = 4781.838 - 480.808 * 9.80665
    assert rcv150.net_buoyancy == pytest.approx(b_minus_w, abs=0.01)
    assert rcv150.net_buoyancy == pytest.approx(15 * 4.4482216, abs=0.05)  # 15 lbf
    sup = _in(Mode.MANUAL, rcv150)
    assert_array_equal(sup.keepalive(0.02), np.zeros(6))
    np.testing.assert_allclose(sup.hold_wrench(), [0, 0, b_minus_w, 0, 0, 0], atol=1e-9)
    sup.on_attitude([0.0, math.radians(30.0), 0.4])
    expected = [-0.5 * b_minus_w, 0.0, math.cos(math.radians(30.0)) * b_minus_w, 0, 0, 0]
    np.testing.assert_allclose(sup.hold_wrench(), expected, atol=1e-9)
    sup.on_attitude([math.nan, 0.0, 0.0])  # ignored: the last good attitude stays
    np.testing.assert_allclose(sup.hold_wrench(), expected, atol=1e-9)
    assert Supervisor(alvin).hold_wrench()[3:].tolist() == [0.0, 0.0, 0.0]


def test_keepalive_only_when_teleop_is_stale(rcv150: Capabilities) -> None:
    """Manual sends zero at the IMU's pace only when the teleop stream is stale or absent."""
    sup = _in(Mode.MANUAL, rcv150)
    assert_array_equal(sup.keepalive(0.02), np.zeros(6))
    sup.on_demand("teleop", 0.1, W)
    assert sup.keepalive(0.5) is None
    assert_array_equal(sup.keepalive(0.61), np.zeros(6))
    sup = _in(Mode.ORIENTATION, rcv150)
    assert sup.keepalive(0.1) is None


def test_status_version_moves_on_every_change(rcv150: Capabilities) -> None:
    """The node republishes on a change: the version must move with mode and link."""
    sup = _in(Mode.MANUAL, rcv150)
    v = sup.version
    sup.tick(0.5)
    assert sup.version == v
    sup.request_mode("orientation", "console", ALL)
    assert sup.version > v
    v = sup.version
    sup.tick(5.0)  # link lost and fallback
    assert sup.version > v
    assert not sup.state().link_ok
    assert sup.state().sources == ("teleop",)


def test_bad_config_and_initial_mode_name_the_field(rcv150: Capabilities) -> None:
    """A non-positive timeout or an unavailable initial mode: ConfigError naming it."""
    with pytest.raises(ConfigError, match="link_timeout"):
        SupervisorConfig(link_timeout=0.0)
    with pytest.raises(ConfigError, match=r"mode.*ALVIN"):
        Supervisor(rcv150, mode=Mode.ALVIN_AUTOPILOT)


def test_control_section_defaults_only_when_asked() -> None:
    """A controller of another mode: refused as before, or the mode's defaults if allowed."""
    own = {"mode": "position", "sample_time": 0.1}
    assert control_section(own, "position", "s.yaml", False) == (own, True)
    with pytest.raises(ConfigError, match=r"control\.mode: must be orientation"):
        control_section(own, "orientation", "s.yaml", False)
    with pytest.raises(ConfigError, match="control: is required"):
        control_section(None, "orientation", "s.yaml", False)
    assert control_section(own, "orientation", "s.yaml", True) == ({"mode": "orientation"}, False)
    assert control_section({}, "position", "s.yaml", True) == ({"mode": "position"}, False)


def test_only_the_allowed_requesters_may_switch_modes_or_send_set_points(
    rcv150: Capabilities,
) -> None:
    """With ``allowed_requesters`` a stranger's request is refused by name and changes
    nothing; the listed names are served as before; with no list anyone is (the default)."""
    config = SupervisorConfig(allowed_requesters=("console", "teleop", "operator"))
    sup = Supervisor(rcv150, config)
    _alive(sup, 0.0)
    refused = sup.request_mode("orientation", "intruder", ALL)
    assert not refused.accepted
    assert refused.reason == (
        "requester 'intruder' is not allowed (allowed_requesters: console, teleop, operator)"
    )
    assert sup.mode is Mode.MANUAL
    assert sup.check_requester("") != ""
    assert sup.check_requester("teleop") == ""
    assert sup.request_mode("orientation", "console", ALL).accepted
    assert sup.mode is Mode.ORIENTATION
    assert Supervisor(rcv150).check_requester("anyone") == ""
    with pytest.raises(ConfigError, match="allowed_requesters"):
        SupervisorConfig(allowed_requesters=("console", " spaced"))


def test_a_mode_accepted_on_a_lagging_clock_gets_its_grace_from_the_next_advance(
    rcv150: Capabilities,
) -> None:
    """In sync a request is served between rounds, on the clock of the last round's messages:
    the world may be a second on. The new mode's source is not silent for that second; its
    source_timeout runs from the clock's next advance (the soak's restart fell back 0.01 s
    after the mode was accepted). On a clock that keeps up (the next advance within half the
    timeout) nothing changes: the timeout runs from the acceptance."""
    sup = Supervisor(rcv150, SupervisorConfig(stall_tolerance=0.0))
    _alive(sup, 11.5, fix=True)
    assert sup.request_mode("position", "console", ALL).accepted  # at 11.5, the world at 12.5
    _alive(sup, 12.51, fix=True)
    sup.tick(12.51)
    assert sup.state().mode is Mode.POSITION
    _alive(sup, 13.4, fix=True)
    sup.tick(13.4)
    assert sup.state().mode is Mode.POSITION  # 0.89 s since the advance
    _alive(sup, 13.52, fix=True)
    sup.tick(13.52)
    assert sup.state().mode is Mode.MANUAL
    assert "silent: position" in sup.state().last_fallback_reason

    sup = Supervisor(rcv150, SupervisorConfig(stall_tolerance=0.0))
    _alive(sup, 11.5, fix=True)
    assert sup.request_mode("position", "console", ALL).accepted
    for t in (11.6, 12.0, 12.4):
        _alive(sup, t, fix=True)
        sup.tick(t)
    assert sup.state().mode is Mode.POSITION
    _alive(sup, 12.52, fix=True)
    sup.tick(12.52)
    assert sup.state().mode is Mode.MANUAL  # 1.02 s after the acceptance: silent
