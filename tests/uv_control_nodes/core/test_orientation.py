"""Tests of the orientation controller core: axes, redesign, set points, limits, status."""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Iterator

import numpy as np
import pytest
from numpy.testing import assert_allclose

from uv_control_nodes.core.axis_model import DesignError
from uv_control_nodes.core.design import PoleSpec
from uv_control_nodes.core.measurement import BodyController, Measurement
from uv_control_nodes.core.orientation import OrientationController, OrientationSettings
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.vehicle import load_vehicle

MDL6_POLES = PoleSpec(0.7, 0.6, 1.0)
RCV_POLES = PoleSpec(1.0, 0.6, 3.0)


def _controller(vehicle: str = "mdl6", **settings: object) -> OrientationController:
    poles = MDL6_POLES if vehicle == "mdl6" else RCV_POLES
    options: dict[str, object] = {"poles": poles, **settings}
    return OrientationController(
        Allocator(load_vehicle(vehicle)),
        OrientationSettings(**options),  # type: ignore[arg-type]
    )


def _m(euler: tuple[float, float, float] = (0.0, 0.0, 0.0), rates: tuple[float, ...] = (0.0,) * 3,
       t: float = 0.0) -> Measurement:  # fmt: skip
    return Measurement(t, np.array(euler, dtype=float), np.array(rates, dtype=float), 10.0)


def test_is_a_body_controller() -> None:
    """It has the contract's shape: sample_time, update -> 6 wrench, status."""
    c: BodyController = _controller()
    assert c.sample_time == pytest.approx(0.05)
    assert c.update(_m()).shape == (6,)
    assert c.status().name == "orientation"


@pytest.mark.parametrize(
    ("vehicle", "axes"), [("mdl6", ("roll", "pitch", "yaw")), ("rcv150", ("yaw",))]
)
def test_active_axes_are_the_actuated_rotations(vehicle: str, axes: tuple[str, ...]) -> None:
    """mdl6 controls roll, pitch and yaw; the RCV-150 yaw only (pitch, roll gravity-stabilised)."""
    c = _controller(vehicle)
    assert c.active_axes == axes
    c.set_setpoint([0.0, 0.0, 0.5])
    demand = c.update(_m())
    assert np.all(demand[:3] == 0.0)
    if vehicle == "rcv150":
        assert demand[3] == 0.0
        assert demand[4] == 0.0
        assert demand[5] != 0.0


def test_model_of_each_axis() -> None:
    """T from the thrusters' lag, J with added inertia, C from drag, K2 from the attitude."""
    c = _controller("rcv150", damping_floor=5.0)
    c.update(_m(rates=(0.0, 0.0, 0.4)))
    model = c.status().model["yaw"]
    assert model["T"] == pytest.approx(0.3)
    assert model["J"] == pytest.approx(107.879)
    assert model["C"] == pytest.approx(2.0 * 203.373 * 0.4)  # linearised quadratic drag
    m6 = _controller("mdl6")
    m6.update(_m(euler=(0.2, 0.3, 0.0)))
    models = m6.status().model
    assert models["roll"]["C"] == pytest.approx(24.0)  # linear drag, no quadratic
    assert models["pitch"]["K2"] == pytest.approx(math.cos(0.2))
    assert models["yaw"]["K2"] == pytest.approx(math.cos(0.2) / math.cos(0.3))


def test_sample_time_below_30_ms_refused() -> None:
    """The report's rule: SMALL SAMPLE TIME."""
    with pytest.raises(DesignError, match="SMALL SAMPLE TIME"):
        _controller(sample_time=0.02)


def test_redesign_triggers_on_a_model_change_beyond_the_threshold() -> None:
    """A change of C or K2 beyond the threshold redesigns; below it, nothing is recomputed."""
    c = _controller("rcv150", redesign_threshold=0.1, damping_floor=5.0)
    c.update(_m(rates=(0.0, 0.0, 0.1)))  # C = 40.7
    first = c.designs()["yaw"]
    c.update(_m(rates=(0.0, 0.0, 0.105)))  # +5 %: below the threshold
    assert c.redesigns == 0
    assert c.designs()["yaw"] is first
    c.update(_m(rates=(0.0, 0.0, 0.2)))  # +100 %
    assert c.redesigns == 1
    new = c.designs()["yaw"]
    assert pytest.approx(2.0 * 203.373 * 0.2) == new.model.C
    # The defining property at the new operating point: the closed loop has the placed poles.
    eig = np.sort_complex(np.linalg.eigvals(new.Ad - np.outer(new.Bd, new.K)))
    assert_allclose(eig, np.sort_complex(first.poles), atol=1e-9)
    m6 = _controller("mdl6", redesign_threshold=0.05)
    m6.update(_m())
    m6.update(_m(euler=(0.0, math.radians(25.0), 0.0)))  # yaw gain 1/cos(25 deg): +10 %
    assert m6.redesigns == 1
    assert pytest.approx(1.0 / math.cos(math.radians(25.0))) == m6.designs()["yaw"].model.K2


def test_fixed_design_never_redesigns_and_is_the_nominal_one() -> None:
    """redesign=False keeps the design of the nominal point (level, at rest)."""
    c = _controller("rcv150", redesign=False, damping_floor=5.0)
    for k in range(20):
        c.update(_m(rates=(0.0, 0.0, 0.05 * k), t=0.05 * k))
    assert c.redesigns == 0
    assert c.status().model["yaw"]["C"] == pytest.approx(5.0)


def test_refused_setpoint_keeps_the_last_good_one() -> None:
    """NaN/Inf or out of range is refused with the axis and value named; the last good stays."""
    c = _controller()
    assert c.set_setpoint([0.1, 0.2, 0.3]) == ""
    good = c.setpoint
    for bad, match in (
        ([0.1, math.nan, 0.3], "pitch must be finite"),
        ([math.inf, 0.0, 0.0], "roll must be finite"),
        ([0.0, 2.0, 0.0], r"pitch 2\.0 rad \(114\.6 deg\) is beyond"),
        ([0.0, 0.0, 7.0], r"yaw 7\.0 rad"),
        ([0.0, 0.0], "3 numbers"),
        ("abc", "3 numbers"),
    ):
        reason = c.set_setpoint(bad)
        assert reason, bad
        assert pytest.approx(good) == c.setpoint
        c.update(_m())
        status = c.status()
        assert status.reason == reason
        assert re.search(match, reason), reason
        assert status.setpoint == pytest.approx(tuple(good))
    assert c.set_setpoint([0.0, 0.0, 0.0]) == ""
    assert c.status().reason == ""


def test_rcv150_ignores_the_range_of_unactuated_axes() -> None:
    """Pitch and roll are not controlled on the RCV-150: only finiteness is required there."""
    c = _controller("rcv150")
    assert c.set_setpoint([0.0, 2.0, 0.5]) == ""
    assert "finite" in c.set_setpoint([0.0, math.nan, 0.5])
    assert c.status().setpoint == (0.5,)


@pytest.mark.parametrize("vehicle", ["mdl6", "rcv150"])
def test_saturation_limits_respected(vehicle: str) -> None:
    """A huge step is limited to the allocator's max_wrench and flagged; no windup after."""
    alloc = Allocator(load_vehicle(vehicle))
    c = _controller(vehicle, poles=PoleSpec(3.0, 0.7, 6.0))
    c.update(_m())
    c.set_setpoint([0.0, 0.0, math.radians(170.0)])
    if vehicle == "mdl6":
        c.set_setpoint([math.radians(60.0), math.radians(-60.0), math.radians(170.0)])
    saturated = False
    for k in range(40):
        demand = c.update(_m(euler=(0.0, 0.0, 0.0), t=0.05 * k))
        assert np.all(np.abs(demand) <= alloc.max_wrench * (1.0 + 1e-12)), demand
        saturated = saturated or c.status().saturated
    assert saturated


def test_overruns_are_counted_with_the_injected_clock() -> None:
    """An update whose wall time exceeds the sample time counts as an overrun."""
    ticks: Iterator[float] = iter([0.0, 0.01, 1.0, 1.2, 2.0, 2.01])
    c = OrientationController(
        Allocator(load_vehicle("mdl6")),
        OrientationSettings(poles=MDL6_POLES),
        clock=lambda: next(ticks),
    )
    c.update(_m())  # 10 ms
    c.update(_m())  # 200 ms > 50 ms
    c.update(_m())  # 10 ms
    assert c.overruns == 1
    assert c.status().overruns == 1


def test_status_contents() -> None:
    """Poles as [re, im] pairs, gains, models, counts, saturation and the set point in use."""
    c = _controller()
    c.set_setpoint([0.1, 0.2, 0.3])
    c.update(_m())
    s = c.status()
    assert s.name == "orientation"
    assert s.active_axes == ("roll", "pitch", "yaw")
    assert s.setpoint == pytest.approx((0.1, 0.2, 0.3))
    h = 0.05
    wd = 0.7 * math.sqrt(1.0 - 0.36)
    placed = [math.exp(-0.6 * 0.7 * h) * math.cos(wd * h), math.exp(-1.0 * h)]
    for axis in s.active_axes:
        pairs = s.poles[axis]
        assert len(pairs) == 3
        assert all(len(p) == 2 for p in pairs)
        assert pairs[0][0] == pytest.approx(placed[0])
        assert pairs[2] == pytest.approx([placed[1], 0.0])
        assert len(s.gains[axis]) == 3
        assert set(s.model[axis]) == {"K1", "T", "K2", "J", "C"}
    assert s.redesigns == 0
    assert s.overruns == 0
    assert s.reason == ""


def test_holds_the_first_attitude_without_a_setpoint() -> None:
    """No set point: the first measured attitude is held (no jump at switch-on)."""
    c = _controller()
    demand = c.update(_m(euler=(0.1, -0.2, 1.0)))
    assert c.setpoint == pytest.approx([0.1, -0.2, 1.0])
    assert_allclose(demand, 0.0, atol=1e-12)


def test_non_finite_measurement_refused() -> None:
    """A NaN attitude is a DesignError, not a NaN demand."""
    c = _controller()
    with pytest.raises(DesignError, match="finite"):
        c.update(_m(euler=(0.0, math.nan, 0.0)))


@pytest.mark.parametrize(("phi", "theta"), [(0.3, 0.5), (-0.7, 0.2), (1.2, -1.0)])
def test_decoupled_moments_drive_each_euler_angle_alone(phi: float, theta: float) -> None:
    """The body moments for per-axis commands u give Euler accelerations T(Theta) J^-1 tau =
    diag(T) u / J (no rate term): each angle sees its own command through its design gain K2."""
    vehicle = dataclasses.replace(load_vehicle("mdl6"), inertia=np.diag([3.0, 4.0, 6.0]))
    c = OrientationController(
        Allocator(vehicle), OrientationSettings(poles=MDL6_POLES, rate_compensation=False)
    )
    u = np.array([1.0, -2.0, 3.0])
    tau = np.array(c._decoupled(list(u), phi, theta))
    # DESIGN §3: Theta_dot = T(Theta) nu2; with nu2_dot = J^-1 tau the Euler accelerations are
    # T J^-1 tau. The axis models' K2 are T's diagonal (1, cos phi, cos phi / cos theta).
    sf, cf, tt, ct = math.sin(phi), math.cos(phi), math.tan(theta), math.cos(theta)
    t_mat = np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])
    j = np.array([3.0, 4.0, 6.0]) + vehicle.added_mass[3:]
    assert_allclose(t_mat @ (tau / j), np.diag(t_mat) * u / j, rtol=1e-12, atol=1e-15)


def test_bad_settings_refused() -> None:
    """Threshold, floor and damping choice are checked."""
    with pytest.raises(DesignError, match="redesign_threshold"):
        OrientationSettings(redesign_threshold=0.0)
    with pytest.raises(DesignError, match="damping_floor"):
        OrientationSettings(damping_floor=-1.0)
    with pytest.raises(DesignError, match="damping"):
        OrientationSettings(damping="cubic")
