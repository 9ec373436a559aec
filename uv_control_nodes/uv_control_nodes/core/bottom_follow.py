"""Bottom following at constant pitch (report ch. 6): the mode ``bottom_follow``.

The operator sets the distance to keep from the bottom and the speed along the path (and may
change both while it runs), plus the yaw to hold and a depth to hold while no bottom is in
sight. The vehicle stays level (the RCV-150's pitch and roll are passive; z_g keeps it level)
and moves in the vertical plane of its heading.

The structure is the report's: a supervisor over servos (ch. 6.2). Each sample:

1. **Echoes to a local bottom map.** Every valid echo of sonars A-D becomes a bottom point in
   the vertical plane of the heading, in the controller's own along-track odometry frame
   (``s``: the integral of the estimated speed; ``z``: depth). Points are kept for ``memory``
   seconds within ``window`` metres. Each beam's points, joined in the order they were seen
   and broken where the beam jumped more than ``gap``, outline the bottom as seen
   (:class:`BottomMap`); the newest end is extended ``extend`` m where the bottom surely goes
   on (a down beam over a rising bottom: just ahead of C is not yet sampled, and on a 30 deg
   slope it is what is nearest; a level beam going down a wall).
2. **Clearance.** The shortest distance from the hull (a level rectangle, ``hull``) to that
   outline, and the unit normal ``n`` from the bottom's nearest point to the hull's. This is
   what is held at the set distance: the raw slant range of the sonar of the type would
   over-state the clearance by ``1 / sin(slope)`` on a wall (15 % at 60 deg) and by
   ``1 / cos(slope)`` on a slope, and at a crest it would forget the edge just passed.
3. **Terrain type** (:mod:`~uv_control_nodes.core.terrain_class`: the sonar that reads least,
   with hysteresis) and the **servo assignment** of ch. 6.3: type 2, the vertical thrusters
   hold the clearance and the horizontal ones the speed; types 1 and 3, the horizontal
   thrusters hold the clearance (AA', BB') and the vertical ones the speed along the wall.
4. **Servos.** Two :class:`~uv_control_nodes.core.observer.AxisController` (pole placement +
   observer, the position controller's axis model: thruster lag, mass, drag linearised at the
   estimated speed and redesigned online), one per axis; their measured outputs never change
   with the type, only their set points do, so a change of type never restarts an observer:

   * z measures the depth (every sample, exact); x measures the odometry ``s``;
   * the distance servo's set point is ``y + (d - c) / n_a``: where the axis should be for
     the clearance to be ``d`` (``n_a`` the normal's component on the axis, at least
     ``0.5`` in magnitude, so an edge seen side-on cannot ask for an infinite move);
   * the speed servo's set point is a reference moving at the set speed's component on the
     axis, kept within ``lead`` m of the axis (a blocked vehicle does not wind it up);
   * both feed the set point's rate forward (the distance servo's: the speed times the
     bottom's slope, so a ramp is followed without the lag of a type-1 loop), the drag's
     affine term through the water (x: with the estimated current), the net buoyancy (z).

   Too close (``c < d``) the along-path speed drops, to a fifth at half the distance, so the
   distance servo gains on a bottom that turns faster than the slope filter follows.

   The along-path speed ``v`` splits on the axes by the slope ``alpha`` (from the normal,
   low-passed), clipped to the type's range: type 2 ``u = v cos(alpha)``, ``w = -u
   tan(alpha)`` fed forward; types 1/3 ``|w| = v |sin(alpha)|``, ``u = |w| / tan |alpha|``
   fed forward (the wall recedes as the vehicle climbs or descends it).
5. **Yaw hold**: the orientation controller's yaw axis (:class:`~uv_control_nodes.core.
   orientation.OrientationController`), so the mode needs no other controller.

**Speed estimate.** The vehicle has no velocity sensor. The vertical speed is the z observer's
(depth is measured every sample). The along-track speed comes from a three-state observer
``[s, u, c]`` on the thrust model (``m u' = F - D(u - c)``, ``F`` the commanded force through a
replica of the thrusters' lag, ``c`` the current along the track, which the model does not
know; :class:`TrackObserver`) corrected at the ship's ~1 Hz fix with a gain placed for the fix
interval
(``eig(Phi^M - L_M C)`` at ``exp(-observer_rates M h)``, the position controller's current
estimator). Sonar range rates were the other candidate: A's rate is ``-u`` only against a
vertical wall and C/D's mix ``u`` with the slope, and over a flat bottom no beam sees ``u`` at
all; the fix and the thrust model work everywhere, and the current state keeps a steady
current from biasing the speed (the fix noise, 0.3 m at 1 Hz, is filtered by the observer's
slow poles). Measured: within 0.02 m/s RMS on every shipped scenario. The map's odometry
integrates this estimate: its drift over the ``memory`` is what limits the memory.

**Trouble** (the supervisor then falls back to manual, quoting the reason): no valid echo from
any sonar for ``sonar_timeout`` s; the clearance below ``clearance_margin`` times the set
distance.

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 6 (Figs. 6.1-6.4), ch. 5 (the position
    controller the distance servos are), ch. 4.6-4.7 (the axis design); Franklin, Powell and
    Workman, Digital Control of Dynamic Systems, 3rd ed., sec. 8.2.3 (current estimator) and
    8.5 (disturbance estimation); DESIGN §5-6; docs/bottom_follow.md.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from uv_control_nodes.core import control_section as section
from uv_control_nodes.core.axis_model import DesignError, FloatArray, check_real
from uv_control_nodes.core.design import (
    MIN_SAMPLE_TIME,
    AxisDesign,
    PoleSpec,
    design_axis,
    discretise_zoh,
    observer_gain,
)
from uv_control_nodes.core.measurement import ControllerStatus, Measurement, SonarEcho
from uv_control_nodes.core.observer import AxisController
from uv_control_nodes.core.orientation import OrientationController, OrientationSettings
from uv_control_nodes.core.position import AxisPlant, axis_plants, force_limits
from uv_control_nodes.core.terrain_class import (
    Assignment,
    ClassifierConfig,
    SonarRoles,
    TerrainClassifier,
    TerrainType,
    assignment_for,
)
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.config import (
    get_float,
    get_int,
    get_mapping,
    reject_unknown,
    to_float,
)
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.core.vehicle import VehicleParams, load_vehicle

__all__ = [
    "BottomFollowConfig",
    "BottomFollowReport",
    "BottomFollower",
    "BottomMap",
    "TrackObserver",
    "make_controller",
    "parse_control",
]

MODE = "bottom_follow"
_SMALL_LIMIT = 1e-9  # N: the feedback part's limit when the feedforward uses the whole axis
_N_MIN = 0.5  # the smallest |normal component| a distance servo divides by
_RISE = math.tan(math.radians(5.0))  # a down sonars' front rising more than this is extended
_MAX_MOVE = 2.0
_MIN_HOLD = 0.5  # m: a clearance held at entry is at least this
_SLOW_GAIN = 1.6  # the along-path speed falls by this times the relative clearance deficit
_SLOW_MIN = 0.2  # ... to at least this fraction of the set speed
_EXTEND_BASE = 0.5  # m: a track's direction at its newest end is taken over this length
# rad: in type 2 the speed splits by the slope clipped to +-60 deg, not +-45: rounding an edge
# (a crest, the lip of a drop) the bottom as seen is steeper than the type says until A or B
# sees the wall, and a 45 deg split leaves the vehicle 1.5 m too far out by then (drop: 4.4 m
# for 3 m); at 60 deg the horizontal speed stays at half the set speed (no stall at a crest).
_LEVEL_MAX = math.radians(
    60.0
)  # m: the largest set-point offset a distance servo asks for in one sample


# ------------------------------------------------------------------------------------------
# Configuration


@dataclass(frozen=True)
class BottomFollowConfig:
    """The validated ``control`` section of mode ``bottom_follow`` (see :func:`parse_control`).

    Args:
        sample_time: s, >= 0.030 (the report's rule); the sonars ping at 10 Hz, so 0.1.
        distance: m, the clearance to keep (hull to bottom) until a set point says otherwise;
            NaN: the clearance seen at the first echo (a mode change never jumps,
            docs/supervision.md), within (0, ``max_distance``].
        speed: m/s, >= 0, the speed along the path.
        depth: m, the depth held while no bottom is in sight (NaN: the depth at the start).
        yaw: rad, the heading held (NaN: the heading at the start).
        poles_x, poles_z: the servos' pole specifications (horizontal, vertical).
        redesign: redesign the servos online as the linearised drag changes.
        redesign_threshold: relative change of the drag's slope that triggers a redesign.
        observer_rates: 1/s, three decay rates of the along-track observer's error over a fix
            interval (position, speed, current).
        fix_period: s, the nominal interval of the ship's fix.
        lead: m, > 0: the speed servo's moving reference stays within this of the axis.
        memory: s, how long bottom points are kept.
        window: m, bottom points farther than this from the vehicle are dropped.
        gap: m, consecutive points of one beam farther apart than this are not joined.
        extend: m, a beam's newest bottom is extended this far where it surely goes on
            (:meth:`BottomMap._extended`).
        slope_time: s, time constant of the low-pass on the bottom's normal.
        hull_half_length, hull_half_height: m, the hull rectangle (0: from the sonar mounts).
        classifier: hysteresis and validity of the terrain classification.
        sonar_timeout: s: no valid echo at all this long is trouble.
        clearance_margin: fraction of the set distance below which the clearance is trouble.
        speed_floor: m/s, the drag is linearised at this speed at rest.
        max_tilt: rad, the side tilt a force may cause (``position.force_limits``).
        max_distance: m, the largest distance set point accepted.
        max_speed: m/s, the largest speed set point accepted.
        euler_noise, rates_noise: rad, rad/s: the attitude sensor's noise in batch runs.
        setpoint_times: s, (k,) increasing.
        setpoints: (k, 4) rows [distance m, speed m/s, depth m, yaw rad] (NaN: keep).
    """

    sample_time: float = 0.1
    distance: float = 3.0
    speed: float = 0.3
    depth: float = math.nan
    yaw: float = math.nan
    poles_x: PoleSpec = field(default_factory=lambda: PoleSpec(0.6, 0.9, 0.8))
    poles_z: PoleSpec = field(default_factory=lambda: PoleSpec(0.8, 0.9, 1.0))
    redesign: bool = True
    redesign_threshold: float = 0.2
    observer_rates: tuple[float, float, float] = (0.5, 0.4, 0.15)
    fix_period: float = 1.0
    lead: float = 1.0
    memory: float = 30.0
    window: float = 12.0
    gap: float = 1.5
    extend: float = 1.0
    slope_time: float = 0.5
    hull_half_length: float = 0.0
    hull_half_height: float = 0.0
    classifier: ClassifierConfig = field(default_factory=ClassifierConfig)
    sonar_timeout: float = 5.0
    clearance_margin: float = 0.4
    speed_floor: float = 0.05
    max_tilt: float = math.radians(15.0)
    max_distance: float = 20.0
    max_speed: float = 1.0
    euler_noise: float = 0.0
    rates_noise: float = 0.0
    setpoint_times: FloatArray = field(default_factory=lambda: np.zeros(0))
    setpoints: FloatArray = field(default_factory=lambda: np.zeros((0, 4)))

    def __post_init__(self) -> None:
        h = check_real("sample_time", self.sample_time, minimum=0.0, strict=True)
        if h < MIN_SAMPLE_TIME:
            raise DesignError(
                f"sample_time {h!r} s is below {MIN_SAMPLE_TIME} s: SMALL SAMPLE TIME"
            )
        check_real("max_distance", self.max_distance, minimum=0.0, strict=True)
        check_real("max_speed", self.max_speed, minimum=0.0, strict=True)
        if not (isinstance(self.distance, float) and math.isnan(self.distance)):
            d = check_real("distance", self.distance, minimum=0.0, strict=True)
            if d > self.max_distance:
                raise DesignError(f"distance must be <= {self.max_distance:g} m (got {d!r})")
        v = check_real("speed", self.speed, minimum=0.0)
        if v > self.max_speed:
            raise DesignError(f"speed must be <= {self.max_speed:g} m/s (got {v!r})")
        for name in ("lead", "memory", "window", "gap", "slope_time", "sonar_timeout",
                     "redesign_threshold", "speed_floor", "fix_period"):  # fmt: skip
            check_real(name, getattr(self, name), minimum=0.0, strict=True)
        for name in ("extend", "hull_half_length", "hull_half_height", "clearance_margin"):
            check_real(name, getattr(self, name), minimum=0.0)
        if len(self.observer_rates) != 3:
            raise DesignError(f"observer_rates must be 3 numbers (got {self.observer_rates!r})")
        for i, rate in enumerate(self.observer_rates):
            check_real(f"observer_rates[{i}]", rate, minimum=0.0, strict=True)
        tilt = check_real("max_tilt", self.max_tilt, minimum=0.0, strict=True)
        if tilt >= math.pi / 2:
            raise DesignError(f"max_tilt must be < pi/2 rad (got {tilt!r})")


_KEYS = (
    "mode", "sample_time", "distance", "speed", "depth", "yaw_deg", "poles", "redesign",
    "redesign_threshold", "observer_rates", "lead", "memory", "window", "gap", "extend",
    "slope_time", "hull", "hysteresis", "trouble", "noise", "setpoints",
)  # fmt: skip


def parse_control(data: Mapping[str, Any], source: str) -> BottomFollowConfig:
    """Validate a scenario's ``control`` section of mode ``bottom_follow``.

    ::

        control:
          mode: bottom_follow
          sample_time: 0.1        # s, >= 0.030, a multiple of dt
          distance: 3.0           # m, hull to bottom (absent: the clearance at the start)
          speed: 0.3              # m/s along the path, >= 0 (absent: 0, hover)
          depth: 26.0             # m, held while no bottom is in sight (default: the start's)
          yaw_deg: 0.0            # deg, the heading held (default: the start's)
          poles:                  # rad/s, -, 1/s, - per servo axis
            x: {wn: 0.6, zeta: 0.9, p3: 0.8, observer_speedup: 5.0}
            z: {wn: 0.8, zeta: 0.9, p3: 1.0, observer_speedup: 5.0}
          redesign: true
          redesign_threshold: 0.2
          observer_rates: [0.5, 0.4, 0.15]   # 1/s, the along-track observer over a fix interval
          lead: 1.0               # m
          memory: 30.0            # s
          window: 12.0            # m
          gap: 1.5                # m
          extend: 1.0             # m
          slope_time: 0.5         # s
          hull: {half_length: 0.743, half_height: 0.565}   # m (default: the sonar mounts)
          hysteresis: {margin_fraction: 0.1, margin: 0.1, confirm: 3, stale_after: 0.5}
          trouble: {sonar_timeout: 5.0, clearance_margin: 0.4}   # s, fraction of distance
          noise: {euler_deg: 0.0, rates_deg_s: 0.0}
          setpoints:              # [t, distance m, speed m/s] or [t, distance, speed, depth m,
            - [0.0, 3.0, 0.3]     #  yaw_deg]; held from t to the next row

    Raises:
        ConfigError: the first bad field, named ``control.<field>``, with its value.
    """
    f = "control"
    reject_unknown(data, _KEYS, f, source)
    d = BottomFollowConfig()

    def num(key: str, default: float, *, strict: bool = True, minimum: float = 0.0) -> float:
        return get_float(data, key, f, source, default=default, minimum=minimum,
                         strict_minimum=strict)  # fmt: skip

    sample_time = section.sample_time(data, d.sample_time, source, positive=True)
    distance = math.nan  # absent: hold the clearance seen at the first echo
    if "distance" in data:
        distance = get_float(data, "distance", f, source, minimum=0.0, strict_minimum=True,
                             maximum=d.max_distance)  # fmt: skip
    # Absent: 0, hover at the distance until a set point (a mode change never jumps).
    speed = get_float(data, "speed", f, source, default=0.0, minimum=0.0,
                      maximum=d.max_speed)  # fmt: skip
    depth = num("depth", math.nan, strict=False) if "depth" in data else math.nan
    yaw = math.radians(get_float(data, "yaw_deg", f, source)) if "yaw_deg" in data else math.nan
    poles = get_mapping(data, "poles", f, source, default={})
    reject_unknown(poles, ("x", "z"), "control.poles", source)
    poles_x = section.pole_spec(poles, "x", d.poles_x, source)
    poles_z = section.pole_spec(poles, "z", d.poles_z, source)
    redesign = section.flag(data, "redesign", d.redesign, source)
    rates_raw = data.get("observer_rates", list(d.observer_rates))
    listed = not isinstance(rates_raw, (str, bytes)) and isinstance(rates_raw, (list, tuple))
    if not listed or len(rates_raw) != 3:
        raise ConfigError("control.observer_rates", "must be 3 numbers", rates_raw,
                          source=source)  # fmt: skip
    rates = tuple(
        to_float(v, f"control.observer_rates[{i}]", source, minimum=0.0, strict_minimum=True)
        for i, v in enumerate(rates_raw)
    )
    hull = get_mapping(data, "hull", f, source, default={})
    reject_unknown(hull, ("half_length", "half_height"), "control.hull", source)
    hull_l = get_float(hull, "half_length", "control.hull", source, default=0.0, minimum=0.0)
    hull_h = get_float(hull, "half_height", "control.hull", source, default=0.0, minimum=0.0)
    hyst = get_mapping(data, "hysteresis", f, source, default={})
    reject_unknown(hyst, ("margin_fraction", "margin", "confirm", "stale_after"),
                   "control.hysteresis", source)  # fmt: skip
    c = ClassifierConfig()
    h_field = "control.hysteresis"
    classifier = ClassifierConfig(
        margin_fraction=get_float(hyst, "margin_fraction", h_field, source,
                                  default=c.margin_fraction, minimum=0.0, maximum=0.9),
        margin=get_float(hyst, "margin", h_field, source, default=c.margin, minimum=0.0),
        confirm=get_int(hyst, "confirm", h_field, source, default=c.confirm, minimum=1),
        stale_after=get_float(hyst, "stale_after", h_field, source, default=c.stale_after,
                              minimum=0.0, strict_minimum=True),
    )  # fmt: skip
    trouble = get_mapping(data, "trouble", f, source, default={})
    reject_unknown(trouble, ("sonar_timeout", "clearance_margin"), "control.trouble", source)
    sonar_timeout = get_float(
        trouble,
        "sonar_timeout",
        "control.trouble",
        source,
        default=d.sonar_timeout,
        minimum=0.0,
        strict_minimum=True,
    )
    margin = get_float(trouble, "clearance_margin", "control.trouble", source,
                       default=d.clearance_margin, minimum=0.0, maximum=1.0)  # fmt: skip
    euler_noise, rates_noise = section.sensor_noise(data, source)
    times, values = _setpoints(data.get("setpoints", []), d, source)
    return BottomFollowConfig(
        sample_time=sample_time,
        distance=distance,
        speed=speed,
        depth=depth,
        yaw=yaw,
        poles_x=poles_x,
        poles_z=poles_z,
        redesign=redesign,
        redesign_threshold=num("redesign_threshold", d.redesign_threshold),
        observer_rates=(rates[0], rates[1], rates[2]),
        lead=num("lead", d.lead),
        memory=num("memory", d.memory),
        window=num("window", d.window),
        gap=num("gap", d.gap),
        extend=num("extend", d.extend, strict=False),
        slope_time=num("slope_time", d.slope_time),
        hull_half_length=hull_l,
        hull_half_height=hull_h,
        classifier=classifier,
        sonar_timeout=sonar_timeout,
        clearance_margin=margin,
        euler_noise=euler_noise,
        rates_noise=rates_noise,
        setpoint_times=times,
        setpoints=values,
    )


def _setpoints(rows: Any, d: BottomFollowConfig, source: str) -> tuple[FloatArray, FloatArray]:
    """``control.setpoints``: [t, distance, speed] or [t, distance, speed, depth, yaw_deg] rows,
    as [distance m, speed m/s, depth m, yaw rad] (NaN depth and yaw for a short row)."""

    def values(row: Sequence[Any], f: str) -> list[float]:
        dist = to_float(row[1], f"{f}[1]", source, minimum=0.0, strict_minimum=True,
                        maximum=d.max_distance)  # fmt: skip
        speed = to_float(row[2], f"{f}[2]", source, minimum=0.0, maximum=d.max_speed)
        depth, yaw = math.nan, math.nan
        if len(row) == 5:
            depth = to_float(row[3], f"{f}[3]", source, minimum=0.0)
            yaw = math.radians(to_float(row[4], f"{f}[4]", source))
        return [dist, speed, depth, yaw]

    return section.setpoint_rows(
        rows, (3, 5), 4, values, source, list_words="t, distance, speed",
        row_words="[t, distance, speed] or [t, distance, speed, depth, yaw_deg]",
    )  # fmt: skip


# ------------------------------------------------------------------------------------------
# The along-track speed observer


def _drag(plant: AxisPlant, v: float) -> float:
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
        offset = _drag(self._plant, rel) - self._c * rel
        self._x = self._phi @ self._x + self._gamma * (thrust - offset)


# ------------------------------------------------------------------------------------------
# The bottom as seen


class BottomMap:
    """Bottom points from the echoes, in the along-track odometry frame (s, z), and the hull's
    clearance to the bottom they outline.

    Each sonar's points are kept in the order they were seen: consecutive echoes of one beam
    lie next to each other on the bottom while the vehicle moves (a track), so joining them in
    time order outlines the bottom without mixing two beams whose points the odometry's drift
    has shifted against each other (sorting every point by ``s`` zigzags on a steep slope seen
    from above: 0.1 m of drift is 0.27 m of depth on a 70 deg face). A track is broken where
    two consecutive points are more than ``gap`` apart (the beam jumped: an edge, a drop).

    Args:
        memory: s, points older than this are dropped.
        window: m, points farther than this (in s) from the vehicle are dropped.
        gap: m, consecutive points of a track farther apart than this are not joined.
        extend: m, the newest end of a track is extended this far where the bottom surely
            goes on (:meth:`_extended`).
        spacing: m, a point closer than this to its sonar's previous one is not stored.
    """

    def __init__(
        self, memory: float, window: float, gap: float, extend: float, spacing: float = 0.1
    ) -> None:
        self.memory = memory
        self.window = window
        self.gap = gap
        self.extend = extend
        self.spacing = spacing
        self._tracks: dict[str, list[tuple[float, float, float]]] = {}  # sonar -> [(s, z, t)]
        self._down: dict[str, bool] = {}

    def __len__(self) -> int:
        return sum(len(v) for v in self._tracks.values())

    def clear(self) -> None:
        """Forget every point."""
        self._tracks.clear()

    def add(self, sonar: str, s: float, z: float, t: float, down: bool) -> None:
        """A bottom point seen by ``sonar`` at sim time ``t`` (m, m, s); ``down``: the sonar
        looks down (C, D), else it looks level (A, B)."""
        track = self._tracks.setdefault(sonar, [])
        self._down[sonar] = down
        if track and math.hypot(s - track[-1][0], z - track[-1][1]) < self.spacing:
            return
        track.append((s, z, t))

    def prune(self, t: float, s_now: float) -> None:
        """Drop points older than ``memory`` or farther than ``window`` from ``s_now``."""
        for name, track in self._tracks.items():
            self._tracks[name] = [
                p for p in track if t - p[2] <= self.memory and abs(p[0] - s_now) <= self.window
            ]

    def polylines(self) -> list[FloatArray]:
        """The pieces of the bottom as seen: (k, 2) arrays of [s, z] in time order."""
        pieces: list[FloatArray] = []
        for name, track in self._tracks.items():
            if not track:
                continue
            arr = np.array([(p[0], p[1]) for p in track])
            steps = np.hypot(np.diff(arr[:, 0]), np.diff(arr[:, 1]))
            cuts = np.flatnonzero(steps > self.gap) + 1
            split = np.split(arr, cuts)
            if self.extend > 0.0:
                split[-1] = self._extended(split[-1], self._down[name])
            pieces.extend(split)
        return pieces

    def _extended(self, xy: FloatArray, down: bool) -> FloatArray:
        """The newest piece of a track with its unseen continuation, where the bottom surely
        goes on; the direction is the track's over its last ~0.5 m.

        * A down sonar (C, D) moving forward over a bottom that rises ahead: the slope just
          ahead of the beam is not yet sampled, and on an up-slope it is what is nearest; a
          level or falling bottom is not extended (past a drop's edge the bottom is not
          where it was).
        * A level sonar (A, B) whose track goes down a wall: the face below the beam's height
          is not sampled, and going down a drop it is what is nearest to the hull's lower
          corner; a track going up is not extended (past a crest there is no wall above).
        """
        if len(xy) < 2:
            return xy
        end = xy[-1]
        back = np.hypot(xy[:, 0] - end[0], xy[:, 1] - end[1])
        far = np.flatnonzero(back >= _EXTEND_BASE)
        ref = xy[far[-1]] if far.size else xy[0]
        d = end - ref
        norm = math.hypot(float(d[0]), float(d[1]))
        if norm < 1e-6:
            return xy
        ds, dz = float(d[0]), float(d[1])
        ok = ds > 0.0 and -dz > _RISE * ds if down else dz > 0.0
        if not ok:
            return xy
        return np.vstack([xy, end + d / norm * self.extend])

    def clearance(
        self, s: float, z: float, half_length: float, half_height: float
    ) -> tuple[float, float, float]:
        """The level hull rectangle's shortest distance to the bottom as seen.

        Args:
            s, z: m, the hull's centre (odometry s, depth).
            half_length, half_height: m, the rectangle's half sizes.

        Returns:
            ``(clearance m, n_s, n_z)``: ``n`` the unit vector from the bottom's nearest point
            to the hull's (NED: ``n_z < 0`` when the bottom is below); clearance 0 when the
            bottom as seen touches or enters the hull; NaN and zeros with no points.
        """
        pieces = self.polylines()
        if not pieces:
            return math.nan, 0.0, 0.0
        # Every vertex and every segment at once (vectorised over the pieces).
        verts = np.concatenate(pieces)
        segs = [p for p in pieces if len(p) >= 2]
        lo_s, hi_s = s - half_length, s + half_length
        lo_z, hi_z = z - half_height, z + half_height
        cs = np.clip(verts[:, 0], lo_s, hi_s)
        cz = np.clip(verts[:, 1], lo_z, hi_z)
        dv = np.hypot(cs - verts[:, 0], cz - verts[:, 1])
        i = int(np.argmin(dv))
        best = (float(dv[i]), float(cs[i] - verts[i, 0]), float(cz[i] - verts[i, 1]))
        seg_e: FloatArray | None = None
        j_best = -1
        if segs:
            a = np.concatenate([p[:-1] for p in segs])
            seg_e = np.concatenate([np.diff(p, axis=0) for p in segs])
            ee = np.maximum(np.einsum("ij,ij->i", seg_e, seg_e), 1e-18)
            corners = np.array([[lo_s, lo_z], [hi_s, lo_z], [hi_s, hi_z], [lo_s, hi_z]])
            w = corners[:, None, :] - a[None, :, :]  # (4, n, 2)
            u = np.clip(np.einsum("cij,ij->ci", w, seg_e) / ee, 0.0, 1.0)
            diff = w - seg_e[None, :, :] * u[:, :, None]
            dist = np.hypot(diff[..., 0], diff[..., 1])
            k = int(np.argmin(dist))
            ci, j = divmod(k, dist.shape[1])
            if dist[ci, j] < best[0]:
                best = (float(dist[ci, j]), float(diff[ci, j, 0]), float(diff[ci, j, 1]))
                j_best = j
        dist0, ds, dz = best
        if dist0 > 1e-9:
            return dist0, ds / dist0, dz / dist0
        if seg_e is not None and j_best >= 0:
            return (0.0, *_segment_normal(seg_e[j_best]))
        return 0.0, 0.0, -1.0


def _segment_normal(e: FloatArray) -> tuple[float, float]:
    """The unit normal of a bottom segment pointing into the water (up for a level one)."""
    es, ez = float(e[0]), float(e[1])
    n = math.hypot(es, ez)
    if n < 1e-12:
        return 0.0, -1.0
    # Rotate the direction (es, ez) by -90 deg in (s, z-down): (ez, -es) points up for es > 0.
    return ez / n, -es / n


# ------------------------------------------------------------------------------------------
# Status


@dataclass(frozen=True)
class BottomFollowReport:
    """What a supervising person wants to see (uv_msgs/BottomFollowStatus).

    Args:
        terrain_type: 0 unknown, 1, 2, 3 (report ch. 6.2).
        assignment: the servo assignment in words.
        clearance: m, the hull's clearance held (from the bottom as seen), NaN when none.
        distance_setpoint: m.
        speed: m/s, the estimated speed along the path.
        speed_setpoint: m/s.
        sonar_names, sonar_valid, sonar_ranges: the sonars A..D, their newest echo's validity
            and range (m; NaN when none yet).
        trouble: the mode is in trouble (the supervisor falls back to manual).
        reason: why ("" when fine).
    """

    terrain_type: int
    assignment: str
    clearance: float
    distance_setpoint: float
    speed: float
    speed_setpoint: float
    sonar_names: tuple[str, ...]
    sonar_valid: tuple[bool, ...]
    sonar_ranges: tuple[float, ...]
    trouble: bool
    reason: str


# ------------------------------------------------------------------------------------------
# The controller


@dataclass(frozen=True)
class _Mount:
    """A sonar's mounting point (body FRD, m) and beam elevation (rad, nose-up)."""

    x: float
    z: float
    pitch: float


class BottomFollower:
    """Bottom following at constant pitch (implements BodyController; module docstring).

    Args:
        vehicle: the vehicle (its mass, drag, thrusters, and the sonars A-D by name).
        config: the tuning (:class:`BottomFollowConfig`).
        allocator: the vehicle's allocator (built from ``vehicle`` if None).
        roles: the sonars' names in the roles of Fig. 6.1 (default A, B, C, D).

    Raises:
        DesignError: a sonar of a role missing from the vehicle, or a servo that cannot be
            designed.

    References:
        MITSG 82-19, ch. 6.
    """

    name = MODE

    def __init__(
        self,
        vehicle: VehicleParams,
        config: BottomFollowConfig | None = None,
        allocator: Allocator | None = None,
        roles: SonarRoles | None = None,
    ) -> None:
        self._config = config if config is not None else BottomFollowConfig()
        cfg = self._config
        self._alloc = allocator if allocator is not None else Allocator(vehicle)
        self._roles = roles if roles is not None else SonarRoles()
        specs = {s.name: s for s in vehicle.sonars}
        missing = [n for n in self._roles.names if n not in specs]
        if missing:
            raise DesignError(
                f"vehicle {vehicle.name!r} lacks the bottom-following sonar(s) {missing} "
                f"(has {sorted(specs)}; report Fig. 6.1: A ahead, B astern, C and D down)"
            )
        self._mounts = {
            n: _Mount(float(specs[n].position[0]), float(specs[n].position[2]),
                      float(specs[n].pitch))
            for n in self._roles.names
        }  # fmt: skip
        self._down = set(self._roles.down)
        half_l = cfg.hull_half_length or max(abs(m.x) for m in self._mounts.values())
        half_h = cfg.hull_half_height or max(abs(self._mounts[n].z) for n in self._roles.down)
        self._hull = (half_l, half_h)
        h = cfg.sample_time
        plants = axis_plants(vehicle)
        self._plant_x, self._plant_z = plants[0], plants[2]
        self._limits = force_limits(vehicle, self._alloc, cfg.max_tilt)
        self._buoyancy_ff = float(vehicle.buoyancy - vehicle.weight)
        self._ctrl_x = AxisController(self._design(self._plant_x, cfg.poles_x, 0.0))
        self._ctrl_z = AxisController(self._design(self._plant_z, cfg.poles_z, 0.0))
        self._track = TrackObserver(
            self._plant_x, h, max(1, round(cfg.fix_period / h)), cfg.observer_rates,
            cfg.speed_floor, cfg.redesign_threshold,
        )  # fmt: skip
        self._lag = self._plant_x.lag
        self._lag_step = -math.expm1(-h / self._lag)
        self._thrust_x = 0.0  # N, replica of the surge thrusters' lag
        self._yaw = OrientationController(self._alloc, OrientationSettings(sample_time=h))
        self._classifier = TerrainClassifier(cfg.classifier, self._roles)
        self._map = BottomMap(cfg.memory, cfg.window, cfg.gap, cfg.extend)
        # Set points.
        self._distance = cfg.distance
        self._speed = cfg.speed
        self._depth_sp = cfg.depth
        self._yaw_sp = cfg.yaw
        # State.
        self._started = False
        self._s = 0.0  # m, along-track odometry
        self._ref = {"x": 0.0, "z": 0.0}  # the speed servos' moving references
        self._role = {"x": "", "z": ""}
        self._normal = (0.0, -1.0)
        self._clearance = math.nan
        self._last_valid_t = 0.0
        self._echo: dict[str, tuple[float, bool]] = {}
        self._kind = TerrainType.UNKNOWN
        self._trouble = ""
        self._reason = ""
        self._redesigns = 0
        self._overruns = 0
        self._saturated = False
        self._log: dict[str, float] = {}
        self._t = 0.0

    # -- design -------------------------------------------------------------------------------

    def _design(self, plant: AxisPlant, spec: PoleSpec, speed: float) -> AxisDesign:
        cfg = self._config
        model = plant.model(speed, cfg.speed_floor)
        return design_axis(model, cfg.sample_time, spec.wn, spec.zeta, spec.p3,
                           spec.observer_speedup)  # fmt: skip

    def _maybe_redesign(self, ctrl: AxisController, plant: AxisPlant, speed: float) -> None:
        cfg = self._config
        if not cfg.redesign:
            return
        design = ctrl.design
        c_new = plant.damping(speed, cfg.speed_floor)
        c_old = design.model.C
        if abs(c_new - c_old) > cfg.redesign_threshold * c_old:
            ctrl.set_design(design.redesigned(design.model.with_damping(c_new)))
            self._redesigns += 1

    # -- BodyController -----------------------------------------------------------------------

    @property
    def sample_time(self) -> float:
        """s."""
        return self._config.sample_time

    @property
    def config(self) -> BottomFollowConfig:
        """The tuning in force."""
        return self._config

    @property
    def terrain_type(self) -> TerrainType:
        """The terrain type in force."""
        return self._kind

    @property
    def assignment(self) -> Assignment:
        """The servo assignment in force."""
        return assignment_for(self._kind)

    @property
    def clearance(self) -> float:
        """m, the hull's clearance to the bottom as seen (NaN before any echo)."""
        return self._clearance

    @property
    def bottom_map(self) -> BottomMap:
        """The bottom as seen."""
        return self._map

    @property
    def track(self) -> TrackObserver:
        """The along-track observer."""
        return self._track

    @property
    def hull(self) -> tuple[float, float]:
        """m, the hull rectangle's half length and half height."""
        return self._hull

    def set_setpoint(self, values: Sequence[float] | Any) -> str:
        """``[distance m, speed m/s]`` or ``[distance, speed, depth m, yaw rad]`` (NaN depth or
        yaw: keep the one in force). A refused set point keeps the last good one.

        Returns:
            "" when accepted, else the reason (also in :meth:`status`).
        """
        cfg = self._config
        try:
            v = [float(x) for x in values]
        except (TypeError, ValueError):
            return self._refuse(f"set point must be [distance, speed(, depth, yaw)] (got "
                                f"{values!r})")  # fmt: skip
        if len(v) not in (2, 4):
            return self._refuse(f"set point must have 2 or 4 numbers (got {len(v)})")
        dist, speed = v[0], v[1]
        if not (math.isfinite(dist) and 0.0 < dist <= cfg.max_distance):
            return self._refuse(
                f"set point distance {dist!r} m refused: must be in (0, {cfg.max_distance:g}]"
            )
        if not (math.isfinite(speed) and 0.0 <= speed <= cfg.max_speed):
            return self._refuse(
                f"set point speed {speed!r} m/s refused: must be in [0, {cfg.max_speed:g}]"
            )
        depth = v[2] if len(v) == 4 else math.nan
        yaw = v[3] if len(v) == 4 else math.nan
        if math.isinf(depth) or (math.isfinite(depth) and depth < 0.0):
            return self._refuse(f"set point depth {depth!r} m refused: must be >= 0 (NaN: keep)")
        if math.isinf(yaw):
            return self._refuse(f"set point yaw {yaw!r} rad refused: must be finite (NaN: keep)")
        self._distance, self._speed = dist, speed
        if math.isfinite(depth):
            self._depth_sp = depth
        if math.isfinite(yaw):
            self._yaw_sp = yaw
            self._yaw.set_setpoint([0.0, 0.0, yaw])
        self._reason = ""
        return ""

    def _refuse(self, reason: str) -> str:
        self._reason = reason
        return reason

    def update(self, m: Measurement) -> FloatArray:
        """One sample: the body wrench [X, 0, Z, 0, 0, N] (N, N m).

        Raises:
            DesignError: a non-finite attitude (from the yaw axis).
        """
        start = time.perf_counter()
        cfg = self._config
        h = cfg.sample_time
        t = float(m.t)
        self._t = t
        euler = np.asarray(m.euler, dtype=float)
        depth = float(m.depth)
        if not math.isfinite(depth):
            depth = float(self._ctrl_z.x_hat[0]) if self._started else math.nan
        if not self._started:
            self._start(t, euler, depth)
        psi_ref = self._yaw_sp
        # 1. The ship's fix corrects the along-track observer.
        fix = m.position_fix
        if fix is not None:
            f = np.asarray(fix, dtype=float)
            if f.shape == (3,) and np.all(np.isfinite(f)):
                self._track.correct(
                    float(f[0]) * math.cos(psi_ref) + float(f[1]) * math.sin(psi_ref)
                )
        u_hat = float(self._track.x_hat[1])
        w_hat = float(self._ctrl_z.x_hat[1])
        # 2. Echoes: the classifier and the map.
        self._take_echoes(m.sonars, t, float(euler[1]), depth, u_hat, w_hat)
        kind = self._classifier.update(t)
        self._kind = kind
        self._map.prune(t, self._s)
        c, n_s, n_z = self._map.clearance(self._s, depth, *self._hull)
        self._clearance = c
        if math.isnan(self._distance) and math.isfinite(c):
            self._distance = min(max(c, _MIN_HOLD), cfg.max_distance)
        if math.isfinite(c) and (n_s != 0.0 or n_z != 0.0):
            k = -math.expm1(-h / cfg.slope_time)
            ns = self._normal[0] + k * (n_s - self._normal[0])
            nz = self._normal[1] + k * (n_z - self._normal[1])
            norm = math.hypot(ns, nz)
            if norm > 1e-9:
                self._normal = (ns / norm, nz / norm)
        # 3. Set points per axis, from the assignment.
        targets = self._targets(kind, c, n_s, n_z, depth)
        # 4. Servos.
        saturated = False
        wrench = np.zeros(6)
        water = float(self._track.x_hat[2])
        for axis, ctrl, plant, y, speed, current in (
            ("x", self._ctrl_x, self._plant_x, self._s, u_hat - water, water),
            ("z", self._ctrl_z, self._plant_z, depth, w_hat, 0.0),
        ):
            r, r_dot = targets[axis]
            self._maybe_redesign(ctrl, plant, speed)
            design = ctrl.design
            mo = design.model
            r_eff = r + (float(design.K[1]) * r_dot + mo.C * r_dot) / design.N
            v = float(ctrl.x_hat[1])
            # F = u_fb + D(v - c) - C v makes the plant J v' = F - D(v - c) the design
            # model J v' = u_fb - C v: the drag through the water (x: the estimated current)
            # beyond what the model has.
            ff = _drag(plant, v - current) - mo.C * v
            if axis == "x":
                limit = float(self._limits[0])
            else:
                ff += self._buoyancy_ff
                limit = float(self._limits[2])
            u_fb = ctrl.step(y, r_eff, max(limit - abs(ff), _SMALL_LIMIT))
            total = u_fb + ff
            sat = ctrl.saturated
            if abs(total) > limit:
                total, sat = math.copysign(limit, total), True
            saturated = saturated or sat
            wrench[0 if axis == "x" else 2] = total
        # 5. Yaw hold.
        wrench[5] = float(self._yaw.update(m)[5])
        # 6. Predict the along-track observer and the odometry to the next sample.
        self._track.predict(self._thrust_x)
        self._thrust_x += (wrench[0] - self._thrust_x) * self._lag_step
        u_next = float(self._track.x_hat[1])
        self._s += 0.5 * h * (u_hat + u_next)
        self._saturated = saturated
        self._trouble = self._trouble_now(t, c)
        speed_est = math.hypot(u_hat, w_hat)
        self._log = {
            "terrain_type": float(int(kind)),
            "clearance": c,
            "assignment": float(assignment_for(kind).code),
            "speed": speed_est,
            "u_hat": u_hat,
            "w_hat": w_hat,
            "current": float(self._track.x_hat[2]),
            "slope_deg": self._slope_deg(),
            "trouble": 1.0 if self._trouble else 0.0,
        }
        if time.perf_counter() - start > h:
            self._overruns += 1
        return wrench

    def log(self) -> Mapping[str, float]:
        """Per-sample values: terrain type, clearance (m), assignment code, speed (m/s) ..."""
        return dict(self._log)

    def status(self) -> ControllerStatus:
        """Set point (distance, speed), poles, gains, models, counts, reason (trouble first)."""
        poles: dict[str, list[list[float]]] = {}
        gains: dict[str, list[float]] = {}
        models: dict[str, dict[str, float]] = {}
        for name, ctrl in (("x", self._ctrl_x), ("z", self._ctrl_z)):
            d = ctrl.design
            poles[name] = [[float(p.real), float(p.imag)] for p in d.poles]
            gains[name] = [float(k) for k in d.K]
            mo = d.model
            models[name] = {"K1": mo.K1, "T": mo.T, "K2": mo.K2, "J": mo.J, "C": mo.C}
        yaw = self._yaw.status()
        poles.update(yaw.poles)
        gains.update(yaw.gains)
        models.update(yaw.model)
        return ControllerStatus(
            name=MODE,
            active_axes=("x", "z", *yaw.active_axes),
            setpoint=(self._distance, self._speed, *yaw.setpoint),
            poles=poles,
            gains=gains,
            model=models,
            redesigns=self._redesigns + yaw.redesigns,
            overruns=self._overruns,
            saturated=self._saturated,
            reason=self._trouble or self._reason,
        )

    def report(self) -> BottomFollowReport:
        """The mode's own status (uv_msgs/BottomFollowStatus)."""
        names = self._roles.names
        valid = tuple(self._echo.get(n, (math.nan, False))[1] for n in names)
        ranges = tuple(self._echo.get(n, (math.nan, False))[0] for n in names)
        return BottomFollowReport(
            terrain_type=int(self._kind),
            assignment=assignment_for(self._kind).text,
            clearance=self._clearance,
            distance_setpoint=self._distance,
            speed=float(self._log.get("speed", 0.0)),
            speed_setpoint=self._speed,
            sonar_names=names,
            sonar_valid=valid,
            sonar_ranges=ranges,
            trouble=bool(self._trouble),
            reason=self._trouble or self._reason,
        )

    # -- internals ----------------------------------------------------------------------------

    def _start(self, t: float, euler: FloatArray, depth: float) -> None:
        if not math.isfinite(depth):
            raise DesignError(f"depth must be finite at the first sample (got {depth!r})")
        self._started = True
        self._last_valid_t = t
        if not math.isfinite(self._depth_sp):
            self._depth_sp = depth
        if not math.isfinite(self._yaw_sp):
            self._yaw_sp = float(euler[2])
        self._yaw.set_setpoint([0.0, 0.0, self._yaw_sp])
        self._ctrl_z.reset([depth, 0.0, 0.0])
        self._ctrl_x.reset([0.0, 0.0, 0.0])
        self._ref = {"x": 0.0, "z": depth}

    def _take_echoes(
        self,
        sonars: Mapping[str, tuple[SonarEcho, ...]],
        t: float,
        theta: float,
        depth: float,
        u_hat: float,
        w_hat: float,
    ) -> None:
        ct, st = math.cos(theta), math.sin(theta)
        for name, echoes in sonars.items():
            mount = self._mounts.get(name)
            if mount is None:
                continue
            for e in echoes:
                ok = bool(e.valid) and math.isfinite(e.range)
                self._classifier.observe(name, e.t, e.range if ok else None)
                self._echo[name] = (float(e.range) if ok else math.nan, ok)
                if not ok:
                    continue
                self._last_valid_t = max(self._last_valid_t, float(e.t))
                angle = float(e.angle) if math.isfinite(e.angle) else mount.pitch
                bx = mount.x + e.range * math.cos(angle)
                bz = mount.z - e.range * math.sin(angle)  # FRD z is down, the angle nose-up
                # Level vehicle pitched by theta: R_y(theta) in the vertical plane.
                ds = ct * bx + st * bz
                dz = -st * bx + ct * bz
                lag = t - float(e.t)  # the ping was before the sample: where the vehicle was
                self._map.add(name, self._s - u_hat * lag + ds, depth - w_hat * lag + dz,
                              float(e.t), name in self._down)  # fmt: skip

    def _slope(self) -> float:
        """rad, the bottom's slope from the low-passed normal (positive rising ahead)."""
        ns, nz = self._normal
        return math.atan2(-ns, -nz)

    def _slope_deg(self) -> float:
        return math.degrees(self._slope())

    def _targets(
        self, kind: TerrainType, c: float, n_s: float, n_z: float, depth: float
    ) -> dict[str, tuple[float, float]]:
        """(set point, its rate) per axis, from the assignment (see the module docstring)."""
        cfg = self._config
        h = cfg.sample_time
        d = self._distance
        v = self._speed
        if math.isfinite(c) and c < d:
            # Too close: slow down along the path (to a fifth at half the distance), so that
            # the distance servo gains on a bottom that turns faster than the slope filter
            # follows (the crest of a step, the lip of a drop).
            v *= max(_SLOW_MIN, 1.0 - _SLOW_GAIN * (d - c) / d)
        alpha = self._slope()
        role = {"x": "speed", "z": "hold"}
        u_ref = v
        w_ref = 0.0
        if kind is TerrainType.LEVEL and math.isfinite(c):
            role = {"x": "speed", "z": "distance"}
            a = min(max(alpha, -_LEVEL_MAX), _LEVEL_MAX)
            u_ref = v * math.cos(a)
            w_ref = -u_ref * math.tan(a)  # NED: a rising bottom makes the depth fall
        elif kind in (TerrainType.CLIMB, TerrainType.DROP) and math.isfinite(c):
            role = {"x": "distance", "z": "speed"}
            lo, hi = (math.pi / 4, math.pi / 2) if kind is TerrainType.CLIMB else (
                -math.pi / 2, -math.pi / 4)  # fmt: skip
            a = min(max(alpha, lo), hi)
            climb = v * abs(math.sin(a))
            w_ref = -climb if kind is TerrainType.CLIMB else climb
            u_ref = climb / max(math.tan(abs(a)), 1e-6)
        out: dict[str, tuple[float, float]] = {}
        for axis, y, rate in (("x", self._s, u_ref), ("z", depth, w_ref)):
            r = role[axis]
            if r != self._role[axis] and r == "speed":
                self._ref[axis] = y  # a new speed servo starts where the axis is
            self._role[axis] = r
            if r == "speed":
                ref = self._ref[axis] + rate * h
                ref = min(max(ref, y - cfg.lead), y + cfg.lead)
                self._ref[axis] = ref
                out[axis] = (ref, rate)
            elif r == "distance":
                n_a = n_z if axis == "z" else n_s
                if axis == "z" or kind is TerrainType.CLIMB:
                    n_a = min(n_a, -_N_MIN)
                else:
                    n_a = max(n_a, _N_MIN)
                move = min(max((d - c) / n_a, -_MAX_MOVE), _MAX_MOVE)
                out[axis] = (y + move, rate)
            else:  # hold: the depth set point
                out[axis] = (self._depth_sp, 0.0)
        return out

    def _trouble_now(self, t: float, c: float) -> str:
        cfg = self._config
        quiet = t - self._last_valid_t
        if quiet > cfg.sonar_timeout:
            return (
                f"sonar invalid too long: no valid echo from {'/'.join(self._roles.names)} "
                f"for {quiet:.1f} s (limit {cfg.sonar_timeout:g} s)"
            )
        margin = cfg.clearance_margin * self._distance
        if math.isfinite(c) and c < margin:
            return (
                f"clearance below the margin: {c:.2f} m < {margin:.2f} m "
                f"({cfg.clearance_margin:.0%} of {self._distance:g} m)"
            )
        return ""


def make_controller(
    scenario: Scenario, config: BottomFollowConfig, allocator: Allocator
) -> BottomFollower:
    """The factory of mode ``bottom_follow``: the vehicle file's sonars A-D, its thrusters.

    The nominal fix interval is the scenario's ``1 / graph.position_fix_rate`` (at least one
    sample).
    """
    vehicle = load_vehicle(scenario.vehicle)
    period = max(config.sample_time, 1.0 / scenario.graph.position_fix_rate)
    return BottomFollower(vehicle, replace(config, fix_period=period), allocator)
