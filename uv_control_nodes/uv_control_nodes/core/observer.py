"""The full-order observer and the per-axis controller (pole placement + observer).

**Predictor form.** The observer is the prediction estimator

    x_hat(k+1) = Ad x_hat(k) + Bd u(k) + L (y(k) - Cd x_hat(k))

(``x_hat(k)`` is the estimate of ``x(k)`` made from the measurements up to ``y(k-1)``), not the
current estimator that would also correct with ``y(k)`` before computing ``u(k)``. Why:

* it is what the report's code runs: ``Z71 = -(A2 + L1 H1 + K1) X71 - ... + L1 X(7) + N R7``
  is ``(Phi - Gamma K - L H) x_hat + L y + Gamma N r``, and its observer polynomial (M2, N2, P2)
  is ``det(zI - Phi + L H)``;
* ``u(k) = -K x_hat(k) + N r`` is ready before ``y(k)`` arrives, so the vehicle computer has a
  whole sample period to measure, update and redesign (the report's "SMALL SAMPLE TIME" is the
  loop overrunning that period), at the cost of one sample of extra estimation lag, which the
  5x faster observer makes small;
* its error obeys ``e(k+1) = (Ad - L Cd) e(k)`` exactly, whatever the input: the poles placed
  by :func:`~uv_control_nodes.core.design.observer_gain` are the poles the error decays at.

**Redesign without a jump.** The states are ``[theta, theta_dot, theta_ddot]`` for every
operating point (see :mod:`~uv_control_nodes.core.axis_model`), so a new design only swaps the
gains: the estimate carries over unchanged.

**Saturation and anti-windup.** :class:`AxisController` limits ``u`` and feeds the *limited*
command to the observer, so the estimate follows the plant that really received it. The control
law has no integrator of its own (the plant has one), so the only thing that can wind up is the
observer's model of the input; feeding it the applied command removes that windup.

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 4.7 and Appendix (the orientation
    controller: X71..X73, Z71..Z73); Franklin, Powell and Workman, Digital Control of Dynamic
    Systems, 3rd ed., sec. 8.2 (prediction vs current estimators) and sec. 9.4.3 (antiwindup:
    the estimator driven by the saturated input).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from uv_control_nodes.core.axis_model import DesignError, check_real
from uv_control_nodes.core.design import AxisDesign
from uv_sim_node.core.types import FloatArray


def _state(value: Any, name: str = "x0") -> FloatArray:
    try:
        x = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise DesignError(f"{name} must be 3 real numbers (got {value!r})") from None
    if x.size != 3 or not np.all(np.isfinite(x)):
        raise DesignError(f"{name} must be 3 finite numbers (got {value!r})")
    return x


def _finite(name: str, value: Any) -> float:
    # The hot path of step(): a plain float() and isfinite, with check_real's message on failure.
    try:
        number = float(value)
    except (TypeError, ValueError):
        return check_real(name, value)
    if not math.isfinite(number) or isinstance(value, bool):
        return check_real(name, value)
    return number


class Observer:
    """Full-order prediction observer of one axis (see the module docstring for the form).

    Args:
        design: the design whose ``Ad, Bd, Cd, L`` the observer runs.
        x0: initial estimate ``[theta, theta_dot, theta_ddot]`` (rad, rad/s, rad/s^2), default
            zeros.

    Raises:
        DesignError: ``design`` not an :class:`AxisDesign`, ``x0`` not 3 finite numbers.

    References:
        MITSG 82-19, ch. 4.7; Franklin, Powell and Workman, eq. (8.31) (prediction estimator).
    """

    def __init__(self, design: AxisDesign, x0: Any = None) -> None:
        self._x = np.zeros(3)
        self.set_design(design)
        self.reset(x0)

    @property
    def design(self) -> AxisDesign:
        """The design in force."""
        return self._design

    @property
    def x_hat(self) -> FloatArray:
        """The current estimate (read-only).

        The estimate is never changed in place (every change stores a new read-only array), so
        it is handed out without a copy: an array once returned keeps its values.
        """
        return self._x

    def set_design(self, design: AxisDesign) -> None:
        """Swap in a redesigned controller's gains; the estimate is kept (no state jump)."""
        if not isinstance(design, AxisDesign):
            raise DesignError(f"design must be an AxisDesign (got {design!r})")
        self._design = design
        # x_hat <- F x_hat + Bd u + L y with F = Ad - L Cd: one matrix-vector product a step.
        self._f = design.observer_error_matrix
        self._bd = design.Bd
        self._l = design.L
        self._bd_list: list[float] = np.asarray(design.Bd, dtype=np.float64).tolist()
        self._l_list: list[float] = np.asarray(design.L, dtype=np.float64).tolist()

    def reset(self, x0: Any = None) -> None:
        """Restart from the estimate ``x0`` (zeros if None)."""
        x = np.zeros(3) if x0 is None else _state(x0)
        x.flags.writeable = False
        self._x = x

    def shift_angle(self, offset: float) -> None:
        """Add ``offset`` (rad) to the estimated angle: a change of the angle's origin.

        Exact for this model: the plant is invariant to a constant angle (``Ad e1 = e1``), so an
        estimate and a measurement moved by the same offset give the same future.
        """
        x = self._x.copy()
        x[0] += offset
        x.flags.writeable = False
        self._x = x

    def update(self, y: float, u: float) -> FloatArray:
        """Advance one sample: take ``y(k)`` and the applied ``u(k)``, return ``x_hat(k+1)``.

        Args:
            y: the measurement of the angle at sample k (rad).
            u: the command actually applied during sample k (after saturation).

        Returns:
            The estimate for sample k+1 (a read-only array).

        Raises:
            DesignError: ``y`` or ``u`` not a finite number.
        """
        return self._advance(_finite("y", y), _finite("u", u))

    def _advance(self, y: float, u: float) -> FloatArray:
        """:meth:`update` for a ``y`` and ``u`` already known to be finite floats."""
        # ndarray.dot is the same BLAS product as ``@`` (to the bit), without the matmul
        # ufunc's dispatch, which costs more than the 3 x 3 product itself. The product stays
        # BLAS's (its gemv rounds otherwise than a Python sum); the rest, element by element,
        # is the same IEEE operations on Python floats as numpy's ``fx + (Bd u + L y)``
        # without four ufunc calls.
        f0, f1, f2 = self._f.dot(self._x).tolist()
        b, g = self._bd_list, self._l_list
        x: FloatArray = np.array(
            [f0 + (b[0] * u + g[0] * y), f1 + (b[1] * u + g[1] * y), f2 + (b[2] * u + g[2] * y)]
        )
        x.flags.writeable = False
        self._x = x
        return x


class AxisController:
    """Pole placement with an observer on one axis, with saturation and anti-windup.

    Each :meth:`step` computes ``u = sat(-K x_hat + N r)`` from the current estimate, then
    updates the observer with the measurement and the *saturated* ``u``.

    Args:
        design: the initial design (see :func:`~uv_control_nodes.core.design.design_axis`).
        x0: initial estimate, default zeros.
        angle_period: rad, if given (``2 pi`` for yaw) the axis is an angle that wraps: each
            measurement is unwrapped to the turn nearest the estimate, the set point to the
            turn nearest the measurement (the short way round), and the estimate is kept
            within half a period of zero. None for an axis that does not wrap (position,
            pitch).

    Raises:
        DesignError: bad design, ``x0`` or ``angle_period``.

    References:
        MITSG 82-19, ch. 4.6-4.7 (u = -K x + N r) and Appendix (U7 = -K1 X71 - K2 X72 - K3 X73
        + N R7); Franklin, Powell and Workman, sec. 9.4.3 (antiwindup).
    """

    def __init__(
        self, design: AxisDesign, x0: Any = None, *, angle_period: float | None = None
    ) -> None:
        self._observer = Observer(design, x0)
        self._period = (
            None
            if angle_period is None
            else check_real("angle_period", angle_period, minimum=0.0, strict=True)
        )
        self._set_gains(design)
        self._u = 0.0
        self._saturated = False

    @property
    def design(self) -> AxisDesign:
        """The design in force."""
        return self._observer.design

    @property
    def x_hat(self) -> FloatArray:
        """The observer's estimate for the next step (read-only, see :attr:`Observer.x_hat`)."""
        return self._observer.x_hat

    @property
    def last_command(self) -> float:
        """The command returned by the last :meth:`step` (0 before the first)."""
        return self._u

    @property
    def saturated(self) -> bool:
        """The last command was limited."""
        return self._saturated

    def set_design(self, design: AxisDesign) -> None:
        """Online redesign: new gains from the next step on, the estimate unchanged."""
        self._observer.set_design(design)
        self._set_gains(design)

    def reset(self, x0: Any = None) -> None:
        """Restart the observer at ``x0`` (zeros if None) and forget the last command."""
        self._observer.reset(x0)
        self._u = 0.0
        self._saturated = False

    def _set_gains(self, design: AxisDesign) -> None:
        self._k = design.K
        self._n = design.N

    def step(self, y_measured: float, r_setpoint: float, u_limit: float = math.inf) -> float:
        """One control period: the command for this sample, then the observer update.

        Args:
            y_measured: the measured angle (rad) or position (m) at this sample.
            r_setpoint: the set point, same units.
            u_limit: the command is limited to ``[-u_limit, u_limit]``; > 0, ``inf`` for none.

        Returns:
            The (limited) command ``u``, in the units of the model's input.

        Raises:
            DesignError: a non-finite measurement or set point, ``u_limit`` not > 0.
        """
        y = _finite("y_measured", y_measured)
        r = _finite("r_setpoint", r_setpoint)
        limit = float(u_limit)
        if not limit > 0.0:
            raise DesignError(f"u_limit must be > 0 (got {u_limit!r})")
        x = self._observer._x  # same module: no copy on the hot path
        period = self._period
        if period is not None:
            y += period * round((x[0] - y) / period)
            r += period * round((y - r) / period)
        u = self._n * r - float(self._k.dot(x))  # .dot: see Observer._advance
        if u > limit:
            u, saturated = limit, True
        elif u < -limit:
            u, saturated = -limit, True
        else:
            saturated = False
        if not math.isfinite(u):  # y and r were checked above; a NaN never leaves this axis
            _finite("u", u)
        self._observer._advance(y, u)
        if period is not None:
            wraps = round(self._observer._x[0] / period)
            if wraps:
                self._observer.shift_angle(-wraps * period)
        self._u = u
        self._saturated = saturated
        return u
