"""The per-axis design model of the orientation and position controllers.

One axis of the vehicle, with the cross-coupling ignored, is a thruster lag in series with a
damped inertia (report ch. 4.6, eq. I; ch. 4.7)::

    thruster  K1 / (T s + 1)        command u (V or N m demand)  ->  moment / force
    body      K2 / (s (J s + C))    moment / force               ->  angle / position

    theta / u = K / (s^3 + B s^2 + A s),   K = K1 K2 / (T J),  B = (T C + J) / (T J),
                                            A = C / (T J)

with the report's states ``x = [theta, theta_dot, theta_ddot]`` and the measured output
``y = theta``. The open-loop poles are 0, -C/J and -1/T.

The model is only valid around an operating point: ``C`` is the drag linearised at the current
rate (:func:`linearised_damping`) and the gain seen by an Euler angle depends on the orientation
(:func:`euler_rate_gain`). The controller is redesigned whenever they change appreciably. Because
the states are physical quantities (angle and its first two derivatives) whatever the parameters,
an estimate stays meaningful across a redesign: only the gains change.

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 4.2 (Euler-rate matrix), ch. 4.4 (quadratic
    drag), ch. 4.6-4.7 (the linear model, G = G1 G2 and its state equations).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum
from typing import Any

import numpy as np

from uv_sim_node.core.errors import UvError
from uv_sim_node.core.types import FloatArray

GIMBAL_COS_MIN = 1e-6
"""|cos(pitch)| below this is treated as gimbal lock: the yaw gain cos(phi)/cos(theta) blows up."""


class DesignError(UvError, ValueError):
    """A controller cannot be designed or run with these inputs.

    Raised for a model field out of range, a sample time below the report's 30 ms, an
    uncontrollable or unobservable model, non-finite numbers. The message names the field or
    the property and the offending value.
    """


def check_real(
    name: str, value: Any, *, minimum: float | None = None, strict: bool = False
) -> float:
    """Return ``value`` as a float after checking it is a finite real number in range.

    Args:
        name: field name, used in the message.
        value: the number to check (``bool`` is refused).
        minimum: lower bound, or None for none.
        strict: the bound is exclusive (``value > minimum``) rather than inclusive.

    Raises:
        DesignError: not a real number, not finite, or below the bound; names field and value.
    """
    # Fast path for the common case, a plain float in range (the controllers call this every
    # sample); anything else, and every failure, goes through the full checks below.
    if (
        type(value) is float
        and math.isfinite(value)
        and (minimum is None or (value > minimum if strict else value >= minimum))
    ):
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise DesignError(f"{name} must be a real number (got {value!r})")
    number = float(value)
    if not math.isfinite(number):
        raise DesignError(f"{name} must be finite (got {number!r})")
    if minimum is not None:
        if strict and not number > minimum:
            raise DesignError(f"{name} must be > {minimum:g} (got {number!r})")
        if not strict and not number >= minimum:
            raise DesignError(f"{name} must be >= {minimum:g} (got {number!r})")
    return number


@dataclass(frozen=True)
class AxisModel:
    """Thruster lag times damped inertia on one axis: theta/u = K / (s^3 + B s^2 + A s).

    Units are those of a rotational axis; on a translational axis read kg for ``J``, N s/m for
    ``C`` and m for theta.

    Args:
        K1: thruster gain, moment per unit command (N m per V, or 1 if the command is already a
            moment demand); any finite value, 0 gives an uncontrollable axis.
        T: s, thruster time constant, > 0.
        K2: body gain, dimensionless scale of the moment reaching the angle (the moment arm
            factor times :func:`euler_rate_gain`); any finite value.
        J: kg m^2, inertia about the axis including added inertia, > 0.
        C: N m s/rad, linearised damping, >= 0 (see :func:`linearised_damping`).

    Raises:
        DesignError: a field is not finite or out of range, naming the field and the value.

    References:
        MITSG 82-19, ch. 4.7 (G1 = K1/(Ts+1), G2 = K2/(s(Js+c)), K, B, A).
    """

    K1: float
    T: float
    K2: float
    J: float
    C: float

    def __post_init__(self) -> None:
        # Store plain floats so that equal models compare and hash equal whatever the caller
        # passed (numpy scalars, ints).
        object.__setattr__(self, "K1", check_real("K1", self.K1))
        object.__setattr__(self, "T", check_real("T", self.T, minimum=0.0, strict=True))
        object.__setattr__(self, "K2", check_real("K2", self.K2))
        object.__setattr__(self, "J", check_real("J", self.J, minimum=0.0, strict=True))
        object.__setattr__(self, "C", check_real("C", self.C, minimum=0.0))

    @property
    def K(self) -> float:  # noqa: N802 (the report's name)
        """rad/s^3 per unit command: the high-frequency gain K1 K2 / (T J)."""
        return self.K1 * self.K2 / (self.T * self.J)

    @property
    def B(self) -> float:  # noqa: N802 (the report's name)
        """1/s: (T C + J) / (T J) = 1/T + C/J, the sum of the two stable open-loop pole rates."""
        return (self.T * self.C + self.J) / (self.T * self.J)

    @property
    def A(self) -> float:  # noqa: N802 (the report's name)
        """1/s^2: C / (T J), the product of the two stable open-loop pole rates."""
        return self.C / (self.T * self.J)

    def open_loop_poles(self) -> FloatArray:
        """1/s: the open-loop poles [0, -C/J, -1/T] (report ch. 4.6: R1, R2, R3)."""
        return np.array([0.0, -self.C / self.J, -1.0 / self.T])

    def continuous(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """State-space matrices of the axis in the report's states [theta, theta_dot, theta_ddot].

        Returns:
            ``(A, B, C, D)`` with shapes (3, 3), (3, 1), (1, 3), (1, 1)::

                A = [[0, 1, 0], [0, 0, 1], [0, -A, -B]],  B = [[0], [0], [K]],
                C = [[1, 0, 0]],                           D = [[0]]

        References:
            MITSG 82-19, ch. 4.7 (the matrices M and G).
        """
        a_mat = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, -self.A, -self.B]])
        b_mat = np.array([[0.0], [0.0], [self.K]])
        c_mat = np.array([[1.0, 0.0, 0.0]])
        d_mat = np.zeros((1, 1))
        return a_mat, b_mat, c_mat, d_mat

    def with_damping(self, C: float) -> AxisModel:
        """A copy with the linearised damping replaced (N m s/rad, >= 0)."""
        return replace(self, C=C)

    def with_gain_scale(self, scale: float) -> AxisModel:
        """A copy with ``K2`` multiplied by ``scale`` (e.g. :func:`euler_rate_gain`)."""
        return replace(self, K2=self.K2 * check_real("scale", scale))


def linearised_damping(c_quadratic: float, rate: float, floor: float) -> float:
    """Linearise quadratic drag ``c |w| w`` at the rate ``w``: C = max(2 c |w|, floor).

    The slope of ``c |w| w`` at ``w`` is ``2 c |w|``; it vanishes at rest, where the floor keeps
    the design model from having a second integrator (and the gains from jumping as the rate
    crosses zero).

    Args:
        c_quadratic: N m/(rad/s)^2 (or N/(m/s)^2 on a translational axis), >= 0.
        rate: rad/s (or m/s), the operating point, any finite value.
        floor: N m s/rad, the smallest damping used, >= 0.

    Returns:
        N m s/rad, the linearised damping C.

    Raises:
        DesignError: an argument is not finite or out of range.

    References:
        MITSG 82-19, ch. 4.4 (drag ~ v^2) and ch. 4.6 ("C.V ... C increases at higher speed").
    """
    c = check_real("c_quadratic", c_quadratic, minimum=0.0)
    w = check_real("rate", rate)
    f = check_real("floor", floor, minimum=0.0)
    return max(2.0 * c * abs(w), f)


class EulerAxis(Enum):
    """The Euler angle controlled by an orientation axis."""

    ROLL = "roll"
    PITCH = "pitch"
    YAW = "yaw"


def euler_rate_gain(axis: EulerAxis | str, phi: float, theta: float) -> float:
    """Scale of the body rate about an axis that reaches its Euler angle: the effective K2 factor.

    From the Euler-rate equations (ZYX, body rates p, q, r)::

        phi_dot   = p + sin(phi) tan(theta) q + cos(phi) tan(theta) r   -> roll scale 1
        theta_dot = cos(phi) q - sin(phi) r                             -> pitch scale cos(phi)
        psi_dot   = (sin(phi) q + cos(phi) r) / cos(theta)              -> yaw scale
                                                                           cos(phi) / cos(theta)

    The design model of an axis keeps only the diagonal term, so its ``K2`` is the moment gain
    times this scale (:meth:`AxisModel.with_gain_scale`); the other terms are the cross-coupling
    the report ignores in the design. The scale is 0 for pitch at phi = +-90 deg and for yaw at
    phi = +-90 deg: the axis is then uncontrollable and :func:`design_axis` refuses it.

    Args:
        axis: the controlled Euler angle (an :class:`EulerAxis` or its value, ``"yaw"``).
        phi: rad, roll.
        theta: rad, pitch.

    Returns:
        The dimensionless scale (negative when the axis is upside down).

    Raises:
        DesignError: an unknown axis, a non-finite angle, or yaw with |cos(theta)| below
            ``GIMBAL_COS_MIN`` (pitch at +-90 deg, where the Euler-rate matrix is singular).

    References:
        MITSG 82-19, ch. 4.2 and ch. 4.6 (psi_dot = cos(phi)/cos(theta) r; theta_dot = cos(phi) q
        - sin(phi) r).
    """
    try:
        which = EulerAxis(axis)
    except ValueError:
        raise DesignError(f"axis must be roll, pitch or yaw (got {axis!r})") from None
    ph = check_real("phi", phi)
    th = check_real("theta", theta)
    if which is EulerAxis.ROLL:
        return 1.0
    if which is EulerAxis.PITCH:
        return math.cos(ph)
    cos_theta = math.cos(th)
    if abs(cos_theta) < GIMBAL_COS_MIN:
        raise DesignError(
            f"theta {th!r} rad: pitch at +-90 deg makes the yaw gain cos(phi)/cos(theta) "
            "singular (gimbal lock)"
        )
    return math.cos(ph) / cos_theta
