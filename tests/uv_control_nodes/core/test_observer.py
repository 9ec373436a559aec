"""Tests of the prediction observer and the saturating axis controller."""

from __future__ import annotations

import math

import numpy as np
import pytest
from axis_cases import CASES, MDL6
from axis_cases import rcv_yaw as _rcv
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from uv_control_nodes.core.axis_model import AxisModel, DesignError
from uv_control_nodes.core.design import AxisDesign, design_axis
from uv_control_nodes.core.observer import AxisController, Observer
from uv_control_nodes.core.step_response import predicted_step, step_metrics, step_response


def _design(name: str, h: float = 0.05) -> AxisDesign:
    model, spec = CASES[name]
    return design_axis(model, h, *spec)


# --------------------------------------------------------------------------------------------
# Observer error dynamics


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("h", [0.03, 0.1])
def test_observer_error_obeys_the_observer_polynomial(name: str, h: float) -> None:
    """The error sequence of a running observer satisfies prod(q - z_i) e = 0 (Cayley-Hamilton)."""
    d = _design(name, h)
    rng = np.random.default_rng(11)
    obs = Observer(d, x0=[0.0, 0.0, 0.0])
    x = np.array([0.3, -0.2, 0.5])
    errors = []
    for _ in range(math.ceil(4.0 / h)):  # 4 s: the slowest observer mode (3.5 /s) falls 1e6
        u = float(rng.normal(scale=5.0))
        errors.append(x - obs.x_hat)
        obs.update(float(d.Cd @ x), u)
        x = d.Ad @ x + d.Bd * u
    e = np.array(errors)
    c = np.real(np.poly(d.observer_poles))
    residual = c[0] * e[3:] + c[1] * e[2:-1] + c[2] * e[1:-2] + c[3] * e[:-3]
    assert_allclose(residual, 0.0, atol=1e-12 * np.max(np.abs(e)))
    assert np.max(np.abs(e[-1])) < 1e-3 * np.max(np.abs(e[0]))


@pytest.mark.parametrize("model", [MDL6, _rcv(0.0), _rcv(1.0)], ids=["mdl6", "rcv_rest", "rcv_1.0"])
def test_observer_error_norm_ratio_tends_to_the_slowest_pole(model: AxisModel) -> None:
    """With the real observer pole slowest, ||e(k+1)|| / ||e(k)|| -> |z3| = exp(-5 p3 T)."""
    h = 0.05
    d = design_axis(model, h, 2.0, 0.7, 0.8)  # observer: pair decays at 7 /s, real pole at 4 /s
    # The plant at rest (x = 0, u = 0) so that e = -x_hat carries no rounding of a large state.
    obs = Observer(d, x0=[1.0, -2.0, 3.0])
    norms = [float(np.linalg.norm(obs.x_hat))]
    for _ in range(160):
        norms.append(float(np.linalg.norm(obs.update(0.0, 0.0))))
    ratios = np.array(norms[1:]) / np.array(norms[:-1])
    # After 140 steps the pair's share has fallen by exp(-(7 - 4) 0.05 140) ~ 1e-9.
    assert_allclose(ratios[-20:], math.exp(-5 * 0.8 * h), rtol=1e-6)


def test_update_returns_the_prediction_estimator_step() -> None:
    """update() computes Ad x + Bd u + L (y - Cd x) and returns a read-only estimate."""
    d = _design("rcv_rest")
    x0 = np.array([0.1, 0.2, -0.3])
    obs = Observer(d, x0)
    out = obs.update(0.4, 12.0)
    expected = d.Ad @ x0 + d.Bd * 12.0 + d.L * (0.4 - d.Cd @ x0)
    assert_allclose(out, expected, rtol=1e-14, atol=1e-15)
    assert_allclose(obs.x_hat, expected, rtol=0, atol=0)
    with pytest.raises(ValueError, match="read-only"):
        out[0] = 1.0
    obs.reset()
    assert_allclose(obs.x_hat, 0.0, atol=0)


def test_observer_refuses_bad_inputs() -> None:
    """Non-finite measurements or commands, a bad x0 or a non-design are refused."""
    obs = Observer(_design("mdl6"))
    with pytest.raises(DesignError, match=r"y must be finite \(got nan\)"):
        obs.update(math.nan, 0.0)
    with pytest.raises(DesignError, match=r"u must be finite \(got inf\)"):
        obs.update(0.0, math.inf)
    with pytest.raises(DesignError, match=r"x0 must be 3 finite numbers"):
        obs.reset([0.0, math.nan, 0.0])
    with pytest.raises(DesignError, match=r"design must be an AxisDesign"):
        Observer("not a design")  # type: ignore[arg-type]


def test_redesign_swaps_gains_without_a_state_jump() -> None:
    """set_design keeps x_hat and the next update uses the new design's matrices."""
    old = _design("rcv_rest")
    new = _design("rcv_1.0")
    obs = Observer(old, [0.2, 0.1, -0.05])
    for k in range(5):
        obs.update(0.01 * k, 3.0)
    before = obs.x_hat.copy()
    obs.set_design(new)
    assert obs.design is new
    assert_allclose(obs.x_hat, before, rtol=0, atol=0)
    after = obs.update(0.3, -2.0)
    expected = new.Ad @ before + new.Bd * -2.0 + new.L * (0.3 - before[0])
    assert_allclose(after, expected, rtol=1e-14, atol=1e-15)


# --------------------------------------------------------------------------------------------
# The axis controller on the linear plant


def _continuous_run(
    controller: AxisController, model: AxisModel, r: float, steps: int, u_limit: float = math.inf
) -> tuple[np.ndarray, np.ndarray]:
    """Close the loop on the continuous linear plant, integrated with DOP853 between samples."""
    a, b, _, _ = model.continuous()
    h = controller.design.sample_time
    x = np.zeros(3)
    ys, us = [], []
    for _ in range(steps + 1):
        ys.append(x[0])
        u = controller.step(x[0], r, u_limit)
        us.append(u)
        sol = solve_ivp(
            lambda _t, s, u=u: a @ s + b[:, 0] * u,
            (0.0, h),
            x,
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
        )
        x = sol.y[:, -1]
    return np.array(ys), np.array(us)


@pytest.mark.parametrize("name", CASES)
def test_closed_loop_tracks_a_step_as_predicted(name: str) -> None:
    """On the continuous linear plant the observer-based loop gives the predicted response."""
    d = _design(name)
    model = CASES[name][0]
    steps = 200  # 10 s
    y, u = _continuous_run(AxisController(d), model, 1.0, steps)
    t, y_pred, u_pred = step_response(d, steps * d.sample_time)
    assert_allclose(y, y_pred, rtol=0, atol=1e-9)
    assert_allclose(u, u_pred, rtol=0, atol=1e-7 * np.max(np.abs(u_pred)))
    got = step_metrics(t, y, 1.0)
    want = predicted_step(d, duration=steps * d.sample_time)
    assert_allclose(got.overshoot, want.overshoot, atol=1e-8)
    assert got.settling_time == want.settling_time


@pytest.mark.parametrize("name", ["mdl6", "rcv_rest"])
def test_wrong_initial_estimate_is_forgotten(name: str) -> None:
    """Started with a wrong estimate the loop still settles on the set point."""
    d = _design(name)
    ctrl = AxisController(d, x0=[0.5, -0.3, 0.2])
    x = np.zeros(3)
    for _ in range(800):  # 40 s: the slowest closed-loop mode (0.7 /s) falls below 1e-12
        u = ctrl.step(float(x[0]), 1.0)
        x = d.Ad @ x + d.Bd * u
    assert_allclose(x, [1.0, 0.0, 0.0], atol=1e-6)
    assert_allclose(ctrl.x_hat, x, atol=1e-9)


def test_step_returns_the_control_law_and_feeds_the_observer() -> None:
    """Unsaturated, u = N r - K x_hat; the observer then advances with that u."""
    d = _design("mdl6")
    ctrl = AxisController(d, x0=[0.1, 0.0, 0.0])
    x_hat = ctrl.x_hat.copy()
    u = ctrl.step(0.12, 0.5)
    assert_allclose(u, d.N * 0.5 - d.K @ x_hat, rtol=1e-14)
    assert_allclose(
        ctrl.x_hat, d.Ad @ x_hat + d.Bd * u + d.L * (0.12 - x_hat[0]), rtol=1e-14, atol=1e-16
    )
    assert ctrl.last_command == u
    assert not ctrl.saturated


def test_step_refuses_bad_inputs() -> None:
    """NaN measurement or set point and a non-positive limit are refused by name."""
    ctrl = AxisController(_design("mdl6"))
    with pytest.raises(DesignError, match=r"y_measured must be finite \(got nan\)"):
        ctrl.step(math.nan, 0.0)
    with pytest.raises(DesignError, match=r"r_setpoint must be finite \(got inf\)"):
        ctrl.step(0.0, math.inf)
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(DesignError, match=r"u_limit must be > 0"):
            ctrl.step(0.0, 1.0, bad)


# --------------------------------------------------------------------------------------------
# Saturation and anti-windup


def _saturated_runs(
    d: AxisDesign, u_limit: float, steps: int, x0_hat: np.ndarray | None = None
) -> dict[str, np.ndarray]:
    """The controller, a naive observer fed the unsaturated u, and exact-state feedback."""
    ctrl = AxisController(d, x0=x0_hat)
    x = np.zeros(3)
    x_naive = np.zeros(3)
    xh_naive = np.zeros(3) if x0_hat is None else np.array(x0_hat, dtype=float)
    x_full = np.zeros(3)
    out: dict[str, list[object]] = {
        k: [] for k in ("y", "u", "err", "y_naive", "err_naive", "y_full")
    }
    for _ in range(steps + 1):
        out["y"].append(x[0])
        out["err"].append(x - ctrl.x_hat)
        u = ctrl.step(float(x[0]), 1.0, u_limit)
        out["u"].append(u)
        x = d.Ad @ x + d.Bd * u
        # naive: saturate the plant input but let the observer believe the linear command
        u_lin = float(d.N - d.K @ xh_naive)
        u_sat = min(max(u_lin, -u_limit), u_limit)
        out["y_naive"].append(x_naive[0])
        out["err_naive"].append(x_naive - xh_naive)
        xh_naive = d.Ad @ xh_naive + d.Bd * u_lin + d.L * (x_naive[0] - xh_naive[0])
        x_naive = d.Ad @ x_naive + d.Bd * u_sat
        # exact-state saturated feedback, the reference the observer-based loop must equal
        out["y_full"].append(x_full[0])
        u_full = min(max(float(d.N - d.K @ x_full), -u_limit), u_limit)
        x_full = d.Ad @ x_full + d.Bd * u_full
    return {k: np.array(v) for k, v in out.items()}


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("fraction", [0.3, 0.1])
def test_saturated_loop_keeps_an_exact_estimate(name: str, fraction: float) -> None:
    """With the applied (limited) u fed back the estimate stays exact, and the loop is exactly
    saturated full-state feedback; an observer fed the unsaturated u loses the state."""
    d = _design(name)
    _, _, u_lin = step_response(d, 0.1)
    u_limit = fraction * abs(u_lin[0])  # N r at t = 0 is the largest linear command
    runs = _saturated_runs(d, u_limit, 600)
    assert np.count_nonzero(np.abs(runs["u"]) == u_limit) >= 5  # the limit is really active
    assert np.max(np.abs(runs["u"])) <= u_limit
    assert_allclose(runs["err"], 0.0, atol=1e-12)
    assert_allclose(runs["y"], runs["y_full"], atol=1e-12)
    assert np.max(np.abs(runs["err_naive"])) > 1e-3
    assert_allclose(runs["y"][-1], 1.0, atol=1e-3)


@pytest.mark.parametrize("fraction", [0.5, 0.2, 0.05])
def test_mdl6_saturation_adds_no_overshoot(fraction: float) -> None:
    """MDL6's body pole (C/J = 6 /s) is far faster than the loop: the limited response is a
    slower approach and overshoots no more than the linear design predicts (no windup)."""
    d = _design("mdl6")
    _, _, u_lin = step_response(d, 0.1)
    runs = _saturated_runs(d, fraction * abs(u_lin[0]), 1200)
    t = np.arange(runs["y"].size) * d.sample_time
    assert step_metrics(t, runs["y"], 1.0).overshoot <= predicted_step(d).overshoot + 1e-9


@pytest.mark.parametrize("name", ["mdl6", "rcv_rest"])
def test_observer_error_under_saturation_still_decays_at_its_poles(name: str) -> None:
    """From a wrong estimate, with the limit active, e(k) = (Ad - L Cd)^k e(0) exactly."""
    d = _design(name)
    _, _, u_lin = step_response(d, 0.1)
    e0 = np.array([0.2, -0.1, 0.05])
    runs = _saturated_runs(d, 0.1 * abs(u_lin[0]), 60, x0_hat=-e0)
    f = d.Ad - np.outer(d.L, d.Cd)
    expected = [np.linalg.matrix_power(f, k) @ e0 for k in range(61)]
    assert_allclose(runs["err"], expected, atol=1e-12)


# --------------------------------------------------------------------------------------------
# Angle wrap and online redesign


def test_yaw_wrap_goes_the_short_way_and_ignores_the_cut() -> None:
    """A yaw set point across +-pi is reached the short way; wrapping the measurement changes
    nothing against a run on the unwrapped angle."""
    d = _design("rcv_rest")
    wrapped = AxisController(d, x0=[3.0, 0.0, 0.0], angle_period=2 * math.pi)
    plain = AxisController(d, x0=[3.0, 0.0, 0.0])
    target_unwrapped = 2 * math.pi - 3.0  # -3.0 rad seen from +3.0: 0.28 rad further on
    x = np.array([3.0, 0.0, 0.0])
    for _ in range(300):
        y = float(x[0])
        y_wrapped = (y + math.pi) % (2 * math.pi) - math.pi
        u = wrapped.step(y_wrapped, -3.0)
        u_plain = plain.step(y, target_unwrapped)
        assert_allclose(u, u_plain, rtol=1e-9, atol=1e-9)
        x = d.Ad @ x + d.Bd * u
    assert_allclose(x[0], target_unwrapped, atol=1e-6)
    assert abs(wrapped.x_hat[0]) <= math.pi + 1e-9


def test_online_redesign_mid_run_is_bumpless() -> None:
    """Swapping designs mid-run keeps the estimate; the command changes only through the gains."""
    d0 = _design("rcv_rest")
    d1 = _design("rcv_0.3")
    ctrl = AxisController(d0)
    x = np.zeros(3)
    for _ in range(40):
        u = ctrl.step(float(x[0]), 0.5)
        x = d0.Ad @ x + d0.Bd * u
    x_hat = ctrl.x_hat.copy()
    ctrl.set_design(d1)
    assert ctrl.design is d1
    assert_allclose(ctrl.x_hat, x_hat, rtol=0, atol=0)
    u = ctrl.step(float(x[0]), 0.5)
    assert_allclose(u, d1.N * 0.5 - d1.K @ x_hat, rtol=1e-14)
