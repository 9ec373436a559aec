"""Tests of the Euler-angle kinematics: R(Theta), T(Theta), skew, quaternions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from tests.fresh_python import fresh_python
from uv_sim_node.core.errors import ModelError
from uv_sim_node.core.kinematics import (
    COS_PITCH_MIN,
    euler_rate_matrix,
    euler_to_quaternion,
    quaternion_to_euler,
    rotation_matrix,
    skew,
    wrap_angle,
)

# Closed-form identities hold to float rounding.
TOL = 1e-12

ANGLES = [
    (0.0, 0.0, 0.0),
    (0.3, -0.2, 1.1),
    (-2.5, 1.2, -3.0),
    (1.0, -1.4, 2.9),
]


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("euler", ANGLES)
def test_rotation_is_zyx_composition(euler: tuple[float, float, float]) -> None:
    """R(Theta) equals Rz(psi) Ry(theta) Rx(phi) and is orthonormal with det +1."""
    phi, theta, psi = euler
    rot = rotation_matrix(euler)
    assert_allclose(rot, _rz(psi) @ _ry(theta) @ _rx(phi), atol=TOL)
    assert_allclose(rot.T @ rot, np.eye(3), atol=TOL)
    assert np.linalg.det(rot) == pytest.approx(1.0, abs=TOL)


def test_rotation_turns_body_x_by_yaw_then_pitch() -> None:
    """Pitch 30 deg nose-up points body x up (NED z negative); yaw 90 deg points it east."""
    nose = rotation_matrix([0.0, math.radians(30.0), 0.0]) @ np.array([1.0, 0.0, 0.0])
    assert_allclose(nose, [math.cos(math.radians(30.0)), 0.0, -0.5], atol=TOL)
    east = rotation_matrix([0.0, 0.0, math.pi / 2]) @ np.array([1.0, 0.0, 0.0])
    assert_allclose(east, [0.0, 1.0, 0.0], atol=TOL)


@pytest.mark.parametrize("euler", ANGLES)
def test_euler_rates_match_rotation_derivative(euler: tuple[float, float, float]) -> None:
    """With Theta_dot = T(Theta) omega, dR/dt equals R S(omega) (central difference, 1e-7)."""
    omega = np.array([0.4, -0.7, 0.25])
    e = np.array(euler)
    rates = euler_rate_matrix(e) @ omega
    h = 1e-6
    d_rot = (rotation_matrix(e + h * rates) - rotation_matrix(e - h * rates)) / (2 * h)
    assert_allclose(d_rot, rotation_matrix(e) @ skew(omega), atol=1e-7)


@pytest.mark.parametrize("theta", [math.pi / 2, -math.pi / 2, math.pi / 2 - 1e-4])
def test_euler_rate_matrix_refuses_gimbal_lock(theta: float) -> None:
    """T(Theta) raises ModelError near pitch +-90 deg instead of returning Inf/NaN."""
    assert abs(math.cos(theta)) < COS_PITCH_MIN
    with pytest.raises(ModelError, match="pitch theta"):
        euler_rate_matrix([0.1, theta, 0.2])


def test_euler_rate_matrix_is_finite_just_outside_the_threshold() -> None:
    """Just outside the threshold T(Theta) is returned and finite."""
    theta = math.acos(COS_PITCH_MIN) - 1e-6
    assert np.all(np.isfinite(euler_rate_matrix([0.3, theta, 0.0])))


def test_skew_is_cross_product() -> None:
    """S(a) b equals a x b."""
    a, b = np.array([0.3, -1.2, 2.0]), np.array([-0.7, 0.4, 1.5])
    assert_allclose(skew(a) @ b, np.cross(a, b), atol=TOL)
    assert_allclose(skew(a), -skew(a).T, atol=0.0)


def _quat_to_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


@pytest.mark.parametrize("euler", ANGLES)
def test_quaternion_matches_rotation_and_roundtrips(euler: tuple[float, float, float]) -> None:
    """The [x, y, z, w] quaternion has unit norm, the same rotation as R, and converts back."""
    q = euler_to_quaternion(euler)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=TOL)
    assert_allclose(_quat_to_matrix(q), rotation_matrix(euler), atol=1e-12)
    assert_allclose(quaternion_to_euler(q), euler, atol=1e-9)


def test_quaternion_of_pure_yaw_is_ros_order() -> None:
    """Yaw 90 deg is [0, 0, sin 45, cos 45] in ROS (x, y, z, w) order."""
    s = math.sqrt(0.5)
    assert_allclose(euler_to_quaternion([0.0, 0.0, math.pi / 2]), [0.0, 0.0, s, s], atol=TOL)


def test_zero_quaternion_is_refused() -> None:
    """A zero quaternion has no orientation: ModelError."""
    with pytest.raises(ModelError, match="quaternion"):
        quaternion_to_euler([0.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("angle", "wrapped"),
    [
        (0.0, 0.0),
        (math.pi + 0.1, -math.pi + 0.1),
        (-math.pi - 0.1, math.pi - 0.1),
        (7.0, 7.0 - 2 * math.pi),
    ],
)
def test_wrap_angle(angle: float, wrapped: float) -> None:
    """wrap_angle maps into [-pi, pi) by whole turns."""
    assert wrap_angle(angle) == pytest.approx(wrapped, abs=TOL)


def test_warm_up_compiles_every_kernel_in_a_fresh_process() -> None:
    """warm_up leaves each numba kernel with a compiled signature (loaded, not pending for the
    first message that needs it); a fresh interpreter, so other tests' calls do not count."""
    code = (
        "from uv_sim_node.core import kinematics as k\n"
        "kernels = (k.rotation_entries, k.euler_rate_entries, k.wrap_angle)\n"
        "before = [len(f.signatures) for f in kernels]\n"
        "k.warm_up()\n"
        "print(before, [len(f.signatures) for f in kernels])\n"
    )
    out = fresh_python(code)
    assert out == "[0, 0, 0] [1, 1, 1]", out
