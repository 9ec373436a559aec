"""Redesign vs fixed design: the report's central claim in numbers (ch. 4.7-4.8, DESIGN §6).

The same attitude step is taken from several operating points (at rest, while turning at
45 deg/s, at pitch 0 and 25 deg) by the orientation controller with online redesign and with
the fixed design made at rest. Each step's overshoot and 2 % settling time are measured on the
full nonlinear 6-DOF simulation and compared with what the placed poles predict for the linear
design model (:func:`~uv_control_nodes.core.step_response.predicted_step`). Online redesign
should keep both within 15 % of the design everywhere; the fixed design drifts as the drag
linearisation (C = 2 c |omega|) and the orientation-dependent gain move away from the rest
point.

The step is measured relative to the motion before it: the turn's steady yaw ramp (and its
offset) is removed, so the figures are those of the step alone.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uv_control_nodes.core.axis_model import AxisModel
from uv_control_nodes.core.closed_loop import ClosedLoopResult, run_closed_loop
from uv_control_nodes.core.design import PoleSpec, design_axis
from uv_control_nodes.core.measurement import ControllerStatus, Measurement
from uv_control_nodes.core.orientation import OrientationController, OrientationSettings
from uv_control_nodes.core.step_response import StepMetrics, predicted_step, step_metrics
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.scenario import Scenario, scenario_from_mapping
from uv_sim_node.core.types import FloatArray

BAND = 0.02  # the 2 % settling band
TOLERANCE = 0.15  # the issue's: within 15 % of the design
SAMPLE_TIME = 0.05  # s
AXES = {"pitch": 1, "yaw": 2}


@dataclass(frozen=True)
class OperatingPoint:
    """Where a step is taken from.

    Args:
        vehicle: a shipped vehicle name or file.
        axis: ``pitch`` or ``yaw``.
        step_deg: the step, deg.
        rate_deg_s: deg/s, the yaw rate of a steady turn before and during the step (0: at rest).
        pitch_deg: deg, the pitch held before the step.
        poles: the pole specification of the design.
    """

    vehicle: str
    axis: str
    step_deg: float
    rate_deg_s: float
    pitch_deg: float
    poles: PoleSpec

    def label(self) -> str:
        """A short description: ``mdl6 yaw +10 deg, pitch 25, turning 45 deg/s``."""
        turning = f"turning {self.rate_deg_s:g} deg/s" if self.rate_deg_s else "at rest"
        return (
            f"{self.vehicle} {self.axis} {self.step_deg:+g} deg, pitch {self.pitch_deg:g}, "
            f"{turning}"
        )


_RCV = PoleSpec(1.0, 0.6, 3.0)
_MDL6 = PoleSpec(0.7, 0.6, 1.0)
POINTS: tuple[OperatingPoint, ...] = (
    OperatingPoint("rcv150", "yaw", 10.0, 0.0, 0.0, _RCV),
    OperatingPoint("rcv150", "yaw", 10.0, 45.0, 0.0, _RCV),
    OperatingPoint("mdl6", "yaw", 10.0, 0.0, 0.0, _MDL6),
    OperatingPoint("mdl6", "yaw", 10.0, 0.0, 25.0, _MDL6),
    OperatingPoint("mdl6", "pitch", 10.0, 0.0, 0.0, _MDL6),
    OperatingPoint("mdl6", "pitch", 10.0, 0.0, 25.0, _MDL6),
    OperatingPoint("mdl6", "yaw", 10.0, 45.0, 25.0, _MDL6),
)
"""The operating points of the study (the issue's: at rest and turning at 45 deg/s, at pitch 0
and 25 deg), on the RCV-150 (yaw only is actuated) and the report's MDL6."""


@dataclass(frozen=True)
class StudyRow:
    """One operating point's result.

    Args:
        point: the operating point.
        predicted: what the placed poles predict for the linear model.
        redesign: measured with online redesign.
        fixed: measured with the fixed design.
        redesigns: how many times the redesigning controller recomputed its design.
    """

    point: OperatingPoint
    predicted: StepMetrics
    redesign: StepMetrics
    fixed: StepMetrics
    redesigns: int

    def off(self, which: str) -> tuple[float, float]:
        """Relative error (overshoot, settling time) of ``redesign`` or ``fixed`` vs the design.

        The overshoot is compared as a fraction of the step (0.095 vs 0.0948 is +0.2 %).
        """
        m = self.redesign if which == "redesign" else self.fixed
        p = self.predicted
        return (m.overshoot - p.overshoot) / p.overshoot, (
            m.settling_time - p.settling_time
        ) / p.settling_time

    def within(self, which: str, tolerance: float = TOLERANCE) -> bool:
        """Whether both figures are within ``tolerance`` of the design."""
        return all(abs(v) <= tolerance for v in self.off(which))


class _Tracking:
    """The orientation controller with a moving set point: a turn at ``rate`` plus a step.

    The set point is ``rate t`` in yaw (its rate fed forward) plus ``step`` on ``axis`` from
    ``t_step``; the other angles are held at ``hold``.
    """

    def __init__(
        self,
        inner: OrientationController,
        *,
        axis: int,
        step: float,
        t_step: float,
        rate: float,
        hold: tuple[float, float, float],
    ) -> None:
        self.inner = inner
        self.axis = axis
        self.step = step
        self.t_step = t_step
        self.rate = rate
        self.hold = hold

    @property
    def sample_time(self) -> float:
        return self.inner.sample_time

    def update(self, m: Measurement) -> FloatArray:
        sp = list(self.hold)
        sp[2] += self.rate * m.t
        if m.t >= self.t_step - 1e-9:
            sp[self.axis] += self.step
        sp[2] = (sp[2] + math.pi) % (2.0 * math.pi) - math.pi
        reason = self.inner.set_setpoint(sp, [0.0, 0.0, self.rate])
        if reason:
            raise ValueError(f"set point refused: {reason}")
        return self.inner.update(m)

    def status(self) -> ControllerStatus:
        return self.inner.status()


def predicted_for(poles: PoleSpec) -> StepMetrics:
    """The step-response metrics the design of ``poles`` predicts.

    The placed poles' response hardly depends on the model (the ZOH zeros only), so one
    representative axis model serves every point.
    """
    design = design_axis(
        AxisModel(1.0, 0.3, 1.0, 107.879, 5.0),
        SAMPLE_TIME,
        poles.wn,
        poles.zeta,
        poles.p3,
        poles.observer_speedup,
    )
    return predicted_step(design, BAND)


def step_from(point: OperatingPoint, *, redesign: bool) -> tuple[StepMetrics, ClosedLoopResult]:
    """Take the point's step in a batch run and measure it relative to the motion before it."""
    axis = AXES[point.axis]
    # The turn (and the thrusters, which start at zero) must be steady before the step.
    t_step, duration = (10.0, 30.0) if point.rate_deg_s == 0.0 else (20.0, 40.0)
    rate = math.radians(point.rate_deg_s)
    pitch = math.radians(point.pitch_deg)
    data: dict[str, Any] = {
        "vehicle": point.vehicle,
        "duration": duration,
        "dt": 0.01,
        "initial": {
            "position": [0.0, 0.0, 10.0],
            "euler_deg": [0.0, point.pitch_deg, 0.0],
            # Body rates of psi_dot = rate at this pitch with phi = 0: omega = T^-1 Theta_dot.
            "velocity": [0.0, 0.0, 0.0, -rate * math.sin(pitch), 0.0, rate * math.cos(pitch)],
        },
        "control": {"mode": "orientation", "sample_time": SAMPLE_TIME},
    }
    scenario = scenario_from_mapping(data, source="redesign study")

    def factory(_sc: Scenario, spec: Any, alloc: Allocator) -> _Tracking:
        settings = OrientationSettings(spec.sample_time, point.poles, redesign=redesign)
        return _Tracking(
            OrientationController(alloc, settings),
            axis=axis,
            step=math.radians(point.step_deg),
            t_step=t_step,
            rate=rate,
            hold=(0.0, pitch, 0.0),
        )

    result = run_closed_loop(scenario, factory)
    angle = np.unwrap(result.states[:, 3 + axis])
    base_line = rate * result.t if axis == 2 else np.full_like(result.t, pitch)
    error = angle - base_line
    i0 = round(t_step / scenario.dt)
    y = error[i0:] - error[i0 - 1]
    metrics = step_metrics(result.t[i0:] - t_step, y, math.radians(point.step_deg), BAND)
    return metrics, result


def study_point(point: OperatingPoint) -> StudyRow:
    """Both designs at one operating point."""
    with_redesign, result = step_from(point, redesign=True)
    fixed, _ = step_from(point, redesign=False)
    return StudyRow(
        point, predicted_for(point.poles), with_redesign, fixed, result.status.redesigns
    )


def study(points: Iterable[OperatingPoint] = POINTS) -> list[StudyRow]:
    """Every operating point."""
    return [study_point(p) for p in points]


def format_table(rows: Sequence[StudyRow]) -> str:
    """A plain-text table: per point, the design and both measured steps with their errors."""
    head = (
        f"{'operating point':<46} {'design':>14} {'online redesign':>24} {'fixed design':>24}\n"
        f"{'':<46} {'OS     Ts':>14} {'OS     Ts    (err %)':>24} {'OS     Ts    (err %)':>24}"
    )
    lines = [head]
    for row in rows:
        p = row.predicted
        cells = [f"{row.point.label():<46} {100 * p.overshoot:5.1f}% {_seconds(p.settling_time)}"]
        for which in ("redesign", "fixed"):
            m = row.redesign if which == "redesign" else row.fixed
            os_err, ts_err = row.off(which)
            cells.append(
                f"{100 * m.overshoot:5.1f}% {_seconds(m.settling_time)} "
                f"({100 * os_err:+4.0f}/{_percent(ts_err)})"
            )
        lines.append(" ".join(cells))
    worst = {w: max(max(abs(v) for v in r.off(w)) for r in rows) for w in ("redesign", "fixed")}
    never = sum(not math.isfinite(r.fixed.settling_time) for r in rows)
    inside = sum(r.within("redesign") for r in rows)
    lines.append(
        f"online redesign: {inside}/{len(rows)} points within {100 * TOLERANCE:.0f} % of the "
        f"design (worst {100 * worst['redesign']:.1f} %); fixed design: "
        f"{sum(r.within('fixed') for r in rows)}/{len(rows)} within"
        + (f", {never} never settled within 2 %" if never else "")
        + (f", worst finite error {100 * _worst_finite(rows, 'fixed'):.0f} %")
    )
    return "\n".join(lines)


def _seconds(value: float) -> str:
    return f"{value:5.2f}s" if math.isfinite(value) else " never"


def _percent(value: float) -> str:
    return f"{100 * value:+4.0f}" if math.isfinite(value) else " inf"


def _worst_finite(rows: Sequence[StudyRow], which: str) -> float:
    values = [abs(v) for r in rows for v in r.off(which) if math.isfinite(v)]
    return max(values) if values else math.nan
