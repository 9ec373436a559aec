"""6-DOF rigid-body dynamics of an underwater vehicle and its fixed-step RK4 (DESIGN §3).

State x = [x, y, z, phi, theta, psi, u, v, w, p, q, r]: NED position (m) and zyx Euler angles
(rad), then body FRD linear (m/s) and angular (rad/s) velocities. Input tau = body wrench
[X, Y, Z, K, M, N] (N, N m) at the body origin; current = NED water velocity (m/s), held
constant over a step.

    (M_RB + M_A) nu_dot = tau - C_RB(nu) nu - C_A(nu_r) nu_r - D(nu_r) nu_r - g(eta)
                          - M_A [omega x v_c ; 0]
    nu_r = nu - [R^T v_current ; 0]

which is the report's p. 31 equations (with the CG offset r_g, corrected in DESIGN §3) written
in Fossen's vector form, plus the optional diagonal added mass M_A (default zero). The last
term is M_A times the rate of the current seen in the body (d/dt R^T v_c = -omega x R^T v_c for
a current constant in NED), so that the added mass acts on the relative acceleration.

The equations exist once, in the numba kernels below (``_rhs``, ``_rk4_work``, ``_simulate``);
:class:`RigidBodyModel` only checks inputs and turns status codes into :class:`ModelError`.
Thruster dynamics are not part of this state (see ``thrusters.py``).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from uv_sim_node.core.errors import ConfigError, ModelError
from uv_sim_node.core.kinematics import (
    COS_PITCH_MIN,
    euler_rate_entries,
    rotation_entries,
    rotation_matrix,
    skew,
    wrap_angle,
)
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import VehicleParams

STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
"""Names of the 12 state components, in order (used in error messages)."""

# Layout of the packed parameter vector (pack_params). Module-level ints are compile-time
# constants inside numba.
P_MASS = 0
P_WEIGHT = 1
P_BUOYANCY = 2
P_RG = 3  # 3: r_g, m
P_RB = 6  # 3: r_b, m
P_INERTIA = 9  # 9: I_o row-major, kg m^2
P_DRAG_Q_POS = 18  # 6: quadratic drag for nu_r,i >= 0
P_DRAG_Q_NEG = 24  # 6: quadratic drag for nu_r,i < 0
P_DRAG_LIN = 30  # 6: linear damping
P_ADDED = 36  # 6: diagonal added mass
P_MASS_MATRIX = 42  # 36: M = M_RB + M_A row-major
P_MASS_INV = 78  # 36: M^-1 row-major
P_SPEED_COUPLED = 114  # 1.0: translational drag C_i |V_r| u_r,i (MDL6), 0.0: C_i |u_r,i| u_r,i
P_SIZE = 115

# Status codes returned by the kernels (0 = ok).
OK = 0
SINGULAR_PITCH = 1
BAD_TAU = 2
BAD_CURRENT = 3
BAD_STATE = 10  # + index of the first non-finite component of the new state
BAD_START = 30  # + index of the first non-finite component of the state given


def mass_matrix(p: VehicleParams) -> FloatArray:
    """M = M_RB + M_A (6x6), body origin.

    M_RB = [[m I3, -m S(r_g)], [m S(r_g), I_o]], M_A = diag(added_mass).

    References:
        Fossen (2011), eq. 3.44; report p. 31 (the r_g terms of equations 1-6).
    """
    s_g = skew(p.r_g)
    m = p.mass
    mrb = np.zeros((6, 6))
    mrb[:3, :3] = m * np.eye(3)
    mrb[:3, 3:] = -m * s_g
    mrb[3:, :3] = m * s_g
    mrb[3:, 3:] = p.inertia
    return mrb + np.diag(p.added_mass)


def pack_params(p: VehicleParams) -> FloatArray:
    """The flat float64 parameter vector the kernels take (layout: the ``P_*`` offsets).

    Raises:
        ConfigError: the mass matrix is not positive definite (cannot be inverted safely): the
            vehicle file's mass, inertia, r_g and added mass do not make a body (e.g. a mass of
            1e-26 kg with the CG 0.56 m off the origin). A file's fault, exit 2 (found by the
            fuzz tests: it was a model error, exit 3).
    """
    mm = mass_matrix(p)
    if np.min(np.linalg.eigvalsh(0.5 * (mm + mm.T))) <= 0.0:
        raise ConfigError(
            "mass",
            "with inertia, r_g and added_mass, M_RB + M_A is not positive definite",
            p.mass,
            source=p.source,
        )
    out = np.zeros(P_SIZE)
    out[P_MASS] = p.mass
    out[P_WEIGHT] = p.weight
    out[P_BUOYANCY] = p.buoyancy
    out[P_RG : P_RG + 3] = p.r_g
    out[P_RB : P_RB + 3] = p.r_b
    out[P_INERTIA : P_INERTIA + 9] = np.asarray(p.inertia).reshape(9)
    out[P_DRAG_Q_POS : P_DRAG_Q_POS + 6] = p.drag_quadratic
    out[P_DRAG_Q_NEG : P_DRAG_Q_NEG + 6] = p.drag_quadratic_negative
    out[P_DRAG_LIN : P_DRAG_LIN + 6] = p.drag_linear
    out[P_ADDED : P_ADDED + 6] = p.added_mass
    out[P_MASS_MATRIX : P_MASS_MATRIX + 36] = mm.reshape(36)
    out[P_MASS_INV : P_MASS_INV + 36] = np.linalg.inv(mm).reshape(36)
    out[P_SPEED_COUPLED] = 1.0 if p.drag_speed_coupled else 0.0
    return out


@njit(cache=True)
def _cross(
    a0: float, a1: float, a2: float, b0: float, b1: float, b2: float
) -> tuple[float, float, float]:
    return (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)


@njit(cache=True)
def _net_force(
    i: int, vi: float, ci: float, tau_i: float, P: FloatArray, speed: float, coupled: bool
) -> float:
    """Axis i of f = tau - C nu - D(nu_r) nu_r - g, with ``ci`` the C and g terms, ``vi`` nu_r,i."""
    cq = P[P_DRAG_Q_POS + i] if vi >= 0.0 else P[P_DRAG_Q_NEG + i]
    magnitude = speed if (coupled and i < 3) else abs(vi)
    force: float = tau_i - ci - P[P_DRAG_LIN + i] * vi - cq * magnitude * vi
    return force


@njit(cache=True)
def _rhs(x: FloatArray, tau: FloatArray, cur: FloatArray, P: FloatArray, out: FloatArray) -> int:
    """x_dot into ``out``; returns a status code (BAD_STATE + i, SINGULAR_PITCH, else OK)."""
    for i in range(12):
        if not math.isfinite(x[i]):  # an RK4 stage state overflowed
            return BAD_STATE + i
    phi, theta, psi = x[3], x[4], x[5]
    u, v, w, p, q, r = x[6], x[7], x[8], x[9], x[10], x[11]
    ct, st = math.cos(theta), math.sin(theta)
    cf, sf = math.cos(phi), math.sin(phi)
    # Pitch must stay in the canonical (-90, 90) deg by a margin: T(Theta) is singular at +-90,
    # and a step that jumps over the window would leave cos(theta) < 0. Also catches NaN.
    if not ct >= COS_PITCH_MIN:
        return SINGULAR_PITCH
    r11, r12, r13, r21, r22, r23, r31, r32, r33 = rotation_entries(phi, theta, psi)
    _, t12, t13, _, t22, t23, _, t32, t33 = euler_rate_entries(phi, theta)

    # Kinematics: p_dot = R nu1, Theta_dot = T nu2 (report p. 32; Fossen 2011 eq. 2.40).
    out[0] = r11 * u + r12 * v + r13 * w
    out[1] = r21 * u + r22 * v + r23 * w
    out[2] = r31 * u + r32 * v + r33 * w
    out[3] = p + t12 * q + t13 * r
    out[4] = t22 * q + t23 * r
    out[5] = t32 * q + t33 * r

    m = P[P_MASS]
    wgt, buo = P[P_WEIGHT], P[P_BUOYANCY]
    xg, yg, zg = P[P_RG], P[P_RG + 1], P[P_RG + 2]
    xb, yb, zb = P[P_RB], P[P_RB + 1], P[P_RB + 2]
    i_o = P[P_INERTIA : P_INERTIA + 9]

    # Current in the body, v_c = R^T v_current, and the water-relative velocity nu_r.
    ucb = r11 * cur[0] + r21 * cur[1] + r31 * cur[2]
    vcb = r12 * cur[0] + r22 * cur[1] + r32 * cur[2]
    wcb = r13 * cur[0] + r23 * cur[1] + r33 * cur[2]
    nr0, nr1, nr2 = u - ucb, v - vcb, w - wcb

    # C_RB(nu) nu = [m w x v - m w x (w x r_g) ... ] in the DESIGN §3 form (Fossen eq. 3.60):
    #   upper: m S(nu2) nu1 - m S(nu2) S(r_g) nu2 = m (w x v) - m w x (r_g x w)
    #   lower: m S(r_g) S(nu2) nu1 - S(I_o nu2) nu2 = m r_g x (w x v) - (I_o w) x w
    wv0, wv1, wv2 = _cross(p, q, r, u, v, w)
    gw0, gw1, gw2 = _cross(xg, yg, zg, p, q, r)
    wgw0, wgw1, wgw2 = _cross(p, q, r, gw0, gw1, gw2)
    gwv0, gwv1, gwv2 = _cross(xg, yg, zg, wv0, wv1, wv2)
    h0 = i_o[0] * p + i_o[1] * q + i_o[2] * r
    h1 = i_o[3] * p + i_o[4] * q + i_o[5] * r
    h2 = i_o[6] * p + i_o[7] * q + i_o[8] * r
    hw0, hw1, hw2 = _cross(h0, h1, h2, p, q, r)
    c0 = m * (wv0 - wgw0)
    c1 = m * (wv1 - wgw1)
    c2 = m * (wv2 - wgw2)
    c3 = m * gwv0 - hw0
    c4 = m * gwv1 - hw1
    c5 = m * gwv2 - hw2

    # Added mass (diagonal): C_A(nu_r) nu_r = [w x a1 ; v_r x a1 + w x a2] with a1 = A11 v_r,
    # a2 = A22 w (Fossen eq. 6.43), and M_A times the body rate of the current,
    # [A11 (w x v_c) ; 0] (Fossen eq. 10.1 with d/dt R^T v_c = -w x R^T v_c).
    a = P[P_ADDED : P_ADDED + 6]
    a10, a11, a12 = a[0] * nr0, a[1] * nr1, a[2] * nr2
    a20, a21, a22 = a[3] * p, a[4] * q, a[5] * r
    wa0, wa1, wa2 = _cross(p, q, r, a10, a11, a12)
    va0, va1, va2 = _cross(nr0, nr1, nr2, a10, a11, a12)
    wb0, wb1, wb2 = _cross(p, q, r, a20, a21, a22)
    wc0, wc1, wc2 = _cross(p, q, r, ucb, vcb, wcb)
    c0 += wa0 + a[0] * wc0
    c1 += wa1 + a[1] * wc1
    c2 += wa2 + a[2] * wc2
    c3 += va0 + wb0
    c4 += va1 + wb1
    c5 += va2 + wb2

    # Restoring forces g(eta) (DESIGN §3; Fossen eq. 4.6), on the left-hand side.
    wb = wgt - buo
    gx, gy, gz = xg * wgt - xb * buo, yg * wgt - yb * buo, zg * wgt - zb * buo
    c0 += wb * st
    c1 += -wb * ct * sf
    c2 += -wb * ct * cf
    c3 += -gy * ct * cf + gz * ct * sf
    c4 += gz * st + gx * ct * cf
    c5 += -gx * ct * sf - gy * st

    # Net generalised force f = tau - C nu - D(nu_r) nu_r - g, drag per axis on nu_r
    # (report ch. 4.4 and 5.2: F = C V^2 per axis; optional linear term). With the speed-coupled
    # option the translational drag is C_i |V_r| u_r,i, as subroutine MDL6 computes it
    # (DRX*Y(1)*TV); for equal C_i that is the rotation-invariant drag of a sphere.
    # f is a tuple, not an array: an array here would be a heap allocation in every one of
    # the four evaluations of an RK4 step (a third of a step's time; the same arithmetic).
    speed = math.sqrt(nr0 * nr0 + nr1 * nr1 + nr2 * nr2)
    coupled = P[P_SPEED_COUPLED] != 0.0
    f = (
        _net_force(0, nr0, c0, tau[0], P, speed, coupled),
        _net_force(1, nr1, c1, tau[1], P, speed, coupled),
        _net_force(2, nr2, c2, tau[2], P, speed, coupled),
        _net_force(3, p, c3, tau[3], P, speed, coupled),
        _net_force(4, q, c4, tau[4], P, speed, coupled),
        _net_force(5, r, c5, tau[5], P, speed, coupled),
    )

    # nu_dot = M^-1 f (M = M_RB + M_A is constant: inverted once in pack_params).
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += P[P_MASS_INV + 6 * i + j] * f[j]
        out[6 + i] = acc
    return OK


@njit(cache=True)
def _check_inputs(tau: FloatArray, cur: FloatArray) -> int:
    for i in range(6):
        if not math.isfinite(tau[i]):
            return BAD_TAU
    for i in range(3):
        if not math.isfinite(cur[i]):
            return BAD_CURRENT
    return OK


@njit(cache=True)
def _rk4(
    x: FloatArray, tau: FloatArray, cur: FloatArray, dt: float, P: FloatArray, out: FloatArray
) -> int:
    """One classical RK4 step (report: "Runge-Kutta of order four"; input held over the step).

    Writes the new state into ``out``, wraps phi and psi into [-pi, pi) (as the report's code
    wraps the angles), and returns a status code. (:func:`_rk4_work` with its own scratch.)
    """
    return _rk4_work(x, tau, cur, dt, P, out, np.empty((5, 12)))


@njit(cache=True)
def _rk4_work(
    x: FloatArray,
    tau: FloatArray,
    cur: FloatArray,
    dt: float,
    P: FloatArray,
    out: FloatArray,
    work: FloatArray,
) -> int:
    """:func:`_rk4` with the stages in ``work`` (5, 12), so that a loop of steps allocates once.

    Every caller steps through this one function: the same arithmetic, the same bits.
    """
    for i in range(12):
        if not math.isfinite(x[i]):
            return BAD_START + i
    status = _check_inputs(tau, cur)
    if status != OK:
        return status
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    xt = work[4]
    status = _rhs(x, tau, cur, P, k1)
    if status != OK:
        return status
    for i in range(12):
        xt[i] = x[i] + 0.5 * dt * k1[i]
    status = _rhs(xt, tau, cur, P, k2)
    if status != OK:
        return status
    for i in range(12):
        xt[i] = x[i] + 0.5 * dt * k2[i]
    status = _rhs(xt, tau, cur, P, k3)
    if status != OK:
        return status
    for i in range(12):
        xt[i] = x[i] + dt * k3[i]
    status = _rhs(xt, tau, cur, P, k4)
    if status != OK:
        return status
    for i in range(12):
        out[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    for i in range(12):
        if not math.isfinite(out[i]):
            return BAD_STATE + i
    if not math.cos(out[4]) >= COS_PITCH_MIN:
        return SINGULAR_PITCH
    out[3] = wrap_angle(out[3])
    out[5] = wrap_angle(out[5])
    return OK


@njit(cache=True)
def _simulate(
    x0: FloatArray, taus: FloatArray, curs: FloatArray, dt: float, P: FloatArray, traj: FloatArray
) -> tuple[int, int]:
    """RK4 over all rows of ``taus``/``curs`` into ``traj`` (n+1, 12); (status, failing step)."""
    for i in range(12):
        traj[0, i] = x0[i]
    work = np.empty((5, 12))
    for k in range(taus.shape[0]):
        status = _rk4_work(traj[k], taus[k], curs[k], dt, P, traj[k + 1], work)
        if status != OK:
            return status, k
    return OK, -1


class RigidBodyModel:
    """The vehicle's 6-DOF rigid-body model (DESIGN §3) with its RK4 integrator.

    Args:
        params: the vehicle's parameters (``load_vehicle``).

    References:
        Kazerooni & Sheridan (1982), ch. 3, equations p. 31-32 (as corrected in DESIGN §3);
        Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control (2011), ch. 3, 6, 10.
    """

    def __init__(self, params: VehicleParams) -> None:
        self.params = params
        self._p = pack_params(params)
        self._mass_matrix = mass_matrix(params)

    @property
    def packed(self) -> FloatArray:
        """The packed parameter vector the kernels use (read-only copy)."""
        return self._p.copy()

    def derivatives(
        self, state: npt.ArrayLike, tau: npt.ArrayLike, current_ned: npt.ArrayLike
    ) -> FloatArray:
        """x_dot at ``state`` with body wrench ``tau`` and NED current ``current_ned``.

        Args:
            state: the 12-state (NED pose, body velocities).
            tau: body wrench [X, Y, Z, K, M, N], N and N m, at the body origin.
            current_ned: water velocity in NED, m/s.

        Raises:
            ConfigError: an input of the wrong length.
            ModelError: pitch near +-90 deg, or a non-finite input.
        """
        x, t, c = self._inputs(state, tau, current_ned)
        status = _check_inputs(t, c)
        if not np.all(np.isfinite(x)):
            status = BAD_START + int(np.argmin(np.isfinite(x)))
        out = np.empty(12)
        if status == OK:
            status = _rhs(x, t, c, self._p, out)
        if status != OK:
            raise self._error(status, x, t, c, -1)
        return out

    def step(
        self, state: npt.ArrayLike, tau: npt.ArrayLike, current_ned: npt.ArrayLike, dt: float
    ) -> FloatArray:
        """The state after one RK4 step of ``dt`` s with ``tau`` and the current held constant.

        Raises:
            ConfigError: an input of the wrong length, ``dt`` not finite and > 0.
            ModelError: pitch near +-90 deg (T(Theta) singular), or a non-finite input or
                resulting state; the message names the quantity.
        """
        x, t, c = self._inputs(state, tau, current_ned)
        _check_dt(dt)
        out = np.empty(12)
        status = _rk4(x, t, c, float(dt), self._p, out)
        if status != OK:
            raise self._error(status, x, t, c, -1)
        return out

    def simulate(
        self,
        state0: npt.ArrayLike,
        tau_steps: npt.ArrayLike,
        current_steps: npt.ArrayLike,
        dt: float,
    ) -> FloatArray:
        """Integrate n RK4 steps in one compiled loop.

        Args:
            state0: initial 12-state.
            tau_steps: (n, 6) body wrench held over each step, N and N m.
            current_steps: (n, 3) NED current over each step, m/s (a single (3,) row is used
                for every step).
            dt: s, the step.

        Returns:
            (n + 1, 12) states, row 0 = state0.

        Raises:
            ConfigError: inputs of the wrong shape, ``dt`` not finite and > 0.
            ModelError: as :meth:`step`, naming the step at which it happened.
        """
        x0 = _vector(state0, 12, "state")
        taus = np.ascontiguousarray(tau_steps, dtype=np.float64)
        if taus.ndim != 2 or taus.shape[1] != 6:
            raise ConfigError("tau_steps", "must have shape (n, 6)", taus.shape)
        curs = np.asarray(current_steps, dtype=np.float64)
        if curs.shape == (3,):
            curs = np.broadcast_to(curs, (taus.shape[0], 3))
        curs = np.ascontiguousarray(curs)
        if curs.shape != (taus.shape[0], 3):
            raise ConfigError(
                "current_steps", f"must have shape ({taus.shape[0]}, 3) or (3,)", curs.shape
            )
        _check_dt(dt)
        traj = np.empty((taus.shape[0] + 1, 12))
        status, k = _simulate(x0, taus, curs, float(dt), self._p, traj)
        if status != OK:
            raise self._error(status, traj[k], taus[k], curs[k], k)
        return traj

    def energy(self, state: npt.ArrayLike) -> float:
        """Total mechanical energy relative to water at rest, J.

        Kinetic 1/2 nu^T (M_RB + M_A) nu plus the potential of weight and buoyancy in NED
        (z down): U = -W (z + (R r_g)_z) + B (z + (R r_b)_z). Without input, drag and current it
        is conserved (C_RB and C_A do no work); drag only removes energy.

        References:
            Fossen (2011), ch. 3.3 (kinetic energy), 4.1 (restoring forces as potential).
        """
        x = _vector(state, 12, "state")
        nu = x[6:]
        rot = rotation_matrix(x[3:6])
        kinetic = 0.5 * float(nu @ self._mass_matrix @ nu)
        z_g = float(x[2]) + float(rot[2] @ self.params.r_g)
        z_b = float(x[2]) + float(rot[2] @ self.params.r_b)
        return kinetic - self.params.weight * z_g + self.params.buoyancy * z_b

    @staticmethod
    def _inputs(
        state: npt.ArrayLike, tau: npt.ArrayLike, current_ned: npt.ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        return (
            _vector(state, 12, "state"),
            _vector(tau, 6, "tau"),
            _vector(current_ned, 3, "current_ned"),
        )

    def _error(
        self, status: int, x: FloatArray, tau: FloatArray, cur: FloatArray, k: int
    ) -> ModelError:
        at = f" at step {k}" if k >= 0 else ""
        name = self.params.name
        if status == SINGULAR_PITCH:
            return ModelError(
                f"{name}: pitch theta = {math.degrees(float(x[4])):.3f} deg{at} reaches (within "
                f"{90.0 - math.degrees(math.acos(COS_PITCH_MIN)):.3g} deg) or passes +-90 deg "
                "during the step: T(Theta) is singular there and zyx Euler angles cannot carry "
                "the attitude through it (pitch must stay inside (-90, 90) deg)"
            )
        if status == BAD_TAU:
            return ModelError(f"{name}: body wrench tau{at} is not finite: {tau.tolist()}")
        if status == BAD_CURRENT:
            return ModelError(f"{name}: current_ned{at} is not finite: {cur.tolist()}")
        if status >= BAD_START:
            return ModelError(
                f"{name}: state {STATE_NAMES[status - BAD_START]}{at} is not finite: {x.tolist()}"
            )
        i = status - BAD_STATE
        return ModelError(
            f"{name}: state {STATE_NAMES[i]} became non-finite in the RK4 step{at} "
            f"(the step started from {x.tolist()}); the step may be too large for this vehicle"
        )


def _vector(value: npt.ArrayLike, length: int, what: str) -> FloatArray:
    out = np.asarray(value, dtype=np.float64)
    if out.shape != (length,):
        raise ConfigError(what, f"must have shape ({length},)", out.shape)
    return out


def _check_dt(dt: float) -> None:
    if not 0.0 < dt < math.inf:
        raise ConfigError("dt", "must be a finite number > 0 s", dt)
