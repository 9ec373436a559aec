"""Closed-loop batch runs: the shipped orientation scenarios and redesign vs the fixed design."""

from __future__ import annotations

import math
import time
import types
from typing import Any

import numpy as np
import pytest
from numba.extending import is_jitted

from uv_control_nodes.core.axis_model import AxisModel
from uv_control_nodes.core.closed_loop import (
    ClosedLoopResult,
    ControlSpec,
    control_from_mapping,
    position_controller,
    run_closed_loop,
)
from uv_control_nodes.core.design import design_axis
from uv_control_nodes.core.measurement import ControllerStatus, Measurement
from uv_control_nodes.core.position import PositionConfig
from uv_control_nodes.core.redesign_study import (
    POINTS,
    OperatingPoint,
    format_table,
    study_point,
)
from uv_control_nodes.core.step_response import StepMetrics, predicted_step, step_metrics
from uv_sim_node.core import dynamics
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.dynamics import RigidBodyModel
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import Scenario, load_scenario, scenario_from_mapping
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import load_vehicle

TOL = 0.15  # the issue's: measured overshoot and settling time within 15 % of the design
BAND = 0.02  # 2 % settling band


def _prediction(spec: ControlSpec, model: AxisModel) -> StepMetrics:
    """What the designed poles predict for the linear model (DESIGN §6)."""
    p = spec.poles
    design = design_axis(model, spec.sample_time, p.wn, p.zeta, p.p3, p.observer_speedup)
    return predicted_step(design, BAND)


def _off(measured: float, predicted: float) -> float:
    return (measured - predicted) / predicted


def test_orientation_step_fig_4_6() -> None:
    """Fig. 4.6: every axis settles within 2 % of its step, overshoot/settling within 15 %."""
    scenario = load_scenario("orientation_step")
    spec = control_from_mapping(scenario.control)
    result = run_closed_loop(scenario)
    predicted = _prediction(spec, AxisModel(1.0, 2.0, 1.0, 4.0, 24.0))
    lines = []
    failures = []
    for i, (name, step_deg) in enumerate((("roll", 18.0), ("pitch", 30.0), ("yaw", 10.0))):
        target = math.radians(step_deg)
        y = result.states[:, 3 + i]
        m = step_metrics(result.t, y, target, BAND)
        final_error = abs(y[-1] - target) / target
        os_off = _off(m.overshoot, predicted.overshoot)
        ts_off = _off(m.settling_time, predicted.settling_time)
        lines.append(
            f"{name}: overshoot {m.overshoot:.4f} (design {predicted.overshoot:.4f}, "
            f"{100 * os_off:+.1f} %), 2 % settling {m.settling_time:.2f} s (design "
            f"{predicted.settling_time:.2f} s, {100 * ts_off:+.1f} %), final error "
            f"{100 * final_error:.3f} %"
        )
        if not (final_error < BAND and abs(os_off) <= TOL and abs(ts_off) <= TOL):
            failures.append(name)
    report = "\n".join(lines) + f"\nreal-time factor {result.realtime_factor:.0f}x"
    print(report)
    assert not failures, f"{failures} outside the criteria:\n{report}"
    assert not result.status.saturated


def test_orientation_disturbance_fig_4_7() -> None:
    """Fig. 4.7: after the manipulator's torque pulse the attitude returns within 2 %."""
    scenario = load_scenario("orientation_disturbance")
    result = run_closed_loop(scenario)
    euler = result.states[:, 3:6]
    peak = np.abs(euler).max(axis=0)
    final = np.abs(euler[-1])
    end_pulse = 4.0
    after = result.t >= end_pulse
    # "Returns within 2 %": the set point is 0, so within 2 % of the excursion, and it stays.
    settle = [
        float(result.t[after][np.flatnonzero(np.abs(euler[after, i]) > BAND * peak[i])[-1] + 1])
        for i in range(3)
    ]
    report = (
        f"peak error deg (roll, pitch, yaw) {np.degrees(peak).round(3).tolist()}, final "
        f"{np.degrees(final).round(5).tolist()}, back within 2 % of the peak at t = "
        f"{[round(s, 2) for s in settle]} s (pulse 2-4 s)"
    )
    print(report)
    assert np.all(final < BAND * peak), report
    assert max(settle) < result.t[-1] - 2.0, report


def test_yaw_step_rcv150() -> None:
    """RCV-150 heading step: settles within 2 %, overshoot and settling within 15 % of design."""
    scenario = load_scenario("yaw_step")
    spec = control_from_mapping(scenario.control)
    result = run_closed_loop(scenario)
    target = math.radians(45.0)
    y = np.unwrap(result.states[:, 5])
    m = step_metrics(result.t, y, target, BAND)
    predicted = _prediction(spec, AxisModel(1.0, 0.3, 1.0, 107.879, spec.damping_floor))
    report = (
        f"yaw_step: overshoot {m.overshoot:.4f} (design {predicted.overshoot:.4f}, "
        f"{100 * _off(m.overshoot, predicted.overshoot):+.1f} %), settling {m.settling_time:.2f}"
        f" s (design {predicted.settling_time:.2f} s, "
        f"{100 * _off(m.settling_time, predicted.settling_time):+.1f} %), redesigns "
        f"{result.status.redesigns}, real-time factor {result.realtime_factor:.0f}x"
    )
    print(report)
    assert abs(y[-1] - target) < BAND * target, report
    assert abs(_off(m.overshoot, predicted.overshoot)) <= TOL, report
    assert abs(_off(m.settling_time, predicted.settling_time)) <= TOL, report


# --------------------------------------------------------------------------------------------
# Redesign vs fixed: the same steps from several operating points (core/redesign_study.py)


@pytest.mark.parametrize("point", POINTS, ids=lambda p: p.label())
def test_redesign_holds_the_design_at_every_operating_point(point: OperatingPoint) -> None:
    """With online redesign the step stays within 15 % of the design at every operating point
    (the report's claim; ``scripts/redesign_study.sh`` prints the same table)."""
    row = study_point(point)
    report = format_table([row])
    print(report)
    os_err, ts_err = row.off("redesign")
    assert abs(os_err) <= TOL, report
    assert abs(ts_err) <= TOL, report
    assert row.within("redesign")


def test_the_fixed_design_drifts_where_the_model_moved() -> None:
    """The fixed design (made at rest) misses the design by more than 15 % while turning, and
    matches it where the model did not move (MDL6 at rest): the study discriminates."""
    turning = next(p for p in POINTS if p.vehicle == "rcv150" and p.rate_deg_s > 0.0)
    at_rest = next(p for p in POINTS if p.vehicle == "mdl6" and p.rate_deg_s == 0.0
                   and p.pitch_deg == 0.0 and p.axis == "yaw")  # fmt: skip
    drifted = study_point(turning)
    assert not drifted.within("fixed"), format_table([drifted])
    assert max(abs(v) for v in drifted.off("fixed")) > 0.5
    same = study_point(at_rest)
    assert same.within("fixed", 0.01), format_table([same])


# --------------------------------------------------------------------------------------------
# The control section and the runner


def _mapping(**control: Any) -> dict[str, Any]:
    return {"vehicle": "mdl6", "duration": 1.0, "dt": 0.01, "control": control}


@pytest.mark.parametrize(
    ("control", "match"),
    [
        ({"sample_time": 0.02}, r"control\.sample_time.*SMALL SAMPLE TIME"),
        ({"poles": {"wn": -1.0}}, r"control\.poles\.wn"),
        ({"poles": {"zeta": math.nan}}, r"control\.poles\.zeta"),
        ({"mode": "dance"}, r"control\.mode"),
        ({"redesign": "yes"}, r"control\.redesign"),
        ({"setpoints": [[0.0, 1.0, 2.0]]}, r"control\.setpoints\[0\]"),
        ({"setpoints": [[1.0, 0, 0, 0], [0.5, 0, 0, 0]]}, r"control\.setpoints\[1\]\[0\]"),
        ({"setpoints": [[0.0, 0, "x", 0]]}, r"control\.setpoints\[0\]\[2\]"),
        ({"speed": 1}, r"control\.speed"),
    ],
)
def test_control_section_refused(control: dict[str, Any], match: str) -> None:
    """A bad control section is a ConfigError naming the field."""
    scenario = scenario_from_mapping(_mapping(**control))
    with pytest.raises(ConfigError, match=match):
        run_closed_loop(scenario)


def test_sample_time_must_be_a_multiple_of_dt() -> None:
    """The controller samples on physics steps."""
    scenario = scenario_from_mapping(_mapping(sample_time=0.055))
    with pytest.raises(ConfigError, match=r"integer multiple of dt"):
        run_closed_loop(scenario)


def _pure_python(kernel: Any, done: dict[Any, Any] | None = None) -> Any:
    """A numba kernel as plain Python: its source, with every kernel it calls also in Python."""
    done = {} if done is None else done
    if not is_jitted(kernel):
        return kernel
    if kernel not in done:
        py = kernel.py_func
        scope = dict(py.__globals__)
        done[kernel] = types.FunctionType(py.__code__, scope, py.__name__, py.__defaults__)
        for name, value in scope.items():
            if is_jitted(value):
                scope[name] = _pure_python(value, done)
    return done[kernel]


def test_runner_records_and_runs_compiled(monkeypatch: pytest.MonkeyPatch) -> None:
    """Records per sample; a physics step of the closed loop, controller included, costs less
    than half of one RK4 step of the same model in pure Python: the kernels run compiled."""
    scenario = load_scenario("orientation_step")
    run_closed_loop(scenario)  # warm the compiled kernels
    result = run_closed_loop(scenario)
    samples = len(result.sample_t)
    assert result.demands.shape == (samples, 6)
    assert result.setpoints.shape == (samples, 3)
    np.testing.assert_allclose(result.setpoints[0], np.radians([18.0, 30.0, 10.0]))
    assert result.states.shape == (scenario.steps + 1, 12)
    assert np.all(result.demands[:, :3] == 0.0)
    # Speed (x real time, target >= 500x) is scripts/bench.py's. Here only a floor that does not
    # depend on the machine or its load: a per-step Python loop pays at least one Python RK4
    # step per physics step; the compiled loop, controller included, costs 5-6x less than that
    # (measured on the 2-core VM, idle and loaded). Interleaved, best of three: the same load.
    model = RigidBodyModel(load_vehicle(scenario.vehicle))
    state = np.array([0.0, 0.0, 10.0, 0.3, 0.5, 0.2, 0.3, 0.0, 0.0, 0.1, 0.1, 0.1])
    tau, current = np.array([10.0, 0.0, 0.0, 1.0, 1.0, 1.0]), np.array([0.1, 0.0, 0.0])
    loop, python = [], []
    for _ in range(3):
        loop.append(run_closed_loop(scenario).wall_time / scenario.steps)
        with monkeypatch.context() as patch:
            patch.setattr(dynamics, "_rk4", _pure_python(dynamics._rk4))
            start = time.perf_counter()
            for _ in range(50):
                model.step(state, tau, current, scenario.dt)
            python.append((time.perf_counter() - start) / 50)
    per_step, python_step = min(loop) * 1e6, min(python) * 1e6
    print(f"closed loop {per_step:.0f} us per physics step, Python RK4 step {python_step:.0f} us")
    assert min(loop) < 0.5 * min(python)


# --------------------------------------------------------------------------------------------
# Mode position: its control section and the position fix


def _position(**control: Any) -> dict[str, Any]:
    return {
        "vehicle": "rcv150",
        "duration": 1.0,
        "dt": 0.01,
        "initial": {"position": [0.0, 0.0, 10.0]},
        "control": {"mode": "position", **control},
    }


@pytest.mark.parametrize(
    ("control", "match"),
    [
        ({"sample_time": 0.02}, r"control\.sample_time.*SMALL SAMPLE TIME.*got 0\.02"),
        ({"damping_floor": 5.0}, r"control\.damping_floor: is not a field of mode position"),
        ({"poles": {"wn": 1.0}}, r"control\.poles\.wn: unknown field"),
        ({"poles": {"horizontal": {"wn": -1.0}}}, r"control\.poles\.horizontal\.wn.*got -1\.0"),
        ({"poles": {"vertical": {"zeta": math.nan}}}, r"control\.poles\.vertical\.zeta.*nan"),
        ({"poles": {"vertical": 3}}, r"control\.poles\.vertical: must be a mapping"),
        ({"redesign": "yes"}, r"control\.redesign.*got 'yes'"),
        ({"redesign_threshold": 0.0}, r"control\.redesign_threshold: must be > 0"),
        ({"fix_rate": 0.0}, r"control\.fix_rate: must be > 0 \(got 0\.0\)"),
        ({"fix_period": 0.05}, r"control\.fix_period: must be >= 0\.1 \(got 0\.05\)"),
        ({"integral_rate": -1.0}, r"control\.integral_rate: must be >= 0 \(got -1\.0\)"),
        ({"integral_band": 0.0}, r"control\.integral_band: must be > 0"),
        ({"speed_floor": "fast"}, r"control\.speed_floor: must be a number \(got 'fast'\)"),
        ({"max_tilt_deg": 90.0}, r"control\.max_tilt_deg: must be < 90 \(got 90\.0\)"),
        ({"noise": {"euler_deg": -1.0}}, r"control\.noise\.euler_deg.*got -1\.0"),
        ({"setpoints": [[0.0, 1.0, 2.0]]}, r"control\.setpoints\[0\]: must be \[t, x, y, z\]"),
        ({"setpoints": [[0.0, 1.0, 2.0, -1.0]]}, r"control\.setpoints\[0\]\[3\].*got -1\.0"),
        ({"setpoints": [[0.0, 2e4, 0.0, 10.0]]}, r"control\.setpoints\[0\]\[1\].*20000"),
        ({"setpoints": [[0.0, 0.0, math.inf, 10.0]]}, r"control\.setpoints\[0\]\[2\]: must be fin"),
    ],
)
def test_position_control_section_refused(control: dict[str, Any], match: str) -> None:
    """Every field of mode position is checked; the error names the field and its value."""
    scenario = scenario_from_mapping(_position(**control))
    with pytest.raises(ConfigError, match=match):
        run_closed_loop(scenario)


def test_orientation_refuses_position_fields() -> None:
    """A position-only field in an orientation section is named, not silently ignored."""
    scenario = scenario_from_mapping(_mapping(fix_rate=0.2))
    with pytest.raises(ConfigError, match=r"control\.fix_rate: is not a field of mode orient"):
        run_closed_loop(scenario)


def test_position_spec_defaults_are_the_cores() -> None:
    """An empty position section is PositionConfig's defaults; the fix period comes later."""
    spec = control_from_mapping({"mode": "position"})
    assert spec.position == PositionConfig()
    assert spec.sample_time == PositionConfig().sample_time
    assert spec.fix_period is None
    assert spec.setpoints.shape == (0, 3)


class _Recorder:
    """A BodyController that demands nothing and records what it is given."""

    def __init__(self, sample_time: float) -> None:
        self._h = sample_time
        self.seen: list[Measurement] = []

    @property
    def sample_time(self) -> float:
        return self._h

    def update(self, m: Measurement) -> FloatArray:
        self.seen.append(m)
        return np.zeros(6)

    def status(self) -> ControllerStatus:
        return ControllerStatus(name="recorder", active_axes=(), setpoint=())


def _recorded(data: dict[str, Any]) -> tuple[_Recorder, ClosedLoopResult]:
    recorders: list[_Recorder] = []

    def factory(sc: Scenario, spec: ControlSpec, alloc: Allocator) -> _Recorder:
        recorders.append(_Recorder(spec.sample_time))
        return recorders[0]

    result = run_closed_loop(scenario_from_mapping(data), factory)
    return recorders[0], result


@pytest.mark.parametrize("rate", [1.0, 3.0, 0.5])
def test_position_fix_as_the_graph_publishes_it(rate: float) -> None:
    """The fix comes every round(1 / (rate dt)) steps from 0, the true position of that step,
    handed over at the next sample; None between fixes."""
    data = _position() | {"duration": 10.0, "graph": {"position_fix_rate": rate,
                                                      "position_fix_noise": 0.0}}  # fmt: skip
    rec, result = _recorded(data)
    every = round(1.0 / (rate * 0.01))
    got = [k for k, m in enumerate(rec.seen) if m.position_fix is not None]
    fix_steps = list(range(0, 1000, every))
    expected = sorted({math.ceil(s / 10) for s in fix_steps if math.ceil(s / 10) < 100})
    assert got == expected
    for k in got:
        step = k * 10
        newest = step - step % every
        fix = rec.seen[k].position_fix
        assert fix is not None
        np.testing.assert_array_equal(fix, result.states[newest, :3])


def test_position_fix_noise_is_seeded() -> None:
    """Gaussian of graph.position_fix_noise per axis, the same for the same seed."""
    data = _position() | {"duration": 200.0, "graph": {"position_fix_noise": 0.3}}
    rec, result = _recorded(data)
    err = np.array(
        [m.position_fix - result.states[k * 10, :3] for k, m in enumerate(rec.seen)
         if m.position_fix is not None]
    )  # fmt: skip
    assert err.shape == (200, 3)
    np.testing.assert_allclose(err.std(axis=0), 0.3, rtol=0.2)  # 200 draws: 10 % sd of the sd
    np.testing.assert_allclose(err.mean(axis=0), 0.0, atol=4 * 0.3 / math.sqrt(200))
    again, _ = _recorded(data)
    np.testing.assert_array_equal(
        [m.position_fix for m in again.seen if m.position_fix is not None],
        [m.position_fix for m in rec.seen if m.position_fix is not None],
    )
    other, _ = _recorded(data | {"seed": 5})
    first = next(m.position_fix for m in other.seen if m.position_fix is not None)
    assert not np.array_equal(first, rec.seen[0].position_fix)


def test_position_fix_period_from_the_graph() -> None:
    """The controller's nominal fix interval is 1 / graph.position_fix_rate unless given."""
    alloc = Allocator(load_vehicle("rcv150"))
    scenario = scenario_from_mapping(_position() | {"graph": {"position_fix_rate": 0.5}})
    spec = control_from_mapping(scenario.control)
    assert position_controller(scenario, spec, alloc).config.fix_period == 2.0
    spec = control_from_mapping({"mode": "position", "fix_period": 3.0})
    assert position_controller(scenario, spec, alloc).config.fix_period == 3.0
    fast = scenario_from_mapping(_position() | {"graph": {"position_fix_rate": 50.0}})
    spec = control_from_mapping(fast.control)
    assert position_controller(fast, spec, alloc).config.fix_period == spec.sample_time


def test_position_mode_runs_built_in() -> None:
    """mode position runs without a factory: a 1 m depth step goes the right way."""
    data = _position(setpoints=[[0.0, 0.0, 0.0, 11.0]]) | {"duration": 20.0}
    result = run_closed_loop(scenario_from_mapping(data))
    assert result.status.name == "position"
    assert result.status.setpoint == (0.0, 0.0, 11.0)
    assert 10.5 < result.states[-1, 2] < 11.5
    np.testing.assert_allclose(result.setpoints[0], [0.0, 0.0, 11.0])
