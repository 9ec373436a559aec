"""Tests of the thruster allocation: the defining properties on each vehicle."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from numpy.testing import assert_allclose

from uv_sim_node.core.allocation import (
    AXIS_NAMES,
    Allocation,
    AllocationError,
    Allocator,
    exclusive_with_orientation,
)
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import (
    SteeringSpec,
    ThrusterSpec,
    VehicleParams,
    load_vehicle,
    shipped_vehicles,
)

X, Y, Z, K, M, N = range(6)

# Tolerances: wrenches are O(1e3) N, so 1e-9 relative is round-off of a few products.
RTOL = 1e-9
ATOL = 1e-9


def _thruster(
    name: str,
    position: tuple[float, float, float],
    direction: tuple[float, float, float],
    forward: float,
    reverse: float,
    steering: SteeringSpec | None = None,
) -> ThrusterSpec:
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    r = np.asarray(position, dtype=np.float64)
    w = np.concatenate([d, np.cross(r, d)])
    return ThrusterSpec(
        name=name,
        position=position,
        direction=(float(d[0]), float(d[1]), float(d[2])),
        unit_wrench=(float(w[0]), float(w[1]), float(w[2]), float(w[3]), float(w[4]), float(w[5])),
        max_forward=forward,
        max_reverse=reverse,
        time_constant=0.5,
        steering=steering,
    )


def _moment_actuator(name: str, axis: int, limit: float) -> ThrusterSpec:
    w = [0.0] * 6
    w[axis] = 1.0
    return ThrusterSpec(
        name=name,
        position=(0.0, 0.0, 0.0),
        direction=(0.0, 0.0, 0.0),
        unit_wrench=(w[0], w[1], w[2], w[3], w[4], w[5]),
        max_forward=limit,
        max_reverse=limit,
        time_constant=2.0,
    )


def _vehicle(name: str, thrusters: list[ThrusterSpec]) -> VehicleParams:
    zero = np.zeros(3)
    return VehicleParams(
        name=name,
        mass=100.0,
        buoyancy=981.0,
        r_g=zero,
        r_b=zero,
        inertia=np.eye(3),
        drag_quadratic=np.ones(6),
        drag_linear=np.zeros(6),
        added_mass=np.zeros(6),
        thrusters=tuple(thrusters),
    )


def rcv150_like() -> VehicleParams:
    """RCV-150 layout: two aft longitudinal thrusters, two 45-deg vertrans on the upper plane."""
    s = math.sqrt(0.5)
    return _vehicle(
        "rcv150_like",
        [
            # Reverse weaker than forward (2 kn vs 1.5 kn), as the report's speeds imply.
            _thruster("aft_port", (-0.6, -0.35, 0.1), (1.0, 0.0, 0.0), 1400.0, 780.0),
            _thruster("aft_starboard", (-0.6, 0.35, 0.1), (1.0, 0.0, 0.0), 1400.0, 780.0),
            _thruster("vertrans_port", (0.0, -0.55, -0.4), (0.0, s, s), 700.0, 500.0),
            _thruster("vertrans_starboard", (0.0, 0.55, -0.4), (0.0, -s, s), 700.0, 500.0),
        ],
    )


ALVIN_STERN_X = -3.2  # m, stern prop aft of the origin


def alvin_like() -> VehicleParams:
    """ALVIN layout: a stern prop steered +-25 deg about body z, two vertical side props."""
    steering = SteeringSpec((0.0, 0.0, 1.0), math.radians(25.0), math.radians(10.0), 0.2)
    return _vehicle(
        "alvin_like",
        [
            _thruster("stern", (ALVIN_STERN_X, 0.0, 0.2), (1.0, 0.0, 0.0), 356.0, 356.0, steering),
            _thruster("control_port", (0.0, -1.3, 0.0), (0.0, 0.0, 1.0), 289.0, 289.0),
            _thruster("control_starboard", (0.0, 1.3, 0.0), (0.0, 0.0, 1.0), 289.0, 289.0),
        ],
    )


def mdl6_like() -> VehicleParams:
    """MDL6: idealised moment actuators on K, M, N."""
    return _vehicle(
        "mdl6_like",
        [
            _moment_actuator("k", K, 50.0),
            _moment_actuator("m", M, 50.0),
            _moment_actuator("n", N, 50.0),
        ],
    )


BUILDERS: dict[str, Callable[[], VehicleParams]] = {
    "rcv150_like": rcv150_like,
    "alvin_like": alvin_like,
    "mdl6_like": mdl6_like,
}

SHIPPED = ("mdl6", "rcv150", "alvin")


def _shipped(name: str) -> VehicleParams:
    """The shipped vehicle; a missing or renamed file is a ConfigError, a failure, not a skip."""
    return load_vehicle(name)


def test_the_shipped_vehicles_are_the_ones_tested() -> None:
    """Every vehicle file that ships is among SHIPPED and every one of SHIPPED ships."""
    assert sorted(SHIPPED) == shipped_vehicles()


def _params(source: str) -> VehicleParams:
    kind, _, name = source.partition(":")
    return BUILDERS[name]() if kind == "built" else _shipped(name)


ALL_SOURCES = [f"built:{n}" for n in BUILDERS] + [f"shipped:{n}" for n in SHIPPED]


def _rotated_direction(spec: ThrusterSpec, angle: float) -> FloatArray:
    """Rodrigues rotation of the thrust direction about the steering axis."""
    assert spec.steering is not None
    k = np.asarray(spec.steering.axis, dtype=np.float64)
    k = k / np.linalg.norm(k)
    u = np.asarray(spec.direction, dtype=np.float64)
    c, s = math.cos(angle), math.sin(angle)
    return u * c + np.cross(k, u) * s + k * float(k @ u) * (1.0 - c)


def _body_wrench(params: VehicleParams, alloc: Allocation) -> FloatArray:
    """Wrench of the commanded thrusts from the geometry, independently of the allocator."""
    total = np.zeros(6)
    for spec, thrust, angle in zip(params.thrusters, alloc.thrust, alloc.angle, strict=True):
        if spec.steering is None:
            assert angle == 0.0
            total += thrust * np.asarray(spec.unit_wrench)
        else:
            u = _rotated_direction(spec, float(angle))
            r = np.asarray(spec.position, dtype=np.float64)
            total += thrust * np.concatenate([u, np.cross(r, u)])
    return total


def _assert_within_limits(params: VehicleParams, alloc: Allocation) -> None:
    for spec, thrust in zip(params.thrusters, alloc.thrust, strict=True):
        assert -spec.max_reverse * (1 + 1e-12) <= thrust <= spec.max_forward * (1 + 1e-12), (
            spec.name,
            thrust,
        )
    for spec, angle in zip(params.thrusters, alloc.angle, strict=True):
        limit = spec.steering.max_angle if spec.steering is not None else 0.0
        assert abs(angle) <= limit + 1e-12, (spec.name, angle)


def _demands(allocator: Allocator, fraction: float, count: int) -> list[FloatArray]:
    """Seeded demands of ``fraction`` x max_wrench per actuated axis, junk on the others.

    A steered vehicle gets full positive surge and a tenth of the yaw, so that the steering angle
    stays small (the clamp has its own test).
    """
    rng = np.random.default_rng(20_240_601)
    steered = any(t.steering is not None for t in allocator.params.thrusters)
    out = []
    for _ in range(count):
        d = rng.uniform(-1.0, 1.0, 6) * 100.0
        for axis in allocator.actuated_axes:
            d[axis] = fraction * allocator.max_wrench[axis] * rng.uniform(-1.0, 1.0)
        if steered:
            # tan(angle) = (N / arm) / X <= 0.1 sin(25 deg): a few degrees.
            d[X] = fraction * allocator.max_wrench[X]
            d[N] *= 0.1
        out.append(d)
    return out


def _actuated(allocator: Allocator, wrench: FloatArray) -> FloatArray:
    return np.asarray(wrench)[list(allocator.actuated_axes)]


@pytest.mark.parametrize(
    ("builder", "axes"),
    [
        (rcv150_like, (X, Y, Z, N)),
        (mdl6_like, (K, M, N)),
        # Stern prop: X and (steered) N; side props: Z and, by their difference, K.
        (alvin_like, (X, Z, K, N)),
    ],
)
def test_actuated_axes(builder: Callable[[], VehicleParams], axes: tuple[int, ...]) -> None:
    """The actuated axes follow from the independent rows of B."""
    assert Allocator(builder()).actuated_axes == axes


@pytest.mark.parametrize("source", ALL_SOURCES)
def test_feasible_demand_is_achieved(source: str) -> None:
    """Within the limits the thrusters produce exactly the demand on the actuated axes."""
    params = _params(source)
    allocator = Allocator(params)
    for demand in _demands(allocator, fraction=0.1, count=20):
        alloc = allocator.allocate(demand)
        assert not alloc.saturated
        assert not alloc.angle_limited
        assert alloc.scale == 1.0
        wrench = _body_wrench(params, alloc)
        size = float(np.abs(demand).max())
        assert_allclose(alloc.achieved, wrench, rtol=RTOL, atol=ATOL * size)
        assert_allclose(
            _actuated(allocator, wrench),
            _actuated(allocator, demand),
            rtol=RTOL,
            atol=ATOL * size,
        )
        _assert_within_limits(params, alloc)


@pytest.mark.parametrize("source", ALL_SOURCES)
def test_saturated_demand_keeps_direction(source: str) -> None:
    """Beyond the limits the achieved wrench is the demand scaled by one factor < 1."""
    params = _params(source)
    allocator = Allocator(params)
    for demand in _demands(allocator, fraction=1.0, count=20):
        big = 5.0 * demand
        alloc = allocator.allocate(big)
        assert not alloc.angle_limited
        assert alloc.saturated
        assert 0.0 < alloc.scale < 1.0
        size = float(np.abs(big).max())
        assert_allclose(
            _actuated(allocator, alloc.achieved),
            alloc.scale * _actuated(allocator, big),
            rtol=1e-9,
            atol=1e-9 * size,
        )
        assert_allclose(alloc.achieved, _body_wrench(params, alloc), rtol=RTOL, atol=ATOL * size)
        _assert_within_limits(params, alloc)
        # The scale is the tightest thruster's: that one sits exactly at its limit.
        usage = [
            t / s.max_forward if t > 0 else -t / max(s.max_reverse, 1e-300)
            for s, t in zip(params.thrusters, alloc.thrust, strict=True)
        ]
        assert_allclose(max(usage), 1.0, rtol=1e-12)


def test_asymmetric_limits_rcv150_surge() -> None:
    """Full surge uses the forward limit ahead and the weaker reverse limit astern."""
    allocator = Allocator(rcv150_like())
    ahead = allocator.allocate([1e5, 0, 0, 0, 0, 0])
    astern = allocator.allocate([-1e5, 0, 0, 0, 0, 0])
    assert_allclose(ahead.thrust, [1400.0, 1400.0, 0.0, 0.0], atol=1e-9)
    assert_allclose(astern.thrust, [-780.0, -780.0, 0.0, 0.0], atol=1e-9)
    assert_allclose(ahead.achieved[X], 2800.0, rtol=1e-12)
    assert_allclose(astern.achieved[X], -1560.0, rtol=1e-12)
    assert_allclose(allocator.max_wrench[X], 2800.0, rtol=1e-12)


@pytest.mark.parametrize("source", ALL_SOURCES)
def test_max_wrench_is_reached_alone(source: str) -> None:
    """A demand far beyond max_wrench on one axis reaches max_wrench there, in one direction."""
    allocator = Allocator(_params(source))
    for axis in range(6):
        reached = []
        for sign in (1.0, -1.0):
            demand = np.zeros(6)
            demand[axis] = sign * 1e9
            reached.append(abs(float(allocator.allocate(demand).achieved[axis])))
        if axis in allocator.actuated_axes:
            assert_allclose(max(reached), allocator.max_wrench[axis], rtol=1e-9)
            assert allocator.max_wrench[axis] > 0.0
        else:
            assert allocator.max_wrench[axis] == 0.0


@pytest.mark.parametrize("source", ALL_SOURCES)
@pytest.mark.parametrize("axis", range(6))
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_demand_raises(source: str, axis: int, bad: float) -> None:
    """NaN or Inf on any axis raises an AllocationError naming that axis; nothing is returned."""
    allocator = Allocator(_params(source))
    demand = np.full(6, 10.0)
    demand[axis] = bad
    with pytest.raises(AllocationError, match=rf"demand\[{axis}\] \({AXIS_NAMES[axis]}\)"):
        allocator.allocate(demand)
    with pytest.raises(AllocationError, match="must be finite"):
        allocator.allocate(demand.tolist())


@pytest.mark.parametrize(
    "demand",
    [[1.0] * 5, [1.0] * 7, [[1.0] * 6], "abcdef", [1, 2, 3, "x", 5, 6], None],
)
def test_malformed_demand_raises(demand: object) -> None:
    """A demand that is not six numbers raises an AllocationError."""
    with pytest.raises(AllocationError, match="must be 6 numbers"):
        Allocator(rcv150_like()).allocate(demand)


@pytest.mark.parametrize("source", ALL_SOURCES)
@pytest.mark.parametrize("huge", [1e300, -1.7e308, 1e151, 1e149])
def test_huge_demand_stays_finite_and_within_limits(source: str, huge: float) -> None:
    """A finite but enormous demand saturates cleanly: finite thrusts, no overflow."""
    params = _params(source)
    allocator = Allocator(params)
    for axis in range(6):
        demand = np.full(6, 1.0)
        demand[axis] = huge
        alloc = allocator.allocate(demand)
        assert np.isfinite(alloc.thrust).all()
        assert np.isfinite(alloc.angle).all()
        assert np.isfinite(alloc.achieved).all()
        assert 0.0 <= alloc.scale <= 1.0
        _assert_within_limits(params, alloc)


def test_rcv150_sum_and_difference() -> None:
    """RCV-150: aft sum is surge, aft difference yaw; vertrans sum heave, difference sway."""
    allocator = Allocator(rcv150_like())
    surge = allocator.allocate([500.0, 0, 0, 0, 0, 0]).thrust
    yaw = allocator.allocate([0, 0, 0, 0, 0, 100.0]).thrust
    heave = allocator.allocate([0, 0, 300.0, 0, 0, 0]).thrust
    sway = allocator.allocate([0, 200.0, 0, 0, 0, 0]).thrust
    assert_allclose(surge, [250.0, 250.0, 0.0, 0.0], atol=1e-9)
    # N = -y T per aft thruster, y = -+0.35 m: T_port - T_starboard = N / 0.35.
    assert_allclose(yaw, [100.0 / 0.7, -100.0 / 0.7, 0.0, 0.0], atol=1e-9)
    # Vertrans at 45 deg: each gives Z = T / sqrt(2) and Y = +-T / sqrt(2).
    assert_allclose(heave, [0.0, 0.0, 150.0 * math.sqrt(2), 150.0 * math.sqrt(2)], atol=1e-9)
    assert_allclose(sway, [0.0, 0.0, 100.0 * math.sqrt(2), -100.0 * math.sqrt(2)], atol=1e-9)


def test_rcv150_roll_and_pitch_are_ignored() -> None:
    """RCV-150: a roll or pitch demand alone moves no thruster; the side effects are reported."""
    allocator = Allocator(rcv150_like())
    alloc = allocator.allocate([0, 0, 0, 40.0, -30.0, 0])
    assert_allclose(alloc.thrust, np.zeros(4), atol=0.0)
    surge = allocator.allocate([500.0, 0, 0, 0, 0, 0])
    # The aft thrusters sit 0.1 m below the origin: surge pitches the nose up by X * z.
    assert_allclose(surge.achieved[M], 500.0 * 0.1, rtol=1e-12)


def test_alvin_stern_prop_serves_surge_and_yaw() -> None:
    """ALVIN: X = T cos(d) and N = x_s T sin(d); the sway T sin(d) is reported, not hidden."""
    allocator = Allocator(alvin_like())
    demand = np.array([200.0, 0.0, 80.0, 0.0, 0.0, 60.0])
    alloc = allocator.allocate(demand)
    thrust, angle = float(alloc.thrust[0]), float(alloc.angle[0])
    expected_angle = math.atan2(60.0 / ALVIN_STERN_X, 200.0)
    assert_allclose(angle, expected_angle, rtol=1e-12)
    assert_allclose(thrust, math.hypot(200.0, 60.0 / ALVIN_STERN_X), rtol=1e-12)
    assert_allclose(alloc.achieved[Y], thrust * math.sin(angle), rtol=1e-12)
    assert_allclose(alloc.achieved[[X, Z, K, N]], demand[[X, Z, K, N]], rtol=1e-12, atol=1e-12)
    # Heave from the control props' sum; their difference cancels the stern prop's roll
    # moment (it sits 0.2 m below the origin), which is why K above is exactly zero.
    assert_allclose(alloc.thrust[1] + alloc.thrust[2], 80.0, rtol=1e-12)
    assert alloc.thrust[1] != alloc.thrust[2]


def test_alvin_reverse_steers_the_other_way() -> None:
    """ALVIN astern: negative thrust, and the same yaw needs the opposite angle."""
    allocator = Allocator(alvin_like())
    ahead = allocator.allocate([200.0, 0, 0, 0, 0, 60.0])
    astern = allocator.allocate([-200.0, 0, 0, 0, 0, 60.0])
    assert astern.thrust[0] < 0.0
    assert_allclose(astern.angle[0], -ahead.angle[0], rtol=1e-12)
    assert_allclose(astern.achieved[[X, N]], [-200.0, 60.0], rtol=1e-12)


def test_alvin_angle_clamps_and_props_still_hold_heave_and_roll() -> None:
    """ALVIN: pure yaw needs 90 deg; the angle clamps at 25 deg, heave and roll stay exact."""
    params = alvin_like()
    allocator = Allocator(params)
    demand = np.array([0.0, 0.0, 50.0, 0.0, 0.0, 100.0])
    alloc = allocator.allocate(demand)
    assert alloc.angle_limited
    assert_allclose(abs(alloc.angle[0]), math.radians(25.0), rtol=1e-12)
    # Yaw is produced in the demanded sense, with surge as the side effect.
    assert alloc.achieved[N] > 0.0
    assert alloc.achieved[X] > 0.0
    assert_allclose(alloc.achieved[[Z, K]], [50.0, 0.0], atol=1e-9)
    assert_allclose(alloc.achieved, _body_wrench(params, alloc), rtol=RTOL, atol=1e-9)
    _assert_within_limits(params, alloc)


def test_mdl6_is_direct() -> None:
    """MDL6: each moment actuator takes its own axis' demand; forces are ignored."""
    alloc = Allocator(mdl6_like()).allocate([9.0, 9.0, 9.0, 5.0, -3.0, 40.0])
    assert_allclose(alloc.thrust, [5.0, -3.0, 40.0], rtol=1e-12)
    assert_allclose(alloc.achieved, [0.0, 0.0, 0.0, 5.0, -3.0, 40.0], rtol=1e-12)


def test_allocation_arrays_are_read_only() -> None:
    """The arrays of an Allocation cannot be changed by whoever receives it."""
    alloc = Allocator(alvin_like()).allocate([100.0, 0, 0, 0, 0, 10.0])
    for array in (alloc.thrust, alloc.angle, alloc.achieved):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 1.0


def test_zero_allocation() -> None:
    """zero() stops every thruster and centres the steering."""
    alloc = Allocator(alvin_like()).zero()
    assert_allclose(alloc.thrust, np.zeros(3), atol=0.0)
    assert_allclose(alloc.angle, np.zeros(3), atol=0.0)
    assert_allclose(alloc.achieved, np.zeros(6), atol=0.0)
    assert not alloc.saturated


def test_no_thrusters_is_a_config_error() -> None:
    """A vehicle without thrusters cannot be allocated to."""
    with pytest.raises(ConfigError, match="thrusters"):
        Allocator(_vehicle("empty", []))


def test_bad_limit_is_a_config_error() -> None:
    """A non-positive forward limit is named by field."""
    spec = _thruster("t", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 0.0, 1.0)
    with pytest.raises(ConfigError, match=r"thrusters\[0\]\.max_forward"):
        Allocator(_vehicle("bad", [spec]))


def test_oblique_steering_axis_is_a_config_error() -> None:
    """A steering axis not perpendicular to the thrust direction is refused."""
    steering = SteeringSpec((1.0, 0.0, 1.0), 0.4, 0.2, 0.2)
    spec = _thruster("t", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 10.0, 10.0, steering)
    with pytest.raises(ConfigError, match=r"thrusters\[0\]\.steering\.axis"):
        Allocator(_vehicle("bad", [spec]))


def test_trainable_props_stay_vertical_by_default() -> None:
    """Steering that is not needed as a rudder is held at zero angle (ALVIN's control props)."""
    base = alvin_like()
    train = SteeringSpec((0.0, 1.0, 0.0), math.radians(89.0), 0.5, 0.2)
    props = [
        _thruster(t.name, t.position, t.direction, t.max_forward, t.max_reverse, train)
        for t in base.thrusters[1:]
    ]
    params = _vehicle("alvin_trainable", [base.thrusters[0], *props])
    allocator = Allocator(params)
    assert allocator.actuated_axes == (X, Z, K, N)
    alloc = allocator.allocate([200.0, 0.0, 80.0, 0.0, 0.0, 60.0])
    assert alloc.angle[0] != 0.0
    assert_allclose(alloc.angle[1:], [0.0, 0.0], atol=0.0)
    # Asked for, the training is used: sway, and pitch (props share surge with the stern prop,
    # which sits 0.2 m low), become axes.
    trained = Allocator(params, steered=["stern", "control_port", "control_starboard"])
    assert trained.actuated_axes == (X, Y, Z, K, M, N)


def test_steered_names_an_unsteered_thruster() -> None:
    """``steered`` must name thrusters that have steering."""
    with pytest.raises(ConfigError, match="steered"):
        Allocator(alvin_like(), steered=["control_port"])


def test_shipped_rcv150_sum_and_difference() -> None:
    """Shipped RCV-150: surge/yaw on the aft pair only, heave/sway on the vertrans only."""
    allocator = Allocator(_shipped("rcv150"))
    assert allocator.actuated_axes == (X, Y, Z, N)
    surge = allocator.allocate([500.0, 0, 0, 0, 0, 0]).thrust
    yaw = allocator.allocate([0, 0, 0, 0, 0, 100.0]).thrust
    heave = allocator.allocate([0, 0, 300.0, 0, 0, 0]).thrust
    sway = allocator.allocate([0, 200.0, 0, 0, 0, 0]).thrust
    assert_allclose(surge[:2], [250.0, 250.0], rtol=1e-12)
    assert_allclose(yaw[0], -yaw[1], rtol=1e-12)
    assert_allclose(heave[2], heave[3], rtol=1e-12)
    assert_allclose(sway[2], -sway[3], rtol=1e-12)
    for pair_zero in (surge[2:], yaw[2:], heave[:2], sway[:2]):
        assert_allclose(pair_zero, [0.0, 0.0], atol=1e-12)


def test_shipped_alvin_uses_the_stern_as_rudder() -> None:
    """Shipped ALVIN: stern prop steers, control props stay vertical, sway is a side effect."""
    allocator = Allocator(_shipped("alvin"))
    assert allocator.actuated_axes == (X, Z, K, N)
    alloc = allocator.allocate([200.0, 0.0, 80.0, 0.0, 0.0, 60.0])
    assert alloc.angle[0] != 0.0
    assert_allclose(alloc.angle[1:], [0.0, 0.0], atol=0.0)
    assert alloc.achieved[Y] != 0.0


def test_shipped_mdl6_is_fully_actuated() -> None:
    """Shipped MDL6: every axis has its own idealised actuator, thrust equals demand."""
    allocator = Allocator(_shipped("mdl6"))
    assert allocator.actuated_axes == (X, Y, Z, K, M, N)
    demand = np.array([1.0, -2.0, 3.0, 10.0, -20.0, 30.0])
    alloc = allocator.allocate(demand)
    assert_allclose(alloc.achieved, demand, rtol=1e-12)


def test_exclusive_with_orientation() -> None:
    """RCV-150: yaw and surge share the aft thrusters; MDL6: one actuator per axis."""
    assert exclusive_with_orientation(load_vehicle("rcv150"))
    assert not exclusive_with_orientation(load_vehicle("mdl6"))
