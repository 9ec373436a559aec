"""Pole placement with an observer for one axis: ZOH, Ackermann, reference gain, online redesign.

The design of report ch. 4.6-4.7 and its Fortran (the orientation controller):

1. discretise the axis model (:class:`~uv_control_nodes.core.axis_model.AxisModel`) with a
   zero-order hold at the sample time, exactly (:func:`discretise_zoh`);
2. place the closed-loop poles at ``z = exp(s T)`` for ``s`` a complex pair of natural frequency
   ``wn`` and damping ``zeta`` and a third real pole ``-p3`` (:func:`desired_poles`,
   :func:`z_plane`) with Ackermann's formula (:func:`acker`);
3. place the observer poles the same way, ``observer_speedup`` (5 in the report) times faster,
   by duality (:func:`observer_gain`);
4. choose the reference gain ``N`` so that ``u = -K x_hat + N r`` has unit DC gain
   (:func:`reference_gain`).

:func:`design_axis` does all four, refusing what the report refuses (a sample time below 30 ms)
and what cannot be designed (uncontrollable, unobservable, non-finite, aliased poles). It is
meant to be called online at every appreciable change of the model, so it validates once and
then works on Python floats: the ZOH in closed form (:func:`discretise_axis`, checked against
:func:`discretise_zoh` and a 100-digit reference in the tests) and Ackermann for n = 3. Measured
~50 us per call on the 2-core development VM (``scipy.linalg.expm`` alone would cost 10 us
single-threaded but 0.3-1 ms when a threaded OpenBLAS has to wake its threads on a busy machine).

Shapes: matrices are 2-D; the single input and output vectors (``Bd``, ``Cd``, ``K``, ``L``) of
the design functions are 1-D of length n (a (n, 1) column or (1, n) row is accepted).

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 4.6 (control law, Ackermann), ch. 4.7
    (estimator, zero-order-hold model), Appendix (the orientation controller's Fortran: M1, N1,
    P1 from W1, ZITA1, PR1; observer W2 = 5 W1, PR2 = 5 PR1, ZITA2 = ZITA1; the 30 ms minimum).
    Franklin, Powell and Workman, Digital Control of Dynamic Systems, 3rd ed., ch. 4 and 6
    (ZOH by the exponential of the augmented matrix), ch. 8 (Ackermann's formula, the
    prediction estimator, the reference input).
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from uv_control_nodes.core.axis_model import AxisModel, DesignError, check_real
from uv_sim_node.core.types import FloatArray

__all__ = [
    "COND_LIMIT",
    "MIN_SAMPLE_TIME",
    "AxisDesign",
    "DesignError",
    "PoleSpec",
    "acker",
    "design_axis",
    "desired_poles",
    "discretise_axis",
    "discretise_zoh",
    "observer_gain",
    "reference_gain",
    "z_plane",
]

ComplexArray = npt.NDArray[np.complex128]

MIN_SAMPLE_TIME = 0.030
"""s: the report's controller refuses sampling times below 30 ms ("SMALL SAMPLE TIME")."""

COND_LIMIT = 1e12
"""Largest 2-norm condition number of the controllability (observability) matrix accepted by
Ackermann's formula. Its gain carries a relative error of about cond * eps; at 1e12 that is
2e-4, beyond which the placed poles cannot be trusted."""

_EPS = float(np.finfo(float).eps)


# --------------------------------------------------------------------------------------------
# Input checks


def _matrix(name: str, value: Any) -> FloatArray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DesignError(f"{name} must be a real array (got {value!r})") from None
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or arr.shape[0] == 0:
        raise DesignError(f"{name} must be a square n x n matrix (got shape {arr.shape})")
    if not np.all(np.isfinite(arr)):
        raise DesignError(f"{name} must be finite (got {arr.tolist()!r})")
    return arr


def _vector(name: str, value: Any, n: int) -> FloatArray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DesignError(f"{name} must be a real array (got {value!r})") from None
    if arr.size != n or arr.ndim > 2 or (arr.ndim == 2 and 1 not in arr.shape):
        raise DesignError(f"{name} must be a vector of length {n} (got shape {arr.shape})")
    if not np.all(np.isfinite(arr)):
        raise DesignError(f"{name} must be finite (got {arr.tolist()!r})")
    return arr.reshape(n)


def _poles(name: str, value: Any, n: int) -> ComplexArray:
    try:
        arr = np.asarray(value, dtype=complex).reshape(-1)
    except (TypeError, ValueError):
        raise DesignError(f"{name} must be an array of numbers (got {value!r})") from None
    if arr.size != n:
        raise DesignError(f"{name} must hold {n} poles, one per state (got {arr.size})")
    if not np.all(np.isfinite(arr)):
        raise DesignError(f"{name} must be finite (got {arr.tolist()!r})")
    return arr


# --------------------------------------------------------------------------------------------
# Zero-order hold


def discretise_zoh(A: Any, B: Any, T: float) -> tuple[FloatArray, FloatArray]:
    """Exact zero-order-hold discretisation of ``x' = A x + B u`` at the sample time ``T``.

    ``Ad = exp(A T)`` and ``Bd = integral_0^T exp(A s) ds B``, both read off the exponential of
    the augmented matrix ``[[A, B], [0, 0]] T`` (no series truncation; scipy's scaling and
    squaring Pade, accurate to a few eps for the well-scaled 4x4 of an axis).

    Args:
        A: (n, n) continuous state matrix.
        B: (n, m) input matrix, or (n,) for a single input (then ``Bd`` is (n,) too).
        T: s, the sample time, > 0.

    Returns:
        ``(Ad, Bd)``, shaped like ``A`` and ``B``.

    Raises:
        DesignError: bad shapes, non-finite entries, ``T`` not > 0.

    References:
        Franklin, Powell and Workman, Digital Control of Dynamic Systems, 3rd ed., sec. 4.3.3
        and 6.2 (Phi and Gamma from one matrix exponential); MITSG 82-19, ch. 4.7 (the report
        expands the series instead).
    """
    a = _matrix("A", A)
    n = a.shape[0]
    try:
        b = np.asarray(B, dtype=float)
    except (TypeError, ValueError):
        raise DesignError(f"B must be a real array (got {B!r})") from None
    one_d = b.ndim == 1
    b2 = b.reshape(n, 1) if one_d and b.size == n else b
    if b2.ndim != 2 or b2.shape[0] != n:
        raise DesignError(f"B must have {n} rows to match A (got shape {b.shape})")
    if not np.all(np.isfinite(b2)):
        raise DesignError(f"B must be finite (got {b2.tolist()!r})")
    h = check_real("T", T, minimum=0.0, strict=True)
    ad, bd = _zoh(a, b2, h)
    return ad, (bd.reshape(n) if one_d else bd)


def _zoh(a: FloatArray, b: FloatArray, h: float) -> tuple[FloatArray, FloatArray]:
    """ZOH of checked (n, n), (n, m) arrays: the unchecked core of :func:`discretise_zoh`."""
    n, m = b.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a
    aug[:n, n:] = b
    # Imported here: scipy.linalg is ~0.5 s of a command's start, and a batch run that never
    # designs a controller (open loop) imports this module through closed_loop all the same.
    from scipy.linalg import expm  # noqa: PLC0415

    e = expm(aug * h)
    return e[:n, :n].copy(), e[:n, n:].copy()


_FACTORIAL = [float(math.factorial(k)) for k in range(32)]
_TAYLOR_SPREAD = 0.25
"""Point sets narrower than this use the Taylor series, wider ones the recurrence."""
_TAYLOR_TERMS = 12  # centred points |y| <= 1/8: tail < 0.125^12 / 12! ~ 1e-19 of the sum


def _exp_divided_difference(points: Sequence[float]) -> float:
    """The divided difference exp[x0, ..., xn] of the exponential, accurate to a few eps.

    Two points: ``e^hi (1 - e^-d) / d`` with ``d = hi - lo`` through ``expm1`` (exact to an ulp,
    no overflow). More points within a spread of :data:`_TAYLOR_SPREAD`: the Taylor series about
    their midpoint mu, ``exp[x] = e^mu sum_k h_k(x - mu) / (n + k)!`` with ``h_k`` the complete
    homogeneous symmetric polynomials (converging like 0.125^k / k!). Wider sets: the recurrence
    on the sorted points, dividing by the spread (> 1/4); the two sub-differences are positive
    with the upper one the larger, so the cancellation costs a few bits at most. Repeated
    points are allowed (they give derivatives).
    """
    n = len(points) - 1
    if n == 0:
        return math.exp(points[0])
    lo = min(points)
    hi = max(points)
    d = hi - lo
    if n == 1:
        return math.exp(hi) * (-math.expm1(-d) / d) if d > 0.0 else math.exp(hi)
    if d <= _TAYLOR_SPREAD:
        mu = 0.5 * (lo + hi)
        h = [1.0] + [0.0] * _TAYLOR_TERMS
        for p in points:
            y = p - mu
            for k in range(1, _TAYLOR_TERMS + 1):
                h[k] += y * h[k - 1]
        total = 0.0
        for k in range(_TAYLOR_TERMS, -1, -1):  # smallest terms first
            total += h[k] / _FACTORIAL[n + k]
        return math.exp(mu) * total
    ordered = sorted(points)
    upper = _exp_divided_difference(ordered[1:])
    lower = _exp_divided_difference(ordered[:-1])
    return (upper - lower) / d


def discretise_axis(model: AxisModel, sample_time: float) -> tuple[FloatArray, FloatArray]:
    """Exact ZOH of an :class:`AxisModel` in closed form, without a general matrix exponential.

    It gives the same ``(Ad, Bd)`` as :func:`discretise_zoh` of ``model.continuous()``.

    The two stable open-loop pole rates are ``1/T`` and ``C/J``; call the smaller ``l1`` and
    the larger ``l2``. In the chain coordinates ``z = [theta, theta_dot, w]`` with ``w =
    theta_ddot + l1 theta_dot`` the axis is the upper bidiagonal ``[[0, 1, 0], [0, -l1, 1], [0,
    0, -l2]]`` fed by ``K u`` into ``w`` (``w' = -l2 w + K u``). The exponential of a bidiagonal
    matrix is given entry by entry by divided differences of exp at its diagonal (Opitz's
    formula); the ZOH input column is the last column of the exponential of the augmented 4x4,
    whose input state adds the point 0. ``x = P z`` with ``P = [[1, 0, 0], [0, 1, 0], [0, -l1,
    1]]`` returns to the report's states; using the smaller rate in ``P`` keeps the transform
    well conditioned when one pole is much faster than the other.

    All the arithmetic is on Python floats: some 10-20 us, and immune to the BLAS thread start-up
    that makes ``scipy.linalg.expm`` of a 4x4 take 0.3-1 ms on a loaded machine with a threaded
    OpenBLAS (it is ~12 us single-threaded).

    Args:
        model: the axis model.
        sample_time: s, > 0.

    Returns:
        ``(Ad, Bd)``: (3, 3) and (3,).

    Raises:
        DesignError: ``sample_time`` not finite and > 0.

    References:
        Opitz (1964), Steigungsmatrizen, ZAMM 44, T52-T54 (divided differences as a function of
        a bidiagonal matrix); Higham, Functions of Matrices (2008), Thm 4.11 and ch. 10;
        MITSG 82-19, ch. 4.7 (the report's closed form of e^(Mt) with D1, D2, D3, a = 1/T,
        b = c/j).
    """
    ad, bd = _axis_zoh(model, check_real("sample_time", sample_time, minimum=0.0, strict=True))
    return np.array(ad), np.array(bd)


def _axis_zoh(model: AxisModel, h: float) -> tuple[list[list[float]], list[float]]:
    """:func:`discretise_axis` on Python floats: (Ad rows, Bd)."""
    r_lag = 1.0 / model.T
    r_body = model.C / model.J
    l1, l2 = (r_lag, r_body) if r_lag <= r_body else (r_body, r_lag)
    k = model.K
    p1 = -l1 * h
    p2 = -l2 * h
    e1 = math.exp(p1)
    e2 = math.exp(p2)
    dd = _exp_divided_difference
    d_01 = dd((0.0, p1))
    d_12 = dd((p1, p2))
    d_20 = dd((p2, 0.0))
    d_012 = dd((0.0, p1, p2))
    d_0120 = dd((0.0, p1, p2, 0.0))
    # exp(M h) in z coordinates (upper triangular) and the ZOH input column.
    z01 = h * d_01
    z02 = h * h * d_012
    z12 = h * d_12
    g0 = k * h * h * h * d_0120
    g1 = k * h * h * d_012
    g2 = k * h * d_20
    # Ad = P Phi_z P^-1 with P^-1 = [[1, 0, 0], [0, 1, 0], [0, l1, 1]]; Bd = P Gamma_z.
    ad = [
        [1.0, z01 + l1 * z02, z02],
        [0.0, e1 + l1 * z12, z12],
        [0.0, l1 * (e2 - e1 - l1 * z12), e2 - l1 * z12],
    ]
    return ad, [g0, g1, g2 - l1 * g1]


# --------------------------------------------------------------------------------------------
# Poles


@dataclass(frozen=True)
class PoleSpec:
    """The design's pole specification, as in the report's ``W1, ZITA1, PR1``.

    Args:
        wn: rad/s, natural frequency of the dominant complex pair, > 0.
        zeta: damping ratio of the pair, > 0 (>= 1 gives two real poles).
        p3: 1/s, rate of the third real pole ``s = -p3``, > 0 (the report's PR1, entered
            positive).
        observer_speedup: the observer poles are ``wn * speedup``, ``p3 * speedup``, same
            zeta; > 0 (5 in the report).

    Raises:
        DesignError: a field not finite or not > 0, naming it and its value.
    """

    wn: float
    zeta: float
    p3: float
    observer_speedup: float = 5.0

    def __post_init__(self) -> None:
        for name in ("wn", "zeta", "p3", "observer_speedup"):
            object.__setattr__(
                self, name, check_real(name, getattr(self, name), minimum=0.0, strict=True)
            )

    def controller_poles(self) -> ComplexArray:
        """1/s: the closed-loop s-plane poles."""
        return desired_poles(self.wn, self.zeta, self.p3)

    def observer_poles(self) -> ComplexArray:
        """1/s: the observer s-plane poles (``observer_speedup`` times faster)."""
        k = self.observer_speedup
        return desired_poles(self.wn * k, self.zeta, self.p3 * k)


def desired_poles(wn: float, zeta: float, p3: float) -> ComplexArray:
    """s-plane poles: a pair of natural frequency ``wn`` and damping ``zeta``, and ``-p3``.

    ``s = -zeta wn +- j wn sqrt(1 - zeta^2)`` and ``s = -p3``; for ``zeta >= 1`` the pair is real,
    ``-wn (zeta -+ sqrt(zeta^2 - 1))``.

    Args:
        wn: rad/s, > 0.
        zeta: > 0.
        p3: 1/s, > 0 (the pole is at ``-p3``).

    Returns:
        complex (3,) array ``[pair +, pair -, -p3]``.

    Raises:
        DesignError: an argument not finite or not > 0.

    References:
        MITSG 82-19, Appendix (WD1 = W1 sqrt(1 - ZITA1^2), ED1 = exp(-ZITA1 W1 T),
        PPR1 = exp(-PR1 T)).
    """
    w = check_real("wn", wn, minimum=0.0, strict=True)
    z = check_real("zeta", zeta, minimum=0.0, strict=True)
    p = check_real("p3", p3, minimum=0.0, strict=True)
    root = cmath.sqrt(z * z - 1.0)  # imaginary for zeta < 1
    return np.array([w * (-z + root), w * (-z - root), -p], dtype=complex)


def z_plane(s_poles: Any, sample_time: float) -> ComplexArray:
    """Map s-plane poles to the z-plane of the sampled system: ``z = exp(s T)``.

    Args:
        s_poles: 1/s, complex array.
        sample_time: s, > 0.

    Raises:
        DesignError: non-finite poles or a bad sample time.
    """
    s = np.asarray(s_poles, dtype=complex).reshape(-1)
    if not np.all(np.isfinite(s)):
        raise DesignError(f"s_poles must be finite (got {s.tolist()!r})")
    h = check_real("sample_time", sample_time, minimum=0.0, strict=True)
    return np.exp(s * h)


def _real_poly(poles: ComplexArray, name: str) -> list[float]:
    """Monic coefficients [1, c1, ..., cn] of prod(z - p), refused unless they are real."""
    coeffs: list[complex] = [1.0 + 0.0j]
    for p in poles.tolist():
        nxt = [coeffs[0]]
        nxt.extend(coeffs[i] - p * coeffs[i - 1] for i in range(1, len(coeffs)))
        nxt.append(-p * coeffs[-1])
        coeffs = nxt
    scale = max(abs(c) for c in coeffs)
    if max(abs(c.imag) for c in coeffs) > 1e-9 * scale:
        raise DesignError(
            f"{name} must be real or come in complex-conjugate pairs (got {poles.tolist()!r})"
        )
    return [c.real for c in coeffs]


# --------------------------------------------------------------------------------------------
# Ackermann's formula, controller and observer


def acker(Ad: Any, Bd: Any, poles: Any) -> FloatArray:
    """State-feedback gain ``K`` placing the eigenvalues of ``Ad - Bd K`` at ``poles``.

    Ackermann's formula, ``K = [0 ... 0 1] W^-1 alpha(Ad)``, with ``W = [Bd, Ad Bd, ...,
    Ad^(n-1) Bd]`` the controllability matrix and ``alpha`` the desired characteristic
    polynomial. Single input only. Controllability is checked first from the singular values of
    ``W``: exactly rank deficient (uncontrollable) and condition number above
    :data:`COND_LIMIT` (numerically uncontrollable) are refused.

    Args:
        Ad: (n, n) state matrix (discrete or continuous: the formula is the same).
        Bd: (n,) or (n, 1) input vector.
        poles: n desired closed-loop poles, real or in conjugate pairs.

    Returns:
        (n,) gain ``K`` for ``u = -K x``.

    Raises:
        DesignError: bad shapes or non-finite entries; poles not conjugate-closed; (Ad, Bd)
            uncontrollable or ill-conditioned.

    References:
        MITSG 82-19, ch. 4.6 (Ackermann's formula); Franklin, Powell and Workman, Digital
        Control of Dynamic Systems, 3rd ed., sec. 8.1.3; python-control ``place_acker``.
    """
    a = _matrix("Ad", Ad)
    n = a.shape[0]
    b = _vector("Bd", Bd, n)
    p = _poles("poles", poles, n)
    return _place(a, b, _real_poly(p, "poles"), "uncontrollable", "(Ad, Bd)")


def observer_gain(Ad: Any, Cd: Any, poles: Any) -> FloatArray:
    """Observer gain ``L`` placing the eigenvalues of ``Ad - L Cd`` at ``poles``, by duality.

    ``L^T = acker(Ad^T, Cd^T, poles)``: the observer's error dynamics ``e(k+1) = (Ad - L Cd)
    e(k)`` are the transpose of a state-feedback problem. Observability is checked first
    (rank and condition number of ``[Cd; Cd Ad; ...]``, as in :func:`acker`).

    Args:
        Ad: (n, n) state matrix.
        Cd: (n,) or (1, n) output row.
        poles: n desired observer poles, real or in conjugate pairs.

    Returns:
        (n,) gain ``L``.

    Raises:
        DesignError: bad shapes or non-finite entries; poles not conjugate-closed; (Ad, Cd)
            unobservable or ill-conditioned.

    References:
        MITSG 82-19, ch. 4.7 and Appendix (L1, L2, L3 from the observer's M2, N2, P2);
        Franklin, Powell and Workman, sec. 8.2.1 (prediction estimator, duality).
    """
    a = _matrix("Ad", Ad)
    n = a.shape[0]
    c = _vector("Cd", Cd, n)
    p = _poles("poles", poles, n)
    return _place(a.T, c, _real_poly(p, "poles"), "unobservable", "(Ad, Cd)")


def _place(
    a: FloatArray, b: FloatArray, coeffs: list[float], failure: str, pair: str
) -> FloatArray:
    """Ackermann on checked arrays; ``failure``/``pair`` word the controllability refusal."""
    n = a.shape[0]
    w = np.empty((n, n))
    col = b
    for k in range(n):
        w[:, k] = col
        col = a @ col
    sv = np.linalg.svd(w, compute_uv=False)
    tol = sv[0] * n * _EPS
    rank = int(np.count_nonzero(sv > tol)) if sv[0] > 0.0 else 0
    matrix = "controllability" if failure == "uncontrollable" else "observability"
    if rank < n:
        raise DesignError(f"{pair} is {failure}: its {matrix} matrix has rank {rank} < {n}")
    cond = float(sv[0] / sv[-1])
    if cond > COND_LIMIT:
        raise DesignError(
            f"{pair} is numerically {failure}: the {matrix} matrix has condition number "
            f"{cond:.3g} > {COND_LIMIT:.0e}"
        )
    eye = np.eye(n)
    alpha = eye
    for c in coeffs[1:]:  # Horner: alpha(a) = a^n + c1 a^(n-1) + ... + cn I
        alpha = alpha @ a + c * eye
    last = np.zeros(n)
    last[-1] = 1.0
    row = np.linalg.solve(w.T, last)  # the last row of W^-1
    gain: FloatArray = row @ alpha
    return gain


def _place3(
    a: list[list[float]], b: list[float], coeffs: list[float], failure: str, pair: str
) -> list[float]:
    """:func:`_place` for n = 3 on Python floats (the online redesign's path, ~5 us).

    The last row of ``W^-1`` for ``W = [c0, c1, c2]`` is ``(c0 x c1) / det W``. The guard uses the
    Frobenius condition number, an upper bound of the 2-norm one within a factor 3; only when it
    is over the limit is the exact (SVD) test of :func:`_place` consulted, so both paths accept
    and refuse the same models.
    """
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    c0 = b
    c1 = [
        a00 * c0[0] + a01 * c0[1] + a02 * c0[2],
        a10 * c0[0] + a11 * c0[1] + a12 * c0[2],
        a20 * c0[0] + a21 * c0[1] + a22 * c0[2],
    ]
    c2 = [
        a00 * c1[0] + a01 * c1[1] + a02 * c1[2],
        a10 * c1[0] + a11 * c1[1] + a12 * c1[2],
        a20 * c1[0] + a21 * c1[1] + a22 * c1[2],
    ]
    x01 = [
        c0[1] * c1[2] - c0[2] * c1[1],
        c0[2] * c1[0] - c0[0] * c1[2],
        c0[0] * c1[1] - c0[1] * c1[0],
    ]
    x12 = [
        c1[1] * c2[2] - c1[2] * c2[1],
        c1[2] * c2[0] - c1[0] * c2[2],
        c1[0] * c2[1] - c1[1] * c2[0],
    ]
    x20 = [
        c2[1] * c0[2] - c2[2] * c0[1],
        c2[2] * c0[0] - c2[0] * c0[2],
        c2[0] * c0[1] - c2[1] * c0[0],
    ]
    det = x01[0] * c2[0] + x01[1] * c2[1] + x01[2] * c2[2]
    norm_w = math.sqrt(sum(v * v for v in (*c0, *c1, *c2)))
    norm_x = math.sqrt(sum(v * v for v in (*x01, *x12, *x20)))
    if not (det != 0.0 and math.isfinite(det) and norm_w * norm_x <= COND_LIMIT * abs(det)):
        gain: list[float] = _place(np.array(a), np.array(b), coeffs, failure, pair).tolist()
        return gain
    r = [v / det for v in x01]
    # K = r alpha(A) = r A^3 + k1 r A^2 + k2 r A + k3 r, by Horner on the row vector.
    _, k1, k2, k3 = coeffs
    v = r
    for c in (k1, k2, k3):
        v = [
            v[0] * a00 + v[1] * a10 + v[2] * a20 + c * r[0],
            v[0] * a01 + v[1] * a11 + v[2] * a21 + c * r[1],
            v[0] * a02 + v[1] * a12 + v[2] * a22 + c * r[2],
        ]
    return v


# --------------------------------------------------------------------------------------------
# Reference gain


def reference_gain(Ad: Any, Bd: Any, Cd: Any, K: Any) -> float:
    """Reference gain ``N`` so that ``u = -K x + N r`` gives a closed-loop DC gain of one.

    The closed loop ``x(k+1) = (Ad - Bd K) x(k) + Bd N r`` settles at ``x = (I - Ad + Bd K)^-1 Bd
    N r``, so ``N = 1 / (Cd (I - Ad + Bd K)^-1 Bd)``. For an axis with an integrator and
    ``Cd = [1, 0, 0]`` this is exactly ``K[0]``.

    Args:
        Ad: (n, n) discrete state matrix.
        Bd: (n,) input vector.
        Cd: (n,) output row.
        K: (n,) state-feedback gain.

    Returns:
        The scalar ``N``.

    Raises:
        DesignError: bad shapes or non-finite entries; a closed-loop pole at z = 1 or a zero at
            z = 1 (no finite ``N`` gives unit DC gain).

    References:
        Franklin, Powell and Workman, sec. 8.4.2 (reference input, N = N_u + K N_x); MITSG
        82-19, Appendix (N = NU/DN).
    """
    a = _matrix("Ad", Ad)
    n = a.shape[0]
    return _reference_gain(a, _vector("Bd", Bd, n), _vector("Cd", Cd, n), _vector("K", K, n))


def _reference_gain(a: FloatArray, b: FloatArray, c: FloatArray, k: FloatArray) -> float:
    n = a.shape[0]
    m = np.eye(n) - a + np.outer(b, k)
    try:
        xs = np.linalg.solve(m, b)
    except np.linalg.LinAlgError:
        raise DesignError("the closed loop has a pole at z = 1: its DC gain is infinite") from None
    dc = float(c @ xs)
    if not math.isfinite(dc) or abs(dc) <= _EPS * float(np.linalg.norm(c) * np.linalg.norm(xs)):
        raise DesignError(f"the closed loop's DC gain is {dc!r}: no reference gain makes it 1")
    return 1.0 / dc


# --------------------------------------------------------------------------------------------
# The axis design


@dataclass(frozen=True, eq=False)
class AxisDesign:
    """A pole-placement controller with observer for one axis at one operating point.

    Build it with :func:`design_axis`. The arrays are read-only.

    Attributes:
        Ad: (3, 3) ZOH state matrix (Phi).
        Bd: (3,) ZOH input vector (Gamma).
        Cd: (3,) output row, ``[1, 0, 0]`` (the angle is measured).
        K: (3,) state-feedback gain, ``u = -K x_hat + N r``.
        N: reference gain, unit DC gain from ``r`` to ``theta``.
        L: (3,) observer gain (predictor form, see :class:`~.observer.Observer`).
        poles: (3,) complex, the placed closed-loop z-poles, eigenvalues of ``Ad - Bd K``.
        observer_poles: (3,) complex, the placed observer z-poles, eigenvalues of ``Ad - L Cd``.
        sample_time: s.
        model: the design model at this operating point.
        spec: the s-plane specification the poles came from.
    """

    Ad: FloatArray
    Bd: FloatArray
    Cd: FloatArray
    K: FloatArray
    N: float
    L: FloatArray
    poles: ComplexArray
    observer_poles: ComplexArray
    sample_time: float
    model: AxisModel
    spec: PoleSpec

    def __post_init__(self) -> None:
        for name in ("Ad", "Bd", "Cd", "K", "L", "poles", "observer_poles"):
            getattr(self, name).flags.writeable = False

    @property
    def closed_loop(self) -> FloatArray:
        """(3, 3) ``Ad - Bd K``, the state-feedback closed loop."""
        result: FloatArray = self.Ad - np.outer(self.Bd, self.K)
        return result

    @property
    def observer_error_matrix(self) -> FloatArray:
        """(3, 3) ``Ad - L Cd``: the observer error obeys ``e(k+1) = (Ad - L Cd) e(k)``."""
        result: FloatArray = self.Ad - np.outer(self.L, self.Cd)
        return result

    def redesigned(self, model: AxisModel, sample_time: float | None = None) -> AxisDesign:
        """The same pole specification for a new operating point (the online redesign).

        Args:
            model: the design model at the new operating point.
            sample_time: s, or None to keep this design's.

        Raises:
            DesignError: as :func:`design_axis`.
        """
        s = self.spec
        h = self.sample_time if sample_time is None else sample_time
        return design_axis(model, h, s.wn, s.zeta, s.p3, s.observer_speedup)


def design_axis(
    model: AxisModel,
    sample_time: float,
    wn: float,
    zeta: float,
    p3: float,
    observer_speedup: float = 5.0,
) -> AxisDesign:
    """Design the pole-placement controller and observer of one axis (report ch. 4.6-4.7).

    ZOH of ``model`` at ``sample_time``; controller poles ``exp(s T)`` for ``s`` from ``(wn,
    zeta, p3)``; observer poles from ``(observer_speedup wn, zeta, observer_speedup p3)``; gains
    by Ackermann; ``N`` for unit DC gain.

    Args:
        model: the axis model at the operating point.
        sample_time: s, >= :data:`MIN_SAMPLE_TIME` (30 ms).
        wn: rad/s, natural frequency of the closed-loop pair, > 0.
        zeta: damping ratio of the pair, > 0.
        p3: 1/s, the third closed-loop pole is at ``s = -p3``, > 0.
        observer_speedup: observer poles this many times faster, > 0 (the report: 5).

    Returns:
        The :class:`AxisDesign`.

    Raises:
        DesignError: ``model`` not an :class:`AxisModel`; a non-finite or out-of-range number
            (named, with its value); ``sample_time`` below 30 ms ("SMALL SAMPLE TIME"); a
            pole pair whose damped frequency times the sample time reaches pi (it would alias);
            the model uncontrollable (e.g. zero gain ``K1 K2``) or unobservable.

    References:
        MITSG 82-19, ch. 4.6-4.7 and Appendix (the orientation controller).
    """
    if not isinstance(model, AxisModel):
        raise DesignError(f"model must be an AxisModel (got {model!r})")
    h = check_real("sample_time", sample_time, minimum=0.0, strict=True)
    if h < MIN_SAMPLE_TIME:
        raise DesignError(
            f"sample_time {h!r} s is below {MIN_SAMPLE_TIME} s: SMALL SAMPLE TIME (the report "
            "refuses < 30 ms)"
        )
    spec = PoleSpec(wn, zeta, p3, observer_speedup)
    s_ctrl = spec.controller_poles()
    s_obs = spec.observer_poles()
    for what, s in (("controller", s_ctrl), ("observer", s_obs)):
        wd_h = abs(s[0].imag) * h
        if wd_h >= math.pi:
            raise DesignError(
                f"{what} poles alias: damped frequency {abs(s[0].imag):.6g} rad/s times "
                f"sample_time {h!r} s is {wd_h:.6g} >= pi; sample faster or slow the poles"
            )
    z_ctrl = np.exp(s_ctrl * h)
    z_obs = np.exp(s_obs * h)
    ad, bd = _axis_zoh(model, h)
    adt = [
        [ad[0][0], ad[1][0], ad[2][0]],
        [ad[0][1], ad[1][1], ad[2][1]],
        [ad[0][2], ad[1][2], ad[2][2]],
    ]
    k = _place3(ad, bd, _real_poly(z_ctrl, "poles"), "uncontrollable", "(Ad, Bd)")
    ell = _place3(
        adt, [1.0, 0.0, 0.0], _real_poly(z_obs, "observer_poles"), "unobservable", "(Ad, Cd)"
    )
    # With an integrator (Ad e1 = e1) and Cd = e1^T, x = r e1 is the closed loop's equilibrium
    # exactly when -K[0] r + N r = 0: N = K[0] (reference_gain() gives the same, see the tests).
    n_ref = k[0]
    return AxisDesign(
        Ad=np.array(ad),
        Bd=np.array(bd),
        Cd=np.array([1.0, 0.0, 0.0]),
        K=np.array(k),
        N=n_ref,
        L=np.array(ell),
        poles=z_ctrl,
        observer_poles=z_obs,
        sample_time=h,
        model=model,
        spec=spec,
    )
