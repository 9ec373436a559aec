"""Tests of the 6-DOF rigid-body model and its RK4: defining physical and numerical properties."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

from uv_sim_node.core.dynamics import RigidBodyModel, mass_matrix, pack_params
from uv_sim_node.core.errors import ModelError
from uv_sim_node.core.kinematics import rotation_matrix, skew, wrap_angle
from uv_sim_node.core.vehicle import VehicleParams, load_vehicle

NO_DRAG: dict[str, object] = {
    "drag_quadratic": np.zeros(6),
    "drag_quadratic_reverse": None,
    "drag_linear": np.zeros(6),
}
ZERO_CURRENT = np.zeros(3)
# A tumbling start: every velocity non-zero, moderate attitude (pitch stays well inside +-90).
TUMBLE = np.array([0.0, 0.0, 10.0, 0.2, 0.3, -0.4, 0.3, -0.2, 0.1, 0.8, 0.5, -0.6])


def _vehicle(name: str, **changes: object) -> VehicleParams:
    """A shipped vehicle with some fields replaced."""
    return dataclasses.replace(load_vehicle(name), **changes)  # type: ignore[arg-type]


def _neutral(name: str, **changes: object) -> VehicleParams:
    """A shipped vehicle made exactly neutral (B = W)."""
    p = load_vehicle(name)
    return dataclasses.replace(p, buoyancy=p.weight, **changes)  # type: ignore[arg-type]


def _constant(
    model: RigidBodyModel,
    x0: np.ndarray,
    tau: np.ndarray,
    seconds: float,
    dt: float,
    current: np.ndarray = ZERO_CURRENT,
) -> np.ndarray:
    """Trajectory under a constant wrench and current."""
    n = round(seconds / dt)
    return model.simulate(x0, np.tile(tau, (n, 1)), current, dt)


def _state_error(a: np.ndarray, b: np.ndarray) -> float:
    """Max-norm difference of two states, roll and yaw compared modulo 2 pi."""
    d = a - b
    d[3] = wrap_angle(float(d[3]))
    d[5] = wrap_angle(float(d[5]))
    return float(np.max(np.abs(d)))


# ------------------------------------------------------------------ equations (DESIGN §3)


def _residual_design_form(
    p: VehicleParams, x: np.ndarray, xdot: np.ndarray, tau: np.ndarray, current: np.ndarray
) -> np.ndarray:
    """M nu_dot + C_RB nu + C_A nu_r + D nu_r + g - tau (+ added-mass current term), in numpy.

    Written from the matrices of DESIGN §3 and Fossen (2011), independently of the kernel.
    """
    m, s_g, i_o = p.mass, skew(p.r_g), p.inertia
    nu, nu2 = x[6:], x[9:]
    rot = rotation_matrix(x[3:6])
    c_rb = np.block(
        [[m * skew(nu2), -m * skew(nu2) @ s_g], [m * s_g @ skew(nu2), -skew(i_o @ nu2)]]
    )
    v_c = rot.T @ current
    nu_r = nu - np.concatenate([v_c, np.zeros(3)])
    a = p.added_mass
    a1, a2 = a[:3] * nu_r[:3], a[3:] * nu_r[3:]
    c_a = np.block([[np.zeros((3, 3)), -skew(a1)], [-skew(a1), -skew(a2)]])
    cq = np.where(nu_r >= 0.0, p.drag_quadratic, p.drag_quadratic_negative)
    drag = p.drag_linear * nu_r + cq * np.abs(nu_r) * nu_r
    phi, theta = x[3], x[4]
    w, b = p.weight, p.buoyancy
    (xg, yg, zg), (xb, yb, zb) = p.r_g, p.r_b
    ct, st, cf, sf = math.cos(theta), math.sin(theta), math.cos(phi), math.sin(phi)
    g = np.array(
        [
            (w - b) * st,
            -(w - b) * ct * sf,
            -(w - b) * ct * cf,
            -(yg * w - yb * b) * ct * cf + (zg * w - zb * b) * ct * sf,
            (zg * w - zb * b) * st + (xg * w - xb * b) * ct * cf,
            -(xg * w - xb * b) * ct * sf - (yg * w - yb * b) * st,
        ]
    )
    # d/dt nu_r = nu_dot + [omega x v_c; 0] for a current constant in NED.
    nu_r_dot = xdot[6:] + np.concatenate([np.cross(nu2, v_c), np.zeros(3)])
    m_rb = mass_matrix(dataclasses.replace(p, added_mass=np.zeros(6)))
    lhs = m_rb @ xdot[6:] + np.diag(a) @ nu_r_dot + c_rb @ nu + c_a @ nu_r + drag + g
    return lhs - tau


@pytest.mark.parametrize(
    "params",
    [
        _vehicle("rcv150", r_g=np.array([0.02, -0.01, 0.0762]), r_b=np.array([0.01, 0.0, -0.01])),
        _vehicle("alvin", added_mass=np.array([1000.0, 8000.0, 8000.0, 500.0, 2e4, 2e4])),
        _vehicle(
            "rcv150",
            inertia=np.array([[110.0, 3.0, -2.0], [3.0, 120.0, 1.0], [-2.0, 1.0, 100.0]]),
            drag_linear=np.full(6, 7.0),
        ),
        load_vehicle("mdl6"),
    ],
    ids=["rcv150-offsets", "alvin-added-mass", "rcv150-full-inertia", "mdl6"],
)
def test_derivatives_satisfy_design_equations(params: VehicleParams) -> None:
    """nu_dot from the kernel makes the DESIGN §3 matrix equation hold (residual < 1e-9 N)."""
    model = RigidBodyModel(params)
    x = np.array([1.0, -2.0, 30.0, 0.3, -0.25, 1.9, 0.4, -0.3, 0.2, 0.15, -0.1, 0.3])
    tau = np.array([120.0, -40.0, 30.0, 5.0, -7.0, 9.0])
    current = np.array([0.3, -0.2, 0.05])
    if params.drag_speed_coupled:  # mdl6: compare with the per-axis form at zero current
        params = dataclasses.replace(params, drag_speed_coupled=False, drag_quadratic=np.zeros(6))
        model = RigidBodyModel(params)
    xdot = model.derivatives(x, tau, current)
    residual = _residual_design_form(params, x, xdot, tau, current)
    assert_allclose(residual, 0.0, atol=1e-9 * max(1.0, params.weight))
    # Kinematics rows: p_dot = R nu1 (Euler rates are tested in test_kinematics).
    assert_allclose(xdot[:3], rotation_matrix(x[3:6]) @ x[6:9], atol=1e-12)


def test_mdl6_drag_is_the_fortran_form() -> None:
    """mdl6 translational drag is DRX*u*|V| (subroutine MDL6): u_dot = -3.14 u |V| / 6."""
    model = RigidBodyModel(load_vehicle("mdl6"))
    x = np.zeros(12)
    x[6:9] = [0.3, -0.4, 1.2]
    speed = 1.3
    xdot = model.derivatives(x, np.zeros(6), ZERO_CURRENT)
    assert_allclose(xdot[6:9], -3.14 * x[6:9] * speed / 6.0, rtol=1e-12)


def test_pack_params_holds_inverse_mass_matrix() -> None:
    """The packed vector carries M and M^-1 with M M^-1 = I (1e-12)."""
    p = _vehicle("alvin", added_mass=np.array([1000.0, 8000.0, 8000.0, 500.0, 2e4, 2e4]))
    packed = pack_params(p)
    m = packed[42:78].reshape(6, 6)
    m_inv = packed[78:114].reshape(6, 6)
    assert_allclose(m, mass_matrix(p), atol=0.0)
    assert_allclose(m @ m_inv, np.eye(6), atol=1e-12)


# ------------------------------------------------------------------ physics properties


TERMINAL_CASES = [
    ("mdl6", 0, 10.0),
    ("mdl6", 1, -8.0),
    ("mdl6", 2, 5.0),
    ("rcv150", 0, 1000.0),
    ("rcv150", 1, -500.0),
    ("rcv150", 2, 400.0),
    ("alvin", 0, 355.858),
    ("alvin", 2, 578.27),  # down: the "down" coefficient
    ("alvin", 2, -578.27),  # up: drag_quadratic_reverse
]


@pytest.mark.parametrize(("name", "axis", "force"), TERMINAL_CASES)
def test_terminal_velocity_is_sqrt_force_over_drag(name: str, axis: int, force: float) -> None:
    """A constant body force along one axis ends at speed sqrt(|F|/C) (rtol 1e-4).

    The other velocities end small (atol 5e-3): with quadratic drag only, what the start-up
    transient put into them decays like m / (C t) (ALVIN heave: 15694 / (1901 * 600) ~ 0.014).
    """
    params = _neutral(name, drag_linear=np.zeros(6))
    coefficient = (params.drag_quadratic if force > 0 else params.drag_quadratic_negative)[axis]
    tau = np.zeros(6)
    tau[axis] = force
    traj = _constant(RigidBodyModel(params), np.zeros(12), tau, 600.0, 0.01)
    expected = math.copysign(math.sqrt(abs(force) / coefficient), force)
    assert_allclose(traj[-1, 6 + axis], expected, rtol=1e-4)
    assert_allclose(np.delete(traj[-1, 6:], axis), 0.0, atol=5e-3)


def _free_period(params: VehicleParams, axis: int) -> float:
    """Analytic small-oscillation period of a free, neutral, undamped body with CG below CB.

    The CG of a free body stays put, so the body swings about it:
        (I_o,ii - m z_g^2) theta_ddot = -z_g W theta,   T = 2 pi sqrt(I_cg,ii / (z_g W)).
    (From the linearised surge/sway rows m(u_dot + z_g q_dot) = 0 and the moment rows.)
    """
    z_g = float(params.r_g[2])
    i_cg = float(params.inertia[axis, axis]) - params.mass * z_g**2
    return 2.0 * math.pi * math.sqrt(i_cg / (z_g * params.weight))


def _upward_crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Times of upward zero crossings, linearly interpolated."""
    idx = np.nonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))[0]
    return t[idx] - y[idx] * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])


@pytest.mark.parametrize("name", ["rcv150", "alvin"])
@pytest.mark.parametrize(("axis", "state_index"), [(0, 3), (1, 4)], ids=["roll", "pitch"])
def test_small_oscillation_period_matches_analytic(name: str, axis: int, state_index: int) -> None:
    """Roll and pitch swing with T = 2 pi sqrt(I_cg / (z_g W)) (rtol 1e-4, 0.5 deg amplitude)."""
    params = _neutral(name, **NO_DRAG)
    period = _free_period(params, axis)
    dt = period / 400.0
    x0 = np.zeros(12)
    x0[state_index] = math.radians(0.5)
    traj = _constant(RigidBodyModel(params), x0, np.zeros(6), 10.5 * period, dt)
    t = np.arange(traj.shape[0]) * dt
    crossings = _upward_crossings(t, traj[:, state_index])
    assert len(crossings) >= 9
    measured = float(np.mean(np.diff(crossings)))
    assert measured == pytest.approx(period, rel=1e-4)


@pytest.mark.parametrize("name", ["rcv150", "alvin"])
def test_free_body_swings_about_its_cg(name: str) -> None:
    """During the free oscillation the CG does not move in NED (atol 1e-7 m)."""
    params = _neutral(name, **NO_DRAG)
    x0 = np.zeros(12)
    x0[3], x0[4] = math.radians(1.0), math.radians(-0.7)
    traj = _constant(RigidBodyModel(params), x0, np.zeros(6), 20.0, 0.005)
    cg = np.array([s[:3] + rotation_matrix(s[3:6]) @ params.r_g for s in traj])
    assert_allclose(cg - cg[0], 0.0, atol=1e-7)


@pytest.mark.parametrize(
    "params",
    [load_vehicle("mdl6"), load_vehicle("alvin"), _neutral("rcv150")],
    ids=["mdl6", "alvin", "rcv150-neutral"],
)
def test_neutral_unforced_vehicle_at_rest_stays_put(params: VehicleParams) -> None:
    """B = W, CG under CB, no input, no current: the state stays zero for 100 s (atol 1e-9)."""
    x0 = np.zeros(12)
    x0[2] = 25.0
    traj = _constant(RigidBodyModel(params), x0, np.zeros(6), 100.0, 0.01)
    assert_allclose(traj - x0, 0.0, atol=1e-9)


def test_positively_buoyant_rcv150_rises_at_terminal_speed() -> None:
    """RCV-150's 15 lb net buoyancy makes it rise at sqrt((B - W)/C_z) (rtol 1e-4)."""
    params = load_vehicle("rcv150")
    traj = _constant(RigidBodyModel(params), np.zeros(12), np.zeros(6), 600.0, 0.01)
    expected = -math.sqrt((params.buoyancy - params.weight) / params.drag_quadratic[2])
    assert_allclose(traj[-1, 8], expected, rtol=1e-4)


@pytest.mark.parametrize("name", ["rcv150", "alvin", "mdl6"])
def test_energy_never_grows_without_input(name: str) -> None:
    """With drag and no input or current, energy falls every step (slack 1e-9 of E_kin(0))."""
    params = load_vehicle(name)
    model = RigidBodyModel(params)
    traj = _constant(model, TUMBLE, np.zeros(6), 30.0, 0.01)
    energy = np.array([model.energy(s) for s in traj])
    kinetic0 = model.energy(TUMBLE) - model.energy(np.concatenate([TUMBLE[:6], np.zeros(6)]))
    assert np.max(np.diff(energy)) <= 1e-9 * kinetic0
    assert energy[-1] < energy[0] - 0.5 * kinetic0


@pytest.mark.parametrize(
    "params",
    [
        _vehicle("rcv150", **NO_DRAG),
        _vehicle(
            "alvin", added_mass=np.array([1000.0, 8000.0, 8000.0, 500.0, 2e4, 2e4]), **NO_DRAG
        ),
        _vehicle("mdl6", **NO_DRAG),
    ],
    ids=["rcv150", "alvin-added-mass", "mdl6"],
)
def test_energy_is_conserved_without_drag(params: VehicleParams) -> None:
    """Without drag or input, C_RB, C_A and g do no net work: drift < 1e-6 of E_kin(0) in 20 s."""
    model = RigidBodyModel(params)
    traj = _constant(model, TUMBLE, np.zeros(6), 20.0, 0.01)
    energy = np.array([model.energy(s) for s in traj])
    kinetic0 = energy[0] - model.energy(np.concatenate([TUMBLE[:6], np.zeros(6)]))
    assert np.max(np.abs(energy - energy[0])) < 1e-6 * kinetic0


# Smooth right-hand sides only: per-axis C |u| u is not twice differentiable where a velocity
# crosses zero, which lowers RK4's observed order there (measured ratio ~6 on rcv150).
RK4_CASES = [
    _vehicle("rcv150", drag_quadratic=np.zeros(6), drag_linear=np.full(6, 50.0)),
    _vehicle(
        "alvin",
        added_mass=np.array([1000.0, 8000.0, 8000.0, 500.0, 2e4, 2e4]),
        drag_quadratic=np.zeros(6),
        drag_quadratic_reverse=None,
        drag_linear=np.full(6, 300.0),
    ),
    load_vehicle("mdl6"),  # speed-coupled drag C u |V|: smooth away from V = 0
]


@pytest.mark.parametrize("params", RK4_CASES, ids=["rcv150-linear", "alvin-added", "mdl6"])
def test_rk4_global_error_falls_16x_when_step_halves(params: VehicleParams) -> None:
    """err(0.04 s) / err(0.02 s) against a 0.0005 s reference is in [13, 19] (4th order)."""
    model = RigidBodyModel(params)
    tau = np.array([50.0, 20.0, -30.0, 5.0, -8.0, 10.0]) * params.mass / 100.0
    current = np.array([0.1, -0.05, 0.02])

    def final(dt: float) -> np.ndarray:
        return _constant(model, TUMBLE, tau, 4.0, dt, current)[-1]

    reference = final(0.0005)
    ratio = _state_error(final(0.04), reference) / _state_error(final(0.02), reference)
    assert 13.0 <= ratio <= 19.0


def test_rotation_stays_orthonormal_and_consistent_along_tumbling() -> None:
    """Along a tumble R stays orthonormal (1e-12) and dp/dt equals R nu (central diff, 1e-5)."""
    params = _vehicle("rcv150", **NO_DRAG)
    dt = 0.001
    traj = _constant(RigidBodyModel(params), TUMBLE, np.zeros(6), 10.0, dt)
    assert np.max(np.abs(traj[:, 4])) < math.radians(80.0)
    for s in traj[::50]:
        rot = rotation_matrix(s[3:6])
        assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
        assert np.linalg.det(rot) == pytest.approx(1.0, abs=1e-12)
    velocity = (traj[2:, :3] - traj[:-2, :3]) / (2 * dt)
    expected = np.array([rotation_matrix(s[3:6]) @ s[6:9] for s in traj[1:-1]])
    assert_allclose(velocity, expected, atol=1e-5)


def test_forward_thrust_pitches_rcv150_transiently_then_settles() -> None:
    """Fig. 5.2: surge thrust with z_g > 0 pitches the nose down (2-10 deg at ~1 s), then dies.

    The thrust acts above the CG, so the body first swings nose down; once the speed is steady
    thrust and drag cancel at the origin and only the gravity couple remains. RCV-150 rises
    (15 lb buoyant) while it moves, which with per-axis drag keeps a < 1 deg residual wobble;
    the neutral variant settles to < 0.01 deg.
    """
    params = load_vehicle("rcv150")
    tau = params.allocation_matrix() @ np.array([500.0, 500.0, 0.0, 0.0])
    assert_allclose(tau, [1000.0, 0.0, 0.0, 0.0, 0.0, 0.0], atol=1e-9)
    dt = 0.01
    traj = _constant(RigidBodyModel(params), np.zeros(12), tau, 200.0, dt)
    t = np.arange(traj.shape[0]) * dt
    theta = np.degrees(traj[:, 4])
    first = int(np.argmax(np.abs(theta) > 0.5))
    assert theta[first] < 0.0  # nose down first
    peak = int(np.argmin(theta))
    assert 0.5 <= t[peak] <= 2.0
    assert -10.0 <= theta[peak] <= -2.0
    late = np.abs(theta[t > 150.0]).max()
    assert late < 1.0
    assert late < 0.2 * abs(theta[peak])
    assert_allclose(traj[-1, 6], math.sqrt(1000.0 / params.drag_quadratic[0]), rtol=2e-3)

    neutral = _constant(RigidBodyModel(_neutral("rcv150")), np.zeros(12), tau, 1000.0, dt)
    assert np.abs(np.degrees(neutral[-10000:, 4])).max() < 0.01


def test_forward_thrust_without_cg_offset_does_not_pitch() -> None:
    """Report ch. 5.3: with z_g = 0 the surge/pitch coupling disappears (|theta| < 1e-12)."""
    params = _neutral("rcv150", r_g=np.zeros(3))
    tau = np.array([1000.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    traj = _constant(RigidBodyModel(params), np.zeros(12), tau, 20.0, 0.01)
    assert np.max(np.abs(traj[:, 4])) < 1e-12


@pytest.mark.parametrize("name", ["rcv150", "mdl6"])
def test_vehicle_drifts_with_the_current(name: str) -> None:
    """Unforced in a uniform current, the NED velocity tends to the current.

    Quadratic drag closes the gap per axis like dv/dt = -(C/m) v^2, so after t each component
    is below m / (C t) (600 s: rcv150 3e-4 m/s, mdl6 3.2e-3 m/s). The norm of three axes (sqrt 3)
    and the slowly decaying attitude wobble (the origin swings about the CG) allow a factor 2.
    """
    params = _neutral(name)
    current = np.array([0.3, -0.2, 0.1])
    x0 = np.zeros(12)
    x0[5] = 0.7
    seconds = 600.0
    traj = _constant(RigidBodyModel(params), x0, np.zeros(6), seconds, 0.01, current)
    s = traj[-1]
    gap = np.linalg.norm(rotation_matrix(s[3:6]) @ s[6:9] - current)
    bound = math.sqrt(3.0) * params.mass / (float(np.min(params.drag_quadratic[:3])) * seconds)
    assert gap < 2.0 * bound
    assert gap < 0.02 * np.linalg.norm(current)


def test_step_and_simulate_agree_exactly() -> None:
    """simulate() is the same kernel as repeated step(): bit-identical states."""
    model = RigidBodyModel(load_vehicle("alvin"))
    rng = np.random.default_rng(7)
    taus = rng.normal(0.0, 200.0, size=(50, 6))
    currents = rng.normal(0.0, 0.2, size=(50, 3))
    traj = model.simulate(TUMBLE, taus, currents, 0.01)
    x = TUMBLE.copy()
    for k in range(50):
        x = model.step(x, taus[k], currents[k], 0.01)
        assert_allclose(x, traj[k + 1], atol=0.0, rtol=0.0)


# ------------------------------------------------------------------ errors


def test_step_near_gimbal_lock_raises() -> None:
    """A step starting within the pitch threshold of 90 deg raises ModelError naming pitch."""
    model = RigidBodyModel(load_vehicle("rcv150"))
    x = np.zeros(12)
    x[4] = math.pi / 2 - 1e-4
    with pytest.raises(ModelError, match="pitch theta"):
        model.step(x, np.zeros(6), ZERO_CURRENT, 0.01)
    with pytest.raises(ModelError, match="pitch theta"):
        model.derivatives(x, np.zeros(6), ZERO_CURRENT)


def test_simulate_into_gimbal_lock_raises_with_step() -> None:
    """Pitching mdl6 up through 90 deg raises ModelError naming the step (never NaN)."""
    model = RigidBodyModel(load_vehicle("mdl6"))
    tau = np.array([0.0, 0.0, 0.0, 0.0, 100.0, 0.0])
    with pytest.raises(ModelError, match=r"pitch theta = .* at step \d+"):
        _constant(model, np.zeros(12), tau, 10.0, 0.01)


@pytest.mark.parametrize(
    ("index", "value", "what"),
    [("state", 6, "state u"), ("tau", 2, "tau"), ("current", 1, "current_ned")],
)
def test_non_finite_inputs_raise(index: str, value: int, what: str) -> None:
    """A NaN in the state, wrench or current raises ModelError naming it."""
    model = RigidBodyModel(load_vehicle("mdl6"))
    x, tau, cur = np.zeros(12), np.zeros(6), np.zeros(3)
    {"state": x, "tau": tau, "current": cur}[index][value] = math.nan
    with pytest.raises(ModelError, match=what):
        model.step(x, tau, cur, 0.01)
    with pytest.raises(ModelError, match=what):
        model.simulate(x, tau[None, :], cur, 0.01)


def test_overflowing_state_raises_naming_the_quantity() -> None:
    """A state that overflows in the step raises ModelError naming the first bad component."""
    model = RigidBodyModel(load_vehicle("mdl6"))
    x = np.zeros(12)
    x[6] = 1e160  # drag 3.14 u |V| overflows to inf
    with pytest.raises(ModelError, match="state u became non-finite in the RK4 step"):
        model.step(x, np.zeros(6), ZERO_CURRENT, 0.01)


@pytest.mark.parametrize("dt", [0.0, -0.01, math.inf, math.nan])
def test_bad_step_is_refused(dt: float) -> None:
    """dt must be finite and > 0."""
    model = RigidBodyModel(load_vehicle("mdl6"))
    with pytest.raises(ValueError, match="dt"):
        model.step(np.zeros(12), np.zeros(6), ZERO_CURRENT, dt)


def test_physics_cores_do_not_import_rclpy() -> None:
    """Importing the physics cores pulls in no rclpy (functional core, thin shell)."""
    code = (
        "import sys\n"
        "import uv_sim_node.core.dynamics, uv_sim_node.core.thrusters\n"
        "import uv_sim_node.core.kinematics, uv_sim_node.core.vehicle\n"
        "assert 'rclpy' not in sys.modules, 'rclpy imported'\n"
    )
    src = str(__import__("pathlib").Path(__file__).resolve().parents[3] / "uv_sim_node")
    result = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": src, "PATH": ""},
        check=False,
    )
    assert result.returncode == 0, result.stderr
