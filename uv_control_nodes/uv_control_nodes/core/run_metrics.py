"""The figures of one batch run that an ensemble's table keeps, per control mode.

Every figure comes from the true trajectory (and the terrain), except the controller's own
``reason`` and, for the ALVIN autopilot, the relay's switch count from its log. Names, units
and the list per mode are :func:`metric_names`; a run that failed has every figure NaN (its
row carries the reason instead).

- Orientation and position (ch. 4-5), per controlled axis (``roll``, ``pitch``, ``yaw`` in
  deg; ``x``, ``y``, ``z`` in m): the final error (set point minus the true value at the end),
  the overshoot (fraction of the step) and the 2 % settling time (s) of the response to the
  schedule's last set point, measured from the value at that set point's time
  (:func:`~uv_control_nodes.core.step_response.step_metrics`, the one the scenario criteria
  use); and the RMS tracking error over the controller's samples after the first set point.
- Bottom following (ch. 6): the least hull clearance (m), contact (clearance <= 0), the RMS of
  the hull clearance minus the set distance (m), and the distance made good along x (m).
- ALVIN autopilot (ch. 7): the least hull clearance, contact, and the relay's switchings per
  minute of sim time.
- Open loop: the final position (m) and speed (m/s), and over a terrain the least clearance.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from uv_control_nodes.core.axis_model import DesignError
from uv_control_nodes.core.closed_loop import ClosedLoopResult, control_from_mapping
from uv_control_nodes.core.hull import hull_clearances
from uv_control_nodes.core.step_response import step_metrics
from uv_sim_node.core.batch import BatchResult
from uv_sim_node.core.kinematics import wrap_angle
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.core.terrain import ProfileTerrain
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import VehicleParams

__all__ = ["CLEARANCE_PERIOD", "closed_loop_metrics", "metric_names", "open_loop_metrics"]

BAND = 0.02  # the 2 % settling band
CLEARANCE_PERIOD = 0.5  # s between two hull-clearance checks (ALVIN moves < 0.4 m in it)
MIN_STEP = 1e-6  # a set-point change below this (rad or m) is no step: no overshoot or settling
_AXES = {"orientation": (("roll", 3), ("pitch", 4), ("yaw", 5)),
         "position": (("x", 0), ("y", 1), ("z", 2))}  # fmt: skip


def metric_names(mode: str, has_terrain: bool) -> tuple[str, ...]:
    """The numeric figures of a run in ``mode`` ("" for open loop), in the table's order."""
    if mode in _AXES:
        unit = "deg" if mode == "orientation" else "m"
        names: list[str] = []
        for axis, _ in _AXES[mode]:
            names += [f"final_error_{axis}_{unit}", f"overshoot_{axis}", f"settling_time_{axis}_s"]
        return (*names, f"rms_error_{unit}", "redesigns", "saturated")
    if mode == "bottom_follow":
        return ("min_clearance_m", "contact", "rms_clearance_error_m", "distance_m")
    if mode == "alvin_autopilot":
        return ("min_clearance_m", "contact", "switchings_per_minute")
    terrain = ("min_clearance_m", "contact") if has_terrain else ()
    return ("final_x_m", "final_y_m", "final_z_m", "final_speed_m_s", *terrain)


def _clearance(
    terrain: ProfileTerrain | None, vehicle: VehicleParams, states: FloatArray, dt: float
) -> dict[str, float]:
    if terrain is None:
        return {"min_clearance_m": math.nan, "contact": math.nan}
    every = max(1, round(CLEARANCE_PERIOD / dt))
    least = float(np.min(hull_clearances(terrain, vehicle, states, every)))
    return {"min_clearance_m": least, "contact": float(least <= 0.0)}


def open_loop_metrics(
    scenario: Scenario, result: BatchResult, vehicle: VehicleParams,
    terrain: ProfileTerrain | None,
) -> dict[str, float]:  # fmt: skip
    """The figures of an open-loop run (see the module docstring)."""
    end = result.states[-1]
    out = {
        "final_x_m": float(end[0]),
        "final_y_m": float(end[1]),
        "final_z_m": float(end[2]),
        "final_speed_m_s": float(np.linalg.norm(end[6:9])),
    }
    if terrain is not None:
        out |= _clearance(terrain, vehicle, result.states, scenario.dt)
    return out


def closed_loop_metrics(
    scenario: Scenario, result: ClosedLoopResult, vehicle: VehicleParams,
    terrain: ProfileTerrain | None,
) -> dict[str, Any]:  # fmt: skip
    """The figures of a closed-loop run, and ``reason``: the controller's, "" when none."""
    mode = scenario.control_mode
    out: dict[str, Any] = {}
    if mode in _AXES:
        out = _tracking(mode, scenario, result)
        out["redesigns"] = float(result.status.redesigns)
        out["saturated"] = float(result.status.saturated)
    elif mode == "bottom_follow":
        out = _clearance(terrain, vehicle, result.states, scenario.dt)
        out["rms_clearance_error_m"] = _rms_clearance_error(scenario, result, vehicle, terrain)
        out["distance_m"] = float(result.states[-1, 0] - result.states[0, 0])
    elif mode == "alvin_autopilot":
        out = _clearance(terrain, vehicle, result.states, scenario.dt)
        switches = result.log.get("switchings", np.zeros(0))
        minutes = (result.sample_t[-1] - result.sample_t[0]) / 60.0 if len(switches) > 1 else 0.0
        count = float(switches[-1] - switches[0]) if len(switches) > 1 else 0.0
        out["switchings_per_minute"] = float(count / minutes) if minutes > 0.0 else 0.0
    out["reason"] = result.status.reason
    return out


def _at_samples(scenario: Scenario, result: ClosedLoopResult) -> FloatArray:
    """The true states at the controller's sample times."""
    rows = np.minimum(np.round(result.sample_t / scenario.dt).astype(int), len(result.t) - 1)
    out: FloatArray = result.states[rows]
    return out


def _tracking(mode: str, scenario: Scenario, result: ClosedLoopResult) -> dict[str, float]:
    """Final error, overshoot, 2 % settling per axis, RMS tracking error (module docstring)."""
    angles = mode == "orientation"
    scale = math.degrees(1.0) if angles else 1.0
    unit = "deg" if angles else "m"
    x = _at_samples(scenario, result)
    sp = result.setpoints
    t = result.sample_t
    have = np.flatnonzero(np.all(np.isfinite(sp), axis=1))
    out: dict[str, float] = {}
    sq = np.zeros(len(t))
    last = int(have[-1]) if have.size else -1
    start = _last_step(sp, have)
    for j, (axis, col) in enumerate(_AXES[mode]):
        y = x[:, col]
        err = sp[:, j] - y
        if angles:
            err = np.array([wrap_angle(float(e)) for e in err])
        sq += np.where(np.isfinite(err), err, 0.0) ** 2
        final = float(err[-1]) * scale if last >= 0 else math.nan
        over, settle = math.nan, math.nan
        if start >= 0:
            step = float(sp[start, j] - y[start])
            if abs(step) > MIN_STEP:
                try:
                    m = step_metrics(t[start:] - t[start], y[start:] - y[start], step, BAND)
                    over, settle = m.overshoot, m.settling_time
                except DesignError:
                    pass  # a non-finite record: the figures stay NaN
        out[f"final_error_{axis}_{unit}"] = final
        out[f"overshoot_{axis}"] = over
        out[f"settling_time_{axis}_s"] = settle
    tracked = sq[have[0] :] if have.size else np.zeros(0)
    out[f"rms_error_{unit}"] = (
        float(np.sqrt(np.mean(tracked))) * scale if tracked.size else math.nan
    )
    return out


def _last_step(sp: FloatArray, have: Any) -> int:
    """The first sample from which the set point is the schedule's last one (-1: none)."""
    if not have.size:
        return -1
    differs = np.flatnonzero(np.any(sp[have] != sp[have[-1]], axis=1))
    return int(have[differs[-1] + 1]) if differs.size else int(have[0])


def _rms_clearance_error(
    scenario: Scenario, result: ClosedLoopResult, vehicle: VehicleParams,
    terrain: ProfileTerrain | None,
) -> float:  # fmt: skip
    """m, RMS of the hull clearance minus the set distance, at the controller's samples."""
    if terrain is None or len(result.sample_t) == 0:
        return math.nan
    every = max(1, round(CLEARANCE_PERIOD / scenario.dt))
    states = result.states
    clearance = hull_clearances(terrain, vehicle, states, every)
    rows = np.arange(0, len(states), every)
    k = np.searchsorted(result.sample_t, rows * scenario.dt, side="right") - 1
    wanted = result.setpoints[np.maximum(k, 0), 0]
    # Before (or without) a scheduled set point the section's own distance is held.
    config = control_from_mapping(scenario.control, scenario.source)
    held = getattr(config, "distance", None)
    wanted = np.where(np.isfinite(wanted), wanted, math.nan if held is None else float(held))
    ok = np.isfinite(wanted) & np.isfinite(clearance)
    if not np.any(ok):
        return math.nan
    return float(np.sqrt(np.mean((clearance[ok] - wanted[ok]) ** 2)))
