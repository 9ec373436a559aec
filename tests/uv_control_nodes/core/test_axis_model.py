"""Tests of the per-axis design model: coefficients, matrices, validation, operating point."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from uv_control_nodes.core.axis_model import (
    AxisModel,
    DesignError,
    EulerAxis,
    euler_rate_gain,
    linearised_damping,
)
from uv_sim_node.core.errors import UvError

# RCV-150 yaw: J = 107.879 kg m^2, quadratic drag 203.373 N m/(rad/s)^2, thruster lag 0.3 s, the
# aft pair's yaw moment gain K2 = 1 per N m (the command is the moment demand, K1 = 1).
RCV_J = 107.879
RCV_CQ = 203.373
RCV_LAG = 0.3
RCV_FLOOR = 1.0  # N m s/rad, the damping used at rest
# MDL6 (the report's Fortran): inertia 4, linear damping 24, thruster lag TAU = 2 s, gains 1.
MDL6 = AxisModel(K1=1.0, T=2.0, K2=1.0, J=4.0, C=24.0)


def _rcv(rate: float) -> AxisModel:
    return AxisModel(1.0, RCV_LAG, 1.0, RCV_J, linearised_damping(RCV_CQ, rate, RCV_FLOOR))


MODELS = {
    "mdl6": MDL6,
    "rcv_rest": _rcv(0.0),
    "rcv_0.3": _rcv(0.3),
    "rcv_1.0": _rcv(1.0),
    "scaled_negative_gain": AxisModel(2.5, 0.7, -0.4, 12.0, 3.0),
    "no_damping": AxisModel(1.0, 0.5, 1.0, 10.0, 0.0),
}


@pytest.mark.parametrize("model", MODELS.values(), ids=MODELS.keys())
def test_coefficients_expand_the_series_connection(model: AxisModel) -> None:
    """K/(s^3 + B s^2 + A s) is K1 K2 / ((T s + 1)(J s + C) s) with the denominator made monic."""
    den = np.polymul(np.polymul([model.T, 1.0], [model.J, model.C]), [1.0, 0.0])
    lead = den[0]
    assert_allclose(den / lead, [1.0, model.B, model.A, 0.0], rtol=1e-14, atol=0.0)
    assert_allclose(model.K1 * model.K2 / lead, model.K, rtol=1e-14)


@pytest.mark.parametrize("model", MODELS.values(), ids=MODELS.keys())
@pytest.mark.parametrize("s", [0.3j, 1.7 + 0.2j, -0.05 + 4j, 10.0])
def test_state_space_realises_the_transfer_function(model: AxisModel, s: complex) -> None:
    """C (sI - A)^-1 B + D equals K1 K2 / ((T s + 1)(J s + C) s) at sample points."""
    a, b, c, d = model.continuous()
    assert [m.shape for m in (a, b, c, d)] == [(3, 3), (3, 1), (1, 3), (1, 1)]
    g_ss = (c @ np.linalg.solve(s * np.eye(3) - a, b) + d)[0, 0]
    g_tf = model.K1 * model.K2 / ((model.T * s + 1.0) * (model.J * s + model.C) * s)
    assert_allclose(g_ss, g_tf, rtol=1e-12)


@pytest.mark.parametrize("model", MODELS.values(), ids=MODELS.keys())
def test_open_loop_poles_are_the_eigenvalues(model: AxisModel) -> None:
    """open_loop_poles() lists 0, -C/J and -1/T, the eigenvalues of A."""
    a, _, _, _ = model.continuous()
    assert_allclose(
        np.sort(np.linalg.eigvals(a).real), np.sort(model.open_loop_poles()), rtol=1e-9, atol=1e-12
    )


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("T", 0.0, r"T must be > 0 \(got 0\.0\)"),
        ("T", -0.3, r"T must be > 0 \(got -0\.3\)"),
        ("J", 0.0, r"J must be > 0 \(got 0\.0\)"),
        ("C", -1.0, r"C must be >= 0 \(got -1\.0\)"),
        ("K1", math.nan, r"K1 must be finite \(got nan\)"),
        ("K2", math.inf, r"K2 must be finite \(got inf\)"),
        ("J", math.nan, r"J must be finite \(got nan\)"),
        ("T", "0.3", r"T must be a real number \(got '0\.3'\)"),
        ("C", True, r"C must be a real number \(got True\)"),
    ],
)
def test_bad_fields_are_refused_by_name_and_value(field: str, value: object, match: str) -> None:
    """Each out-of-range or non-finite field raises DesignError naming the field and value."""
    fields = {"K1": 1.0, "T": 0.3, "K2": 1.0, "J": 107.879, "C": 1.0, field: value}
    with pytest.raises(DesignError, match=match):
        AxisModel(**fields)  # type: ignore[arg-type]


def test_design_error_is_a_value_error_of_the_project() -> None:
    """DesignError is both a ValueError and a UvError, so shells can catch either."""
    assert issubclass(DesignError, ValueError)
    assert issubclass(DesignError, UvError)


def test_model_is_frozen_and_stores_floats() -> None:
    """Fields cannot be reassigned and numpy or int inputs are stored as floats."""
    model = AxisModel(np.float64(1.0), 2, 1, np.int64(4), 24)  # type: ignore[arg-type]
    assert all(type(getattr(model, f)) is float for f in ("K1", "T", "K2", "J", "C"))
    assert model == MDL6
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.C = 1.0  # type: ignore[misc]


def test_copies_replace_damping_and_scale_gain() -> None:
    """with_damping and with_gain_scale change only their field."""
    assert MDL6.with_damping(3.0) == AxisModel(1.0, 2.0, 1.0, 4.0, 3.0)
    assert MDL6.with_gain_scale(0.5) == AxisModel(1.0, 2.0, 0.5, 4.0, 24.0)
    with pytest.raises(DesignError, match=r"C must be >= 0 \(got -3\.0\)"):
        MDL6.with_damping(-3.0)


@pytest.mark.parametrize("rate", [-1.2, -0.3, 0.05, 0.3, 1.0])
def test_linearised_damping_is_the_slope_of_quadratic_drag(rate: float) -> None:
    """Above the floor, C equals d(c |w| w)/dw at the operating rate (central difference)."""
    step = 1e-6
    drag = lambda w: RCV_CQ * abs(w) * w  # noqa: E731
    slope = (drag(rate + step) - drag(rate - step)) / (2 * step)
    assert_allclose(linearised_damping(RCV_CQ, rate, 0.0), slope, rtol=1e-8)
    assert linearised_damping(RCV_CQ, rate, 0.0) == linearised_damping(RCV_CQ, -rate, 0.0)


def test_linearised_damping_floor_holds_at_rest() -> None:
    """At rest (and for small rates) the floor is used, so C never vanishes."""
    assert linearised_damping(RCV_CQ, 0.0, RCV_FLOOR) == RCV_FLOOR
    assert linearised_damping(RCV_CQ, 1e-4, RCV_FLOOR) == RCV_FLOOR
    assert linearised_damping(RCV_CQ, 0.5, RCV_FLOOR) == 2 * RCV_CQ * 0.5


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((-1.0, 0.2, 1.0), r"c_quadratic must be >= 0 \(got -1\.0\)"),
        ((1.0, math.nan, 1.0), r"rate must be finite \(got nan\)"),
        ((1.0, 0.2, -0.1), r"floor must be >= 0 \(got -0\.1\)"),
    ],
)
def test_linearised_damping_refuses_bad_arguments(
    args: tuple[float, float, float], match: str
) -> None:
    """Negative drag or floor and a non-finite rate are refused by name."""
    with pytest.raises(DesignError, match=match):
        linearised_damping(*args)


def _euler_rate_matrix(phi: float, theta: float) -> np.ndarray:
    """ZYX Euler-angle rates from body rates: [phi, theta, psi]_dot = T(phi, theta) [p, q, r]."""
    sp, cp, tt, ct = math.sin(phi), math.cos(phi), math.tan(theta), math.cos(theta)
    return np.array([[1.0, sp * tt, cp * tt], [0.0, cp, -sp], [0.0, sp / ct, cp / ct]])


ANGLES = [(0.0, 0.0), (0.4, -0.3), (-1.2, 0.9), (math.pi / 2, 0.2), (2.8, -1.4)]


@pytest.mark.parametrize(("phi", "theta"), ANGLES)
@pytest.mark.parametrize(
    ("axis", "index"), [(EulerAxis.ROLL, 0), (EulerAxis.PITCH, 1), (EulerAxis.YAW, 2)]
)
def test_euler_rate_gain_is_the_diagonal_of_the_rate_matrix(
    axis: EulerAxis, index: int, phi: float, theta: float
) -> None:
    """The gain is the rate of the axis' own Euler angle per unit body rate about that axis."""
    expected = _euler_rate_matrix(phi, theta)[index, index]
    assert_allclose(euler_rate_gain(axis, phi, theta), expected, rtol=1e-12, atol=1e-15)
    assert euler_rate_gain(axis.value, phi, theta) == euler_rate_gain(axis, phi, theta)


def test_euler_rate_gain_refuses_gimbal_lock_and_unknown_axes() -> None:
    """Yaw at pitch +-90 deg, an unknown axis name and non-finite angles are refused."""
    with pytest.raises(DesignError, match=r"theta 1\.5707963\d* rad: .*gimbal lock"):
        euler_rate_gain(EulerAxis.YAW, 0.0, math.pi / 2)
    with pytest.raises(DesignError, match=r"axis must be roll, pitch or yaw \(got 'heave'\)"):
        euler_rate_gain("heave", 0.0, 0.0)
    with pytest.raises(DesignError, match=r"phi must be finite \(got nan\)"):
        euler_rate_gain(EulerAxis.PITCH, math.nan, 0.0)
