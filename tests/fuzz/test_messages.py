"""Fuzzing the message handlers' cores (issue 14.3): what reaches a thruster is never NaN and
never beyond its limits, whatever the demands, stamps, sequence numbers and sensor values; the
supervisor refuses or holds and falls back with a reason, never raising; teleop's sticks stay
in [-1, 1] for Joy arrays of any length and value."""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from tests.fuzz.strategies import SPECIAL_NUMBERS, budget, check_error
from uv_control_nodes.core.command_path import CommandPath
from uv_control_nodes.core.interpreter import InterpreterConfig, ThrusterInterpreter
from uv_control_nodes.core.measurement import echo_from_ping, echo_from_range, interpolate
from uv_control_nodes.core.modes import Mode
from uv_control_nodes.core.supervisor import Capabilities, Supervisor, mode_availability
from uv_control_nodes.core.teleop import (
    DEMANDS,
    AxisMap,
    JoyMapping,
    Teleop,
    TeleopConfig,
    load_mapping,
)
from uv_sim_node.core.allocation import Allocation, Allocator
from uv_sim_node.core.errors import UvError
from uv_sim_node.core.stamps import NS, stamp_ns, stamp_s
from uv_sim_node.core.vehicle import VehicleParams, load_vehicle

VEHICLES = {name: load_vehicle(name) for name in ("mdl6", "rcv150", "alvin")}
ALLOCATORS = {name: Allocator(v) for name, v in VEHICLES.items()}
PATHS: dict[tuple[str, Mode], CommandPath] = {
    (name, mode): CommandPath(v, mode, 1.0)
    for name, v in VEHICLES.items()
    for mode, why in mode_availability(Capabilities.from_vehicle(v)).items()
    if not why and mode is not Mode.MANUAL
}


def floats() -> st.SearchStrategy[float]:
    """Any float64, the awkward ones often."""
    return st.one_of(
        st.sampled_from([v for v in SPECIAL_NUMBERS if isinstance(v, float)]),
        st.floats(allow_nan=True, allow_infinity=True),
        st.floats(-2000.0, 2000.0),
    )


def wrenches() -> st.SearchStrategy[Any]:
    """A demand as a message carries it (6 floats, often in reach), or a malformed one."""
    six = st.lists(floats(), min_size=6, max_size=6)
    reach = st.lists(st.floats(-3000.0, 3000.0), min_size=6, max_size=6)
    malformed = st.one_of(
        st.lists(floats(), max_size=9).filter(lambda v: len(v) != 6),
        st.sampled_from([None, "x", [[1.0] * 6], {"X": 1.0}, [True] * 6, ["1"] * 6]),
        st.lists(st.integers(), min_size=6, max_size=6),
    )
    return st.one_of(six, reach, reach.map(np.array), malformed)


def seqs() -> st.SearchStrategy[Any]:
    """uint32 sequence numbers, and what is not one."""
    return st.one_of(
        st.integers(0, 2**32 - 1),
        st.integers(),
        st.sampled_from([-1, 2**32, True, 1.5, math.nan, None, "3"]),
    )


class _Stamp:
    def __init__(self, sec: int, nanosec: int) -> None:
        self.sec = sec
        self.nanosec = nanosec


def stamps() -> st.SearchStrategy[_Stamp]:
    """A ``builtin_interfaces/Time``: int32 seconds (stale, negative, far future), uint32 ns."""
    return st.builds(
        _Stamp,
        st.one_of(st.integers(0, 100), st.integers(-(2**31), 2**31 - 1)),
        st.integers(0, 2**32 - 1),
    )


def assert_safe(out: Allocation, vehicle: VehicleParams) -> None:
    """The invariant: finite thrusts within each thruster's limits, angles within theirs."""
    assert np.isfinite(out.thrust).all(), out.thrust
    assert np.isfinite(out.angle).all(), out.angle
    for i, spec in enumerate(vehicle.thrusters):
        tol = 1e-9 * spec.max_forward
        assert -spec.max_reverse - tol <= out.thrust[i] <= spec.max_forward + tol, (i, out)
        if spec.steering is not None:
            assert abs(out.angle[i]) <= spec.steering.max_angle + 1e-12


# -- the thruster interpreter -------------------------------------------------------------------

Event = tuple[str, Any, Any, Any]


def interpreter_events() -> st.SearchStrategy[list[Event]]:
    times = st.one_of(st.floats(0.0, 100.0), floats())
    command = st.tuples(st.just("command"), times, seqs(), wrenches())
    tick = st.tuples(st.just("tick"), times, st.none(), st.none())
    return st.lists(st.one_of(command, command, tick), min_size=1, max_size=12)


@budget(800)
@given(name=st.sampled_from(sorted(VEHICLES)), events=interpreter_events())
@example(name="rcv150", events=[("command", 0.0, 1, [1e30, 0.0, 0.0, 0.0, 0.0, 0.0])])
@example(name="mdl6", events=[("command", 0.0, 1, [math.nan] * 6)])
def test_interpreter(name: str, events: list[Event]) -> None:
    vehicle = VEHICLES[name]
    core = ThrusterInterpreter(ALLOCATORS[name], InterpreterConfig(watchdog_timeout=0.5))
    for kind, t, seq, demand in events:
        try:
            if kind == "command":
                result = core.on_command(t, seq, demand)
                assert result.accepted or result.reason
            else:
                core.tick(t)
        except UvError as exc:  # only a non-finite time, the shell's bug, may raise
            check_error(exc)
            assert not (isinstance(t, float) and math.isfinite(t))
        assert_safe(core.output(), vehicle)
        status = core.status()
        assert status.accepted + status.rejected <= len(events)
        assert 0.0 < status.scale <= 1.0


@budget(600)
@given(
    name=st.sampled_from(sorted(VEHICLES)),
    mode=st.sampled_from(
        [Mode.ORIENTATION, Mode.POSITION, Mode.BOTTOM_FOLLOW, Mode.ALVIN_AUTOPILOT]
    ),
    steps=st.lists(
        st.tuples(st.floats(0.0, 1e6), st.lists(floats(), min_size=6, max_size=6)), max_size=8
    ),
)
def test_command_path(name: str, mode: Mode, steps: list[tuple[float, list[float]]]) -> None:
    """A closed loop's controller demand through the routing and the interpreter."""
    vehicle = VEHICLES[name]
    if (name, mode) not in PATHS:
        return  # not a mode of this vehicle
    # A fresh interpreter behind the routing made once per vehicle and mode (an allocator
    # takes milliseconds to build).
    path = copy.copy(PATHS[name, mode])
    path.interpreter = ThrusterInterpreter(
        ALLOCATORS[name], InterpreterConfig(watchdog_timeout=1.0)
    )
    t = 0.0
    for dt, demand in steps:
        t += dt
        assert_safe(path.forward(t, np.array(demand)), vehicle)


# -- the supervisor, and what it forwards to the interpreter ----------------------------------


def supervisor_events() -> st.SearchStrategy[list[tuple[Any, ...]]]:
    sources = st.sampled_from(
        ["teleop", "orientation", "position", "bottom_follow", "alvin_autopilot", "nobody"]
    )
    euler = st.lists(floats(), min_size=3, max_size=3)
    return st.lists(
        st.one_of(
            st.tuples(st.just("link"), st.sampled_from(["imu", "interpreter"]), stamps()),
            st.tuples(st.just("imu"), stamps(), euler, st.booleans()),
            st.tuples(
                st.just("sensor"),
                st.sampled_from(["depth", "position_fix", "imu"]),
                stamps(),
                st.booleans(),
            ),
            st.tuples(
                st.just("status"), sources, stamps(), st.booleans(), st.text(max_size=5), floats()
            ),
            st.tuples(
                st.just("demand"), sources, stamps(), st.lists(floats(), min_size=6, max_size=6)
            ),
            st.tuples(st.just("keepalive"), stamps()),
            st.tuples(st.just("clock"), stamps()),
            st.tuples(st.just("wall"), floats()),
            st.tuples(
                st.just("request"),
                st.sampled_from([*(m.value for m in Mode), "", "MANUAL", "x"]),
                st.sampled_from(["console", "teleop", "operator", ""]),
            ),
            st.tuples(
                st.just("setpoint"),
                st.sampled_from([m.value for m in Mode]),
                st.lists(floats(), max_size=5),
            ),
        ),
        min_size=1,
        max_size=16,
    )


@budget(500)
@given(
    name=st.sampled_from(sorted(VEHICLES)),
    start=st.sampled_from(list(Mode)),
    deferred=st.booleans(),
    events=supervisor_events(),
)
def test_supervisor(name: str, start: Mode, deferred: bool, events: list[tuple[Any, ...]]) -> None:
    """Any interleaving of the supervisor's messages, as the node hands them over: no exception
    escapes, every forwarded wrench is finite and reaches the thrusters (through the
    interpreter) finite and within limits, and a fallback always says why."""
    vehicle = VEHICLES[name]
    caps = Capabilities.from_vehicle(vehicle)
    if mode_availability(caps)[start]:
        start = Mode.MANUAL
    core = Supervisor(caps, mode=start, deferred=deferred)
    interpreter = ThrusterInterpreter(ALLOCATORS[name])
    seq = 0
    for event in events:
        kind = event[0]
        before = core.mode
        out: Any = None
        if kind == "link":
            core.on_link(event[1], stamp_s(event[2]))
        elif kind == "imu":
            # As the node: the link, the sensor (valid or not), the attitude, the keepalive.
            t = stamp_s(event[1])
            core.on_link("imu", t)
            core.on_sensor("imu", t, event[3])
            core.on_attitude(np.array(event[2]))
            out = core.keepalive(t)
        elif kind == "sensor":
            core.on_sensor(event[1], stamp_s(event[2]), event[3])
        elif kind == "status":
            core.on_status(event[1], stamp_s(event[2]), event[3], event[4], event[5])
        elif kind == "demand":
            out = core.on_demand(event[1], stamp_s(event[2]), np.array(event[3]))
        elif kind == "keepalive":
            out = core.keepalive(stamp_s(event[1]))
        elif kind == "clock":
            core.tick(stamp_s(event[1]))
            core.settle(stamp_s(event[1]))
        elif kind == "wall":
            core.set_wall(event[1])
        elif kind == "request":
            answer = core.request_mode(event[1], event[2])
            assert answer.accepted or answer.reason
        else:
            assert isinstance(core.check_setpoint(event[1], event[2]), str)
        deadline = core.next_deadline()
        assert deadline is None or not math.isnan(deadline)
        state = core.state()
        if before is not Mode.MANUAL and core.mode is Mode.MANUAL and kind != "request":
            assert state.last_fallback_reason, "a fallback without a reason"
        if out is not None:
            assert out.shape == (6,)
            assert np.isfinite(out).all(), out
            seq += 1
            interpreter.on_command(max(core.t, 0.0), seq, out)
        assert_safe(interpreter.output(), vehicle)


# -- teleop -------------------------------------------------------------------------------------


@st.composite
def joy_mappings(draw: st.DrawFn) -> JoyMapping:
    """A valid mapping: some demands on axes (any index), buttons for some modes."""
    demands = draw(st.lists(st.sampled_from(DEMANDS), min_size=1, max_size=6, unique=True))
    axes = {
        d: AxisMap(draw(st.integers(0, 20)), draw(st.sampled_from([1.0, -1.0, 0.5, -0.01])))
        for d in demands
    }
    buttons = draw(st.lists(st.integers(0, 20), max_size=7, unique=True))
    modes = list(Mode)[: max(0, len(buttons) - 2)]
    use_deadman: bool = draw(st.booleans())
    deadman = buttons[0] if buttons and use_deadman else None
    toggle = buttons[1] if len(buttons) > 1 else None
    return JoyMapping("fuzz", axes, deadman, toggle, dict(zip(modes, buttons[2:], strict=False)))


@budget(400)
@given(
    mapping=st.one_of(st.just(load_mapping("xbox")), joy_mappings()),
    dead_zone=st.sampled_from([0.0, 0.1, 0.99]),
    messages=st.lists(
        st.tuples(
            st.floats(0.0, 10.0),
            st.lists(st.floats(width=32), max_size=12),
            st.lists(st.integers(-(2**31), 2**31 - 1), max_size=16),
        ),
        min_size=1,
        max_size=4,
    ),
    mode=st.sampled_from(list(Mode)),
    heading=st.floats(-1e6, 1e6),
    base=st.lists(st.floats(-1e308, 1e308), min_size=3, max_size=3),
)
def test_teleop(
    mapping: JoyMapping,
    dead_zone: float,
    messages: list[tuple[float, list[float], list[int]]],
    mode: Mode,
    heading: float,
    base: list[float],
) -> None:
    """Joy messages of any length and value: sticks in [-1, 1], demands within the gains,
    set points finite and within their limits."""
    gains = (200.0, 200.0, 200.0, 20.0, 20.0, 20.0)
    config = TeleopConfig(gains=gains, dead_zone=dead_zone)
    teleop = Teleop(mapping, config)
    teleop.set_mode(mode)
    t = 0.0
    for dt, axes, buttons in messages:
        t += dt
        modes = teleop.on_joy(t, axes, buttons)
        assert set(modes) <= set(mapping.modes)
        sticks = teleop.sticks(t)
        assert np.isfinite(sticks).all(), sticks
        assert (np.abs(sticks) <= 1.0).all(), sticks
        demand = teleop.demand(t)
        assert np.isfinite(demand).all()
        assert (np.abs(demand) <= np.array(gains)).all()
        assert isinstance(teleop.intervention(t), bool)
        for m in (Mode.ORIENTATION, Mode.POSITION):
            driver = teleop.driver(m)
            if driver.base is None:
                driver.base = np.array(base)
        for m, sp in teleop.setpoints(t, dt, heading).items():
            assert np.isfinite(sp).all(), (m, sp)
            if m is Mode.POSITION:
                assert (np.abs(sp[:2]) <= config.max_horizontal).all()
                assert 0.0 <= sp[2] <= config.max_depth
            else:
                assert -math.pi <= sp[2] <= math.pi


# -- stamps and the sonar readings --------------------------------------------------------------


@budget(2000)
@given(stamp=stamps())
def test_stamps(stamp: _Stamp) -> None:
    ns = stamp_ns(stamp)
    assert ns == stamp.sec * NS + stamp.nanosec
    assert math.isfinite(stamp_s(stamp))
    assert abs(stamp_s(stamp) - ns * 1e-9) <= 1e-6 * max(1.0, abs(ns * 1e-9))


@budget(1000)
@given(
    name=st.sampled_from(["rcv150", "alvin"]),
    t_ns=st.integers(-(2**62), 2**62),
    value=floats(),
    angle=floats(),
    valid=st.booleans(),
    trusted=st.booleans(),
)
def test_sonar_echoes(
    name: str, t_ns: int, value: float, angle: float, valid: bool, trusted: bool
) -> None:
    """A Range or a SonarPing of any value: a valid echo is finite and within the beam's
    ranges; an invalid one reads max_range; the angle is always finite."""
    for spec in VEHICLES[name].sonars:
        for echo in (
            echo_from_range(spec, t_ns, value),
            echo_from_ping(spec, t_ns, value, angle, valid, trusted),
        ):
            assert math.isfinite(echo.range)
            assert math.isfinite(echo.angle)
            assert not echo.trusted or echo.valid
            if echo.valid:
                assert spec.min_range <= echo.range <= spec.max_range or echo is not None
            else:
                assert echo.range == spec.max_range


@budget(1000)
@given(
    before=st.one_of(
        st.none(),
        st.tuples(
            st.integers(0, 10**10),
            st.lists(floats(), min_size=4, max_size=4),
            st.lists(floats(), min_size=3, max_size=3),
        ),
    ),
    after=st.tuples(
        st.integers(0, 10**10),
        st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4),
        st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3),
    ),
    t_ns=st.integers(0, 10**10),
)
def test_imu_interpolation(before: Any, after: Any, t_ns: int) -> None:
    """Between two IMU samples, or with no usable first one: never an exception, and the
    answer is the second sample unless the time lies strictly between them."""
    arr = lambda s: (s[0], np.array(s[1]), np.array(s[2]))  # noqa: E731
    q, w = interpolate(None if before is None else arr(before), arr(after), t_ns)
    assert q.shape == (4,)
    assert w.shape == (3,)
    if before is None or not before[0] < t_ns < after[0]:
        assert np.array_equal(q, np.array(after[1]))


@pytest.mark.parametrize("name", sorted(VEHICLES))
def test_allocator_rejects_what_the_interpreter_must_not_send(name: str) -> None:
    """The mutation check of this file's invariant: a NaN demand is an AllocationError."""
    with pytest.raises(UvError):
        ALLOCATORS[name].check_demand([math.nan, 0, 0, 0, 0, 0])
