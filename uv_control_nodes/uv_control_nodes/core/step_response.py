"""The predicted step response of an axis design: simulated closed loop and its figures of merit.

What the scenarios' criteria and the redesign study compare a run with: the design's linear
closed loop ``x(k+1) = (Ad - Bd K) x + Bd N r`` stepped from rest (:func:`step_response`), the
overshoot and the settling time of a sampled response (:func:`step_metrics`, also applied to the
simulated and the graph's runs), and both together for a design (:func:`predicted_step`).

No rclpy: pure Python.

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 4.6 (the control law ``u = -K x_hat + N r``
    the loop is made of); Franklin, Powell and Workman, Digital Control of Dynamic Systems, 3rd
    ed., ch. 8 (the reference input); the design itself: :mod:`~uv_control_nodes.core.design`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from uv_control_nodes.core.axis_model import DesignError, check_real
from uv_control_nodes.core.design import AxisDesign
from uv_sim_node.core.types import FloatArray

__all__ = ["StepMetrics", "predicted_step", "step_metrics", "step_response"]


@dataclass(frozen=True)
class StepMetrics:
    """Step-response figures of merit, on the sampled output.

    Attributes:
        overshoot: peak beyond the target as a fraction of the step (0.1 = 10 %), >= 0.
        settling_time: s, the first sample time after which the output stays within the band
            of the target (``inf`` if it never does within the record).
        peak_time: s, time of the peak.
        final_value: the last sample of the record.
    """

    overshoot: float
    settling_time: float
    peak_time: float
    final_value: float


def step_metrics(t: Any, y: Any, target: float, band: float = 0.02) -> StepMetrics:
    """Overshoot and settling time of a sampled response ``y(t)`` to a step from 0 to ``target``.

    Args:
        t: s, sample times, increasing.
        y: output samples, same length as ``t``.
        target: the step's final value, nonzero.
        band: the settling band as a fraction of ``|target|`` (0.02: the 2 % settling time).

    Raises:
        DesignError: mismatched or empty records, non-finite values, ``target`` zero.
    """
    tt = np.asarray(t, dtype=float).reshape(-1)
    yy = np.asarray(y, dtype=float).reshape(-1)
    if tt.size == 0 or tt.size != yy.size:
        raise DesignError(f"t and y must be non-empty and equally long (got {tt.size}, {yy.size})")
    if not (np.all(np.isfinite(tt)) and np.all(np.isfinite(yy))):
        raise DesignError("t and y must be finite")
    r = check_real("target", target)
    if r == 0.0:
        raise DesignError("target must be nonzero (got 0.0)")
    tol = check_real("band", band, minimum=0.0, strict=True) * abs(r)
    signed = (yy - r) * math.copysign(1.0, r)
    i_peak = int(np.argmax(signed))
    outside = np.flatnonzero(np.abs(yy - r) > tol)
    if outside.size == 0:
        settling = float(tt[0])
    elif outside[-1] + 1 < tt.size:
        settling = float(tt[outside[-1] + 1])
    else:
        settling = math.inf
    return StepMetrics(
        overshoot=max(0.0, float(signed[i_peak]) / abs(r)),
        settling_time=settling,
        peak_time=float(tt[i_peak]),
        final_value=float(yy[-1]),
    )


def step_response(
    design: AxisDesign, duration: float, amplitude: float = 1.0
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Sampled response of the design's linear closed loop to a step of the set point at t = 0.

    Simulates ``x(k+1) = Ad x + Bd u``, ``u = -K x + N r`` from rest (with the observer started
    at the true state the estimate stays exact, so this is also the observer-based loop).

    Args:
        design: the design.
        duration: s, length of the record, > 0.
        amplitude: the step of ``r`` (rad or m), finite.

    Returns:
        ``(t, y, u)``: s, the sample times ``k T`` for ``k = 0..ceil(duration / T)``; the output;
        the command.
    """
    h = design.sample_time
    steps = math.ceil(check_real("duration", duration, minimum=0.0, strict=True) / h)
    r = check_real("amplitude", amplitude)
    acl = design.closed_loop
    bn = design.Bd * (design.N * r)
    x = np.zeros(3)
    y = np.empty(steps + 1)
    u = np.empty(steps + 1)
    for i in range(steps + 1):
        y[i] = design.Cd @ x
        u[i] = design.N * r - design.K @ x
        x = acl @ x + bn
    t: FloatArray = np.arange(steps + 1, dtype=float) * h
    return t, y, u


def predicted_step(
    design: AxisDesign, band: float = 0.02, duration: float | None = None
) -> StepMetrics:
    """Predicted step metrics of a design, from simulating its discrete closed loop.

    Args:
        design: the design.
        band: the settling band as a fraction of the step (0.02: 2 % settling time).
        duration: s, length of the simulation; None for long enough that the slowest
            closed-loop mode has decayed to ``band / 1000`` (at most 20,000 samples).

    Returns:
        Overshoot (fraction) and settling time (s) of the sampled output, for the scenario
        criteria.
    """
    if duration is None:
        slowest = float(np.max(np.abs(design.poles)))
        if slowest >= 1.0:
            samples = 20_000
        elif slowest > 0.0:
            samples = math.ceil(math.log(band * 1e-3) / math.log(slowest))
        else:
            samples = 10
        duration = min(max(samples, 10), 20_000) * design.sample_time
    t, y, _ = step_response(design, duration)
    return step_metrics(t, y, 1.0, band)
