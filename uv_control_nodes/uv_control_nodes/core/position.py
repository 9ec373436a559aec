"""The position controller: per NED axis pole placement with an observer, redesigned online.

Report ch. 5: "the position controller has the same structure that the orientation controller
has" (ch. 5.6). Each translational NED axis (x north, y east, z down) the vehicle actuates gets
an :class:`~uv_control_nodes.core.observer.AxisController` on the model (DESIGN §6)::

    thruster  1 / (T s + 1)     force demand (N)  ->  force
    body      1 / (s (J s + C)) force             ->  position (m)

with ``T`` the slowest thruster lag, ``J`` the mass plus the added mass along the axis and ``C``
the quadratic drag linearised at the estimated speed (floored at rest) plus the linear drag. The
NED force demand is rotated into the body with ``R(Theta)^T`` and limited to the allocator's
``max_wrench``.

What this module adds to the per-axis structure, and why:

* **Net buoyancy fed forward.** ``B - W`` is known: the NED force ``[0, 0, B - W]`` is added to
  the demand, so the loop does not have to find it.
* **Integral action.** The plant's own integrator makes the loop type 1 for the set point but
  not for a constant force: a 0.15 m/s current on the RCV-150 pushes with ``C v^2 = 59 N``, which
  over the stiffness ``K[0]`` of a loop slow enough to filter a 0.3 m fix (~20 N/m) would be a
  3 m offset. A slow integral of ``r - x_hat`` (rate ``integral_rate`` times the loop stiffness)
  is added to the force, outside the observer (the observer sees the feedback part only: the
  feedforward is what cancels the disturbance it does not model). Anti-windup: the observer is
  fed the applied command (as in ``AxisController``) and the integral is frozen while the axis
  saturates in the direction of the error, runs only within ``integral_band`` of the set point
  (a long move would otherwise wind it up: 3.3 m of overshoot on the RCV-150's 9 m surge
  step without the band), and is clamped to the axis limit.
* **A 1 Hz noisy fix.** Depth comes every sample, accurate: the z observer runs as designed, at
  the sample time. The horizontal fix comes about once a second: between fixes the x and y
  observers only *predict* (the step is given ``y = x_hat[0]``, which makes the innovation zero:
  ``x+ = Ad x_hat + Bd u`` exactly). At a fix they are corrected with a gain designed for the
  fix interval, not the sample time: a current-estimator gain ``Lc = Phi_M^-1 L_M`` with
  ``L_M`` placing ``eig(Phi_M - L_M Cd)`` for ``Phi_M = Ad^M`` the M-sample transition
  (``M h`` = ``fix_period``): the integrator mode at ``exp(-fix_rate M h)``, the drag and
  thruster modes left where they are when faster (:func:`fix_observer_poles`). The error over
  one fix interval then decays at those poles (the defining property, tested). Applying the
  per-sample gain once a second instead would place nothing: its error map
  ``Ad^(M-1) (Ad - L Cd)`` is not what was designed, and a 5x-faster-than-loop observer passes
  the 0.3 m noise almost unfiltered. The fix rate is chosen slow (default 0.2 1/s) because it
  sets how much of the noise reaches the vehicle.
* **Online redesign** (switchable): when the linearised drag of an axis differs from its design's
  by more than ``redesign_threshold`` (relative), the axis is redesigned with the same pole
  specification; the estimate carries over (its states are physical).

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 5.1 (position and orientation control not
    simultaneous), 5.3 (pitch coupling from Z_g, Fig. 5.2), 5.4 (the fix from the ship), 5.6
    (same structure as the orientation controller, redesign as the drag changes), Fig. 5.3;
    Franklin, Powell and Workman, Digital Control of Dynamic Systems, 3rd ed., sec. 8.2
    (current estimator), sec. 8.5 (integral control and disturbance estimation), sec. 9.4.3
    (antiwindup).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from uv_control_nodes.core.axis_model import AxisModel, DesignError, check_real, linearised_damping
from uv_control_nodes.core.design import AxisDesign, PoleSpec, design_axis, observer_gain
from uv_control_nodes.core.measurement import ControllerStatus, Measurement
from uv_control_nodes.core.observer import AxisController
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.kinematics import rotation_entries, rotation_matrix
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import VehicleParams

NED_AXES: tuple[str, ...] = ("x", "y", "z")
"""Names of the NED position axes (north, east, down)."""

HORIZONTAL_SPEC = PoleSpec(0.4, 0.9, 0.8)
"""Default x and y loops: wn 0.4 rad/s, zeta 0.9, third pole 0.8 1/s (slow: a 1 Hz noisy fix)."""

VERTICAL_SPEC = PoleSpec(0.6, 0.9, 0.8)
"""Default z loop: wn 0.6 rad/s, zeta 0.9, third pole 0.8 1/s (depth is measured every sample)."""

_MIN_LAG = 0.01  # s: an ideal actuator (time constant 0) is modelled with this lag
_SMALL_LIMIT = 1e-9  # N: the feedback part's limit when the feedforward uses the whole axis


@dataclass(frozen=True)
class PositionConfig:
    """Tuning of the position controller.

    Args:
        sample_time: s, >= 0.030 (the report's rule).
        horizontal: pole specification of the x and y loops (their ``observer_speedup`` is
            unused: those observers are corrected at the fixes, see ``fix_rate``).
        vertical: pole specification of the z loop and its per-sample observer.
        fix_rate: 1/s, > 0: the horizontal observers' error decays at least this fast between
            fixes (see :func:`fix_observer_poles`); slower filters more of the fix noise.
        fix_period: s, the nominal interval between horizontal fixes, a multiple of
            ``sample_time`` (rounded to one).
        integral_rate: 1/s, the integral force gain as a fraction of the loop stiffness
            ``K[0]`` (0 switches the integral off).
        integral_band: m, > 0: the integral runs only while the estimated error is within
            this band (conditional integration: a long move does not wind it up).
        speed_floor: m/s, the speed at which the drag is linearised when at rest.
        redesign: redesign online when the linearised drag changes.
        redesign_threshold: relative change of ``C`` that triggers a redesign, > 0.
        max_depth: m, the deepest depth set point accepted.
        max_horizontal: m, the largest |x| or |y| set point accepted.
        max_tilt: rad, in (0, pi/2): a body force is limited so that the moment its thrusters
            put on an unactuated, gravity-stabilised axis as a side effect would tilt the
            vehicle at most this much in steady state (:func:`force_limits`).
    """

    sample_time: float = 0.1
    horizontal: PoleSpec = HORIZONTAL_SPEC
    vertical: PoleSpec = VERTICAL_SPEC
    fix_rate: float = 0.2
    fix_period: float = 1.0
    integral_rate: float = 0.1
    integral_band: float = 1.0
    speed_floor: float = 0.05
    redesign: bool = True
    redesign_threshold: float = 0.2
    max_depth: float = 6000.0
    max_horizontal: float = 10_000.0
    max_tilt: float = math.radians(15.0)

    def __post_init__(self) -> None:
        check_real("sample_time", self.sample_time, minimum=0.0, strict=True)
        check_real("fix_period", self.fix_period, minimum=self.sample_time)
        check_real("integral_rate", self.integral_rate, minimum=0.0)
        check_real("integral_band", self.integral_band, minimum=0.0, strict=True)
        check_real("speed_floor", self.speed_floor, minimum=0.0, strict=True)
        check_real("redesign_threshold", self.redesign_threshold, minimum=0.0, strict=True)
        check_real("max_depth", self.max_depth, minimum=0.0, strict=True)
        check_real("max_horizontal", self.max_horizontal, minimum=0.0, strict=True)
        tilt = check_real("max_tilt", self.max_tilt, minimum=0.0, strict=True)
        if tilt >= math.pi / 2:
            raise DesignError(f"max_tilt must be < pi/2 rad (got {tilt!r})")
        check_real("fix_rate", self.fix_rate, minimum=0.0, strict=True)
        for name in ("horizontal", "vertical"):
            if not isinstance(getattr(self, name), PoleSpec):
                raise DesignError(f"{name} must be a PoleSpec (got {getattr(self, name)!r})")


@dataclass(frozen=True)
class AxisPlant:
    """What the design model of one NED axis is made of, from the vehicle file.

    Args:
        lag: s, thruster time constant T.
        mass: kg, mass plus added mass along the axis (J).
        drag_quadratic: N/(m/s)^2, quadratic drag coefficient along the axis.
        drag_linear: N/(m/s), linear drag along the axis.
    """

    lag: float
    mass: float
    drag_quadratic: float
    drag_linear: float

    def damping(self, speed: float, floor_speed: float) -> float:
        """N s/m: C = max(2 c |v|, 2 c v_floor) + linear drag (:func:`linearised_damping`)."""
        floor = 2.0 * self.drag_quadratic * floor_speed
        return linearised_damping(self.drag_quadratic, speed, floor) + self.drag_linear

    def model(self, speed: float, floor_speed: float) -> AxisModel:
        """The axis model linearised at ``speed`` (m/s); K1 = K2 = 1 (the input is a force)."""
        return AxisModel(
            K1=1.0, T=self.lag, K2=1.0, J=self.mass, C=self.damping(speed, floor_speed)
        )


def axis_plants(vehicle: VehicleParams) -> tuple[AxisPlant, AxisPlant, AxisPlant]:
    """The design-model ingredients of the x, y, z axes (body axes = NED axes when level).

    The thruster lag is the slowest of the thrusters that act on the translational axes.
    """
    lags = [
        t.time_constant for t in vehicle.thrusters if any(abs(v) > 0.0 for v in t.unit_wrench[:3])
    ]
    lag = max([_MIN_LAG, *lags])
    plants = tuple(
        AxisPlant(
            lag=lag,
            mass=float(vehicle.mass + vehicle.added_mass[i]),
            drag_quadratic=float(vehicle.drag_quadratic[i]),
            drag_linear=float(vehicle.drag_linear[i]),
        )
        for i in range(3)
    )
    return plants[0], plants[1], plants[2]


def force_limits(vehicle: VehicleParams, allocator: Allocator, max_tilt: float) -> FloatArray:
    """N, the body force limits [X, Y, Z] the position controller keeps to.

    Each is the allocator's ``max_wrench`` on that axis, lowered where the thrusters that make
    the force also make a moment about an unactuated axis (roll or pitch): a force ``F`` that
    gives the side moment ``k F`` tilts a gravity-stabilised vehicle to ``asin(k F / (z_g W -
    z_b B))`` in steady state, so ``F <= sin(max_tilt) (z_g W - z_b B) / k``. The RCV-150's sway
    comes from the difference of its vertrans thrusters on the upper plane: 100 N of sway puts
    85 N m of roll on it, against a restoring 359 N m; at the full 764 N it would capsize (seen
    in simulation). Its limit at 15 deg tilt is 109 N. An axis with no side moment, or a vehicle
    with no restoring moment, keeps ``max_wrench``; unactuated axes get 0.

    References:
        MITSG 82-19, ch. 5.3 (Z_g: the passive roll and pitch controller, its coupling).
    """
    limits = np.array(allocator.max_wrench[:3], dtype=float)
    restoring = float(vehicle.r_g[2]) * vehicle.weight - float(vehicle.r_b[2]) * vehicle.buoyancy
    unactuated = [a for a in (3, 4) if a not in allocator.actuated_axes]
    for j in range(3):
        if j not in allocator.actuated_axes:
            limits[j] = 0.0
            continue
        unit = np.zeros(6)
        unit[j] = 1.0
        achieved = allocator.allocate(unit).achieved
        side = max([abs(float(achieved[a])) for a in unactuated] + [0.0])
        if side > 1e-9 and restoring > 0.0:
            limits[j] = min(limits[j], math.sin(max_tilt) * restoring / side)
    return limits


def fix_observer_poles(design: AxisDesign, samples: int, rate: float) -> FloatArray:
    """z-poles (over one fix interval) that the horizontal observer's error is placed at.

    Each open-loop mode of the M-sample transition ``Phi_M = Ad^M`` (``1`` for the integrator,
    ``exp(-C/J M h)``, ``exp(-M h / T)``) that is slower than ``exp(-rate M h)`` is moved there;
    the faster ones are left where they are. Forcing a fast mode slow (or a slow one much
    faster) would need gains growing like ``exp(C/J M h)`` (measured: 1e5 at 0.5 m/s for the
    RCV-150), which amplify the fix noise; the drag and thruster modes decay by themselves.
    """
    target = math.exp(-rate * samples * design.sample_time)
    modes = np.sort(np.linalg.eigvals(np.linalg.matrix_power(design.Ad, samples)).real)[::-1]
    poles: FloatArray = np.minimum(modes, target)
    return poles


def fix_correction_gain(design: AxisDesign, samples: int, rate: float) -> FloatArray:
    """Current-estimator gain ``Lc`` for a position fix every ``samples`` samples.

    ``Phi_M = Ad^M``; ``L_M`` places ``eig(Phi_M - L_M Cd)`` at :func:`fix_observer_poles`;
    ``Lc = Phi_M^-1 L_M``. Corrected at a fix with ``x_hat += Lc (y - x_hat[0])``, the estimate
    error then obeys ``e(next fix) = Phi_M (I - Lc Cd) e = (Phi_M - L_M Cd) e``.

    Args:
        design: the axis design (its ``Ad``, ``Cd``, sample time).
        samples: M, samples between fixes, >= 1.
        rate: 1/s, the slowest error decay rate accepted, > 0.

    References:
        Franklin, Powell and Workman, sec. 8.2.3 (current estimator, L_c = Phi^-1 L_p).
    """
    if samples < 1:
        raise DesignError(f"samples must be >= 1 (got {samples!r})")
    check_real("rate", rate, minimum=0.0, strict=True)
    phi = np.linalg.matrix_power(design.Ad, samples)
    l_m = observer_gain(phi, design.Cd, fix_observer_poles(design, samples, rate))
    # pinv, not solve: a thruster lag much shorter than the fix interval makes Phi_M singular to
    # working precision (MDL6's 0.02 s over 1 s: exp(-50)); that mode is left in place, so the
    # part of L_M along it is ~0 and is dropped.
    gain: FloatArray = np.linalg.pinv(phi) @ l_m
    return gain


class PositionController:
    """Position control of the translational axes the vehicle actuates (BodyController).

    Args:
        vehicle: the vehicle's parameters (mass, drag, buoyancy, thrusters).
        config: the tuning.
        allocator: the vehicle's allocator (its ``actuated_axes`` and ``max_wrench`` are used);
            built from ``vehicle`` if None.

    Raises:
        DesignError: a bad configuration or an axis that cannot be designed.

    References:
        MITSG 82-19, ch. 5; see the module docstring.
    """

    def __init__(
        self,
        vehicle: VehicleParams,
        config: PositionConfig | None = None,
        allocator: Allocator | None = None,
    ) -> None:
        self._config = config if config is not None else PositionConfig()
        cfg = self._config
        self._alloc = allocator if allocator is not None else Allocator(vehicle)
        self._axes = tuple(i for i in range(3) if i in self._alloc.actuated_axes)
        self._max_wrench = force_limits(vehicle, self._alloc, cfg.max_tilt)
        self._limit_list: list[float] = self._max_wrench.tolist()  # per-sample use: floats
        self._plants = axis_plants(vehicle)
        self._buoyancy_ff = np.array([0.0, 0.0, vehicle.buoyancy - vehicle.weight])
        h = cfg.sample_time
        self._fix_samples = max(1, round(cfg.fix_period / h))
        self._ctrl: dict[int, AxisController] = {}
        self._lc: dict[int, FloatArray] = {}
        for i in self._axes:
            spec = cfg.vertical if i == 2 else cfg.horizontal
            model = self._plants[i].model(0.0, cfg.speed_floor)
            design = design_axis(model, h, spec.wn, spec.zeta, spec.p3, spec.observer_speedup)
            self._ctrl[i] = AxisController(design)
            if i != 2:
                self._lc[i] = fix_correction_gain(design, self._fix_samples, cfg.fix_rate)
        self._integral = np.zeros(3)
        self._setpoint: FloatArray | None = None
        self._started = {i: False for i in self._axes}
        self._redesigns = 0
        self._overruns = 0
        self._saturated = False
        self._reason = ""
        self._last_force_ned = np.zeros(3)

    # ---------------------------------------------------------------------------------------
    # BodyController

    @property
    def sample_time(self) -> float:
        """s, the controller's sample time."""
        return self._config.sample_time

    @property
    def config(self) -> PositionConfig:
        """The tuning in force."""
        return self._config

    @property
    def active_axes(self) -> tuple[str, ...]:
        """Names of the NED axes controlled."""
        return tuple(NED_AXES[i] for i in self._axes)

    @property
    def setpoint(self) -> FloatArray | None:
        """m, NED, the set point in use (None before one is given or the first update)."""
        return None if self._setpoint is None else self._setpoint.copy()

    @property
    def estimate(self) -> FloatArray:
        """(3, 3) rows x, y, z: the estimate [position, velocity, acceleration], m, NED."""
        out = np.zeros((3, 3))
        for i, c in self._ctrl.items():
            out[i] = c.x_hat
        return out

    @property
    def force_ned(self) -> FloatArray:
        """N, NED, the last force demand before the rotation into the body."""
        return self._last_force_ned.copy()

    def design(self, axis: str) -> AxisDesign:
        """The design in force on ``axis`` (``x``, ``y`` or ``z``)."""
        return self._ctrl[NED_AXES.index(axis)].design

    def set_redesign(self, enabled: bool) -> None:
        """Switch the online redesign on or off (off: the designs in force stay)."""
        self._config = _replace_config(self._config, redesign=bool(enabled))

    def set_setpoint(self, setpoint: Any) -> str:
        """Take a new NED position set point (m); refuse a bad one, keeping the last good.

        Accepted: three finite numbers, ``0 <= z <= max_depth``, ``|x|, |y| <= max_horizontal``.
        A refusal sets :attr:`ControllerStatus.reason` to a message naming the axis and value.

        Returns:
            "" when accepted, else the reason (also in :meth:`status`), as the orientation
            controller does.
        """
        try:
            r = np.array(setpoint, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            return self._refuse(f"setpoint must be 3 numbers [x, y, z] m NED (got {setpoint!r})")
        if r.size != 3:
            return self._refuse(f"setpoint must be 3 numbers [x, y, z] m NED (got {r.size})")
        cfg = self._config
        for i, name in enumerate(NED_AXES):
            v = float(r[i])
            if not math.isfinite(v):
                return self._refuse(f"setpoint {name} = {v!r} m refused: must be finite")
            if i < 2 and abs(v) > cfg.max_horizontal:
                return self._refuse(
                    f"setpoint {name} = {v!r} m refused: |{name}| must be <= "
                    f"{cfg.max_horizontal:g} m"
                )
            if i == 2 and not 0.0 <= v <= cfg.max_depth:
                return self._refuse(
                    f"setpoint z = {v!r} m refused: depth must be in [0, {cfg.max_depth:g}] m"
                )
        self._setpoint = r
        self._reason = ""
        return ""

    def _refuse(self, reason: str) -> str:
        self._reason = reason
        return reason

    def update(self, m: Measurement) -> FloatArray:
        """One sample: the body wrench demand [X, Y, Z, 0, 0, 0] (N).

        Until the first horizontal fix the x and y axes demand nothing (they have nothing to
        start the estimate from); until a set point is given the vehicle holds where it first
        was seen.
        """
        start = time.perf_counter()
        cfg = self._config
        h = cfg.sample_time
        e = m.euler
        if type(e) is np.ndarray and e.dtype == np.float64 and e.shape == (3,):
            # rotation_matrix's entries without its conversions (the runner's own array)
            entries = rotation_entries(float(e[0]), float(e[1]), float(e[2]))
            rot = np.array(entries, dtype=np.float64).reshape(3, 3)
        else:
            rot = rotation_matrix(e)
            entries = tuple(rot.ravel().tolist())
        fix = None if m.position_fix is None else np.asarray(m.position_fix, dtype=float)
        if fix is not None and (fix.shape != (3,) or not np.all(np.isfinite(fix))):
            fix = None  # a malformed fix is ignored: the observers keep predicting
        depth = float(m.depth)
        meas: dict[int, float | None] = {0: None, 1: None, 2: None}
        if fix is not None:
            meas[0], meas[1] = float(fix[0]), float(fix[1])
        if math.isfinite(depth):
            meas[2] = depth
        # Start the axes that have a first measurement; the set point defaults to holding.
        for i in self._axes:
            y = meas[i]
            if not self._started[i] and y is not None:
                self._ctrl[i].reset([y, 0.0, 0.0])
                self._started[i] = True
        if self._setpoint is None and all(self._started.values()):
            self._setpoint = np.array(
                [float(self._ctrl[i].x_hat[0]) if i in self._ctrl else 0.0 for i in range(3)]
            )
        force = np.zeros(3)
        limits = self._ned_limits(entries)
        saturated = False
        if self._setpoint is not None:
            for i in self._axes:
                if not self._started[i]:
                    continue
                u, sat = self._axis_step(i, meas[i], float(self._setpoint[i]), limits[i], h)
                force[i] = u
                saturated |= sat
        body = rot.T.dot(force)  # the product of ``@``, without the matmul ufunc's overhead
        wrench = np.zeros(6)
        for j in self._axes:
            limit = self._limit_list[j]  # force_limits(): max_wrench, tilt-limited
            if abs(body[j]) > limit:
                body[j] = math.copysign(limit, body[j])
                saturated = True
            wrench[j] = body[j]
        self._last_force_ned = force
        self._saturated = saturated
        if time.perf_counter() - start > h:
            self._overruns += 1
        return wrench

    def status(self) -> ControllerStatus:
        """Set point, poles, gains, models, redesign and overrun counts, saturation, reason."""
        poles: dict[str, list[list[float]]] = {}
        gains: dict[str, list[float]] = {}
        models: dict[str, dict[str, float]] = {}
        for i, c in self._ctrl.items():
            d = c.design
            name = NED_AXES[i]
            poles[name] = [[float(p.real), float(p.imag)] for p in d.poles]
            gains[name] = [float(k) for k in d.K]
            mo = d.model
            models[name] = {"K1": mo.K1, "T": mo.T, "K2": mo.K2, "J": mo.J, "C": mo.C}
        sp = self._setpoint
        return ControllerStatus(
            name="position",
            active_axes=self.active_axes,
            setpoint=() if sp is None else tuple(float(sp[i]) for i in self._axes),
            poles=poles,
            gains=gains,
            model=models,
            redesigns=self._redesigns,
            overruns=self._overruns,
            saturated=self._saturated,
            reason=self._reason,
        )

    # ---------------------------------------------------------------------------------------
    # Internals

    def _ned_limits(self, rot: tuple[float, ...]) -> list[float]:
        """N per NED axis: the largest force that alone keeps every body axis within limits.

        ``rot``: R's nine entries, row-major (Python floats: cheaper than numpy indexing).
        """
        out = [math.inf, math.inf, math.inf]
        wrench = self._limit_list
        for i in self._axes:
            for j in range(3):
                g = abs(rot[3 * i + j])  # body j component of a unit NED i force: R^T[j, i]
                if g > 1e-6:
                    lim = wrench[j] / g if j in self._axes else 0.0
                    out[i] = min(out[i], lim)
        return out

    def _axis_step(
        self, i: int, y: float | None, r: float, limit: float, h: float
    ) -> tuple[float, bool]:
        cfg = self._config
        ctrl = self._ctrl[i]
        self._maybe_redesign(i)
        x = ctrl.x_hat
        if i != 2:
            if y is not None:  # a fix: current-estimator correction at the fix gain
                corrected = np.asarray(x, dtype=float) + self._lc[i] * (y - float(x[0]))
                ctrl.reset(corrected)
                x = ctrl.x_hat
            y_step = float(x[0])  # zero innovation: the observer only predicts
        else:
            y_step = float(x[0]) if y is None else y
        ff = float(self._buoyancy_ff[i] + self._integral[i])
        u_fb = ctrl.step(y_step, r, max(limit - abs(ff), _SMALL_LIMIT))
        total = u_fb + ff
        saturated = ctrl.saturated
        if abs(total) > limit:
            total = math.copysign(limit, total)
            saturated = True
        error = r - float(x[0])
        integrate = cfg.integral_rate > 0.0 and abs(error) <= cfg.integral_band
        if integrate and not (saturated and error * total > 0.0):
            ki = cfg.integral_rate * float(ctrl.design.K[0])
            self._integral[i] = _clip(float(self._integral[i]) + ki * h * error, limit)
        return total, saturated

    def _maybe_redesign(self, i: int) -> None:
        cfg = self._config
        if not cfg.redesign:
            return
        ctrl = self._ctrl[i]
        design = ctrl.design
        speed = float(ctrl.x_hat[1])
        if math.isfinite(speed):
            # AxisPlant.damping inlined (its checks passed at construction; the same floats):
            # max(2 c |v|, 2 c v_floor) + linear drag.
            plant = self._plants[i]
            c = plant.drag_quadratic
            c_new = max(2.0 * c * abs(speed), 2.0 * c * cfg.speed_floor) + plant.drag_linear
        else:
            c_new = self._plants[i].damping(speed, cfg.speed_floor)  # raises its DesignError
        c_old = design.model.C
        if abs(c_new - c_old) <= cfg.redesign_threshold * c_old:
            return
        new = design.redesigned(design.model.with_damping(c_new))
        ctrl.set_design(new)
        if i != 2:
            self._lc[i] = fix_correction_gain(new, self._fix_samples, cfg.fix_rate)
        self._redesigns += 1


def _clip(value: float, bound: float) -> float:
    """``float(np.clip(value, -bound, bound))`` on floats, without numpy's per-call overhead.

    The same comparisons in the same order as numpy's clip (max with the lower bound, then min
    with the upper), so the result is the same to the bit, signed zeros and NaN included.
    """
    low = -bound if value <= -bound else value
    return bound if low >= bound else low


def _replace_config(config: PositionConfig, **changes: Any) -> PositionConfig:
    return replace(config, **changes)
