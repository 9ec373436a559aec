"""A run's summary: its error criteria next to what the thrusters spent (issue 12).

``batch`` prints it and writes it beside the CSV (``OUT.summary.json``); the scenario tests
bound its figures. Errors by mode, from the true state at the controller's samples:

* orientation, position: per axis of the set point, the final error and the RMS error from the
  first scheduled set point on (degrees for angles, wrapped; metres);
* bottom_follow, alvin_autopilot: the least and the mean altitude of the body origin above the
  bottom (m), and for ALVIN the relay's switchings per minute.

The effort: :mod:`uv_sim_node.core.effort` per thruster, over the whole run.

No rclpy.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from uv_control_nodes.core.closed_loop import ClosedLoopResult, mode_of
from uv_sim_node.core.batch import BatchResult
from uv_sim_node.core.effort import ThrusterEffort, thruster_effort
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.core.terrain import load_terrain
from uv_sim_node.core.vehicle import load_vehicle

# Set point axis -> (state column, is an angle).
_AXES = {
    "orientation": (("roll", 3, True), ("pitch", 4, True), ("yaw", 5, True)),
    "position": (("x", 0, False), ("y", 1, False), ("z", 2, False)),
}


def _at_samples(scenario: Scenario, result: ClosedLoopResult) -> np.ndarray:
    """The true state at each controller sample, (k, 12)."""
    idx = np.clip(np.rint(result.sample_t / scenario.dt).astype(int), 0, len(result.t) - 1)
    return np.asarray(result.states[idx])


def tracking_errors(scenario: Scenario, result: ClosedLoopResult) -> dict[str, dict[str, float]]:
    """Per set-point axis: ``final`` and ``rms`` (deg or m); {} for modes without such axes."""
    axes = _AXES.get(mode_of(scenario.control))
    if axes is None or len(result.sample_t) == 0:
        return {}
    states = _at_samples(scenario, result)
    out: dict[str, dict[str, float]] = {}
    for j, (name, col, angle) in enumerate(axes):
        if j >= result.setpoints.shape[1]:
            break
        sp = result.setpoints[:, j]
        live = np.isfinite(sp)
        if not np.any(live):
            continue
        err = sp[live] - states[live, col]
        if angle:
            # Wrapped to (-pi, pi]: a yaw set point of 179 deg met at -179 deg is 2 deg off.
            err = np.degrees(np.remainder(err + math.pi, 2.0 * math.pi) - math.pi)
        out[name] = {"final": float(err[-1]), "rms": float(np.sqrt(np.mean(err**2)))}
    return out


def clearance(scenario: Scenario, result: BatchResult | ClosedLoopResult) -> dict[str, float]:
    """m, the least and the mean altitude of the body origin over the run's terrain."""
    if not scenario.terrain:
        return {}
    terrain = load_terrain(scenario.terrain)
    below = [terrain.depth_below(float(x)) for x in result.states[::10, 0]]
    bottom = np.array([math.nan if d is None else d for d in below], dtype=float)
    alt = bottom - result.states[::10, 2]
    alt = alt[np.isfinite(alt)]
    if alt.size == 0:
        return {}
    return {"least_altitude": float(alt.min()), "mean_altitude": float(alt.mean())}


def effort(scenario: Scenario, t: Any, thrust: Any) -> tuple[ThrusterEffort, ...]:
    """Per thruster of the scenario's vehicle, over the whole run."""
    return thruster_effort(t, thrust, load_vehicle(scenario.vehicle).thrusters)


def closed_loop_summary(scenario: Scenario, result: ClosedLoopResult) -> dict[str, Any]:
    """The JSON-ready summary of a closed-loop run (module docstring)."""
    mode = mode_of(scenario.control)
    errors: dict[str, Any] = dict(tracking_errors(scenario, result))
    if mode in ("bottom_follow", "alvin_autopilot"):
        errors.update(clearance(scenario, result))
    if "switchings" in result.log and len(result.sample_t) > 1:
        minutes = float(result.sample_t[-1] - result.sample_t[0]) / 60.0
        errors["switchings_per_minute"] = float(result.log["switchings"][-1]) / minutes
    return {
        "scenario": scenario.name,
        "mode": mode,
        "duration": float(result.t[-1]),
        "errors": errors,
        "effort": [e.as_dict() for e in effort(scenario, result.t, result.thrust)],
        "reason": result.status.reason,
    }
