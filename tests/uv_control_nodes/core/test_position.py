"""Tests of the position controller core, in closed loop with the simulated RCV-150 and MDL6."""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass

import numpy as np
import pytest
from numpy.testing import assert_allclose

from uv_control_nodes.core.axis_model import DesignError
from uv_control_nodes.core.design import design_axis
from uv_control_nodes.core.measurement import Measurement
from uv_control_nodes.core.position import (
    PositionConfig,
    PositionController,
    axis_plants,
    fix_correction_gain,
    fix_observer_poles,
    force_limits,
)
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.current import CurrentModel, CurrentSpec
from uv_sim_node.core.disturbance import WrenchSchedule
from uv_sim_node.core.simulation import Simulation
from uv_sim_node.core.vehicle import VehicleParams, load_vehicle

SIM_DT = 0.01  # s, physics step
FIG_5_3 = np.array([9.144, -12.192, 15.24])  # m, R = 30 I - 40 J + 50 K ft (report Fig. 5.3)
START = np.array([0.0, 0.0, 10.0])  # m NED, at rest at 10 m depth
CURRENT = (0.1, 0.1, 0.0)  # m/s NED, 0.14 m/s
RCV_C = 2633.414  # N/(m/s)^2, RCV-150 translational quadratic drag


@dataclass
class Run:
    """A closed-loop record sampled at the controller's rate."""

    t: np.ndarray
    state: np.ndarray  # (n, 12)
    wrench: np.ndarray  # (n, 6) demands
    controller: PositionController


def _loop(
    vehicle: VehicleParams,
    setpoint: np.ndarray,
    duration: float,
    *,
    noise: float = 0.0,
    current: tuple[float, float, float] = (0.0, 0.0, 0.0),
    config: PositionConfig | None = None,
    seed: int = 1,
) -> Run:
    """Simulation + Allocator + PositionController, the fix at 1 Hz with Gaussian noise."""
    alloc = Allocator(vehicle)
    s0 = np.zeros(12)
    s0[:3] = START
    sim = Simulation(
        vehicle, SIM_DT, s0, CurrentModel(CurrentSpec(velocity_ned=current)), WrenchSchedule()
    )
    ctrl = PositionController(vehicle, config, alloc)
    rng = np.random.default_rng(seed)
    h = ctrl.sample_time
    sub = round(h / SIM_DT)
    per_fix = round(1.0 / h)
    steps = round(duration / h)
    t = np.empty(steps)
    states = np.empty((steps, 12))
    wrenches = np.empty((steps, 6))
    for k in range(steps):
        st = sim.state.copy()
        fix = st[:3] + rng.normal(0.0, noise, 3) if k % per_fix == 0 else None
        w = ctrl.update(Measurement(k * h, st[3:6], st[9:12], float(st[2]), fix))
        if k == 0:
            assert ctrl.set_setpoint(setpoint) == ""
        a = alloc.allocate(w)
        sim.advance(np.tile(a.thrust, (sub, 1)), np.tile(a.angle, (sub, 1)))
        t[k], states[k], wrenches[k] = k * h, st, w
    return Run(t, states, wrenches, ctrl)


@pytest.fixture(scope="module")
def rcv150() -> VehicleParams:
    """The RCV-150."""
    return load_vehicle("rcv150")


def _tail_error(run: Run, target: np.ndarray) -> np.ndarray:
    """m, per NED axis, the largest |true position - target| over the last 20 % of the run."""
    tail = run.state[int(0.8 * len(run.t)) :, :3]
    result: np.ndarray = np.abs(tail - target).max(axis=0)
    return result


# ------------------------------------------------------------------------------------------
# position_step (Fig. 5.3)


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize(
    ("noise", "bound"),
    [
        # A 0.3 m fix at 1 Hz does NOT hold 0.1 m: measured 0.166 / 0.178 / 0.265 m (seeds 1-3;
        # 0.17-0.27 m over seeds 1-6), the noise the slow fix observer lets through. Bound:
        # the fix's own standard deviation per axis, 0.3 m: the loop must filter the fixes (one
        # that followed them would sit up to ~3 sigma = 0.9 m off per axis within 60 fixes).
        (0.3, 0.3),
        # A 0.05 m fix at 1 Hz does: measured 0.072 / 0.085 / 0.087 m (0.07-0.093 over 1-6).
        # (0.1 m is the borderline: 0.077-0.117 m over seeds 1-6.) Bound: the scenario's own
        # criterion, within 0.1 m over the last 20 % (position_step.yaml ships this 0.05 m fix).
        (0.05, 0.1),
    ],
)
def test_position_step_rcv150(rcv150: VehicleParams, noise: float, bound: float, seed: int) -> None:
    """Fig. 5.3 move in a 0.14 m/s current: over the last 20 % of 300 s the true position
    stays within the bound (the norm of the per-axis worst errors)."""
    target = START + FIG_5_3
    run = _loop(rcv150, target, 300.0, noise=noise, current=CURRENT, seed=seed)
    err = _tail_error(run, target)
    assert float(np.linalg.norm(err)) < bound, err
    # The move: sway is slow (tilt-limited to 109 N, against the current), it arrives within
    # 0.5 m before the last 20 % (measured 171-193 s over seeds 1-6 and both fixes, against
    # 240 s). Why: the tail window above must judge holding, not the approach. 0.5 m is above
    # the worst tail error (0.27 m) and far below the 22 m move, so it marks the arrival.
    near = np.flatnonzero(np.linalg.norm(run.state[:, :3] - target, axis=1) < 0.5)
    assert near.size
    assert run.t[near[0]] < 0.8 * run.t[-1]
    # Roll and pitch stay small: the sway force is limited so the side roll cannot capsize it.
    # force_limits holds the steady tilt to max_tilt = 15 deg; the transient adds 6.9 deg
    # (measured 21.88-21.92 deg over seeds 1-6 and both fixes). Bound: 25 deg, a stated margin
    # of 3 deg (14 %) over that; unlimited, the 764 N sway would roll it over (its side moment
    # 0.85 * 764 = 649 N m exceeds the 359 N m of z_g W at 90 deg).
    assert float(np.abs(run.state[:, 3:5]).max()) < math.radians(25.0)


def test_position_step_noise_free_fix_rcv150(rcv150: VehicleParams) -> None:
    """With an exact 1 Hz fix the same move settles within 0.1 m of the target by 240 s."""
    target = START + FIG_5_3
    run = _loop(rcv150, target, 300.0, noise=0.0, current=CURRENT)
    err = np.linalg.norm(run.state[:, :3] - target, axis=1)
    outside = np.flatnonzero(err > 0.1)
    assert outside.size
    # Bound: the scenario's criterion, within 0.1 m over the last 20 % of the run (from 240 s
    # on); measured: within 0.1 m from 216.9 s on.
    assert run.t[outside[-1]] < 0.8 * 300.0


# ------------------------------------------------------------------------------------------
# forward_pitch_coupling (Fig. 5.2)


def test_forward_pitch_coupling_settles_by_itself(rcv150: VehicleParams) -> None:
    """A surge step pitches the RCV-150 while it accelerates; the pitch dies out by itself."""
    target = START + np.array([5.0, 0.0, 0.0])
    run = _loop(rcv150, target, 120.0)
    theta = run.state[:, 4]
    peak = float(np.abs(theta).max())
    i_peak = int(np.argmax(np.abs(theta)))
    assert peak > math.radians(0.5)  # measured 3.8 deg
    assert run.t[i_peak] < 15.0  # during the acceleration
    # measured: peak 3.8 deg at 2.2 s, 0.21 deg over the last 24 s (5.5 %): the quadratic pitch
    # drag damps a small residual oscillation only slowly
    assert float(np.abs(theta[int(0.8 * len(theta)) :]).max()) < 0.1 * peak
    # Only surge was demanded (no pitch control: the RCV-150 has none).
    assert_allclose(run.wrench[:, 3:], 0.0, atol=0.0)
    # With Z_g = 0 the coupling disappears (report ch. 5.3).
    centred = dataclasses.replace(rcv150, r_g=np.zeros(3))
    run0 = _loop(centred, target, 30.0)
    assert float(np.abs(run0.state[:, 4]).max()) < 1e-3 * peak


# ------------------------------------------------------------------------------------------
# Redesign vs fixed


def _moving_controller(
    vehicle: VehicleParams, speed: float, *, redesign: bool
) -> PositionController:
    """Feed a controller the fixes of a level vehicle moving north at ``speed`` for 60 s."""
    ctrl = PositionController(vehicle, PositionConfig(redesign=redesign))
    h = ctrl.sample_time
    for k in range(600):
        t = k * h
        x = speed * t
        fix = np.array([x, 0.0, 10.0]) if k % 10 == 0 else None
        ctrl.update(Measurement(t, np.zeros(3), np.zeros(3), 10.0, fix))
        assert ctrl.set_setpoint([x + speed * 2.0, 0.0, 10.0]) == ""  # a set point moving ahead
    return ctrl


@pytest.mark.parametrize("speed", [0.0, 0.5])
def test_redesign_vs_fixed_surge(rcv150: VehicleParams, speed: float) -> None:
    """On the surge model linearised at rest and at 0.5 m/s: redesigned, the closed-loop poles
    are the placed ones; the design made at rest, kept fixed, drifts at 0.5 m/s."""
    plant = axis_plants(rcv150)[0]
    cfg = PositionConfig()
    spec = cfg.horizontal
    at_rest = design_axis(plant.model(0.0, cfg.speed_floor), 0.1, spec.wn, spec.zeta, spec.p3)
    true_model = plant.model(speed, cfg.speed_floor)
    redesigned = at_rest.redesigned(true_model)
    placed = np.sort_complex(redesigned.poles)

    def achieved(gains: np.ndarray) -> np.ndarray:
        acl = redesigned.Ad - np.outer(redesigned.Bd, gains)  # the true ZOH model at `speed`
        result: np.ndarray = np.sort_complex(np.linalg.eigvals(acl))
        return result

    assert_allclose(achieved(redesigned.K), placed, atol=1e-9)
    drift = float(np.abs(achieved(at_rest.K) - placed).max())
    if speed == 0.0:
        assert drift < 1e-9
    else:
        # 10x the drag: the fixed design's poles move by 0.32 in z; in s its slowest pole goes
        # from -0.36 to -0.008 1/s (a 125 s time constant) and the pair to -2.9 +- 2.5j
        assert drift > 0.01
        fixed_s = np.log(achieved(at_rest.K).astype(complex)) / 0.1
        placed_s = np.log(placed.astype(complex)) / 0.1
        # the slowest closed-loop rate of the fixed design vs the placed one (1/s)
        assert float(-fixed_s.real.max()) < 0.9 * float(-placed_s.real.max())


def test_redesign_online_tracks_speed_and_is_switchable(rcv150: VehicleParams) -> None:
    """Moving, the surge model is redesigned at the estimated speed (counted); off, never."""
    plant = axis_plants(rcv150)[0]
    on = _moving_controller(rcv150, 0.5, redesign=True)
    speed_hat = float(on.estimate[0, 1])
    # It sees itself moving: at 0.25 m/s the linearised drag 2 c v is 5x the floor's (2 c 0.05),
    # so the redesigned model is far from the at-rest one (measured 0.32 m/s against the fixes'
    # 0.5 m/s: this fake vehicle does not answer the demands the observer predicts with).
    assert speed_hat > 0.25
    c_now = plant.damping(speed_hat, 0.05)
    # The design's C is within the redesign threshold (20 %) of the C at the estimate: a larger
    # change redesigns (measured 1.1 % off; the last check read the estimate one step earlier).
    threshold = PositionConfig().redesign_threshold
    assert pytest.approx(c_now, rel=threshold) == on.design("x").model.C
    assert on.status().redesigns >= 1
    off = _moving_controller(rcv150, 0.5, redesign=False)
    assert off.status().redesigns == 0
    assert pytest.approx(plant.damping(0.0, 0.05), rel=1e-12) == off.design("x").model.C


# ------------------------------------------------------------------------------------------
# The fix observer


def test_fix_observer_error_decays_at_its_poles(rcv150: VehicleParams) -> None:
    """Corrected at each fix, the error over a fix interval has hand-derived eigenvalues: the
    integrator moved to exp(-rate * 1 s), the faster drag and lag modes left where they are."""
    mass = float(rcv150.mass + rcv150.added_mass[0])  # 480.808 kg: the report has no added mass
    c_quad = float(rcv150.drag_quadratic[0])  # 2633.414 N/(m/s)^2
    lag = max(t.time_constant for t in rcv150.thrusters)  # 0.3 s, all four thrusters
    rate, interval = 0.2, 1.0  # 1/s and s: the fix every 10 samples of 0.1 s
    for speed in (0.0, 0.2, 0.5):
        # C linearised at the speed, 2 c |v|, and at rest the floor 2 c v_floor (0.05 m/s); the
        # RCV-150 has no linear drag.
        c_lin = 2.0 * c_quad * max(speed, 0.05) + float(rcv150.drag_linear[0])
        # Ad^10 has modes 1 (integrator), exp(-C/J 1 s) (0.58 at rest, 0.11 at 0.2 m/s) and
        # exp(-1 s / T) (0.036): only the integrator is slower than exp(-0.2) = 0.82 and moves.
        expected = np.sort(
            [math.exp(-rate * interval), math.exp(-c_lin / mass * interval),
             math.exp(-interval / lag)]
        )  # fmt: skip
        design = design_axis(axis_plants(rcv150)[0].model(speed, 0.05), 0.1, 0.4, 0.9, 0.8)
        lc = fix_correction_gain(design, 10, rate)
        phi = np.linalg.matrix_power(design.Ad, 10)
        err_map = phi @ (np.eye(3) - np.outer(lc, design.Cd))
        eig = np.linalg.eigvals(err_map)
        assert_allclose(eig.imag, 0.0, atol=1e-9)
        assert_allclose(np.sort(eig.real), expected, rtol=1e-9, atol=1e-12)
        assert_allclose(np.sort(fix_observer_poles(design, 10, rate)), expected, rtol=1e-9)
        # By hand: Ad's first column is e1 (the integrator), so Phi (I - Lc Cd) with Lc = [l, 0,
        # 0] has the eigenvalues 1 - l and those of Phi's lower 2x2 block (drag, lag). The
        # placement is unique (one output), so Lc = [1 - exp(-rate 1 s), 0, 0]: the fast modes
        # are left alone, and the gain stays moderate.
        assert_allclose(lc, [1.0 - math.exp(-rate * interval), 0.0, 0.0], rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------------------------------
# Set points, saturation, status


def _started(vehicle: VehicleParams) -> PositionController:
    ctrl = PositionController(vehicle)
    ctrl.update(Measurement(0.0, np.zeros(3), np.zeros(3), 10.0, np.array([1.0, 2.0, 10.0])))
    return ctrl


@pytest.mark.parametrize(
    ("setpoint", "match"),
    [
        ([math.nan, 0.0, 10.0], r"setpoint x = nan m refused: must be finite"),
        ([0.0, math.inf, 10.0], r"setpoint y = inf m refused: must be finite"),
        ([0.0, 0.0, -1.0], r"setpoint z = -1.0 m refused: depth must be in \[0, 6000\] m"),
        ([0.0, 2e4, 10.0], r"setpoint y = 20000.0 m refused: \|y\| must be <= 10000 m"),
        ([0.0, 0.0], r"setpoint must be 3 numbers"),
        ("abc", r"setpoint must be 3 numbers"),
    ],
)
def test_setpoint_refused_last_good_kept(
    rcv150: VehicleParams, setpoint: object, match: str
) -> None:
    """A bad set point is refused with a reason naming the axis; the last good one stays."""
    ctrl = _started(rcv150)
    assert ctrl.set_setpoint([3.0, 4.0, 12.0]) == ""
    assert ctrl.set_setpoint(setpoint) == ctrl.status().reason != ""
    status = ctrl.status()
    assert status.reason
    assert re.search(match, status.reason), status.reason
    assert status.setpoint == (3.0, 4.0, 12.0)
    assert ctrl.set_setpoint([3.0, 4.0, 13.0]) == ""
    assert ctrl.status().reason == ""


def test_hold_where_first_seen(rcv150: VehicleParams) -> None:
    """Before any set point the controller holds the first measured position."""
    assert _started(rcv150).status().setpoint == (1.0, 2.0, 10.0)


def test_saturation_respected(rcv150: VehicleParams) -> None:
    """A far set point saturates: the demands stay within the (tilt-limited) max_wrench."""
    alloc = Allocator(rcv150)
    limits = force_limits(rcv150, alloc, PositionConfig().max_tilt)
    # the RCV-150's sway is tilt-limited (side roll 0.85 N m per N), surge and heave are not
    assert_allclose(limits[[0, 2]], alloc.max_wrench[[0, 2]], rtol=1e-12)
    assert limits[1] == pytest.approx(math.sin(math.radians(15.0)) * 0.0762 * rcv150.weight / 0.85,
                                      rel=1e-6)  # fmt: skip
    run = _loop(rcv150, START + np.array([500.0, -500.0, 500.0]), 30.0)
    peak = np.abs(run.wrench[:, :3]).max(axis=0)
    assert np.all(peak <= limits * (1.0 + 1e-12))
    assert_allclose(peak, limits, rtol=1e-6)  # it does use the whole of each limit
    assert run.controller.status().saturated
    # no windup: the integral stayed off outside its band
    assert_allclose(run.controller._integral, 0.0, atol=0.0)


def test_status_contents(rcv150: VehicleParams) -> None:
    """Name, axes, set point, placed poles, gains and the design model per axis."""
    ctrl = _started(rcv150)
    status = ctrl.status()
    assert status.name == "position"
    assert status.active_axes == ("x", "y", "z")
    assert status.redesigns == 0
    assert status.overruns == 0
    assert status.reason == ""
    for axis in ("x", "y", "z"):
        design = ctrl.design(axis)
        poles = np.array([complex(re, im) for re, im in status.poles[axis]])
        cl = np.linalg.eigvals(design.Ad - np.outer(design.Bd, np.array(status.gains[axis])))
        assert_allclose(np.sort_complex(cl), np.sort_complex(poles), atol=1e-9)
        model = status.model[axis]
        assert set(model) == {"K1", "T", "K2", "J", "C"}
        assert model["T"] == pytest.approx(0.3)
        assert model["J"] == pytest.approx(480.808)
        assert model["C"] == pytest.approx(2.0 * RCV_C * 0.05)  # floor at rest
        assert model["K1"] == model["K2"] == 1.0


def test_buoyancy_fed_forward(rcv150: VehicleParams) -> None:
    """At rest on its set point the z demand is the net buoyancy B - W (66.7 N down)."""
    ctrl = _started(rcv150)
    w = ctrl.update(Measurement(0.1, np.zeros(3), np.zeros(3), 10.0, None))
    assert w[2] == pytest.approx(rcv150.buoyancy - rcv150.weight, rel=1e-9)
    assert_allclose(w[[0, 1, 3, 4, 5]], 0.0, atol=1e-9)


def test_ned_force_rotated_into_body(rcv150: VehicleParams) -> None:
    """Heading east, a north set point becomes a body sway (port) demand: Y < 0."""
    ctrl = PositionController(rcv150)
    euler = np.array([0.0, 0.0, math.pi / 2])
    ctrl.update(Measurement(0.0, euler, np.zeros(3), 10.0, np.array([0.0, 0.0, 10.0])))
    assert ctrl.set_setpoint([1.0, 0.0, 10.0]) == ""
    w = ctrl.update(Measurement(0.1, euler, np.zeros(3), 10.0, None))
    assert ctrl.force_ned[0] > 0.0
    assert w[1] == pytest.approx(-ctrl.force_ned[0], rel=1e-9)
    assert abs(w[0]) < 1e-9 * abs(w[1])


# ------------------------------------------------------------------------------------------
# Exclusivity and other vehicles


def test_mdl6_all_axes() -> None:
    """MDL6 actuates all three translations; the model's lag is its force actuators' 0.02 s."""
    ctrl = PositionController(load_vehicle("mdl6"))
    assert ctrl.status().active_axes == ("x", "y", "z")
    assert pytest.approx(0.02) == ctrl.design("x").model.T
    assert pytest.approx(6.0) == ctrl.design("x").model.J


def test_config_refused() -> None:
    """A sample time below 30 ms and bad tunables are refused."""
    with pytest.raises(DesignError, match="SMALL SAMPLE TIME"):
        PositionController(load_vehicle("rcv150"), PositionConfig(sample_time=0.02, fix_period=1.0))
    with pytest.raises(DesignError, match="max_tilt"):
        PositionConfig(max_tilt=2.0)
    with pytest.raises(DesignError, match="fix_rate"):
        PositionConfig(fix_rate=0.0)
