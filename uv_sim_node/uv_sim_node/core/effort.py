"""What the thrusters spend: effort, thrust reversals and saturation of a run (issue 12).

A controller is judged by its error *and* by what it costs to get there: the integral of
``|T|`` (N s, proportional to the energy of a propeller at constant speed, like ALVIN's
hydraulic motors, and to wear) and of ``T^2`` (N^2 s, the quadratic cost of LQ design and the
electric losses of a DC thruster), how often the thrust reverses (a propeller through zero:
the hunting a pilot hears), and how long a thruster sits at its limit (where the controller
has lost authority).

Reversals are counted with a dead band: the sign of a thruster changes only when its thrust
passes 1 % of its limit on the other side, so that a thrust resting at 0 with round-off, or
decaying through zero in its lag after a relay stops, is not a reversal. Saturation is the
thrust within 0.1 % of its limit (the lag never reaches it exactly).

No rclpy: plain functions over a run's arrays, used by batch summaries, pictures and tests.

References:
    Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control (2011), ch. 12.3
    (control allocation's cost ``T^T W T``); Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 7
    (ALVIN's props at constant speed: effort is on-time).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.dynamics import RigidBodyModel, mass_matrix
from uv_sim_node.core.errors import UvError
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import ThrusterSpec, VehicleParams

#: Fraction of a thruster's limit its thrust must pass on the other side to count a reversal.
REVERSAL_BAND = 0.01
#: Fraction of the limit within which the thrust counts as saturated.
SATURATION_BAND = 1e-3


class EffortError(UvError, ValueError):
    """Arrays that do not describe one run."""


@dataclass(frozen=True)
class ThrusterEffort:
    """One thruster over a run (or a window of it).

    Args:
        name: the thruster.
        abs_integral: N s, integral of ``|T|``.
        square_integral: N^2 s, integral of ``T^2``.
        reversals: sign reversals of the thrust (dead band :data:`REVERSAL_BAND`).
        reversals_per_minute: per minute of the window.
        saturated_time: s at the limit (:data:`SATURATION_BAND`).
        duration: s, the window.
    """

    name: str
    abs_integral: float
    square_integral: float
    reversals: int
    reversals_per_minute: float
    saturated_time: float
    duration: float

    @property
    def mean_abs(self) -> float:
        """N, the mean ``|T|`` (the effort rate)."""
        return self.abs_integral / self.duration if self.duration > 0.0 else 0.0

    def as_dict(self) -> dict[str, float | int | str]:
        """The fields and the mean, for a JSON summary."""
        out: dict[str, float | int | str] = dict(asdict(self))
        out["mean_abs"] = self.mean_abs
        return out


def _check(t: FloatArray, thrust: FloatArray, n: int) -> None:
    if t.ndim != 1 or t.size < 2:
        raise EffortError(f"t must be 1-D with >= 2 samples, got shape {t.shape}")
    if thrust.shape != (t.size, n):
        raise EffortError(f"thrust must be ({t.size}, {n}) for {n} thrusters, got {thrust.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0.0)):
        raise EffortError("t must be finite and increasing")
    if not np.all(np.isfinite(thrust)):
        raise EffortError("thrust must be finite")


def reversals(thrust: FloatArray, band: float) -> int:
    """Sign reversals of one thruster's thrust with a dead band ``band`` (N, > 0)."""
    signs = np.where(thrust > band, 1, np.where(thrust < -band, -1, 0))
    nonzero = signs[signs != 0]
    return int(np.count_nonzero(np.diff(nonzero))) if nonzero.size > 1 else 0


def thruster_effort(
    t: FloatArray,
    thrust: FloatArray,
    thrusters: Sequence[ThrusterSpec],
    window: tuple[float, float] | None = None,
) -> tuple[ThrusterEffort, ...]:
    """Effort, reversals and saturation per thruster.

    Args:
        t: s, (n,) sample times (a run's physics steps).
        thrust: (n, m) actual thrust per thruster, N (N m for a moment actuator).
        thrusters: the m thrusters, for their names and limits.
        window: s, ``(start, end)`` to judge only part of the run (inclusive).

    Raises:
        EffortError: shapes that do not match, or non-finite values.
    """
    t = np.asarray(t, dtype=np.float64)
    thrust = np.asarray(thrust, dtype=np.float64)
    _check(t, thrust, len(thrusters))
    if window is not None:
        keep = (t >= window[0]) & (t <= window[1])
        if np.count_nonzero(keep) < 2:
            raise EffortError(f"window {window} holds fewer than 2 samples of the run")
        t, thrust = t[keep], thrust[keep]
    duration = float(t[-1] - t[0])
    dt = np.diff(t)
    out = []
    for i, spec in enumerate(thrusters):
        x = thrust[:, i]
        limit = np.where(x >= 0.0, spec.max_forward, spec.max_reverse)
        at_limit = np.abs(x) >= (1.0 - SATURATION_BAND) * limit
        # Trapezoids for the integrals; a sample at the limit holds until the next.
        a = np.abs(x)
        abs_int = float(np.sum(0.5 * (a[1:] + a[:-1]) * dt))
        sq_int = float(np.sum(0.5 * (x[1:] ** 2 + x[:-1] ** 2) * dt))
        n_rev = reversals(x, REVERSAL_BAND * max(spec.max_forward, spec.max_reverse))
        out.append(
            ThrusterEffort(
                name=spec.name,
                abs_integral=abs_int,
                square_integral=sq_int,
                reversals=n_rev,
                reversals_per_minute=60.0 * n_rev / duration if duration > 0.0 else 0.0,
                saturated_time=float(np.sum(dt[at_limit[:-1]])),
                duration=duration,
            )
        )
    return tuple(out)


def cumulative_abs(t: FloatArray, thrust: FloatArray) -> FloatArray:
    """N s, the running integral of ``|T|`` per thruster, (n, m), 0 at ``t[0]``."""
    t = np.asarray(t, dtype=np.float64)
    a = np.abs(np.asarray(thrust, dtype=np.float64))
    if a.ndim == 1:
        a = a[:, None]
    steps = 0.5 * (a[1:] + a[:-1]) * np.diff(t)[:, None]
    return np.vstack([np.zeros((1, a.shape[1])), np.cumsum(steps, axis=0)])


def holding_wrench(params: VehicleParams, state: FloatArray, current_ned: FloatArray) -> FloatArray:
    """N, N m: the body wrench that keeps the vehicle in ``state`` (its pose and body velocity).

    ``M nu_dot = tau + f(x)`` (DESIGN §3: restoring, drag of the relative flow, Coriolis), so
    the wrench of no acceleration is ``tau* = -M nu_dot(tau = 0)``: against the net buoyancy
    and its moments at a hold (velocity 0), plus the drag of the current or of a steady speed.
    """
    model = RigidBodyModel(params)
    x_dot = model.derivatives(np.asarray(state, dtype=np.float64), np.zeros(6), current_ned)
    return np.asarray(-(mass_matrix(params) @ x_dot[6:12]), dtype=np.float64)


def holding_thrust(params: VehicleParams, state: FloatArray, current_ned: FloatArray) -> FloatArray:
    """N per thruster: the allocator's thrusts for :func:`holding_wrench`.

    Only the actuated axes: on a passive one the vehicle finds its own balance.
    """
    wrench = holding_wrench(params, state, current_ned)
    return np.asarray(Allocator(params).allocate(wrench).thrust, dtype=np.float64)
