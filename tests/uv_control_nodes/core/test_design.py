"""Tests of the axis design: ZOH, desired poles, Ackermann, observer gain, reference gain."""

from __future__ import annotations

import math
import subprocess
import sys
from decimal import Decimal, localcontext
from pathlib import Path

import numpy as np
import pytest
from axis_cases import CASES, MDL6, MDL6_SPEC, RCV_SPEC
from axis_cases import rcv_yaw as _rcv
from numpy.testing import assert_allclose
from scipy import signal
from scipy.linalg import expm

from uv_control_nodes.core.axis_model import AxisModel, DesignError
from uv_control_nodes.core.design import (
    COND_LIMIT,
    AxisDesign,
    acker,
    design_axis,
    desired_poles,
    discretise_axis,
    discretise_zoh,
    observer_gain,
    reference_gain,
    z_plane,
)
from uv_control_nodes.core.step_response import predicted_step, step_metrics, step_response

SAMPLE_TIMES = [0.03, 0.05, 0.1]


def _match(actual: np.ndarray, expected: np.ndarray) -> np.ndarray:
    """Reorder ``actual`` so that each entry is the one nearest the same entry of ``expected``."""
    remaining = list(np.asarray(actual, dtype=complex))
    out = []
    for e in np.asarray(expected, dtype=complex):
        i = int(np.argmin([abs(a - e) for a in remaining]))
        out.append(remaining.pop(i))
    return np.array(out)


def _assert_same_poles(actual: np.ndarray, expected: np.ndarray, rtol: float = 1e-9) -> None:
    assert_allclose(_match(actual, expected), expected, rtol=rtol, atol=0.0)


# --------------------------------------------------------------------------------------------
# ZOH


def _quadrature_bd(a: np.ndarray, b: np.ndarray, h: float, nodes: int = 24) -> np.ndarray:
    """integral_0^h expm(A s) B ds by Gauss-Legendre (exact to eps for these smooth integrands)."""
    x, w = np.polynomial.legendre.leggauss(nodes)
    s = 0.5 * h * (x + 1.0)
    total = sum(wi * expm(a * si) for wi, si in zip(w, s, strict=True))
    result: np.ndarray = 0.5 * h * total @ b
    return result


@pytest.mark.parametrize(("model", "spec"), CASES.values(), ids=CASES.keys())
@pytest.mark.parametrize("h", SAMPLE_TIMES)
def test_zoh_is_the_exponential_and_its_integral(
    model: AxisModel, spec: tuple[float, float, float], h: float
) -> None:
    """discretise_zoh gives Ad = expm(A T) and Bd = integral of expm(A s) B over one period."""
    a, b, _, _ = model.continuous()
    ad, bd = discretise_zoh(a, b, h)
    assert_allclose(ad, expm(a * h), rtol=1e-12, atol=1e-15)
    assert_allclose(bd, _quadrature_bd(a, b, h), rtol=1e-12, atol=1e-18)
    ad1, bd1 = discretise_zoh(a, b[:, 0], h)
    assert bd1.shape == (3,)
    assert_allclose(bd1, bd[:, 0], rtol=0, atol=0)
    assert_allclose(ad1, ad, rtol=0, atol=0)


def _lagrange_sylvester_reference(model: AxisModel, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(Ad, Bd) in 100-digit decimal arithmetic from the three distinct eigenvalues 0, -1/T, -C/J.

    exp(A h) = sum_i e^(l_i h) prod_(j != i) (A - l_j I) / (l_i - l_j), and Bd the same with
    (e^(l h) - 1) / l (h at l = 0) applied to B: an independent computation of the ZOH with no
    cancellation at this precision.
    """
    with localcontext() as ctx:
        ctx.prec = 100
        t, j, c = Decimal(model.T), Decimal(model.J), Decimal(model.C)
        k = Decimal(model.K1) * Decimal(model.K2) / (t * j)
        hh = Decimal(h)
        zero, one = Decimal(0), Decimal(1)
        a = [[zero, one, zero], [zero, zero, one], [zero, -c / (t * j), -(t * c + j) / (t * j)]]
        lam = [zero, -one / t, -c / j]
        eye = [[one if r == q else zero for q in range(3)] for r in range(3)]

        def mul(x: list[list[Decimal]], y: list[list[Decimal]]) -> list[list[Decimal]]:
            return [
                [sum((x[r][m] * y[m][q] for m in range(3)), zero) for q in range(3)]
                for r in range(3)
            ]

        ad = [[zero] * 3 for _ in range(3)]
        gam = [[zero] * 3 for _ in range(3)]
        for i in range(3):
            p = eye
            for q in range(3):
                if q != i:
                    shifted = [[a[r][s] - lam[q] * eye[r][s] for s in range(3)] for r in range(3)]
                    p = [[v / (lam[i] - lam[q]) for v in row] for row in mul(p, shifted)]
            e = (lam[i] * hh).exp()
            g = hh if lam[i] == 0 else (e - one) / lam[i]
            for r in range(3):
                for s in range(3):
                    ad[r][s] += e * p[r][s]
                    gam[r][s] += g * p[r][s]
        return (
            np.array([[float(v) for v in row] for row in ad]),
            np.array([float(gam[r][2] * k) for r in range(3)]),
        )


CLOSED_FORM_MODELS = {
    **{name: model for name, (model, _) in CASES.items()},
    "slow_lag": AxisModel(1.0, 50.0, 1.0, 4.0, 24.0),
    "light_damping": AxisModel(1.0, 0.3, 1.0, 107.879, 1e-6),
    "stiff_body": AxisModel(1.3, 0.01, 0.7, 1e-3, 1e5),
    "heavy_position_axis": AxisModel(2.0, 0.5, 1.0, 1500.0, 800.0),
}


@pytest.mark.parametrize("model", CLOSED_FORM_MODELS.values(), ids=CLOSED_FORM_MODELS.keys())
@pytest.mark.parametrize("h", [0.03, 0.05, 0.1, 1.0])
def test_closed_form_zoh_matches_a_high_precision_reference(model: AxisModel, h: float) -> None:
    """discretise_axis equals a 100-digit Lagrange-Sylvester ZOH to 1e-13 of the largest entry."""
    ad_ref, bd_ref = _lagrange_sylvester_reference(model, h)
    ad, bd = discretise_axis(model, h)
    assert_allclose(ad, ad_ref, rtol=1e-13, atol=1e-13 * np.max(np.abs(ad_ref)))
    assert_allclose(bd, bd_ref, rtol=1e-13, atol=1e-13 * np.max(np.abs(bd_ref)))


@pytest.mark.parametrize(
    "model",
    [
        AxisModel(1.0, 0.5, 1.0, 10.0, 0.0),  # C = 0: a double integrator behind the lag
        AxisModel(1.0, 0.5, 1.0, 4.0, 8.0),  # 1/T = C/J: a repeated pole
        AxisModel(1.0, 0.5, 1.0, 4.0, 8.0 * (1 + 1e-9)),  # nearly repeated
        AxisModel(1.0, 0.3, 1.0, 107.879, 1e-300),  # C/J underflows towards 0
    ],
    ids=["no_damping", "repeated", "nearly_repeated", "tiny_damping"],
)
@pytest.mark.parametrize("h", [0.03, 0.1, 2.0])
def test_closed_form_zoh_handles_coincident_poles(model: AxisModel, h: float) -> None:
    """At and near coincident poles (where 1/(a-b) formulas fail) the closed form equals expm."""
    a, b, _, _ = model.continuous()
    ad_ref, bd_ref = discretise_zoh(a, b[:, 0], h)
    ad, bd = discretise_axis(model, h)
    assert_allclose(ad, ad_ref, rtol=1e-12, atol=1e-14 * np.max(np.abs(ad_ref)))
    assert_allclose(bd, bd_ref, rtol=1e-12, atol=1e-14 * np.max(np.abs(bd_ref)))


def test_zoh_refuses_bad_inputs() -> None:
    """Non-square A, mismatched B, non-finite entries and T <= 0 are refused by name."""
    a, b, _, _ = MDL6.continuous()
    with pytest.raises(
        DesignError, match=r"A must be a square n x n matrix \(got shape \(3, 2\)\)"
    ):
        discretise_zoh(a[:, :2], b, 0.05)
    with pytest.raises(DesignError, match=r"B must have 3 rows to match A \(got shape \(2,\)\)"):
        discretise_zoh(a, [1.0, 2.0], 0.05)
    with pytest.raises(DesignError, match=r"A must be finite"):
        discretise_zoh(np.where(a == 1.0, np.nan, a), b, 0.05)
    with pytest.raises(DesignError, match=r"T must be > 0 \(got 0\.0\)"):
        discretise_zoh(a, b, 0.0)
    with pytest.raises(DesignError, match=r"sample_time must be > 0 \(got -0\.05\)"):
        discretise_axis(MDL6, -0.05)


# --------------------------------------------------------------------------------------------
# Desired poles


@pytest.mark.parametrize(("wn", "zeta", "p3"), [(1.0, 0.7, 1.5), (1.5, 0.8, 2.0), (3.0, 0.2, 0.4)])
def test_desired_poles_have_the_natural_frequency_and_damping(
    wn: float, zeta: float, p3: float
) -> None:
    """The pair has |s| = wn and -Re(s)/|s| = zeta, conjugate; the third pole is -p3."""
    s = desired_poles(wn, zeta, p3)
    assert_allclose(np.abs(s[:2]), wn, rtol=1e-14)
    assert_allclose(-s[:2].real / np.abs(s[:2]), zeta, rtol=1e-14)
    assert s[0] == np.conj(s[1])
    assert s[0].imag > 0
    assert s[2] == -p3


def test_overdamped_pair_is_real() -> None:
    """zeta >= 1 gives two real poles with product wn^2 and sum -2 zeta wn."""
    s = desired_poles(2.0, 1.25, 1.0)
    assert np.all(s.imag == 0)
    assert_allclose(s[0] * s[1], 4.0, rtol=1e-14)
    assert_allclose(s[0] + s[1], -5.0, rtol=1e-14)


@pytest.mark.parametrize("h", SAMPLE_TIMES)
def test_z_poles_give_the_reports_characteristic_equation(h: float) -> None:
    """prod(z - exp(s T)) has the report's M1, N1, P1 (z^3 + M1 z^2 + N1 z + P1)."""
    w1, zita1, pr1 = MDL6_SPEC
    wd1 = w1 * math.sqrt(1 - zita1**2)
    ppr1 = math.exp(-pr1 * h)
    ed1 = math.exp(-zita1 * w1 * h)
    m1 = -2 * ed1 * math.cos(wd1 * h) - ppr1
    n1 = ed1**2 + 2.0 * ed1 * ppr1 * math.cos(wd1 * h)
    p1 = -ppr1 * ed1**2
    coeffs = np.poly(z_plane(desired_poles(w1, zita1, pr1), h))
    assert_allclose(coeffs.imag, 0.0, atol=1e-15)
    assert_allclose(coeffs.real, [1.0, m1, n1, p1], rtol=1e-13)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((0.0, 0.7, 1.5), r"wn must be > 0 \(got 0\.0\)"),
        ((1.0, -0.1, 1.5), r"zeta must be > 0 \(got -0\.1\)"),
        ((1.0, 0.7, -1.5), r"p3 must be > 0 \(got -1\.5\)"),
        ((math.nan, 0.7, 1.5), r"wn must be finite \(got nan\)"),
    ],
)
def test_desired_poles_refuse_bad_specs(args: tuple[float, float, float], match: str) -> None:
    """A non-positive or non-finite spec is refused naming the value."""
    with pytest.raises(DesignError, match=match):
        desired_poles(*args)


# --------------------------------------------------------------------------------------------
# Controller and observer gains


@pytest.mark.parametrize(("model", "spec"), CASES.values(), ids=CASES.keys())
@pytest.mark.parametrize("h", SAMPLE_TIMES)
def test_design_places_controller_and_observer_poles(
    model: AxisModel, spec: tuple[float, float, float], h: float
) -> None:
    """eig(Ad - Bd K) and eig(Ad - L Cd) are the placed z-poles, exp(s T) of the spec."""
    d = design_axis(model, h, *spec)
    assert_allclose(d.poles, np.exp(desired_poles(*spec) * h), rtol=1e-15)
    wn, zeta, p3 = spec
    assert_allclose(d.observer_poles, np.exp(desired_poles(5 * wn, zeta, 5 * p3) * h), rtol=1e-15)
    _assert_same_poles(np.linalg.eigvals(d.Ad - np.outer(d.Bd, d.K)), d.poles)
    _assert_same_poles(np.linalg.eigvals(d.Ad - np.outer(d.L, d.Cd)), d.observer_poles)


@pytest.mark.parametrize(("model", "spec"), CASES.values(), ids=CASES.keys())
@pytest.mark.parametrize("h", SAMPLE_TIMES)
def test_fast_path_equals_the_general_functions(
    model: AxisModel, spec: tuple[float, float, float], h: float
) -> None:
    """design_axis' 3x3 path gives the gains of acker, observer_gain and reference_gain."""
    d = design_axis(model, h, *spec)
    a, b, _, _ = model.continuous()
    ad, bd = discretise_zoh(a, b[:, 0], h)
    assert_allclose(d.Ad, ad, rtol=1e-12, atol=1e-15)
    assert_allclose(d.Bd, bd, rtol=1e-12, atol=1e-18)
    assert_allclose(d.K, acker(d.Ad, d.Bd, d.poles), rtol=1e-9, atol=1e-9 * np.max(np.abs(d.K)))
    assert_allclose(
        d.L, observer_gain(d.Ad, d.Cd, d.observer_poles), rtol=1e-9, atol=1e-9 * np.max(np.abs(d.L))
    )
    assert_allclose(d.N, reference_gain(d.Ad, d.Bd, d.Cd, d.K), rtol=1e-9)


@pytest.mark.parametrize(("model", "spec"), CASES.values(), ids=CASES.keys())
@pytest.mark.parametrize("h", SAMPLE_TIMES)
def test_closed_loop_dc_gain_is_one(
    model: AxisModel, spec: tuple[float, float, float], h: float
) -> None:
    """Cd (I - Ad + Bd K)^-1 Bd N = 1, and N = K[0] for the integrating axis."""
    d = design_axis(model, h, *spec)
    dc = d.Cd @ np.linalg.solve(np.eye(3) - d.Ad + np.outer(d.Bd, d.K), d.Bd) * d.N
    assert_allclose(dc, 1.0, rtol=1e-10)
    assert_allclose(d.N, d.K[0], rtol=1e-12)


def test_acker_places_poles_of_a_general_system() -> None:
    """acker works for any n: a random controllable 4-state system gets the requested poles."""
    rng = np.random.default_rng(7)
    a = rng.normal(size=(4, 4))
    b = rng.normal(size=(4, 1))
    poles = np.array([0.5 + 0.3j, 0.5 - 0.3j, -0.2, 0.8])
    k = acker(a, b, poles)
    assert k.shape == (4,)
    _assert_same_poles(np.linalg.eigvals(a - b @ k[None, :]), poles)
    ell = observer_gain(a, b.T, poles)
    _assert_same_poles(np.linalg.eigvals(a - ell[:, None] @ b.T), poles)


def test_acker_refuses_uncontrollable_and_ill_conditioned_pairs() -> None:
    """A mode the input cannot reach, or nearly so, is refused before the formula is used."""
    a = np.diag([0.9, 0.8, 0.5])
    poles = [0.1, 0.2, 0.3]
    with pytest.raises(DesignError, match=r"\(Ad, Bd\) is uncontrollable: .* rank 2 < 3"):
        acker(a, [1.0, 1.0, 0.0], poles)
    near = np.diag([0.9, 0.9 + 1e-12, 0.5])  # condition number ~1.5e13
    with pytest.raises(
        DesignError, match=r"\(Ad, Bd\) is numerically uncontrollable: .*condition number"
    ):
        acker(near, [1.0, 1.0, 1.0], poles)
    assert COND_LIMIT == 1e12


def test_observer_gain_refuses_unobservable_pairs() -> None:
    """Measuring only the rate of an integrating axis leaves the angle unobservable."""
    d = design_axis(MDL6, 0.05, *MDL6_SPEC)
    with pytest.raises(DesignError, match=r"\(Ad, Cd\) is unobservable: .* rank 2 < 3"):
        observer_gain(d.Ad, [0.0, 1.0, 0.0], d.observer_poles)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"Ad": np.full((3, 3), np.nan)}, r"Ad must be finite"),
        ({"Bd": [0.0, 1.0]}, r"Bd must be a vector of length 3 \(got shape \(2,\)\)"),
        ({"poles": [0.1, 0.2]}, r"poles must hold 3 poles, one per state \(got 2\)"),
        ({"poles": [0.1 + 0.1j, 0.1 + 0.1j, 0.3]}, r"poles must be real or come in complex"),
        ({"poles": [0.1, math.inf, 0.3]}, r"poles must be finite"),
    ],
)
def test_acker_refuses_bad_arguments(kwargs: dict[str, object], match: str) -> None:
    """Shapes, finiteness and conjugate symmetry are checked on entry."""
    d = design_axis(MDL6, 0.05, *MDL6_SPEC)
    args: dict[str, object] = {"Ad": d.Ad, "Bd": d.Bd, "poles": d.poles, **kwargs}
    with pytest.raises(DesignError, match=match):
        acker(args["Ad"], args["Bd"], args["poles"])


def test_reference_gain_refuses_a_pole_at_one() -> None:
    """With no feedback the integrator keeps a pole at z = 1: no N gives unit DC gain."""
    d = design_axis(MDL6, 0.05, *MDL6_SPEC)
    with pytest.raises(DesignError, match=r"pole at z = 1"):
        reference_gain(d.Ad, d.Bd, d.Cd, np.zeros(3))


# --------------------------------------------------------------------------------------------
# design_axis refusals


@pytest.mark.parametrize("h", [0.029, 0.01, 0.001])
def test_small_sample_time_is_refused(h: float) -> None:
    """Below 30 ms the design is refused as the report does, naming the value."""
    with pytest.raises(
        DesignError,
        match=rf"sample_time {h!r} s is below 0\.03 s: SMALL SAMPLE TIME "
        r"\(the report refuses < 30 ms\)",
    ):
        design_axis(MDL6, h, *MDL6_SPEC)


def test_thirty_milliseconds_is_accepted() -> None:
    """Exactly 30 ms is the report's minimum and is accepted."""
    assert design_axis(MDL6, 0.030, *MDL6_SPEC).sample_time == 0.030


@pytest.mark.parametrize(
    "model",
    [AxisModel(1.0, 0.3, 0.0, 107.879, 1.0), AxisModel(0.0, 2.0, 1.0, 4.0, 24.0)],
    ids=["yaw_gain_zero_at_roll_90", "dead_thruster"],
)
def test_zero_gain_axis_is_refused_as_uncontrollable(model: AxisModel) -> None:
    """K1 K2 = 0 (e.g. yaw at roll 90 deg) makes Bd = 0: refused as uncontrollable."""
    with pytest.raises(DesignError, match=r"\(Ad, Bd\) is uncontrollable: .* rank 0 < 3"):
        design_axis(model, 0.05, *RCV_SPEC)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((0.05, math.nan, 0.7, 1.5), r"wn must be finite \(got nan\)"),
        ((0.05, 1.0, math.nan, 1.5), r"zeta must be finite \(got nan\)"),
        ((0.05, 1.0, 0.7, math.inf), r"p3 must be finite \(got inf\)"),
        ((math.nan, 1.0, 0.7, 1.5), r"sample_time must be finite \(got nan\)"),
        ((0.05, 1.0, 0.7, 1.5, math.nan), r"observer_speedup must be finite \(got nan\)"),
        ((0.05, 1.0, 0.7, 1.5, 0.0), r"observer_speedup must be > 0 \(got 0\.0\)"),
    ],
)
def test_non_finite_design_inputs_are_refused(args: tuple[float, ...], match: str) -> None:
    """NaN and inf in the sample time or the spec are refused by name."""
    with pytest.raises(DesignError, match=match):
        design_axis(MDL6, *args)


def test_non_model_is_refused() -> None:
    """A model that is not an AxisModel is refused before anything is computed."""
    with pytest.raises(DesignError, match=r"model must be an AxisModel \(got \(1, 2, 1, 4, 24\)\)"):
        design_axis((1, 2, 1, 4, 24), 0.05, *MDL6_SPEC)  # type: ignore[arg-type]


def test_aliasing_observer_is_refused() -> None:
    """An observer pair whose damped frequency reaches pi / T would alias in the z-plane."""
    with pytest.raises(DesignError, match=r"observer poles alias: .* >= pi"):
        design_axis(MDL6, 0.3, 3.0, 0.3, 1.0)


# --------------------------------------------------------------------------------------------
# The design object and online redesign


def test_design_arrays_are_read_only() -> None:
    """The frozen design's arrays cannot be modified in place."""
    d = design_axis(MDL6, 0.05, *MDL6_SPEC)
    for name in ("Ad", "Bd", "Cd", "K", "L", "poles", "observer_poles"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(d, name)[0] = 0.0


RATES = [0.0, 0.1, 0.3, 0.6, 1.0]  # rad/s, yaw rates of the operating points


@pytest.mark.parametrize("rate", RATES)
def test_online_redesign_keeps_the_poles_a_fixed_design_loses(rate: float) -> None:
    """Redesigned at each operating point the poles stay placed; the rest design's drift."""
    fixed = design_axis(_rcv(0.0), 0.05, *RCV_SPEC)
    plant = design_axis(_rcv(rate), 0.05, *RCV_SPEC)  # the true ZOH at this operating point
    redesigned = fixed.redesigned(_rcv(rate))
    assert isinstance(redesigned, AxisDesign)
    _assert_same_poles(np.linalg.eigvals(plant.Ad - np.outer(plant.Bd, redesigned.K)), fixed.poles)
    drifted = np.linalg.eigvals(plant.Ad - np.outer(plant.Bd, fixed.K))
    drift = np.max(np.abs(_match(drifted, fixed.poles) - fixed.poles))
    if rate >= 0.1:
        assert drift > 1e-3  # C = 41 N m s/rad already moves them visibly


def _scipy_step(
    model: AxisModel, h: float, spec: tuple[float, float, float], samples: int
) -> tuple[np.ndarray, np.ndarray]:
    """Reference step of the closed loop, built without the design module: scipy's ZOH and
    place_poles in the states [thrust, rate, angle], the poles exp(s h) of the spec by hand,
    unit DC gain, scipy's dstep. Returns (t, y) at k h for k = 0..samples-1."""
    wn, zeta, p3 = spec
    # T f' = K1 u - f, J w' = K2 f - C w, theta' = w (report ch. 4.7: G1 G2 = K1 K2 / (s (Ts
    # + 1) (Js + C))).
    a = np.array(
        [[-1.0 / model.T, 0.0, 0.0], [model.K2 / model.J, -model.C / model.J, 0.0],
         [0.0, 1.0, 0.0]]
    )  # fmt: skip
    b = np.array([[model.K1 / model.T], [0.0], [0.0]])
    c = np.array([[0.0, 0.0, 1.0]])
    d0 = np.zeros((1, 1))
    ad, bd, cd, _, _ = signal.cont2discrete((a, b, c, d0), h, method="zoh")
    wd = wn * math.sqrt(1.0 - zeta * zeta)
    s_poles = np.array([complex(-zeta * wn, wd), complex(-zeta * wn, -wd), complex(-p3, 0.0)])
    k = signal.place_poles(ad, bd, np.exp(s_poles * h)).gain_matrix
    acl = ad - bd @ k
    n_ref = 1.0 / (cd @ np.linalg.solve(np.eye(3) - acl, bd)).item()
    t, (y,) = signal.dstep((acl, bd * n_ref, cd, d0, h), n=samples)
    return np.asarray(t), np.asarray(y)[:, 0]


@pytest.mark.parametrize(("model", "spec"), CASES.values(), ids=CASES.keys())
def test_predicted_step_is_that_of_an_independent_closed_loop(
    model: AxisModel, spec: tuple[float, float, float]
) -> None:
    """predicted_step gives the overshoot, 2 % settling time, peak time and final value of the
    same closed loop built with scipy (ZOH, place_poles, dstep); the response settles at 1."""
    h = 0.05
    d = design_axis(model, h, *spec)
    metrics = predicted_step(d, duration=30.0)
    t, y = _scipy_step(model, h, spec, 601)  # 0..30 s, the samples of a 30 s record
    # The metrics by hand: the nearest sample to the band's edge is 8e-5 away (mdl6), far
    # beyond the 1e-12 the two responses differ by, so the settling sample is the same.
    outside = np.flatnonzero(np.abs(y - 1.0) > 0.02)
    assert_allclose(metrics.overshoot, max(0.0, float(y.max()) - 1.0), rtol=1e-9, atol=1e-12)
    assert_allclose(metrics.settling_time, t[outside[-1] + 1], rtol=0.0, atol=1e-12)
    assert_allclose(metrics.peak_time, t[int(np.argmax(y))], rtol=0.0, atol=1e-12)
    assert_allclose(metrics.final_value, y[-1], rtol=0.0, atol=1e-9)
    assert_allclose(y[-1], 1.0, atol=1e-6)
    _, _, u = step_response(d, 30.0)
    assert_allclose(u[-1], 0.0, atol=1e-4 * abs(d.N))
    assert 0.0 <= metrics.overshoot < 0.05  # zeta 0.7-0.8 with a third pole: a few percent
    assert metrics.settling_time < 10.0
    assert predicted_step(d).settling_time == metrics.settling_time


def test_step_metrics_on_a_known_sequence() -> None:
    """y = 1 - (-0.5)^k: 50 % overshoot at k = 1, inside 2 % from k = 6 (0.5^6 < 0.02 < 0.5^5)."""
    k = np.arange(40)
    y = 1.0 - (-0.5) ** k
    m = step_metrics(k * 0.1, y, 1.0)
    assert_allclose(m.overshoot, 0.5, rtol=1e-15)
    assert_allclose(m.settling_time, 0.6, rtol=1e-15)
    assert_allclose(m.peak_time, 0.1, rtol=1e-15)
    mirrored = step_metrics(k * 0.1, -y, -1.0)
    assert (mirrored.overshoot, mirrored.settling_time) == (m.overshoot, m.settling_time)
    assert step_metrics(k[:3] * 0.1, y[:3], 1.0).settling_time == math.inf


def test_cores_do_not_import_rclpy() -> None:
    """Importing the design core in a fresh interpreter loads no rclpy."""
    root = Path(__file__).resolve().parents[3]
    code = (
        "import sys\n"
        "import uv_control_nodes.core.axis_model, uv_control_nodes.core.design\n"
        "import uv_control_nodes.core.observer\n"
        "assert 'rclpy' not in sys.modules, 'rclpy imported'\n"
    )
    env_path = f"{root / 'uv_sim_node'}:{root / 'uv_control_nodes'}"
    result = subprocess.run(
        [sys.executable, "-c", code],
        env={"PYTHONPATH": env_path, "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        check=False,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
