"""Thruster allocation: a body-axis demand wrench to per-thruster thrust and steering angle.

This is the arithmetic of the report's remote micro, which "simply interprets the commands and
then activates the thrusters" (ch. 5.4): the surface sends a wrench ``[X, Y, Z, K, M, N]``
(body FRD, N and N*m) and the vehicle turns it into thrusts within the thrusters' limits.

One method covers the three shipped vehicles:

* Every thruster contributes its unit wrench ``w0`` (a column of ``B``, DESIGN §4). A thruster
  with a steering angle ``d`` about an axis ``k`` perpendicular to its direction ``u`` gives
  ``T (cos(d) w0 + sin(d) w1)`` with ``w1 = [k x u, r x (k x u)]``; it is split into two
  *virtual* thrusts ``a = T cos(d)`` and ``b = T sin(d)``, which enter linearly. By default
  only rudders are steered: a steering angle that gives surge, heave or heading the fixed
  directions cannot (ALVIN's stern prop); other steerable thrusters stay at zero angle.
* The actuated axes are picked greedily, in the order X, Z, N, Y, M, K, as those rows of the
  extended matrix that raise its rank. The pseudo-inverse of ``B`` restricted to those rows is
  computed once; each demand then costs one small matrix product.
* A steered thruster's ``(a, b)`` becomes ``T = hypot(a, b)`` (negative when ``a < 0``) and
  ``d = atan(b / a)``; beyond the angle limit ``d`` is clamped and ``T`` is the projection
  ``a cos(d) + b sin(d)`` of the wanted thrust vector onto the reachable one; the fixed
  thrusters are then re-solved for what remains (ALVIN's props still hold heave and roll).
* If a thruster would exceed its limit on the side of its sign, every thrust is multiplied by
  one common factor, so the achieved wrench keeps the demanded direction.

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 5.4 (the remote micro), ch. 8 (RCV-150:
    sum/difference thrusters; ALVIN: steered stern propeller and two control propellers).
    Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control (2011), ch. 11.2
    (unconstrained allocation by the pseudo-inverse of the configuration matrix).
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from uv_sim_node.core.errors import ConfigError, UvError
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import ThrusterSpec, VehicleParams

AXIS_NAMES: tuple[str, ...] = ("X", "Y", "Z", "K", "M", "N")
"""Names of the wrench components, body FRD: forces X, Y, Z (N), moments K, M, N (N*m)."""

# Rows are taken in this order when deciding which axes are actuated: surge, heave and heading
# first (the report's joystick axes), then sway, and pitch and roll last, because most vehicles
# are gravity-stabilised about those. The order decides, e.g., that ALVIN's steered stern prop
# serves yaw (with sway as a side effect) rather than sway.
_AXIS_PRIORITY = (0, 2, 5, 1, 4, 3)

# The axes a steering angle is used for by default (see ``_rudders``): surge, heave, heading.
_PRIMARY_AXES = (0, 2, 5)

# A row is actuated only if it is independent of the rows already chosen by more than this
# (smallest singular value of the row-normalised matrix): a 1000:1 lever is not a control axis.
_RANK_RTOL = 1e-3

# A row whose norm is below this fraction of B's largest entry is zero (no thruster acts on it).
_ZERO_ROW_RTOL = 1e-9

# Demands above this magnitude are normalised before the product so that nothing overflows; no
# vehicle is within a hundred orders of magnitude of it.
_HUGE = 1e150

# 1/max_reverse for a thruster that cannot reverse: finite, so that 0 * it stays 0, and large
# enough that any negative thrust scales the command to (nearly) nothing.
_NO_REVERSE_INVERSE = 1e30

# How far a steering axis may be from perpendicular to the thrust direction (|cos|).
_PERPENDICULAR_TOL = 1e-6


class AllocationError(UvError, ValueError):
    """A demand that cannot be allocated: wrong length, not numbers, NaN or Inf.

    Args:
        field: what is wrong, e.g. ``demand[3] (K)``.
        problem: e.g. ``must be finite``.
        value: the offending value.
    """

    def __init__(self, field: str, problem: str, value: Any) -> None:
        self.field = field
        self.problem = problem
        self.value = value
        super().__init__(f"{field}: {problem} (got {value!r})")


@dataclass(frozen=True, slots=True)
class Allocation:
    """What to send to the thrusters, and what it does to the body.

    Arrays are read-only: the same object may be handed out again (the last good output).

    Args:
        thrust: N (N*m for an idealised moment actuator), one per thruster in vehicle order;
            positive along the thruster's direction.
        angle: rad, steering angle per thruster (0 for fixed thrusters), about its steering axis.
        achieved: the body wrench [X, Y, Z, K, M, N] these commands produce in steady state, body
            FRD, N and N*m, including side effects on unactuated axes.
        scale: common factor (0, 1] applied because a thruster saturated; 1.0 otherwise.
        saturated: True when ``scale < 1``.
        angle_limited: True when a steering angle was clamped to its limit, so the actuated
            axes are not exactly the demand (nor parallel to it).
    """

    thrust: FloatArray
    angle: FloatArray
    achieved: FloatArray
    scale: float
    saturated: bool
    angle_limited: bool = False


@dataclass(frozen=True, slots=True)
class _Steered:
    """Bookkeeping of one steered thruster: its index and its two virtual columns."""

    index: int
    col_a: int
    col_b: int
    max_angle: float


def _read_only(array: FloatArray) -> FloatArray:
    array.flags.writeable = False
    return array


def _unit(vector: Sequence[float], field: str) -> FloatArray:
    out = np.asarray(vector, dtype=np.float64)
    norm = float(np.linalg.norm(out))
    if out.shape != (3,) or not math.isfinite(norm) or norm == 0.0:
        raise ConfigError(field, "must be a finite non-zero 3-vector", tuple(vector))
    return out / norm


def _select_axes(B: FloatArray, priority: Sequence[int] = _AXIS_PRIORITY) -> tuple[int, ...]:
    """Greedy choice of independent rows of B in ``priority`` order, sorted.

    Each row is normalised first so that the units (N vs N*m) do not decide the rank.
    """
    chosen: list[int] = []
    # Round-off in a cross product must not count as an axis once the row is normalised.
    floor = _ZERO_ROW_RTOL * float(np.abs(B).max())
    for axis in priority:
        if float(np.linalg.norm(B[axis])) <= floor:
            continue
        rows = np.array([B[i] / np.linalg.norm(B[i]) for i in [*chosen, axis]])
        singular = np.linalg.svd(rows, compute_uv=False)
        # More rows than thrust columns can never be independent (svd returns fewer values).
        if len(singular) == len(chosen) + 1 and float(singular[-1]) > _RANK_RTOL:
            chosen.append(axis)
    return tuple(sorted(chosen))


def _rudders(fixed: list[FloatArray], candidates: dict[int, FloatArray]) -> set[int]:
    """Thrusters whose steering the allocator uses by default.

    A steering angle is used only as a rudder: when it gives the vehicle one of surge, heave or
    heading that the fixed thrust directions (and the rudders found so far) cannot. Otherwise
    the thruster stays at zero angle. This is the report's use of ALVIN: the stern prop steers
    the heading, the control props push vertically (ch. 7) even though they can be trained.
    Using every steering angle would make, e.g., ALVIN's sway an "axis" whose zero demand
    forbids the stern prop to steer.
    """
    used: set[int] = set()
    columns = list(fixed)
    reached = set(_select_axes(np.array(columns).T, _PRIMARY_AXES))
    for i, column in candidates.items():
        trial = set(_select_axes(np.array([*columns, column]).T, _PRIMARY_AXES))
        if trial > reached:
            used.add(i)
            columns.append(column)
            reached = trial
    return used


class Allocator:
    """Allocates body-axis demands to a vehicle's thrusters (see the module docstring).

    Args:
        params: the vehicle; its thrusters in order, with ``unit_wrench`` filled.
        steered: names of the thrusters whose steering angle the allocator uses; the others
            are held at zero angle. Default: the rudders (a steering angle that alone gives
            surge, heave or heading), e.g. ALVIN's stern prop but not its control props.

    Raises:
        ConfigError: no thrusters, non-finite unit wrench, bad limits, a steering axis not
            perpendicular to its thruster's direction, or ``steered`` naming an unsteered
            thruster.

    References:
        MITSG 82-19, ch. 5.4 and ch. 8; Fossen (2011), ch. 11.2.
    """

    def __init__(self, params: VehicleParams, *, steered: Collection[str] | None = None) -> None:
        if not params.thrusters:
            raise ConfigError("thrusters", "vehicle has no thrusters to allocate to", ())
        fixed = [self._checked_unit_wrench(i, spec) for i, spec in enumerate(params.thrusters)]
        candidates = {
            i: self._steering_column(spec, f"thrusters[{i}]")
            for i, spec in enumerate(params.thrusters)
            if spec.steering is not None
        }
        if steered is None:
            used = _rudders(fixed, candidates)
        else:
            names = [spec.name for spec in params.thrusters]
            for name in steered:
                if name not in names or names.index(name) not in candidates:
                    raise ConfigError("steered", "names no thruster with steering", name)
            used = {names.index(name) for name in steered}

        columns: list[FloatArray] = []
        steered_specs: list[_Steered] = []
        physical_cols: list[int] = []
        for i, spec in enumerate(params.thrusters):
            physical_cols.append(len(columns))
            columns.append(fixed[i])
            if i in used and spec.steering is not None:
                columns.append(candidates[i])
                steered_specs.append(
                    _Steered(i, len(columns) - 2, len(columns) - 1, spec.steering.max_angle)
                )
        self._steered = tuple(steered_specs)

        self._params = params
        self._n = len(params.thrusters)
        self._B_ext = _read_only(np.array(columns, dtype=np.float64).T.copy())
        self._physical_cols = np.array(physical_cols, dtype=np.intp)
        self._axes = _select_axes(self._B_ext)
        restricted = self._B_ext[list(self._axes)]
        pinv = np.linalg.pinv(restricted)
        # The full-width pseudo-inverse has zero columns for unactuated axes: one product then
        # maps the 6-vector demand, with no indexing on the hot path.
        self._P = np.zeros((self._B_ext.shape[1], 6))
        self._P[:, list(self._axes)] = pinv
        self._steered_cols, self._fixed_cols, self._fixed_index, self._P_fixed = (
            self._fixed_resolver(physical_cols)
        )
        self._inv_forward = np.array([1.0 / t.max_forward for t in params.thrusters])
        self._neg_inv_reverse = np.array(
            [
                -1.0 / t.max_reverse if t.max_reverse > 0.0 else -_NO_REVERSE_INVERSE
                for t in params.thrusters
            ]
        )
        self._inv_forward_list: list[float] = self._inv_forward.tolist()  # for _ratio
        self._neg_inv_reverse_list: list[float] = self._neg_inv_reverse.tolist()
        self._zero_angle = _read_only(np.zeros(self._n))
        self._max_wrench = _read_only(self._compute_max_wrench())

    @staticmethod
    def _checked_unit_wrench(i: int, spec: ThrusterSpec) -> FloatArray:
        """The thruster's unit wrench at zero steering, with its limits checked."""
        name = f"thrusters[{i}]"
        w0 = np.asarray(spec.unit_wrench, dtype=np.float64)
        if w0.shape != (6,) or not np.isfinite(w0).all():
            raise ConfigError(f"{name}.unit_wrench", "must be 6 finite numbers", spec.unit_wrench)
        if not (math.isfinite(spec.max_forward) and spec.max_forward > 0.0):
            raise ConfigError(f"{name}.max_forward", "must be finite and > 0", spec.max_forward)
        if not (math.isfinite(spec.max_reverse) and spec.max_reverse >= 0.0):
            raise ConfigError(f"{name}.max_reverse", "must be finite and >= 0", spec.max_reverse)
        return w0

    @staticmethod
    def _steering_column(spec: ThrusterSpec, name: str) -> FloatArray:
        """Unit wrench of the thrust component that steering turns in: [k x u, r x (k x u)]."""
        assert spec.steering is not None
        max_angle = spec.steering.max_angle
        if not (math.isfinite(max_angle) and max_angle >= 0.0):
            raise ConfigError(f"{name}.steering.max_angle", "must be finite and >= 0", max_angle)
        u = _unit(spec.direction, f"{name}.direction")
        k = _unit(spec.steering.axis, f"{name}.steering.axis")
        if abs(float(k @ u)) > _PERPENDICULAR_TOL:
            raise ConfigError(
                f"{name}.steering.axis",
                "must be perpendicular to the thrust direction",
                tuple(spec.steering.axis),
            )
        side = np.cross(k, u)
        r = np.asarray(spec.position, dtype=np.float64)
        return np.concatenate([side, np.cross(r, side)])

    def _fixed_resolver(
        self, physical_cols: list[int]
    ) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp], npt.NDArray[np.intp], FloatArray]:
        """Columns and pseudo-inverse that re-solve the fixed thrusters for a given steered part.

        Used when a steering angle clamps: the fixed thrusters then take up what they can of the
        residual (e.g. ALVIN's control props cancel the roll moment of the clamped stern prop).
        """
        steered_cols = [c for s in self._steered for c in (s.col_a, s.col_b)]
        steered_index = {s.index for s in self._steered}
        fixed_index = [i for i in range(self._n) if i not in steered_index]
        fixed_cols = [physical_cols[i] for i in fixed_index]
        P_fixed = np.zeros((len(fixed_cols), 6))
        if fixed_cols and self._axes:
            restricted = self._B_ext[np.ix_(list(self._axes), fixed_cols)]
            P_fixed[:, list(self._axes)] = np.linalg.pinv(restricted)
        return (
            np.array(steered_cols, dtype=np.intp),
            np.array(fixed_cols, dtype=np.intp),
            np.array(fixed_index, dtype=np.intp),
            P_fixed,
        )

    @property
    def params(self) -> VehicleParams:
        """The vehicle this allocator was built for."""
        return self._params

    @property
    def actuated_axes(self) -> tuple[int, ...]:
        """Indices into [X, Y, Z, K, M, N] of the axes the thrusters command independently."""
        return self._axes

    @property
    def max_wrench(self) -> FloatArray:
        """Per axis, the largest |wrench| the allocator reaches for a demand on that axis alone.

        N or N*m, body FRD; the larger of the positive and the negative direction (thrusters
        may be weaker in reverse); 0 on unactuated axes.
        """
        return self._max_wrench

    @property
    def extended_matrix(self) -> FloatArray:
        """B with a second column after each steered thruster's (its ``w1``), 6 x n_virtual."""
        return self._B_ext

    def zero(self) -> Allocation:
        """All thrusters stopped, steering centred."""
        zeros = _read_only(np.zeros(self._n))
        return Allocation(zeros, self._zero_angle, _read_only(np.zeros(6)), 1.0, False)

    def check_demand(self, demand: Any) -> FloatArray:
        """Convert a demand to a float 6-vector, or raise.

        Args:
            demand: [X, Y, Z, K, M, N], body FRD, N and N*m.

        Raises:
            AllocationError: not 6 numbers, or a NaN/Inf component (named by axis).
        """
        d = self._as_array(demand)
        for value in d.tolist():  # on Python floats: cheaper than isfinite().all() for six
            if not math.isfinite(value):
                raise self._non_finite(d)
        return d

    def allocate(self, demand: Any) -> Allocation:
        """Thrusts and steering angles that produce ``demand`` on the actuated axes.

        Args:
            demand: [X, Y, Z, K, M, N], body FRD, N and N*m. Components on unactuated axes are
                ignored (``achieved`` reports what the thrusters do there).

        Returns:
            The allocation; ``achieved`` equals the demand on the actuated axes when it is
            feasible, else ``scale`` times it (same direction), unless a steering angle clamps.

        Raises:
            AllocationError: not 6 numbers, or NaN/Inf in any component.
        """
        # The node hands in float64 arrays; anything else goes through the checked conversion.
        if type(demand) is np.ndarray and demand.dtype == np.float64 and demand.shape == (6,):
            d: FloatArray = demand
        else:
            d = self._as_array(demand)
        # The usual demand, every component within +-_HUGE (a NaN fails the comparison), on
        # Python floats: cheaper than numpy's reduction for six numbers, and the same test.
        huge = _HUGE
        for value in d.tolist():
            if not -huge <= value <= huge:
                break
        else:
            return self._finish(d, 1.0)
        # One reduction catches NaN (comparison is False), Inf and huge values together.
        peak = float(np.abs(d).max())
        if not peak <= _HUGE:
            if not math.isfinite(peak):
                raise self._non_finite(d)
            return self._finish(d / peak, peak)
        return self._finish(d, 1.0)

    @staticmethod
    def _as_array(demand: Any) -> FloatArray:
        """Shape-checked float conversion (finiteness is checked by the caller)."""
        try:
            d = np.asarray(demand, dtype=np.float64)
        except (TypeError, ValueError):
            raise AllocationError(
                "demand", "must be 6 numbers [X, Y, Z, K, M, N]", demand
            ) from None
        if d.shape != (6,):
            raise AllocationError(
                "demand", "must be 6 numbers [X, Y, Z, K, M, N]", f"shape {d.shape}"
            )
        return d

    @staticmethod
    def _non_finite(d: FloatArray) -> AllocationError:
        axis = int(np.flatnonzero(~np.isfinite(d))[0])
        return AllocationError(
            f"demand[{axis}] ({AXIS_NAMES[axis]})", "must be finite", float(d[axis])
        )

    def _solve(self, d: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, bool]:
        """Unsaturated virtual thrusts, physical thrusts and angles for demand ``d``."""
        # ndarray.dot on the hot path: the same BLAS product as ``@`` (to the bit) without the
        # matmul ufunc's dispatch, which costs more than these 6-wide products.
        v = self._P.dot(d)
        if not self._steered:
            return v, v, self._zero_angle, False
        thrust = v[self._physical_cols]
        angle = np.zeros(self._n)
        limited = False
        for s in self._steered:
            a = float(v[s.col_a])
            b = float(v[s.col_b])
            # Reverse thrust (a < 0) steers the other way: keep |d| <= pi/2, sign in T.
            ang = math.atan2(b, a) if a >= 0.0 else math.atan2(-b, -a)
            if abs(ang) > s.max_angle:
                ang = math.copysign(s.max_angle, ang)
                limited = True
            c, sn = math.cos(ang), math.sin(ang)
            # Projection of the wanted thrust vector (a, b) onto the direction (cos, sin): the
            # closest reachable one; equals +-hypot(a, b) when the angle is not clamped.
            t = a * c + b * sn
            thrust[s.index] = t
            angle[s.index] = ang
            v[s.col_a] = t * c
            v[s.col_b] = t * sn
        if limited and len(self._fixed_cols):
            steered = self._steered_cols
            residual = d - self._B_ext[:, steered] @ v[steered]
            fixed = self._P_fixed @ residual
            v[self._fixed_cols] = fixed
            thrust[self._fixed_index] = fixed
        return v, thrust, angle, limited

    def _ratio(self, thrust: FloatArray) -> float:
        """max over thrusters of |t_i| / limit_i, with the limit on the side of t_i's sign."""
        # On Python floats (the same products, the same maxima): a handful of thrusters cost
        # less so than numpy's three temporaries. The thrusts are finite (a finite demand of at
        # most _HUGE through finite matrices) and so are the inverses, so no NaN is lost.
        forward, reverse = self._inv_forward_list, self._neg_inv_reverse_list
        values: list[float] = thrust.tolist()
        return max(
            t * f if t * f >= t * r else t * r
            for t, f, r in zip(values, forward, reverse, strict=True)
        )

    def _finish(self, d: FloatArray, gain: float) -> Allocation:
        """Allocate ``gain * d``, saturating by a common factor."""
        v, thrust, angle, limited = self._solve(d)
        total = self._ratio(thrust) * gain
        if total <= 1.0:
            scale, saturated, factor = 1.0, False, gain
        else:
            # total > 1 implies ratio > 0: every thrust is divided by the worst ratio.
            scale, saturated, factor = 1.0 / total, True, gain / total
        if factor != 1.0:
            v = v * factor
            thrust = v if thrust is v else thrust * factor
        achieved = self._B_ext.dot(v)  # see _solve
        # v is private to this call, so a fixed-thruster vehicle hands it out as the thrust.
        thrust.flags.writeable = False
        angle.flags.writeable = False
        achieved.flags.writeable = False
        return Allocation(thrust, angle, achieved, scale, saturated, limited)

    def _compute_max_wrench(self) -> FloatArray:
        out = np.zeros(6)
        for axis in self._axes:
            for sign in (1.0, -1.0):
                direction = np.zeros(6)
                direction[axis] = sign
                v, thrust, _, _ = self._solve(direction)
                ratio = self._ratio(thrust)
                if ratio > 0.0:
                    out[axis] = max(out[axis], abs(float((self._B_ext @ v)[axis])) / ratio)
        return out


def exclusive_with_orientation(vehicle: VehicleParams) -> bool:
    """True if position and orientation control must not run at the same time (report ch. 5.1).

    They must not when one thruster serves both a translational and a rotational actuated axis:
    the allocator's pseudo-inverse then has a thruster row with entries in a force column and a
    moment column. The RCV-150's aft thrusters give surge (sum) and yaw (difference): True. The
    idealised MDL6 has one actuator per axis: False.

    What a supervisor should do with it: when True, at most one of the position and the
    orientation modes is active; a request for the other is refused with this reason, or the
    running one is stopped first (handing over at the current pose). Yaw *hold* (a constant set
    point) may stay on under position control if the operator accepts the coupling (issue 3);
    the report's own rule is one at a time.
    """
    alloc = Allocator(vehicle)
    axes = alloc.actuated_axes
    trans = [a for a in axes if a < 3]
    rot = [a for a in axes if a >= 3]
    if not trans or not rot:
        return False
    p = np.linalg.pinv(alloc.extended_matrix[list(axes)])  # (virtual thrusters, len(axes))
    col = {a: i for i, a in enumerate(axes)}
    scale = float(np.abs(p).max())
    tol = 1e-9 * scale
    uses_t = np.abs(p[:, [col[a] for a in trans]]).max(axis=1) > tol
    uses_r = np.abs(p[:, [col[a] for a in rot]]).max(axis=1) > tol
    return bool(np.any(uses_t & uses_r))
