"""The along-track observer of the bottom follower: position, speed and water current.

The vehicle has no velocity sensor. Along its track it has the thrust it commands and the
ship's ~1 Hz position fix: a three-state observer ``[s, u, c]`` (position m, speed m/s, the
water current along the track m/s) on the thrust model ``m u' = F - D(u - c)`` predicts every
sample and is corrected at each fix with a gain placed for the fix interval
(:class:`TrackObserver`). Used by :mod:`~uv_control_nodes.core.bottom_follow` for its speed
servo and the bottom map's odometry. :func:`drag`, the axis's drag through the water, is what
the observer predicts with and the follower feeds forward.

No rclpy: pure Python.

References:
    Franklin, Powell and Workman, Digital Control of Dynamic Systems, 3rd ed., sec. 8.2.3
    (current estimator) and 8.5.2 (an unknown constant as an extra state); DESIGN §3 (the drag
    through the water); docs/bottom_follow.md.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from uv_control_nodes.core.axis_model import DesignError
from uv_control_nodes.core.design import discretise_zoh, observer_gain
from uv_control_nodes.core.position import AxisPlant
from uv_sim_node.core.types import FloatArray

__all__ = ["TrackObserver", "drag"]


def drag(plant: AxisPlant, v: float) -> float:
    """N, the axis's drag at the speed through the water ``v`` (m/s): c |v| v + c_lin v."""
    return plant.drag_quadratic * abs(v) * v + plant.drag_linear * v


class TrackObserver:
    """Along-track position, speed and water current ``[s, u, c]`` from the thrust model and fix.

    Model (one axis, level vehicle): ``s' = u``, ``m u' = F - D(u - c)``, ``c' = 0``: the drag
    ``D`` acts on the speed through the water (DESIGN §3), ``c`` the current along the track,
    ``F`` the thrust (the caller's replica of the thrusters' lag). ``D`` is linearised at the
    estimated relative speed (its slope ``C`` and affine term, so the prediction is exact to
    first order there), ZOH at the sample time ``h``. Between fixes the estimate is only
    predicted; at a fix it is corrected with ``Lc = Phi_M^+ L_M``, ``L_M`` placing
    ``eig(Phi_M - L_M C)`` over the M-sample transition ``Phi_M`` (:attr:`fix_poles`): the
    error then decays at those poles from fix to fix (the defining property, tested).

    Why a current and not a constant force: the current's force is ``D(u - c) - D(u)``, which
    changes with the speed; a force state estimated while cruising is wrong by ~300 N when a
    wall stops the vehicle (0.15 m/s against at 0.4 m/s), and the servo drifts off the wall.

    Args:
        plant: the axis's mass and drag (``position.AxisPlant``).
        sample_time: s.
        fix_samples: M, samples between fixes, >= 1.
        rates: 1/s, the error decay rates over a fix interval of the position, speed and
            current modes (a faster drag mode is left where it is).
        speed_floor: m/s, the drag is linearised at least at this speed.
        redesign_threshold: relative change of ``C`` that recomputes the gains.

    References:
        Franklin, Powell and Workman, sec. 8.2.3 (current estimator), 8.5.2 (an unknown
        constant as an extra state).
    """

    def __init__(
        self,
        plant: AxisPlant,
        sample_time: float,
        fix_samples: int,
        rates: tuple[float, float, float],
        speed_floor: float,
        redesign_threshold: float = 0.2,
    ) -> None:
        if fix_samples < 1:
            raise DesignError(f"fix_samples must be >= 1 (got {fix_samples!r})")
        self._plant = plant
        self._h = float(sample_time)
        self._m = int(fix_samples)
        self._rates = rates
        self._floor = speed_floor
        self._threshold = redesign_threshold
        self._x = np.zeros(3)
        self._started = False
        self._design(self._plant.damping(0.0, speed_floor))

    @property
    def x_hat(self) -> FloatArray:
        """[s m, u m/s, c m/s] (a copy)."""
        return self._x.copy()

    @property
    def started(self) -> bool:
        """A fix has been taken."""
        return self._started

    @property
    def correction_gain(self) -> FloatArray:
        """(3,) ``Lc``, applied at a fix."""
        return self._lc.copy()

    @property
    def fix_poles(self) -> FloatArray:
        """The z-poles (over one fix interval) the estimate error is placed at."""
        poles: FloatArray = self._poles.copy()
        return poles

    @property
    def transition(self) -> tuple[FloatArray, FloatArray]:
        """The one-sample ``(Phi, Gamma)`` in force."""
        return self._phi.copy(), self._gamma.copy()

    def _design(self, c: float) -> None:
        mass = self._plant.mass
        a = np.array([[0.0, 1.0, 0.0], [0.0, -c / mass, c / mass], [0.0, 0.0, 0.0]])
        b = np.array([0.0, 1.0 / mass, 0.0])
        phi, gamma = discretise_zoh(a, b, self._h)
        phi_m = np.linalg.matrix_power(phi, self._m)
        # The integrators (position, current) are placed at the rates; the drag mode
        # exp(-C/m M h) is left where it is when faster (forcing it slower would need gains of
        # exp(C/m M h): 1e2 at 0.4 m/s, which amplify the fix noise), as position.py does.
        targets = np.sort(np.exp(-np.array(self._rates) * self._m * self._h))[::-1]
        modes = np.sort(np.linalg.eigvals(phi_m).real)[::-1]
        poles = np.minimum(modes, targets)
        l_m = observer_gain(phi_m, np.array([1.0, 0.0, 0.0]), poles)
        self._phi, self._gamma, self._c = phi, gamma, c
        self._phi_m = phi_m
        self._poles = poles
        self._lc = np.linalg.pinv(phi_m) @ l_m

    def fix_error_matrix(self) -> FloatArray:
        """``Phi_M (I - Lc C)``: the estimate error from one fix to the next (placed)."""
        c_row = np.array([[1.0, 0.0, 0.0]])
        out: FloatArray = self._phi_m @ (np.eye(3) - np.outer(self._lc, c_row))
        return out

    def reset(self, x0: Sequence[float]) -> None:
        """Restart at ``[s, u, c]``."""
        self._x = np.array(x0, dtype=float).reshape(3)
        self._started = True

    def correct(self, s_fix: float) -> None:
        """A fix (m, along track): the first starts the estimate, later ones correct it."""
        if not self._started:
            self.reset([s_fix, float(self._x[1]), float(self._x[2])])
            return
        self._x = self._x + self._lc * (s_fix - float(self._x[0]))

    def predict(self, thrust: float) -> None:
        """Advance one sample under the thrust ``thrust`` (N), held over it."""
        rel = float(self._x[1] - self._x[2])
        c_new = self._plant.damping(rel, self._floor)
        if abs(c_new - self._c) > self._threshold * self._c:
            self._design(c_new)
        # D(v) = c|v|v + c_lin v ~ C v + (D(v0) - C v0) at v = u - c: the affine term is an input.
        offset = drag(self._plant, rel) - self._c * rel
        self._x = self._phi @ self._x + self._gamma * (thrust - offset)
