"""The campaign's judge and catalogue (core/faults.py) against hand-made records."""

from __future__ import annotations

import math

import pytest

from uv_control_nodes.core.faults import (
    LINK_TIMEOUT,
    MODES,
    SOURCE_TIMEOUT,
    VALUE_KINDS,
    Fault,
    FaultClass,
    Record,
    bag_shortfall,
    campaign,
    expect,
    judge,
    soak,
    table,
)

LIMITS = [(784.0, 1394.0), (784.0, 1394.0)]


def _record(start: float = 10.0, **kw: object) -> Record:
    """A quiet window: thrust steady at 100 N, the mode in force, nothing asked."""
    rec = Record(start=start, end=start + 8.0, limits=LIMITS)
    rec.commands = [(start + 0.1 * i, [100.0, 100.0]) for i in range(80)]
    rec.applied = [(start + 0.1 * i, [100.0, 100.0], 10.0) for i in range(80)]
    rec.status = [(start, "position", "", 0.0)]
    for k, v in kw.items():
        setattr(rec, k, v)
    return rec


def test_a_quiet_window_is_handled_when_nothing_is_expected() -> None:
    v = judge(Fault("position", "kill", "teleop"), _record())
    assert v.handled, v.leaks
    assert v.react is None
    assert v.depth_lost == 0.0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -1e30, 1394.0 * 1.01])
def test_a_thrust_out_of_limits_or_not_finite_is_a_leak(bad: float) -> None:
    rec = _record()
    rec.commands[40] = (14.0, [100.0, bad])
    v = judge(Fault("position", "kill", "teleop"), rec)
    assert not v.handled
    assert "/vehicle/thruster_command thrust[1]" in v.leaks[0], v.leaks


def test_a_wrong_number_of_thrusts_applied_is_a_leak() -> None:
    rec = _record()
    rec.applied[3] = (10.3, [1.0, 1.0, 1.0], 10.0)
    assert any(
        "has 3 thrusts" in leak for leak in judge(Fault("position", "kill", "teleop"), rec).leaks
    )


def test_the_expected_fallback_in_time_is_handled_and_timed() -> None:
    fault = Fault("position", "kill", "position_controller")
    status = [
        (10.0, "position", "", 0.0),
        (11.3, "manual", "silent: position sent no command", 11.2),
    ]
    v = judge(fault, _record(status=status, requests=[("mode position", True, "ok")]))
    assert v.handled, v.leaks
    assert v.react == pytest.approx(1.2)
    assert expect(fault).within == pytest.approx(SOURCE_TIMEOUT + 0.5)


def test_a_late_wrong_or_missing_fallback_is_a_leak() -> None:
    fault = Fault("position", "kill", "link")
    late = [(20.0, "manual", "link lost: no /surface/imu for 5 s", 15.0)]
    wrong = [(11.0, "manual", "silent: position", 11.0)]
    asked = [("mode position", True, "ok")]
    assert (
        "fell back `link lost` 5.00 s after, later than 2 s"
        in judge(fault, _record(status=late, requests=asked)).leaks
    )
    assert any(
        "no fallback `link lost`" in x
        for x in judge(fault, _record(status=wrong, requests=asked)).leaks
    )
    assert any("no fallback" in x for x in judge(fault, _record(requests=asked)).leaks)
    assert LINK_TIMEOUT + 0.5 < 15.0 - 10.0


def test_a_fallback_where_none_is_expected_is_a_leak() -> None:
    status = [(12.0, "manual", "link lost: no /surface/imu", 11.9)]
    v = judge(Fault("position", "partition", "tether", 0.5), _record(status=status))
    assert v.leaks == ("fell back unexpectedly: link lost: no /surface/imu",)


def test_an_old_fallback_before_the_window_is_not_this_faults() -> None:
    status = [(10.0, "manual", "silent: position", 3.0)]
    assert judge(Fault("position", "kill", "teleop"), _record(status=status)).handled


def test_the_thrusters_must_stop_in_time_when_the_commands_stop() -> None:
    fault = Fault("position", "kill", "supervisor")
    asked = [("mode position", True, "ok")]
    stopped = _record(requests=asked)
    stopped.commands = [
        (10.0 + 0.1 * i, [100.0, 100.0] if i < 10 else [0.0, 0.0]) for i in range(80)
    ]
    v = judge(fault, stopped)
    assert v.handled, v.leaks
    assert v.react == pytest.approx(1.0)
    never = judge(fault, _record(requests=asked))
    assert "the thrusters never stopped" in never.leaks
    late = _record(requests=asked)
    late.commands = [(10.0 + 0.1 * i, [100.0, 100.0] if i < 30 else [0.0, 0.0]) for i in range(80)]
    assert any("stopped 3.00 s after" in x for x in judge(fault, late).leaks)


def test_the_drives_stop_counts_from_the_applied_thrust_within_1_percent() -> None:
    """With the interpreter dead there are no commands: the lagged thrust decays below 1 %."""
    fault = Fault("position", "kill", "thruster_interpreter")
    rec = _record(
        requests=[("mode position", True, "ok")],
        status=[(11.6, "manual", "link lost: no /surface/interpreter/status", 11.6)],
    )
    rec.commands = []
    rec.lag = 0.2
    rec.applied = [
        (10.0 + 0.1 * i, [100.0 * math.exp(-max(0.0, 0.1 * i - 1.0) / 0.2)] * 2, 10.0)
        for i in range(80)
    ]
    v = judge(fault, rec)
    assert v.handled, v.leaks
    # 100 N * exp(-(t - 1) / 0.2) <= 13.94 N (1 % of 1394 N) from t = 1.4 s
    assert "thrust below 1 % at +1.40 s" in v.seen
    slow = _record(requests=rec.requests, status=rec.status)
    # mdl6's 2 s motors from 1000 N: 1 % (13.9 N) 8.5 s after the stop, past the 8 s window
    slow.commands, slow.lag = [], 2.0
    slow.applied = [
        (10.0 + 0.1 * i, [1000.0 * math.exp(-max(0.0, 0.1 * i - 1.0) / 2.0)] * 2, 10.0)
        for i in range(80)
    ]
    assert "the thrusters never stopped" in judge(fault, slow).leaks
    slow.end = 20.0
    slow.applied += [
        (18.0 + 0.1 * i, [1000.0 * math.exp(-(7.0 + 0.1 * i) / 2.0)] * 2, 10.0) for i in range(20)
    ]
    late = judge(fault, slow)
    assert late.handled, late.leaks  # 9.5 s <= 1.5 s + ln(100) * 2 s = 10.7 s


def test_recovery_must_be_asked_and_accepted() -> None:
    fault = Fault("position", "kill", "position_controller")
    status = [(11.2, "manual", "silent: position", 11.2)]
    assert "the mode was never asked for again" in judge(fault, _record(status=status)).leaks
    refused = judge(fault, _record(status=status, requests=[("mode position", False, "no")]))
    assert "mode position refused after the cause was gone: no" in refused.leaks


def test_an_injected_request_must_be_refused_and_a_message_refused_by_someone() -> None:
    svc = Fault("position", "value", "/surface/supervisor/set_setpoint", value="nan")
    ok = judge(svc, _record(requests=[("injected set_setpoint nan", False, "must be finite")]))
    assert ok.handled
    assert "refused: must be finite" in ok.seen
    bad = judge(svc, _record(requests=[("injected set_setpoint nan", True, "")]))
    assert bad.leaks == ("injected set_setpoint nan was accepted",)
    msg = Fault("position", "value", "/surface/imu", value="frame")
    said = judge(msg, _record(refused="position_controller: refused /surface/imu"))
    assert said.handled
    assert "position_controller: refused /surface/imu" in said.seen
    quiet = judge(msg, _record())
    assert quiet.handled, "saying so is not what the graph owes: the invariants are"
    assert quiet.seen == "dropped without a word"
    assert table([quiet]).endswith("(bad messages dropped without a word: 1)")


def test_tracebacks_unasked_exits_and_bag_losses_are_leaks() -> None:
    rec = _record(tracebacks={"link": "KeyError: 'x'"}, exits={"teleop": 1}, lost=3)
    leaks = judge(Fault("position", "kill", "teleop"), rec).leaks
    assert leaks == (
        "link wrote a traceback: KeyError: 'x'",
        "teleop exited with code 1 unasked",
        "the bag lacks 3 messages at the clean stop",
    )


def test_the_ci_profile_has_one_run_of_each_class() -> None:
    runs = campaign("ci")
    classes = [{f.klass for f in r.faults} for r in runs]
    assert all(len(c) == 1 for c in classes)
    assert sorted(c.pop().value for c in classes) == sorted(k.value for k in FaultClass)


def test_the_full_profile_covers_the_issue() -> None:
    faults = [f for r in campaign("full") for f in r.faults]
    names = {f.name for f in faults}
    assert len(names) == len(faults), "every fault has a name of its own"
    for mode in MODES:
        for node in (
            "link",
            "thruster_interpreter",
            "supervisor",
            "teleop",
            "bag_record",
            "simulator",
        ):
            assert {f"{mode}/kill/{node}", f"{mode}/stop/{node}"} <= names
        for amount in ("0.5", "3", "30"):
            assert f"{mode}/partition/tether/{amount}" in names
        for amount in ("5", "20", "50"):
            assert f"{mode}/loss/tether/{amount}" in names
        assert f"{mode}/delay/link/2" in names
        for kind in VALUE_KINDS:
            assert f"{mode}/value/vehicle.thruster_command/{kind}" in names
    assert {"bottom_follow/blind/all/10", "alvin_autopilot/stuck/all/10"} <= names
    with pytest.raises(ValueError, match="--profile: 'most'"):
        campaign("most")


def test_the_table_counts_tried_handled_and_leaked() -> None:
    good = judge(Fault("position", "kill", "teleop"), _record())
    bad = judge(Fault("position", "kill", "teleop"), _record(lost=1))
    text = table([good, bad])
    assert text.splitlines()[-1] == "faults tried 2, handled 1, leaked 1"
    assert "| `position/kill/teleop` |" in text
    assert "**no**: the bag lacks 1" in text


def test_the_soak_is_a_fault_every_period_in_turn() -> None:
    run = soak(2.0, 300.0)
    assert len(run.faults) == 24
    assert run.window == 300.0
    assert run.pacing == "sync"
    assert run.scenario == "position_step"
    kinds = [f.kind for f in run.faults]
    assert kinds[:10] == kinds[10:20]
    assert {"kill", "value"} == set(kinds)
    for bad in ((0.0, 300.0), (2.0, -1.0), (math.inf, 300.0), (0.01, 300.0)):
        with pytest.raises(ValueError, match="--soak"):
            soak(*bad)


def test_in_manual_a_lost_link_owes_no_fallback_but_the_thrusters_stop() -> None:
    want = expect(Fault("manual", "kill", "link"))
    assert want.fallback is None
    assert want.thrust_stop
    assert expect(Fault("position", "kill", "link")).fallback == "link lost"


# -- the bag's shortfall ---------------------------------------------------------------------


def _heard(
    seqs: list[int], t0: float = 0.0, wall0: float = 100.0
) -> list[tuple[int, float, float]]:
    """Messages ``seqs`` at 10 Hz of sim time from ``t0``, heard 0.1 s of wall time apart."""
    return [(s, t0 + 0.1 * i, wall0 + 0.1 * i) for i, s in enumerate(seqs)]


def test_a_bag_with_everything_heard_lacks_nothing() -> None:
    heard = _heard(list(range(1, 51)))
    assert bag_shortfall(heard, [(s, t) for s, t, _w in heard]) == 0
    assert bag_shortfall(heard, [(s, t) for s, t, _w in heard] + [(99, 9.9)]) == 0  # more: fine


def test_every_hole_of_one_life_counts_first_middle_and_last() -> None:
    heard = _heard(list(range(1, 51)))
    recorded = [(s, t) for s, t, _w in heard]
    assert bag_shortfall(heard, recorded[1:]) == 1  # the first life owes its first message
    assert bag_shortfall(heard, recorded[:20] + recorded[23:]) == 3
    assert bag_shortfall(heard, recorded[:-2]) == 2  # no kill: its last ones count too
    assert bag_shortfall(heard, []) == 50


def test_a_restarted_publisher_owes_nothing_before_the_bag_first_heard_it() -> None:
    before = _heard(list(range(1, 31)))
    after = _heard(list(range(1, 21)), t0=10.0, wall0=110.0)  # seq from 1 again: a restart
    recorded = [(s, t) for s, t, _w in before] + [(s, t) for s, t, _w in after[2:]]
    assert bag_shortfall(before + after, recorded) == 0
    # ... but a hole after it counts, and so does a life the bag has nothing of.
    assert bag_shortfall(before + after, recorded[:35] + recorded[36:]) == 1
    assert bag_shortfall(before + after, recorded[:30]) == 20


def test_a_killed_publisher_owes_only_what_it_sent_about_its_kill() -> None:
    heard = _heard(list(range(1, 31)))  # heard from wall 100.0 to 102.9
    recorded = [(s, t) for s, t, _w in heard][:-3]
    assert bag_shortfall(heard, recorded, kills=[103.0]) == 0
    assert bag_shortfall(heard, recorded, kills=[110.0]) == 3  # killed long after: a loss
    assert bag_shortfall(heard, recorded[:10] + recorded[11:], kills=[103.0]) == 1


def test_same_stamp_other_seq_is_another_message() -> None:
    heard = [(1, 0.0, 100.0), (2, 0.0, 100.1), (3, 0.0, 100.2)]
    assert bag_shortfall(heard, [(1, 0.0), (3, 0.0)]) == 1
    states = [(0, 0.02 * i, 100.0 + 0.02 * i) for i in range(100)]  # no seq: one life
    recorded = [(0, t) for _s, t, _w in states]
    assert bag_shortfall(states, recorded[:25] + recorded[26:]) == 1
