"""The orientation controller: one pole-placement axis with observer per actuated rotation.

Each rotational axis the vehicle's thrusters command independently (``Allocator.actuated_axes``:
roll, pitch and yaw on ``mdl6``, yaw only on ``rcv150``) gets an
:class:`~uv_control_nodes.core.observer.AxisController` on the design model of DESIGN §6::

    Euler angle / moment demand = K2 / (s (J s + C) (T s + 1))     (K1 = 1: the demand is N m)

    T   s, the lag of the thrusters that act on the axis (the slowest of them)
    J   kg m^2, the inertia about the body origin on the axis plus its added inertia
    C   N m s/rad, the quadratic drag linearised at the measured body rate (with a floor, so it
        is not zero at rest) plus the linear drag
    K2  euler_rate_gain(axis, phi, theta): 1 for roll, cos(phi) for pitch, cos(phi)/cos(theta)
        for yaw

**Online redesign** (report ch. 4.6, "we teach the computer how to design the controller
whenever it is necessary"): at every update the model of each axis is rebuilt at the measured
operating point; when ``C`` or ``K2`` moved by more than ``redesign_threshold`` (relative) from
the model the axis's design was made for, the axis is redesigned with the same poles
(:meth:`AxisDesign.redesigned`, ~50 us). The estimate carries over (no bump). With
``redesign=False`` the design made for the nominal operating point (level, at rest: the
damping floor) is kept: the fixed, offline design the report compares against.

**Decoupling** (an addition to the report's per-axis design, on a vehicle that actuates all
three rotations): the per-axis commands are mapped to body moments through the Euler-rate
matrix, with the rate terms cancelled ahead of the thrusters' lag, so that each angle sees its
design model's diagonal gain ``K2`` and not the other axes (see :meth:`OrientationController.
_decoupled`). Without it (``decouple=False``) the 10 deg yaw step of Fig. 4.6 overshoots by
~30 % instead of the designed ~4 %, driven by the 30 deg pitch manoeuvre through
``psi_dot = (sin(phi) q + cos(phi) r) / cos(theta)``.

The per-axis demands are limited to the allocator's ``max_wrench`` on that axis, and the
observer is fed the limited demand (anti-windup, see :mod:`~uv_control_nodes.core.observer`).

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 4.2 (Euler rates), ch. 4.4 (quadratic
    drag), ch. 4.6-4.7 and Appendix (the orientation controller); DESIGN §6.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uv_control_nodes.core.axis_model import (
    AxisModel,
    DesignError,
    EulerAxis,
    check_real,
    euler_rate_gain,
)
from uv_control_nodes.core.design import AxisDesign, PoleSpec, design_axis
from uv_control_nodes.core.measurement import ControllerStatus, Measurement
from uv_control_nodes.core.observer import AxisController
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.types import FloatArray

__all__ = ["ROTATION_AXES", "OrientationController", "OrientationSettings"]

ROTATION_AXES: tuple[EulerAxis, ...] = (EulerAxis.ROLL, EulerAxis.PITCH, EulerAxis.YAW)
"""The Euler angles in the order [phi, theta, psi]; wrench index ``3 + i`` is the moment."""

_DEFAULT_LIMITS = (math.radians(80.0), math.radians(80.0), 2.0 * math.pi)


@dataclass(frozen=True)
class OrientationSettings:
    """Tunables of the orientation controller.

    Args:
        sample_time: s, >= 0.030 (the report's rule; :func:`design_axis` refuses less).
        poles: the s-plane specification of every axis (wn rad/s, zeta, p3 1/s, observer
            speedup).
        redesign: redesign online when the model moved (False: the fixed design).
        redesign_threshold: relative change of ``C`` or ``K2`` that triggers a redesign, > 0.
        damping_floor: N m s/rad, the smallest linearised quadratic-drag damping (at rest).
        setpoint_limits: rad, the largest |set point| accepted per axis [phi, theta, psi]
            (yaw wraps: 2 pi accepts any heading written either way round).
        decouple: on a vehicle that actuates all three rotations, map the per-axis commands
            through the Euler-rate matrix so that each angle sees only its diagonal gain K2
            (see :meth:`OrientationController.update`); False sends them straight to K, M, N.
    """

    sample_time: float = 0.05
    poles: PoleSpec = field(default_factory=lambda: PoleSpec(0.7, 0.6, 1.0))
    redesign: bool = True
    redesign_threshold: float = 0.05
    damping_floor: float = 5.0
    setpoint_limits: tuple[float, float, float] = _DEFAULT_LIMITS
    decouple: bool = True
    rate_compensation: bool = True
    damping: str = "slope"

    def __post_init__(self) -> None:
        check_real("redesign_threshold", self.redesign_threshold, minimum=0.0, strict=True)
        check_real("damping_floor", self.damping_floor, minimum=0.0)
        if self.damping not in ("slope", "secant"):
            raise DesignError(f"damping must be slope or secant (got {self.damping!r})")
        if len(self.setpoint_limits) != 3:
            raise DesignError(f"setpoint_limits must be 3 numbers (got {self.setpoint_limits!r})")
        for axis, limit in zip(ROTATION_AXES, self.setpoint_limits, strict=True):
            check_real(f"setpoint_limits.{axis.value}", limit, minimum=0.0, strict=True)
        if not isinstance(self.poles, PoleSpec):
            raise DesignError(f"poles must be a PoleSpec (got {self.poles!r})")


@dataclass
class _Axis:
    """One controlled Euler angle: its index, plant constants and controller."""

    index: int  # 0 roll, 1 pitch, 2 yaw
    euler: EulerAxis
    T: float
    J: float
    c_quadratic: float
    c_linear: float
    limit: float  # N m, the allocator's reach on this axis
    offset: float = 0.0  # N m, the affine term of the drag's linearisation at the design point
    controller: AxisController | None = None


class OrientationController:
    """Orientation control of the actuated rotations of one vehicle (implements BodyController).

    Args:
        allocator: the vehicle's allocator (its parameters, actuated axes and ``max_wrench``).
        settings: the tunables (:class:`OrientationSettings`).
        clock: s, a monotonic wall clock for counting overruns (injectable for tests).

    Raises:
        DesignError: sample time below 30 ms, bad settings, or a vehicle with no actuated
            rotation (named).

    References:
        MITSG 82-19, ch. 4.6-4.7 and Appendix.
    """

    name = "orientation"

    def __init__(
        self,
        allocator: Allocator,
        settings: OrientationSettings | None = None,
        *,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        self._settings = settings if settings is not None else OrientationSettings()
        s = self._settings
        # A design at a nominal model checks the sample time and the poles up front.
        design_axis(
            AxisModel(1.0, 1.0, 1.0, 1.0, 1.0),
            s.sample_time,
            s.poles.wn,
            s.poles.zeta,
            s.poles.p3,
            s.poles.observer_speedup,
        )
        self._sample_time = float(s.sample_time)
        params = allocator.params
        inertia = np.asarray(params.inertia, dtype=float)
        added = np.asarray(params.added_mass, dtype=float)
        quad = np.maximum(
            np.asarray(params.drag_quadratic, dtype=float),
            np.asarray(params.drag_quadratic_negative, dtype=float),
        )
        linear = np.asarray(params.drag_linear, dtype=float)
        max_wrench = allocator.max_wrench
        self._axes: list[_Axis] = []
        for i, euler in enumerate(ROTATION_AXES):
            w = 3 + i
            if w not in allocator.actuated_axes:
                continue
            lags = [t.time_constant for t in params.thrusters if abs(t.unit_wrench[w]) > 0.0]
            if not lags:
                continue
            self._axes.append(
                _Axis(
                    index=i,
                    euler=euler,
                    T=max(lags),
                    J=float(inertia[i, i] + added[w]),
                    c_quadratic=float(quad[w]),
                    c_linear=float(linear[w]),
                    limit=float(max_wrench[w]),
                )
            )
        if not self._axes:
            raise DesignError(f"vehicle {params.name!r} has no actuated rotation to control")
        self._clock = clock
        self._decouple = s.decouple and len(self._axes) == 3
        self._limits = [a.limit for a in self._axes] if self._decouple else [1.0, 1.0, 1.0]
        self._inertia = [a.J for a in self._axes] if self._decouple else [1.0, 1.0, 1.0]
        self._lag = [a.T for a in self._axes] if self._decouple else [1.0, 1.0, 1.0]
        self._lag_step = [-math.expm1(-self._sample_time / lag) for lag in self._lag]
        self._tau_hat = [0.0, 0.0, 0.0]
        self._nm_prev: list[list[float]] | None = None
        self._t_prev: list[list[float]] | None = None
        self._mu_prev: list[float] | None = None
        self._setpoint = np.zeros(3)
        self._have_setpoint = False
        self._setpoint_rates = [0.0, 0.0, 0.0]
        self._reason = ""
        self._redesigns = 0
        self._overruns = 0
        self._saturated = False
        self._demand = np.zeros(6)

    # ----------------------------------------------------------------------------------------
    # BodyController

    @property
    def sample_time(self) -> float:
        """s, the controller's sample time (>= 30 ms)."""
        return self._sample_time

    @property
    def settings(self) -> OrientationSettings:
        """The tunables in force."""
        return self._settings

    @property
    def active_axes(self) -> tuple[str, ...]:
        """Names of the controlled Euler angles (``roll``, ``pitch``, ``yaw``)."""
        return tuple(a.euler.value for a in self._axes)

    @property
    def setpoint(self) -> FloatArray:
        """rad, the set point in use [phi, theta, psi] (a copy)."""
        return self._setpoint.copy()

    @property
    def redesigns(self) -> int:
        """Designs recomputed since the first one (the initial design is not counted)."""
        return self._redesigns

    @property
    def overruns(self) -> int:
        """Updates whose wall time exceeded the sample time."""
        return self._overruns

    def designs(self) -> dict[str, AxisDesign]:
        """The design in force per active axis (empty before the first update)."""
        return {a.euler.value: a.controller.design for a in self._axes if a.controller is not None}

    def set_setpoint(
        self, euler: Sequence[float] | Any, rates: Sequence[float] | Any = None
    ) -> str:
        """Take a new attitude set point [phi, theta, psi] (rad), or refuse it.

        Every component must be finite; the components of the active axes must be within
        ``settings.setpoint_limits``. A refused set point leaves the last good one in force.

        Args:
            euler: rad, [phi, theta, psi].
            rates: rad/s, the set point's Euler rates when it moves (a turn at a constant
                rate), default zeros. They feed forward ``K[1] r_dot`` and the drag the model
                needs at that rate, so that a moving set point is tracked without the lag a
                type-1 loop would have; the caller moves ``euler`` along.

        Returns:
            "" when accepted, else the reason (also in :meth:`status`), naming the axis and
            the value.
        """
        try:
            values = [float(v) for v in euler]
        except (TypeError, ValueError):
            return self._refuse(f"set point must be 3 numbers [phi, theta, psi] (got {euler!r})")
        if len(values) != 3:
            return self._refuse(f"set point must be 3 numbers [phi, theta, psi] (got {euler!r})")
        active = {a.index for a in self._axes}
        for i, (axis, value) in enumerate(zip(ROTATION_AXES, values, strict=True)):
            if not math.isfinite(value):
                return self._refuse(f"set point {axis.value} must be finite (got {value!r})")
            limit = self._settings.setpoint_limits[i]
            if i in active and abs(value) > limit:
                return self._refuse(
                    f"set point {axis.value} {value!r} rad ({math.degrees(value):.4g} deg) is "
                    f"beyond +-{limit:.4g} rad ({math.degrees(limit):.4g} deg)"
                )
        try:
            rate_values = [0.0, 0.0, 0.0] if rates is None else [float(v) for v in rates]
        except (TypeError, ValueError):
            return self._refuse(f"set point rates must be 3 numbers (got {rates!r})")
        if len(rate_values) != 3 or not all(map(math.isfinite, rate_values)):
            return self._refuse(f"set point rates must be 3 finite numbers (got {rates!r})")
        self._setpoint = np.array(values)
        self._setpoint_rates = rate_values
        self._have_setpoint = True
        self._reason = ""
        return ""

    def _refuse(self, reason: str) -> str:
        self._reason = reason
        return reason

    def update(self, m: Measurement) -> FloatArray:
        """One sample: the body wrench demand [X, Y, Z, K, M, N] (moments only, N m).

        The first update starts each observer at the measured angle and (Euler) rate and, if
        no set point was given, holds the measured attitude.

        Raises:
            DesignError: a non-finite measurement, or an attitude where an axis cannot be
                designed (pitch at +-90 deg, roll at +-90 deg for pitch and yaw).
        """
        start = self._clock()
        euler = np.asarray(m.euler, dtype=float)
        rates = np.asarray(m.rates, dtype=float)
        if euler.shape != (3,) or rates.shape != (3,):
            raise DesignError(
                f"measurement euler and rates must be 3 numbers (got {euler!r}, {rates!r})"
            )
        ev = euler.tolist()
        rv = rates.tolist()
        if not all(map(math.isfinite, ev + rv)):
            raise DesignError(f"measurement must be finite (euler {ev!r}, rates {rv!r})")
        phi, theta = ev[0], ev[1]
        if not self._have_setpoint:
            self._setpoint = euler.copy()
            self._have_setpoint = True
        demand = np.zeros(6)
        saturated = False
        u_axes = [0.0, 0.0, 0.0]
        redesign = self._settings.redesign
        tol = self._settings.redesign_threshold
        cos_phi = math.cos(phi)
        for axis in self._axes:
            i = axis.index
            ctrl = axis.controller
            if ctrl is None:
                # The fixed design is the offline one, made for the nominal operating point
                # (level, at rest); a redesigning controller starts from the measured one.
                point = (phi, theta, rv[i]) if redesign else (0.0, 0.0, 0.0)
                ctrl = self._start(axis, self._model(axis, *point), ev, rv)
            elif redesign:
                # The operating point on floats; an AxisModel is built only for a redesign.
                c = self._damping(axis, rv[i])
                k2 = self._gain(axis, cos_phi, theta)
                old = ctrl.design.model
                if abs(c - old.C) > tol * max(abs(old.C), 1e-12) or abs(k2 - old.K2) > tol * max(
                    abs(old.K2), 1e-12
                ):
                    ctrl.set_design(ctrl.design.redesigned(self._model(axis, phi, theta, rv[i])))
                    axis.offset = self._offset(axis, rv[i], ctrl.design.model.C)
                    self._redesigns += 1
            r = float(self._setpoint[i])
            r_dot = self._setpoint_rates[i]
            design = ctrl.design
            if r_dot != 0.0:
                # u = N r' - K x with r' = r + (K1 r_dot + C r_dot / K2) / N: the rate error
                # and the model's steady input at that rate, fed forward.
                mo = design.model
                r += (float(design.K[1]) * r_dot + mo.C * r_dot / mo.K2) / design.N
            b = axis.offset
            u = ctrl.step(ev[i], r, max(axis.limit - abs(b), 1e-3 * axis.limit)) + b
            u_axes[i] = u
            saturated = saturated or ctrl.saturated
        if self._decouple:
            if self._settings.rate_compensation:
                extra = self._rate_terms(phi, theta, rv)
                u_axes = [u_axes[i] + extra[i] for i in range(3)]
            moments = self._decoupled(u_axes, phi, theta)
            peak = max(abs(moments[i]) / self._limits[i] for i in range(3))
            if peak > 1.0:
                moments = [v / peak for v in moments]
                saturated = True
            demand[3:6] = moments
            self._advance_lag(moments)
        else:
            for axis in self._axes:
                i = axis.index
                demand[3 + i] = min(max(u_axes[i], -axis.limit), axis.limit)
        self._saturated = saturated
        self._demand = demand
        if self._clock() - start > self._sample_time:
            self._overruns += 1
        return demand

    def _decoupling(self, phi: float, theta: float) -> list[list[float]]:
        """``Nm = J D^-1 T(Theta) J^-1``: body moments to per-axis (Euler-frame) moments.

        With ``Theta_dot = T(Theta) omega`` and ``D = diag(1, cos(phi), cos(phi)/cos(theta))``
        the diagonal of ``T`` (the ``K2`` of each axis), ``T J^-1 tau = D J^-1 (Nm tau)``: the
        moment ``Nm tau`` drives each Euler angle through its design model's gain alone.
        """
        sp, cp = math.sin(phi), math.cos(phi)
        ct = math.cos(theta)
        tt = math.tan(theta)
        t_mat = [[1.0, sp * tt, cp * tt], [0.0, cp, -sp], [0.0, sp / ct, cp / ct]]
        d = [1.0, cp, cp / ct]
        j = self._inertia
        return [[j[i] / d[i] * t_mat[i][k] / j[k] for k in range(3)] for i in range(3)]

    def _rate_terms(self, phi: float, theta: float, rates: list[float]) -> list[float]:
        """Per-axis moments that cancel ``T_dot omega``, led through the thrusters' lag.

        ``Theta_ddot = T omega_dot + T_dot omega``; the second term is the rate coupling the
        design model lacks. It is cancelled by the per-axis moment ``-J D^-1 T_dot omega``,
        commanded ahead of the lag (``mu + T_lag mu_dot``); ``T_dot`` is a difference over one
        sample, so the term starts at the second update.
        """
        sp, cp = math.sin(phi), math.cos(phi)
        ct, tt = math.cos(theta), math.tan(theta)
        t_mat = [[1.0, sp * tt, cp * tt], [0.0, cp, -sp], [0.0, sp / ct, cp / ct]]
        prev = self._t_prev
        self._t_prev = t_mat
        if prev is None:
            return [0.0, 0.0, 0.0]
        h = self._sample_time
        d = [1.0, cp, cp / ct]
        mu = [
            -self._inertia[i]
            / d[i]
            * sum((t_mat[i][k] - prev[i][k]) * rates[k] for k in range(3))
            / h
            for i in range(3)
        ]
        mu_prev = self._mu_prev
        self._mu_prev = mu
        if mu_prev is None:
            return mu
        return [mu[i] + self._lag[i] * (mu[i] - mu_prev[i]) / h for i in range(3)]

    def _decoupled(self, u: list[float], phi: float, theta: float) -> list[float]:
        """Body moment commands that give the per-axis moment commands ``u`` (N m).

        ``tau_c = Nm^-1 (u - T_lag Nm_dot tau)``: with the thrusters' lag ``tau' = (tau_c -
        tau) / T_lag`` the per-axis moment ``mu = Nm tau`` then obeys ``mu' = (u - mu) / T_lag``,
        the lag of the design model, while the attitude (hence ``Nm``) turns; ``tau`` is the
        controller's own replica of the thrusters' lag, ``Nm_dot`` a difference over one sample.
        ``Nm^-1 = J T^-1 D J^-1`` in closed form.
        """
        nm = self._decoupling(phi, theta)
        h = self._sample_time
        tau = self._tau_hat
        w = list(u)
        if self._nm_prev is not None:
            prev = self._nm_prev
            for i in range(3):
                rate = sum((nm[i][k] - prev[i][k]) * tau[k] for k in range(3)) / h
                w[i] -= self._lag[i] * rate
        self._nm_prev = nm
        sp, cp = math.sin(phi), math.cos(phi)
        st, ct = math.sin(theta), math.cos(theta)
        j0, j1, j2 = self._inertia
        a0, a1, a2 = w[0] / j0, w[1] / j1, w[2] / j2
        d1 = cp * a1
        d2 = cp / ct * a2
        # omega_dot = T^-1 Theta_ddot with T^-1 = [[1, 0, -st], [0, cp, sp ct], [0, -sp, cp ct]]
        return [
            j0 * (a0 - st * d2),
            j1 * (cp * d1 + sp * ct * d2),
            j2 * (-sp * d1 + cp * ct * d2),
        ]

    def _advance_lag(self, command: list[float]) -> None:
        """The replica of the thrusters' lag, held ``command`` over one sample (exact ZOH)."""
        for i in range(3):
            self._tau_hat[i] += (command[i] - self._tau_hat[i]) * self._lag_step[i]

    def _damping(self, axis: _Axis, rate: float) -> float:
        """N m s/rad: quadratic drag linearised at ``rate`` (with the floor) plus linear drag."""
        if axis.c_quadratic > 0.0:
            factor = 2.0 if self._settings.damping == "slope" else 1.0
            return max(factor * axis.c_quadratic * abs(rate), self._settings.damping_floor) + (
                axis.c_linear
            )
        return axis.c_linear

    @staticmethod
    def _gain(axis: _Axis, cos_phi: float, theta: float) -> float:
        """K2 on floats: :func:`euler_rate_gain` without its checks (done by the redesign)."""
        if axis.euler is EulerAxis.ROLL:
            return 1.0
        if axis.euler is EulerAxis.PITCH:
            return cos_phi
        cos_theta = math.cos(theta)
        return cos_phi / cos_theta if cos_theta != 0.0 else math.inf

    def _model(self, axis: _Axis, phi: float, theta: float, rate: float) -> AxisModel:
        k2 = euler_rate_gain(axis.euler, phi, theta)
        return AxisModel(1.0, axis.T, k2, axis.J, self._damping(axis, rate))

    @staticmethod
    def _offset(axis: _Axis, rate: float, c_design: float) -> float:
        """N m, ``D(w) - C w`` at the design point: the affine part of the drag's linearisation.

        The drag ``D(w) = c |w| w + c_lin w`` is ``C w + b`` to first order about ``w``; adding
        ``b`` to the command makes the plant what the design model says, ``J w' = u - C w``
        (0 at rest and for linear drag).
        """
        drag = axis.c_quadratic * abs(rate) * rate + axis.c_linear * rate
        return drag - c_design * rate

    def _start(
        self, axis: _Axis, model: AxisModel, euler: list[float], rates: list[float]
    ) -> AxisController:
        p = self._settings.poles
        design = design_axis(model, self._sample_time, p.wn, p.zeta, p.p3, p.observer_speedup)
        x0 = [euler[axis.index], model.K2 * rates[axis.index], 0.0]
        period = 2.0 * math.pi if axis.euler is EulerAxis.YAW else None
        axis.controller = AxisController(design, x0, angle_period=period)
        rate = rates[axis.index] if self._settings.redesign else 0.0
        axis.offset = self._offset(axis, rate, model.C)
        return axis.controller

    def status(self) -> ControllerStatus:
        """What the controller is using: set point, poles, gains, models, counts, reason."""
        poles: dict[str, list[list[float]]] = {}
        gains: dict[str, list[float]] = {}
        model: dict[str, dict[str, float]] = {}
        for name, d in self.designs().items():
            poles[name] = [[float(z.real), float(z.imag)] for z in d.poles]
            gains[name] = [float(k) for k in d.K]
            mo = d.model
            model[name] = {"K1": mo.K1, "T": mo.T, "K2": mo.K2, "J": mo.J, "C": mo.C}
        return ControllerStatus(
            name=self.name,
            active_axes=self.active_axes,
            setpoint=tuple(float(self._setpoint[a.index]) for a in self._axes),
            poles=poles,
            gains=gains,
            model=model,
            redesigns=self._redesigns,
            overruns=self._overruns,
            saturated=self._saturated,
            reason=self._reason,
        )
