"""Euler-angle kinematics of a body in NED (DESIGN §2-3): R(Theta), T(Theta), S(a), quaternions.

Angles are zyx Euler angles Theta = [phi, theta, psi] (roll, pitch, yaw, rad): the body is turned
by yaw psi about z, then pitch theta about the new y, then roll phi about the new x (report
ch. 3.3-3.4). Body frame FRD, world frame NED.

The ``*_entries`` functions are the single implementation, compiled with numba so that the
dynamics kernels use exactly the same code; the public functions wrap them for numpy callers.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from uv_sim_node.core.errors import ConfigError, ModelError
from uv_sim_node.core.types import FloatArray

COS_PITCH_MIN = 1e-3
"""|cos(theta)| below this (pitch within ~0.057 deg of +-90 deg) makes T(Theta) singular."""


@njit(cache=True)
def rotation_entries(phi: float, theta: float, psi: float) -> tuple[float, ...]:
    """R = Rz(psi) Ry(theta) Rx(phi), body FRD -> NED, as 9 numbers in row-major order.

    References:
        Report p. 32 (transformation matrix 1-3); Fossen (2011), eq. 2.18.
    """
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return (
        cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf,
        sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf,
        -st, ct * sf, ct * cf,
    )  # fmt: skip


@njit(cache=True)
def euler_rate_entries(phi: float, theta: float) -> tuple[float, ...]:
    """T(Theta) with Theta_dot = T [p, q, r], as 9 numbers in row-major order.

    The caller checks |cos(theta)| >= COS_PITCH_MIN first (this kernel cannot raise).

    References:
        Report p. 32 (transformation matrix 4-6); Fossen (2011), eq. 2.28.
    """
    cf, sf = math.cos(phi), math.sin(phi)
    ct = math.cos(theta)
    tt = math.tan(theta)
    return (
        1.0, sf * tt, cf * tt,
        0.0, cf, -sf,
        0.0, sf / ct, cf / ct,
    )  # fmt: skip


def _euler3(euler: npt.ArrayLike) -> FloatArray:
    e = np.asarray(euler, dtype=np.float64)
    if e.shape != (3,):
        raise ConfigError("euler", "must have shape (3,): [phi, theta, psi], rad", e.shape)
    return e


def rotation_matrix(euler: npt.ArrayLike) -> FloatArray:
    """R(Theta): body FRD to NED rotation, p_dot = R [u, v, w].

    Args:
        euler: [phi, theta, psi], rad.

    Returns:
        3x3 orthonormal matrix, det +1.

    References:
        Report ch. 3.4 and p. 32; Fossen (2011), eq. 2.18.
    """
    e = _euler3(euler)
    entries = rotation_entries(float(e[0]), float(e[1]), float(e[2]))
    return np.array(entries, dtype=np.float64).reshape(3, 3)


def euler_rate_matrix(euler: npt.ArrayLike, cos_min: float = COS_PITCH_MIN) -> FloatArray:
    """T(Theta): Theta_dot = T [p, q, r].

    Args:
        euler: [phi, theta, psi], rad (psi is not used).
        cos_min: smallest |cos(theta)| accepted.

    Raises:
        ConfigError: ``euler`` not 3 numbers.
        ModelError: pitch too close to +-90 deg (T is singular there; never returns NaN/Inf).

    References:
        Report p. 32 and ch. 4.2; Fossen (2011), eq. 2.28.
    """
    e = _euler3(euler)
    check_pitch(float(e[1]), cos_min)
    return np.array(euler_rate_entries(float(e[0]), float(e[1])), dtype=np.float64).reshape(3, 3)


def check_pitch(theta: float, cos_min: float = COS_PITCH_MIN) -> None:
    """Raise ModelError when pitch ``theta`` (rad) makes T(Theta) singular."""
    if not math.isfinite(theta) or abs(math.cos(theta)) < cos_min:
        limit = math.degrees(math.acos(min(cos_min, 1.0)))
        raise ModelError(
            f"pitch theta = {math.degrees(theta):.4f} deg is within {90.0 - limit:.3g} deg of "
            "+-90 deg: the Euler-angle rate matrix T(Theta) is singular there"
        )


def skew(a: npt.ArrayLike) -> FloatArray:
    """S(a), the cross-product matrix: S(a) b = a x b.

    References:
        Fossen (2011), eq. 2.10.
    """
    v = np.asarray(a, dtype=np.float64)
    if v.shape != (3,):
        raise ConfigError("a", "must have shape (3,): the vector of S(a)", v.shape)
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def euler_to_quaternion(euler: npt.ArrayLike) -> FloatArray:
    """Unit quaternion [x, y, z, w] (ROS order) of the zyx Euler angles, body FRD in NED.

    Args:
        euler: [phi, theta, psi], rad.

    References:
        Fossen (2011), eq. 2.51 (zyx composition q = q_z(psi) q_y(theta) q_x(phi)).
    """
    phi, theta, psi = _euler3(euler)
    cf, sf = math.cos(phi / 2.0), math.sin(phi / 2.0)
    ct, st = math.cos(theta / 2.0), math.sin(theta / 2.0)
    cp, sp = math.cos(psi / 2.0), math.sin(psi / 2.0)
    w = cp * ct * cf + sp * st * sf
    x = cp * ct * sf - sp * st * cf
    y = cp * st * cf + sp * ct * sf
    z = sp * ct * cf - cp * st * sf
    return np.array([x, y, z, w], dtype=np.float64)


def quaternion_to_euler(quaternion: npt.ArrayLike) -> FloatArray:
    """zyx Euler angles [phi, theta, psi] (rad) of a quaternion [x, y, z, w] (ROS order).

    The quaternion is normalised first; at pitch +-90 deg roll and yaw are not separable and
    the split returned is one valid choice.

    Raises:
        ConfigError: not 4 numbers.
        ModelError: a zero or non-finite quaternion.

    References:
        Fossen (2011), eqs. 2.64-2.66.
    """
    q = np.asarray(quaternion, dtype=np.float64)
    if q.shape != (4,):
        raise ConfigError("quaternion", "must have shape (4,): [x, y, z, w]", q.shape)
    norm = float(np.linalg.norm(q))
    if not math.isfinite(norm) or norm < 1e-12:
        raise ModelError(f"quaternion {q.tolist()} has no orientation (zero or non-finite norm)")
    x, y, z, w = q / norm
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.array([phi, theta, psi], dtype=np.float64)


@njit(cache=True)
def wrap_angle(angle: float) -> float:
    """Angle wrapped into [-pi, pi), rad."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def warm_up() -> None:
    """Load this module's compiled kernels now (numba's cache: ~0.7 s; longer when it compiles).

    A node calls it at start-up so that no message waits for it later: the first call otherwise
    lands on whichever message needs it first (a supervisor's first fallback froze it for
    seconds, and the interpreter's watchdog fired).
    """
    rotation_entries(0.0, 0.0, 0.0)
    euler_rate_entries(0.0, 0.0)
    wrap_angle(0.0)


# The report's and Fossen's symbols, for readers who look for them.
R = rotation_matrix
T = euler_rate_matrix
S = skew
