"""The header contracts: each reason, its boundaries, and nothing legitimate refused."""

from __future__ import annotations

import pytest

from uv_sim_node.core.contracts import (
    BODY_FRAME,
    MAP_FRAME,
    MAX_LEAD,
    SENSOR_MAX_AGE,
    THRUSTER_MAX_AGE,
    Contract,
    Kind,
    Refusal,
    RefusalLog,
    contract_for,
    judge,
    thrust_problem,
    wrench_problem,
)

NS = 1_000_000_000
IMU = Contract(BODY_FRAME, max_age=3.0)


def test_wrong_frame_is_refused_with_topic_field_and_value() -> None:
    r = judge("/surface/imu", IMU, "map", 22 * NS, 22 * NS)
    assert r == Refusal(
        Kind.FRAME, "refused /surface/imu: header.frame_id 'map' (expected 'base_link_frd')"
    )


def test_empty_or_right_frame_and_any_frame_are_accepted() -> None:
    assert judge("/surface/imu", IMU, "", NS, NS) is None
    assert judge("/surface/imu", IMU, BODY_FRAME, NS, NS) is None
    assert judge("/x", Contract(None), "anything", NS, NS) is None


def test_stale_stamp_reason_and_boundary() -> None:
    now = 22_300_000_000
    r = judge("/surface/imu", IMU, BODY_FRAME, 12_300_000_000, now)
    assert r is not None
    assert r.kind is Kind.STALE
    assert r.reason == (
        "refused /surface/imu: header.stamp 12.300 s is stale: 10.0 s older than now "
        "22.300 s (max 3 s)"
    )
    # Exactly max_age old is still good; one ns more is not.
    assert judge("/surface/imu", IMU, BODY_FRAME, now - 3 * NS, now) is None
    r = judge("/surface/imu", IMU, BODY_FRAME, now - 3 * NS - 1, now)
    assert r is not None
    assert r.kind is Kind.STALE


def test_stale_reason_names_the_limit() -> None:
    c = Contract(BODY_FRAME, max_age=1.0, age_limit="watchdog_timeout")
    r = judge("/vehicle/body_command", c, BODY_FRAME, 1 * NS, 3_500_000_000)
    assert r is not None
    assert r.reason == (
        "refused /vehicle/body_command: header.stamp 1.000 s is stale: 2.5 s older than now "
        "3.500 s (max 1 s, the watchdog_timeout)"
    )


def test_future_stamp_reason_and_boundary() -> None:
    now = 22_300_000_000
    r = judge("/vehicle/thruster_command", IMU, BODY_FRAME, now + 10**9 * NS, now)
    assert r is not None
    assert r.kind is Kind.AHEAD
    assert r.reason == (
        "refused /vehicle/thruster_command: header.stamp 1000000022.300 s is 1e+09 s ahead of "
        "now 22.300 s (max 1 s)"
    )
    assert judge("/t", IMU, BODY_FRAME, now + NS, now) is None
    r = judge("/t", IMU, BODY_FRAME, now + NS + 1, now)
    assert r is not None
    assert r.kind is Kind.AHEAD


def test_the_frame_is_judged_before_the_stamp() -> None:
    r = judge("/t", IMU, "map", 0, 10**6 * NS)
    assert r is not None
    assert r.kind is Kind.FRAME


@pytest.mark.parametrize("now", [None, 0])
def test_a_reader_without_time_judges_no_stamp(now: int | None) -> None:
    """Before its first /clock (or off use_sim_time) a node cannot tell a stale stamp."""
    assert judge("/t", IMU, BODY_FRAME, 5 * NS, now) is None
    assert judge("/t", IMU, BODY_FRAME, 10**9 * NS, now) is None
    assert judge("/t", IMU, "map", 5 * NS, now) is not None  # the frame still counts


def test_a_zero_stamp_is_a_sender_without_time_yet() -> None:
    assert judge("/t", IMU, BODY_FRAME, 0, 100 * NS) is None


def test_unlimited_contract_never_refuses_on_time() -> None:
    c = Contract(MAP_FRAME, max_age=None, max_lead=None)
    assert judge("/t", c, MAP_FRAME, 1, 10**12 * NS) is None
    assert judge("/t", c, MAP_FRAME, 10**12 * NS, 1) is None


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf")])
def test_contract_rejects_bad_limits(bad: float) -> None:
    with pytest.raises(ValueError, match="max_age"):
        Contract(None, max_age=bad)


def test_table_frames_per_topic() -> None:
    frames = {
        "/surface/imu": BODY_FRAME,
        "/vehicle/imu": BODY_FRAME,
        "/surface/depth": MAP_FRAME,
        "/surface/position_fix": MAP_FRAME,
        "/vehicle/body_command": BODY_FRAME,
        "/surface/body_command": BODY_FRAME,
        "/surface/position/body_command": BODY_FRAME,
        "/vehicle/thruster_command": BODY_FRAME,
        "/surface/position/setpoint": MAP_FRAME,
        "/vehicle/sonar/down": "sonar_down",
        "/surface/sonar/forward": "sonar_forward",
        "/surface/sonar_ping/down": BODY_FRAME,
        "/surface/orientation/setpoint": None,
    }
    for topic, frame in frames.items():
        c = contract_for(topic)
        assert c is not None, topic
        assert c.frame_id == frame, topic
    for topic in ("/joy", "/surface/interpreter/status", "/vehicle/sonar_angle/down", "/clock"):
        assert contract_for(topic) is None, topic
    thr = contract_for("/vehicle/thruster_command")
    assert thr is not None
    assert thr.max_age == THRUSTER_MAX_AGE
    imu = contract_for("/surface/imu")
    assert imu is not None
    assert (imu.max_age, imu.max_lead) == (SENSOR_MAX_AGE, MAX_LEAD)


def test_nothing_legitimate_is_refused() -> None:
    """What the graph sends: the simulator's frames at its own time; a sensor over the
    acoustic link up to ~9 s of queue and 0.5 s of propagation late; a reader's clock 1 s
    behind its sender at a high real-time factor; zero stamps before the first clock."""
    now = 100 * NS
    legit = [
        ("/surface/imu", BODY_FRAME, now - 9_500_000_000),
        ("/surface/depth", MAP_FRAME, now - 29 * NS),
        ("/surface/position_fix", MAP_FRAME, now),
        ("/surface/sonar/down", "sonar_down", now - NS),
        ("/surface/sonar_ping/down", BODY_FRAME, now + NS),
        ("/vehicle/thruster_command", BODY_FRAME, now - 2 * NS),
        ("/vehicle/thruster_command", "", 0),
        ("/surface/position/setpoint", MAP_FRAME, now),
        ("/surface/orientation/setpoint", "", now),
    ]
    for topic, frame, stamp in legit:
        c = contract_for(topic)
        assert c is not None
        assert judge(topic, c, frame, stamp, now) is None, (topic, frame, stamp)


def test_log_is_throttled_per_topic_and_kind_and_counts_all() -> None:
    log = RefusalLog(period=5.0)
    frame = Refusal(Kind.FRAME, "refused /a: header.frame_id 'x' (expected 'y')")
    stale = Refusal(Kind.STALE, "refused /a: stale")
    first = log.refused("/a", frame, 100.0)
    assert first == "refused /a: header.frame_id 'x' (expected 'y'); 1 refused on /a"
    assert log.refused("/a", frame, 101.0) is None
    assert log.refused("/a", frame, 104.9) is None
    assert log.refused("/a", stale, 102.0) is not None  # another kind: its own first line
    assert log.refused("/b", frame, 102.0) is not None  # another topic too
    again = log.refused("/a", frame, 105.0)
    assert again == (
        "refused /a: header.frame_id 'x' (expected 'y'); 5 refused on /a (2 more like it not "
        "logged)"
    )
    assert log.counts == {"/a": 5, "/b": 1}
    assert log.total == 6


def test_a_wrench_must_be_six_finite_numbers() -> None:
    assert wrench_problem("/surface/teleop/body_command", [1.0, 0, 0, 0, 0, -2.0]) is None
    bad = wrench_problem("/surface/teleop/body_command", [1.0, 0, 0, 0, float("inf"), 0])
    assert bad == Refusal(
        Kind.VALUE, "refused /surface/teleop/body_command: wrench M = inf is not finite"
    )


def test_a_thrust_must_be_finite_and_within_the_drive_by_1_percent() -> None:
    limits = [(784.0, 1394.0), (784.0, 1394.0)]
    topic = "/vehicle/thruster_command"
    assert thrust_problem(topic, [1394.0 * 1.0099, -784.0 * 1.0099], limits) is None
    nan = thrust_problem(topic, [0.0, float("nan")], limits)
    assert nan is not None
    assert nan.reason == "refused /vehicle/thruster_command: thrust[1] = nan is not finite"
    big = thrust_problem(topic, [1e30, 0.0], limits)
    assert big is not None
    assert big.kind is Kind.VALUE
    assert big.reason == (
        "refused /vehicle/thruster_command: thrust[0] = 1e+30 N is beyond the drive's -784..1394 N"
    )
    assert thrust_problem(topic, [0.0, -784.0 * 1.02], limits) is not None
