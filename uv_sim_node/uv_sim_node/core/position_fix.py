"""The surface ship's tracking fix of the vehicle (report ch. 5.4): when it comes, how noisy.

"The position of the vehicle with respect to the mother ship can be detected roughly by sonar
sensors on the mother ship": the true NED position plus Gaussian noise of standard deviation
``graph.position_fix_noise`` per axis, at every ``publish_every(graph.position_fix_rate, dt)``
physics steps from t = 0. One model for the graph's simulator (which publishes it) and the
closed-loop batch runs (which hand it to the controller), drawing the same noise for the same
scenario seed: fix ``i`` always gets the ``i``-th draw of its own stream.
"""

from __future__ import annotations

import numpy as np

from uv_sim_node.core.scenario import Scenario, publish_every
from uv_sim_node.core.types import FloatArray

__all__ = ["FIX_STREAM", "PositionFix"]

FIX_STREAM = 7919
"""The fix noise's stream: seeded ``[seed, FIX_STREAM]``, apart from every other stream."""


class PositionFix:
    """The fix of one run.

    Args:
        every: physics steps between two fixes (>= 1).
        noise: m, standard deviation per axis (>= 0).
        seed: the scenario's seed.
    """

    def __init__(self, every: int, noise: float, seed: int) -> None:
        self.every = max(1, int(every))
        self.noise = float(noise)
        self._rng = np.random.default_rng([int(seed), FIX_STREAM])
        self._next = 0  # the next fix's step
        self._last: tuple[int, FloatArray] | None = None

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> PositionFix:
        """The fix the scenario's graph settings describe."""
        g = scenario.graph
        return cls(publish_every(g.position_fix_rate, scenario.dt), g.position_fix_noise,
                   scenario.seed)  # fmt: skip

    def is_due(self, step: int) -> bool:
        """Whether a fix is taken at physics step ``step``."""
        return step % self.every == 0

    def measure(self, step: int, position: FloatArray) -> FloatArray:
        """The fix at ``step`` (a due step) of the true ``position`` (m, NED).

        Fixes are taken in order: the noise of fix ``i`` is the ``i``-th draw, whether or not
        the fixes before it were taken (a simulator that does not hold t = 0 never publishes
        the first). The same step again (the simulator repeats its t = 0 sensors while it
        waits for the graph) gives the same fix.

        Raises:
            ValueError: a step that is not due, or one before the last fix.
        """
        if self._last is not None and step == self._last[0]:
            return self._last[1].copy()
        if not self.is_due(step) or step < self._next:
            raise ValueError(f"fix at step {step}: the next fix is at step {self._next}")
        while self._next < step:  # fixes not taken still use their draws
            self._rng.normal(0.0, self.noise, 3)
            self._next += self.every
        self._next += self.every
        noisy: FloatArray = np.asarray(position, dtype=np.float64)[:3] + self._rng.normal(
            0.0, self.noise, 3
        )
        self._last = (step, noisy)
        return noisy.copy()
