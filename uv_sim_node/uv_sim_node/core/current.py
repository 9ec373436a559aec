"""Water current: a constant NED velocity plus first-order Gauss-Markov turbulence.

Each NED axis of the turbulence b is an independent stationary first-order Gauss-Markov
(Ornstein-Uhlenbeck) process with standard deviation sigma and correlation time T, so that
E[b(t) b(t + tau)] = sigma^2 exp(-|tau| / T). It is discretised exactly at the step dt:

    b[k+1] = a b[k] + sigma sqrt(1 - a^2) w[k],    a = exp(-dt / T),  w[k] ~ N(0, I3)

and starts from its stationary distribution, so the statistics do not depend on the start time.

References: report ch. 2, 4.5 and 5.5 (water flow as the main disturbance); DESIGN §3
(disturbances); Fossen (2011), "Handbook of Marine Craft Hydrodynamics and Motion Control",
ch. 8 (currents as Gauss-Markov processes).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from uv_sim_node.core.config import get_float, get_int, get_vector, reject_unknown
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.types import FloatArray

_FIELDS = ("velocity_ned", "turbulence_std", "correlation_time", "seed")


@dataclass(frozen=True)
class CurrentSpec:
    """Parameters of the water current.

    Args:
        velocity_ned: m/s, NED, the mean current (x north, y east, z down).
        turbulence_std: m/s, >= 0, stationary standard deviation of the turbulence per axis.
        correlation_time: s, > 0, the turbulence's correlation time T.
        seed: seeds the turbulence when no generator is injected.

    Raises:
        ConfigError: a non-finite velocity, a negative turbulence, a correlation time not > 0.
    """

    velocity_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)
    turbulence_std: float = 0.0
    correlation_time: float = 10.0
    seed: int = 0

    def __post_init__(self) -> None:
        if len(self.velocity_ned) != 3 or not all(math.isfinite(v) for v in self.velocity_ned):
            raise ConfigError("velocity_ned", "must be 3 finite numbers (m/s)", self.velocity_ned)
        if not (math.isfinite(self.turbulence_std) and self.turbulence_std >= 0.0):
            raise ConfigError("turbulence_std", "must be finite and >= 0 m/s", self.turbulence_std)
        if not (math.isfinite(self.correlation_time) and self.correlation_time > 0.0):
            raise ConfigError("correlation_time", "must be finite and > 0 s", self.correlation_time)


class CurrentModel:
    """The current at the vehicle, advanced step by step or as a whole series.

    Args:
        spec: the current's parameters.
        rng: random source of the turbulence; ``numpy.random.default_rng(spec.seed)`` if None.

    References: DESIGN §3; Fossen (2011) ch. 8.
    """

    def __init__(self, spec: CurrentSpec, rng: np.random.Generator | None = None) -> None:
        self.spec = spec
        self._mean = np.array(spec.velocity_ned, dtype=np.float64)
        self._rng = rng if rng is not None else np.random.default_rng(spec.seed)
        self._sigma = spec.turbulence_std
        # Stationary start: b[0] ~ N(0, sigma^2 I3). No draw at all without turbulence.
        self._b = self._rng.standard_normal(3) * self._sigma if self._sigma > 0.0 else np.zeros(3)

    @property
    def is_steady(self) -> bool:
        """True without turbulence: the current is the mean for ever (no draws are made)."""
        return self._sigma == 0.0

    def velocity(self) -> FloatArray:
        """m/s, NED: the current now (mean + turbulence), without advancing."""
        return self._mean + self._b

    def step(self, dt: float) -> FloatArray:
        """Advance the turbulence by dt and return the new current.

        Args:
            dt: s, > 0.

        Returns:
            (3,) m/s, NED.

        Raises:
            ConfigError: ``dt`` not finite and > 0.
        """
        a, gain = self._coefficients(dt)
        if self._sigma > 0.0:
            self._b = a * self._b + gain * self._rng.standard_normal(3)
        return self.velocity()

    def series(self, n: int, dt: float) -> FloatArray:
        """The next n currents, the same as n calls of ``step(dt)`` (and leaves the same state).

        Args:
            n: >= 0, number of steps.
            dt: s, > 0.

        Returns:
            (n, 3) m/s, NED: row k is the current after k + 1 steps.

        Raises:
            ConfigError: ``n`` < 0, or ``dt`` not finite and > 0.
        """
        if n < 0:
            raise ConfigError("n", "must be >= 0", n)
        a, gain = self._coefficients(dt)
        if self._sigma == 0.0 or n == 0:
            return np.tile(self.velocity(), (n, 1))
        # The same draws in the same order as n calls of step (row-major fill).
        w = self._rng.standard_normal((n, 3))
        # y[k] = a y[k-1] + gain w[k], with y[-1] = b: zi = a b for the transposed form.
        # Imported here: scipy.signal costs ~0.7 s of start-up that most runs never need.
        from scipy.signal import lfilter  # noqa: PLC0415

        b, _ = lfilter([gain], [1.0, -a], w, axis=0, zi=(a * self._b)[None, :])
        self._b = np.asarray(b[-1], dtype=np.float64).copy()
        return np.asarray(b, dtype=np.float64) + self._mean

    def _coefficients(self, dt: float) -> tuple[float, float]:
        """(a, sigma sqrt(1 - a^2)) of the exact discretisation at dt."""
        if not (math.isfinite(dt) and dt > 0.0):
            raise ConfigError("dt", "must be finite and > 0 s", dt)
        a = math.exp(-dt / self.spec.correlation_time)
        return a, self._sigma * math.sqrt(1.0 - a * a)


def current_from_mapping(data: Mapping[str, Any], field: str, source: str) -> CurrentSpec:
    """Read the scenario's ``current:`` mapping.

    Keys (all optional): ``velocity_ned`` ([3] m/s, default 0), ``turbulence_std`` (m/s,
    default 0), ``correlation_time`` (s, default 10), ``seed`` (integer >= 0, default 0).

    Args:
        data: the mapping (empty for no current).
        field: its dotted path (``current``), for error messages.
        source: the file it came from.

    Raises:
        ConfigError: unknown key or bad value, naming ``field.key`` and the value.
    """
    reject_unknown(data, _FIELDS, field, source)
    velocity = get_vector(data, "velocity_ned", field, source, 3, default=[0.0, 0.0, 0.0])
    seed = get_int(data, "seed", field, source, default=0, minimum=0)
    return CurrentSpec(
        velocity_ned=(float(velocity[0]), float(velocity[1]), float(velocity[2])),
        turbulence_std=get_float(data, "turbulence_std", field, source, default=0.0, minimum=0.0),
        correlation_time=get_float(
            data, "correlation_time", field, source, default=10.0, minimum=0.0, strict_minimum=True
        ),
        seed=seed,
    )
