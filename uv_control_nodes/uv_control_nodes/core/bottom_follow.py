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
   (:class:`~uv_control_nodes.core.bottom_map.BottomMap`); the newest end is extended
   ``extend`` m where the bottom surely goes on (a down beam over a rising bottom: just ahead
   of C is not yet sampled, and on a 30 deg slope it is what is nearest; a level beam going
   down a wall).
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
know; :class:`~uv_control_nodes.core.track_observer.TrackObserver`) corrected at the ship's
~1 Hz fix with a gain placed for the fix interval (``eig(Phi^M - L_M C)`` at
``exp(-observer_rates M h)``, the position controller's current estimator). Sonar range rates
were the other candidate: A's rate is ``-u`` only against a vertical wall and C/D's mix ``u``
with the slope, and over a flat bottom no beam sees ``u`` at all; the fix and the thrust model
work everywhere, and the current state keeps a steady current from biasing the speed (the fix
noise, 0.3 m at 1 Hz, is filtered by the observer's slow poles). Measured: within 0.02 m/s RMS
on every shipped scenario. The map's odometry integrates this estimate: its drift over the
``memory`` is what limits the memory.

**Trouble** (the supervisor then falls back to manual, quoting the reason): no valid echo from
any sonar for ``sonar_timeout`` s; the clearance below ``clearance_margin`` times the set
distance.

**Modules.** This one is the follower (:class:`BottomFollower`, the mode's factory
:func:`make_controller`) and the mode's entry points (:data:`MODE`, :func:`parse_control`); the
``control`` section, its reading and its limits: :mod:`~uv_control_nodes.core.
bottom_follow_section`; the along-track observer: :mod:`~uv_control_nodes.core.track_observer`;
the bottom as seen and the clearance: :mod:`~uv_control_nodes.core.bottom_map`.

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
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from uv_control_nodes.core.axis_model import DesignError
from uv_control_nodes.core.bottom_follow_section import BottomFollowConfig, parse_control
from uv_control_nodes.core.bottom_map import BottomMap
from uv_control_nodes.core.design import AxisDesign, PoleSpec, design_axis
from uv_control_nodes.core.measurement import ControllerStatus, Measurement, SonarEcho
from uv_control_nodes.core.observer import AxisController
from uv_control_nodes.core.orientation import OrientationController, OrientationSettings
from uv_control_nodes.core.position import AxisPlant, axis_plants, force_limits
from uv_control_nodes.core.terrain_class import (
    Assignment,
    SonarRoles,
    TerrainClassifier,
    TerrainType,
    assignment_for,
)
from uv_control_nodes.core.track_observer import TrackObserver, drag
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import VehicleParams, load_vehicle

__all__ = [
    "MODE",
    "BottomFollowReport",
    "BottomFollower",
    "make_controller",
    "parse_control",
]

MODE = "bottom_follow"
_SMALL_LIMIT = 1e-9  # N: the feedback part's limit when the feedforward uses the whole axis
_N_MIN = 0.5  # the smallest |normal component| a distance servo divides by
_MAX_MOVE = 2.0  # m: the largest set-point offset a distance servo asks for in one sample
_MIN_HOLD = 0.5  # m: a clearance held at entry is at least this
_SLOW_GAIN = 1.6  # the along-path speed falls by this times the relative clearance deficit
_SLOW_MIN = 0.2  # ... to at least this fraction of the set speed
# rad: in type 2 the speed splits by the slope clipped to +-60 deg, not +-45: rounding an edge
# (a crest, the lip of a drop) the bottom as seen is steeper than the type says until A or B
# sees the wall, and a 45 deg split leaves the vehicle 1.5 m too far out by then (drop: 4.4 m
# for 3 m); at 60 deg the horizontal speed stays at half the set speed (no stall at a crest).
_LEVEL_MAX = math.radians(60.0)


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
            n: _Mount(
                float(specs[n].position[0]), float(specs[n].position[2]), float(specs[n].pitch)
            )
            for n in self._roles.names
        }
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
            self._plant_x,
            h,
            max(1, round(cfg.fix_period / h)),
            cfg.observer_rates,
            cfg.speed_floor,
            cfg.redesign_threshold,
        )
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
        return design_axis(
            model, cfg.sample_time, spec.wn, spec.zeta, spec.p3, spec.observer_speedup
        )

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
        """Take a set point ``[distance, speed]`` or ``[distance, speed, depth, yaw]``.

        Units: distance m, speed m/s, depth m (NED z), yaw rad; a NaN depth or yaw keeps the one in
        force. A refused set point keeps the last good one.

        Returns:
            "" when accepted, else the reason (also in :meth:`status`).
        """
        cfg = self._config
        try:
            v = [float(x) for x in values]
        except (TypeError, ValueError):
            return self._refuse(
                f"set point must be [distance, speed(, depth, yaw)] (got {values!r})"
            )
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
            ff = drag(plant, v - current) - mo.C * v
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
                self._map.add(
                    name,
                    self._s - u_hat * lag + ds,
                    depth - w_hat * lag + dz,
                    float(e.t),
                    name in self._down,
                )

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
            lo, hi = (
                (math.pi / 4, math.pi / 2)
                if kind is TerrainType.CLIMB
                else (-math.pi / 2, -math.pi / 4)
            )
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
