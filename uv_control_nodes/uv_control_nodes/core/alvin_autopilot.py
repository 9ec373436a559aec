"""The ALVIN autopilot (report ch. 7): TANG's bottom fit and aim, the ALVIN bang-bang servo.

Mode ``alvin_autopilot`` of the closed-loop runner and the ``alvin_autopilot`` node. In the
vertical plane, at zero pitch and roll (ALVIN's CG 22 in below its CB keeps it level) and a
constant heading, the loop is the report's Fig. 7.1:

* **Sweep** (MOTOR7): the first sonar is commanded ``sweep_angle(n, N, amplitude, offset)``,
  ``n`` advancing with each of its pings (N pings per sweep period, at its 2 Hz).
* **TANG**: each ping gives (angle, range). When the sweep reaches its bottom (the report: "when
  theta equals -90 degrees") the trusted echoes of the last period are fitted by the report's
  least squares (:func:`~uv_control_nodes.core.tang.fit_line`). The echoes were taken from
  different places over the period (6 s at 0.5 m/s is 3 m), so each is first moved into the
  frame of the vehicle at the fit: by the measured change of depth (the pressure sensor, exact)
  and the dead-reckoned change of x (the surge model below); the beam elevation includes the
  measured pitch.
* **MATH** aims the second (track) sonar so that a beam of the wanted range L meets the fitted
  bottom line *when the vehicle is at its wanted clearance*: it solves ``L sin(theta) = C* + L
  cos(theta) tan(alpha)`` with ``C* = -d / cos(alpha)`` the offset the fitted line has at the
  wanted perpendicular clearance ``d = L sin(grazing)``, i.e. the beam meets the bottom at a
  fixed ``grazing`` angle (default 45 deg). Using the fitted offset C itself, as a literal
  reading of the report would, makes the sonar read L wherever the vehicle is after each fit:
  the servo then holds the range only until the next fit and the clearance drifts by up to a
  dead zone per sweep with nothing to bring it back (docs/alvin_autopilot.md). The fitted C
  gives the clearance estimate (status, trouble) and its residual the roughness.
* **TANG's band**: the dead zone and hysteresis for the servo from the fit's roughness
  (:func:`~uv_control_nodes.core.tang.choose_band`).
* **ALVIN** (the servo): at each track ping, the relay
  (:class:`~uv_control_nodes.core.alvin_servo.BangBangServo`) on ``range - L`` gives -1 / 0 / +1;
  the vertical props push with a fixed force (``vertical_thrust`` times the allocator's heave
  limit: "the hydraulic motor must turn at constant speed"). A valid echo beyond the trusted
  range, or none within the sonar's reach, reads as "farther than wanted" (go down): the
  bottom is beyond where the beam was aimed.
* **Speed** open loop: the stern prop pushes ``X = C_x u |u| + D_x u`` (the vehicle file's surge
  drag at the set speed), which is the speed it settles to in still water (surge is a stable
  first-order system, time constant ``m / (2 C_x u)`` = 27 s at 0.54 m/s). There is no velocity
  sensor and the ship's fix (0.3 m at 1 Hz) differenced would be noisier than the speed itself;
  a current changes the speed over ground, which only scales TANG's motion compensation. The
  same surge model, run on the demand, gives the speed and x estimates used there.
* **Heading** held at its first value by a PD on yaw (the stern prop's steering).
* **Trouble** (latched, with the first reason): no valid track echo for ``sonar_timeout``; no
  slope fit for ``sonar_timeout``; a trusted track range below ``range_margin`` times L; the
  fitted clearance below ``clearance_margin``.

The ``control`` section (defaults shown)::

    control:
      mode: alvin_autopilot
      sample_time: 0.1            # s, >= 0.030, an integer multiple of dt
      grazing_deg: 45.0           # the track beam's angle to the fitted bottom
      sweep: {period: 6.0, amplitude_deg: 70.0, offset_deg: 55.0}   # s; top -20, bottom -90 deg
      band: {min_dead_zone: 0.4, min_hysteresis: 0.25, dead_zone_per_noise: 3.0,
             hysteresis_per_noise: 3.0, max_dead_zone: 1.5}          # m, see tang.choose_band
      vertical_thrust: 1.0        # fraction of the heave limit the props push with when on
      range_margin: 0.5           # trouble below this fraction of the wanted range
      clearance_margin: 2.0       # m, trouble when the fitted clearance is below
      sonar_timeout: 10.0         # s
      yaw: {kp: 2000.0, kd: 20000.0}   # N m/rad, N m s/rad
      predict_stop: true          # corrections that end at rest (rest_manoeuvre); false: the
                                  # report's relay on the range alone
      aim_offset: wanted          # or fitted: the literal reading (drifts into the bottom)
      noise: {euler_deg: 0.0, rates_deg_s: 0.0}
      setpoints: [[t, range_m, speed_m_s], ...]

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 7 (Figs. 7.1, 7.4, 7.6, 7.7; TANG, MATH,
    ALVIN), ch. 8 (ALVIN's data); DESIGN §5-6.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uv_control_nodes.core import control_section as section
from uv_control_nodes.core.alvin_servo import BangBangServo
from uv_control_nodes.core.design import MIN_SAMPLE_TIME
from uv_control_nodes.core.measurement import ControllerStatus, Measurement, SonarEcho
from uv_control_nodes.core.rest_manoeuvre import HeaveModel, Phase, RestManoeuvre
from uv_control_nodes.core.tang import (
    BandSettings,
    LineFit,
    choose_band,
    clearance_normal_offset,
    fit_line,
    track_angle,
)
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.config import get_float, get_mapping, get_str, reject_unknown, to_float
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.core.sonar import sweep_angle, sweep_samples_per_period
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import SonarSpec, VehicleParams

MODE = "alvin_autopilot"
SWEEP_SONAR = "sweep"
TRACK_SONAR = "track"

_KEYS = (
    "mode",
    "sample_time",
    "grazing_deg",
    "sweep",
    "band",
    "vertical_thrust",
    "range_margin",
    "clearance_margin",
    "sonar_timeout",
    "yaw",
    "predict_stop",
    "aim_offset",
    "noise",
    "setpoints",
)


@dataclass(frozen=True)
class SweepSettings:
    """The first sonar's MOTOR7 sweep.

    Args:
        period: s, one sweep (top, bottom, top).
        amplitude: rad, theta_m, peak to peak.
        offset: rad, theta_c (angle = amplitude/2 cos(2 pi n/N) - offset).
    """

    period: float = 6.0
    amplitude: float = math.radians(70.0)
    offset: float = math.radians(55.0)


@dataclass(frozen=True)
class AlvinConfig:
    """A validated ``control`` section of mode ``alvin_autopilot`` (module docstring).

    Args:
        sample_time: s.
        grazing: rad, in (0, pi/2], the track beam's angle to the fitted bottom.
        sweep: the sweep.
        band: how TANG picks the dead zone and hysteresis.
        vertical_thrust: in (0, 1], fraction of the heave limit pushed when the relay is on.
        range_margin: in (0, 1), trouble when a trusted track range is below it times L.
        clearance_margin: m, trouble when the fitted clearance is below it.
        sonar_timeout: s, trouble when no valid track echo or no fit for this long.
        yaw_kp: N m/rad.
        yaw_kd: N m s/rad.
        predict_stop: the relay starts a correction on the range at which full thrust would
            stop the relative heave motion (``AlvinAutopilot._stopping_error``) and the
            correction ends at rest (``rest_manoeuvre``); false: the report's relay on the
            range alone.
        aim_offset: ``wanted``: MATH aims with the offset the fitted line has at the wanted
            clearance (the default); ``fitted``: with the fitted offset C itself (a literal
            reading of the report, kept to show why it is not the default: the clearance is
            then held by nothing and drifts into the bottom, see the module docstring).
        euler_noise: rad.
        rates_noise: rad/s.
        setpoint_times: s, (k,).
        setpoints: (k, 2) [wanted range m, speed m/s].
        redesign: unused (no design to redo); the node shell reads the field.
    """

    sample_time: float = 0.1
    grazing: float = math.radians(45.0)
    sweep: SweepSettings = field(default_factory=SweepSettings)
    band: BandSettings = field(default_factory=BandSettings)
    vertical_thrust: float = 1.0
    range_margin: float = 0.5
    clearance_margin: float = 2.0
    sonar_timeout: float = 10.0
    yaw_kp: float = 2000.0
    yaw_kd: float = 20000.0
    predict_stop: bool = True
    aim_offset: str = "wanted"
    euler_noise: float = 0.0
    rates_noise: float = 0.0
    setpoint_times: FloatArray = field(default_factory=lambda: np.zeros(0))
    setpoints: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    redesign: bool = False


def parse_control(data: Mapping[str, Any], source: str) -> AlvinConfig:
    """Validate the whole ``control`` section of mode ``alvin_autopilot``.

    Raises:
        ConfigError: the first bad field, named (``control.sweep.period``) with its value.
    """
    f = "control"
    reject_unknown(data, _KEYS, f, source)
    d = AlvinConfig()
    sample_time = section.sample_time(data, d.sample_time, source)
    grazing = get_float(
        data,
        "grazing_deg",
        f,
        source,
        default=math.degrees(d.grazing),
        minimum=0.0,
        strict_minimum=True,
        maximum=90.0,
    )
    sw = get_mapping(data, "sweep", f, source, default={})
    reject_unknown(sw, ("period", "amplitude_deg", "offset_deg"), "control.sweep", source)
    sweep = SweepSettings(
        period=get_float(
            sw,
            "period",
            "control.sweep",
            source,
            default=d.sweep.period,
            minimum=0.0,
            strict_minimum=True,
        ),
        amplitude=math.radians(
            get_float(
                sw,
                "amplitude_deg",
                "control.sweep",
                source,
                default=math.degrees(d.sweep.amplitude),
                minimum=0.0,
                strict_minimum=True,
                maximum=360.0,
            )
        ),
        offset=math.radians(
            get_float(
                sw,
                "offset_deg",
                "control.sweep",
                source,
                default=math.degrees(d.sweep.offset),
                minimum=-360.0,
                maximum=360.0,
            )
        ),
    )
    bd = get_mapping(data, "band", f, source, default={})
    band_keys = (
        "min_dead_zone",
        "min_hysteresis",
        "dead_zone_per_noise",
        "hysteresis_per_noise",
        "max_dead_zone",
    )
    reject_unknown(bd, band_keys, "control.band", source)
    band = BandSettings(
        **{
            k: get_float(bd, k, "control.band", source, default=getattr(d.band, k), minimum=0.0)
            for k in band_keys
        }
    )
    if band.max_dead_zone < band.min_dead_zone:
        raise ConfigError(
            "control.band.max_dead_zone",
            "must be >= min_dead_zone",
            band.max_dead_zone,
            source=source,
        )
    vertical = get_float(
        data,
        "vertical_thrust",
        f,
        source,
        default=d.vertical_thrust,
        minimum=0.0,
        strict_minimum=True,
        maximum=1.0,
    )
    margin = get_float(
        data,
        "range_margin",
        f,
        source,
        default=d.range_margin,
        minimum=0.0,
        strict_minimum=True,
        maximum=0.99,
    )
    clearance = get_float(
        data, "clearance_margin", f, source, default=d.clearance_margin, minimum=0.0
    )
    timeout = get_float(
        data, "sonar_timeout", f, source, default=d.sonar_timeout, minimum=0.0, strict_minimum=True
    )
    yaw = get_mapping(data, "yaw", f, source, default={})
    reject_unknown(yaw, ("kp", "kd"), "control.yaw", source)
    kp = get_float(yaw, "kp", "control.yaw", source, default=d.yaw_kp, minimum=0.0)
    kd = get_float(yaw, "kd", "control.yaw", source, default=d.yaw_kd, minimum=0.0)
    predict = section.flag(data, "predict_stop", d.predict_stop, source)
    aim = get_str(data, "aim_offset", f, source, default=d.aim_offset, choices=("wanted", "fitted"))
    euler_noise, rates_noise = section.sensor_noise(data, source)
    times, values = _setpoints(data.get("setpoints", []), source)
    return AlvinConfig(
        sample_time=sample_time,
        grazing=math.radians(grazing),
        sweep=sweep,
        band=band,
        vertical_thrust=vertical,
        range_margin=margin,
        clearance_margin=clearance,
        sonar_timeout=timeout,
        yaw_kp=kp,
        yaw_kd=kd,
        predict_stop=predict,
        aim_offset=aim,
        euler_noise=euler_noise,
        rates_noise=rates_noise,
        setpoint_times=times,
        setpoints=values,
    )


def _setpoints(rows: Any, source: str) -> tuple[FloatArray, FloatArray]:
    """``control.setpoints``: [t, range m (> 0), speed m/s (>= 0)] rows."""

    def values(row: Sequence[Any], name: str) -> list[float]:
        rng = to_float(row[1], f"{name}[1]", source, minimum=0.0, strict_minimum=True)
        speed = to_float(row[2], f"{name}[2]", source, minimum=0.0)
        return [rng, speed]

    return section.setpoint_rows(
        rows,
        (3,),
        2,
        values,
        source,
        list_words="t, range, speed",
        row_words="[t, range_m, speed_m_s]",
    )


def _sonar(vehicle: VehicleParams, name: str) -> SonarSpec:
    for spec in vehicle.sonars:
        if spec.name == name:
            if not spec.steerable:
                raise ConfigError(
                    f"sonars[{name}]",
                    "must be steerable for the ALVIN autopilot",
                    False,
                    source=vehicle.source,
                )
            return spec
    raise ConfigError(
        "sonars",
        f"needs a steerable sonar named {name!r} for the ALVIN autopilot",
        [s.name for s in vehicle.sonars],
        source=vehicle.source,
    )


def make_controller(
    scenario: Scenario, config: AlvinConfig, allocator: Allocator
) -> AlvinAutopilot:
    """The mode's factory: the autopilot for the scenario's vehicle.

    Raises:
        ConfigError: the vehicle lacks the sonars, or a scheduled set point is beyond what the
            vehicle can do (range beyond the trusted range, speed beyond the stern prop's).
    """
    autopilot = AlvinAutopilot(allocator.params, config, allocator)
    for i, row in enumerate(config.setpoints):
        reason = autopilot.check_setpoint(row)
        if reason:
            raise ConfigError(
                f"control.setpoints[{i}]", reason, [float(v) for v in row], source=scenario.source
            )
    return autopilot


@dataclass(frozen=True)
class AutopilotState:
    """What the autopilot publishes (uv_msgs/AutopilotStatus), SI."""

    slope: float
    offset: float
    fit_points: int
    track_angle: float
    track_range: float
    track_valid: bool
    wanted_range: float
    dead_zone: float
    hysteresis: float
    vertical_command: int
    switchings: int
    switchings_per_minute: float
    trouble: bool
    reason: str


@dataclass
class _Ping:
    t: float
    elevation: float  # rad, world (beam + pitch)
    range: float
    depth: float  # m, sonar depth at the ping (interpolated)
    x: float  # m, dead-reckoned x at the ping


class AlvinAutopilot:
    """TANG + MATH + the ALVIN servo + open-loop speed + heading hold (module docstring).

    Args:
        vehicle: the vehicle (sonars ``sweep`` and ``track``, surge drag, mass).
        config: the validated section.
        allocator: the vehicle's allocator (its heave limit sets the relay's force).
    """

    def __init__(self, vehicle: VehicleParams, config: AlvinConfig, allocator: Allocator) -> None:
        if not (math.isfinite(config.sample_time) and config.sample_time >= MIN_SAMPLE_TIME):
            raise ConfigError(
                "sample_time",
                f"must be >= {MIN_SAMPLE_TIME} s (SMALL SAMPLE TIME, the report's rule)",
                config.sample_time,
            )
        self.config = config
        self.vehicle = vehicle
        self.sweep_spec = _sonar(vehicle, SWEEP_SONAR)
        self.track_spec = _sonar(vehicle, TRACK_SONAR)
        self._n_sweep = sweep_samples_per_period(config.sweep.period, self.sweep_spec.rate)
        limits = allocator.max_wrench
        self._heave = config.vertical_thrust * float(limits[2])
        self._surge_limit = float(limits[0])
        self._cx = float(vehicle.drag_quadratic[0])
        self._dx = float(vehicle.drag_linear[0])
        self._mass_x = float(vehicle.mass + vehicle.added_mass[0])
        self._prop_tau = max(
            (t.time_constant for t in vehicle.thrusters if abs(t.direction[0]) > 0.5),
            default=1.0,
        )
        self._max_speed = self._speed_for_thrust(self._surge_limit)
        self._trusted = self.track_spec.trusted_range or self.track_spec.max_range
        self.wanted_range: float | None = None
        self.speed = 0.0
        self.reason = ""
        self.trouble = False
        self.trouble_reason = ""
        self.servo = BangBangServo(
            *choose_band(None, config.grazing, self.track_spec.resolution, config.band)
        )
        self.fit: LineFit | None = None
        self.fits = 0
        self.aim = -config.grazing  # level bottom until the first fit
        self._sweep_count = 0
        self._pings: deque[_Ping] = deque(maxlen=self._n_sweep)
        self._history: deque[tuple[float, float, float]] = deque(maxlen=64)  # t, depth, x
        self._u_hat = 0.0
        self._x_hat = 0.0
        self._thrust_x = 0.0
        self._t_last: float | None = None
        self._t_first: float | None = None
        self._psi0: float | None = None
        self._last_track: SonarEcho | None = None
        self._last_valid_track_t: float | None = None
        self._last_fit_t: float | None = None
        self._demand = np.zeros(6)
        self._z_mount = float(self.sweep_spec.position[2])
        self._zdot = 0.0
        self._last_sweep_t: float | None = None
        mass_z = float(vehicle.mass + vehicle.added_mass[2])
        self._decel_range = self._heave / mass_z / math.sin(config.grazing)
        self._heave_tau = max(
            (t.time_constant for t in vehicle.thrusters if abs(t.direction[2]) > 0.5),
            default=0.0,
        )
        self.heave_model = HeaveModel(
            mass=mass_z,
            drag_down=float(vehicle.drag_quadratic[2]),
            drag_up=float(vehicle.drag_quadratic_negative[2]),
            net_weight=float(vehicle.weight - vehicle.buoyancy),
            force=self._heave,
            lag=self._heave_tau,
            sample_time=config.sample_time,
        )
        self.manoeuvre = RestManoeuvre(self.servo, self.heave_model)
        # rad: the slope one sweep can resolve, the range quantum over the sweep's footprint
        # (its top beam at the trusted range): 0.1 m / 11.5 m = 0.5 deg for ALVIN.
        top = config.sweep.amplitude / 2.0 - config.sweep.offset
        footprint = self._trusted * max(math.cos(top), 0.1)
        self._level_slope = self.track_spec.resolution / footprint
        self._w = 0.0  # m/s, the sonar's vertical speed (NED) at the sample
        self._error_est: float | None = None  # m, range error now, carried between pings
        self._ping_error: tuple[float, float] | None = None  # (t, error) of a new trusted ping

    # -- the BodyController protocol --------------------------------------------------------

    @property
    def sample_time(self) -> float:
        """s."""
        return self.config.sample_time

    def check_setpoint(self, values: Sequence[float]) -> str:
        """Why ``[range, speed]`` cannot be used ("" if it can)."""
        if len(values) != 2:
            return f"needs [range m, speed m/s], got {len(values)} values"
        rng, speed = (float(v) for v in values)
        if not (math.isfinite(rng) and math.isfinite(speed)):
            return f"range and speed must be finite, got {rng!r}, {speed!r}"
        low = self.track_spec.min_range / self.config.range_margin
        if not low < rng <= self._trusted:
            return (
                f"range {rng:g} m must be in ({low:g}, {self._trusted:g}] m (readings beyond "
                f"the trusted range are not trusted; the margin is {self.config.range_margin:g} "
                "of it)"
            )
        if not 0.0 <= speed <= self._max_speed:
            return f"speed {speed:g} m/s must be in [0, {self._max_speed:.3f}] m/s (stern prop)"
        return ""

    def set_setpoint(self, values: Sequence[float]) -> str:
        """Take ``[wanted range m, speed m/s]``; returns "" or why it was refused."""
        reason = self.check_setpoint(values)
        if reason:
            self.reason = reason
            return reason
        self.wanted_range, self.speed = (float(v) for v in values)
        if self._t_first is None:
            self._u_hat = self.speed  # engaged while cruising at the set speed (no sensor)
        self.reason = ""
        return ""

    def update(self, m: Measurement) -> FloatArray:
        """One sample: speed model, TANG on the sweep's pings, the servo on the track's."""
        t = float(m.t)
        if self._t_first is None:
            self._t_first = t
            self._psi0 = float(m.euler[2])
            self._last_valid_track_t = t
            self._last_fit_t = t
        dt = self._advance_model(t)
        thrust_before = self.manoeuvre.thrust
        self.manoeuvre.advance_thrust(dt)
        pitch = float(m.euler[1])
        depth = float(m.depth) + self._z_mount * math.cos(pitch)  # the sonar's depth
        if dt > 0.0 and self._history:
            # Heave rate from the pressure sensor's depth, lightly filtered (0.3 s).
            raw = (depth - self._history[-1][1]) / dt
            self._zdot += (raw - self._zdot) * (1.0 - math.exp(-dt / 0.3))
            # The speed now: the mean over the last sample plus half a sample of the model's
            # acceleration (second order; the manoeuvre's vernier needs ~1e-4 m/s).
            mid_thrust = 0.5 * (thrust_before + self.manoeuvre.thrust)
            self._w = raw + 0.5 * dt * self.heave_model.acceleration(raw, mid_thrust)
        self._history.append((t, depth, self._x_hat))
        self._carry_error(t, dt)
        # A ping stamped at or before the last one taken is a repeat (the graph's simulator
        # repeats its sensors while it holds the world at t = 0): it is not a new sweep step.
        for echo in m.sonars.get(SWEEP_SONAR, ()):
            if self._last_sweep_t is None or echo.t > self._last_sweep_t:
                self._last_sweep_t = echo.t
                self._on_sweep_ping(echo, pitch, t)
        for echo in m.sonars.get(TRACK_SONAR, ()):
            if self._last_track is None or echo.t > self._last_track.t:
                self._on_track_ping(echo)
        if self.config.predict_stop and self._error_est is not None:
            slope, gain = self._rest_line()
            if slope == 0.0 and self.servo.state == 0:
                sign = self.manoeuvre.drifts_out(self._error_est, self._w, gain)
                if sign:
                    self.manoeuvre.start(sign)
            if self.manoeuvre.phase is not Phase.REST:
                self.manoeuvre.step(self._error_est, self._w, self._rest_speed(slope), gain)
        self._check_trouble(t)
        x_force = self._surge_thrust(self.speed)
        z_force = self.servo.state * self._heave
        assert self._psi0 is not None
        yaw_error = math.remainder(float(m.euler[2]) - self._psi0, 2.0 * math.pi)
        n_moment = -self.config.yaw_kp * yaw_error - self.config.yaw_kd * float(m.rates[2])
        self._demand = np.array([x_force, 0.0, z_force, 0.0, 0.0, n_moment])
        return self._demand.copy()

    def sonar_commands(self) -> Mapping[str, float]:
        """rad: the sweep's next MOTOR7 angle and TANG's aim of the track sonar."""
        sw = self.config.sweep
        return {
            SWEEP_SONAR: sweep_angle(self._sweep_count, self._n_sweep, sw.amplitude, sw.offset),
            TRACK_SONAR: self.aim,
        }

    def status(self) -> ControllerStatus:
        """The generic status: surge, heave, yaw; set point [range, speed]."""
        reason = self.trouble_reason if self.trouble else self.reason
        wanted = math.nan if self.wanted_range is None else self.wanted_range
        return ControllerStatus(
            name=MODE, active_axes=("X", "Z", "N"), setpoint=(wanted, self.speed), reason=reason
        )

    def autopilot_state(self) -> AutopilotState:
        """The mode's own status (uv_msgs/AutopilotStatus)."""
        fit = self.fit
        echo = self._last_track
        return AutopilotState(
            slope=math.nan if fit is None else fit.slope,
            offset=math.nan if fit is None else fit.offset,
            fit_points=0 if fit is None else fit.points,
            track_angle=self.aim,
            track_range=math.nan if echo is None else echo.range,
            track_valid=echo is not None and echo.valid,
            wanted_range=math.nan if self.wanted_range is None else self.wanted_range,
            dead_zone=self.servo.dead_zone,
            hysteresis=self.servo.hysteresis,
            vertical_command=self.servo.state,
            switchings=self.servo.switchings,
            switchings_per_minute=self.switchings_per_minute,
            trouble=self.trouble,
            reason=self.trouble_reason if self.trouble else self.reason,
        )

    @property
    def switchings_per_minute(self) -> float:
        """The relay's switchings per minute of sim time since the start."""
        if self._t_first is None or self._t_last is None or self._t_last <= self._t_first:
            return 0.0
        return 60.0 * self.servo.switchings / (self._t_last - self._t_first)

    def log(self) -> Mapping[str, float]:
        """Per-sample values for ``ClosedLoopResult.log`` (SI: rad, m, m/s)."""
        s = self.autopilot_state()
        return {
            "slope": s.slope,
            "offset": s.offset,
            "clearance_estimate": math.nan if self.fit is None else self.fit.clearance,
            "fit_points": float(s.fit_points),
            "fits": float(self.fits),
            "track_angle": s.track_angle,
            "track_range": s.track_range,
            "track_valid": float(s.track_valid),
            "track_trusted": float(self._last_track is not None and self._last_track.trusted),
            "wanted_range": s.wanted_range,
            "dead_zone": s.dead_zone,
            "hysteresis": s.hysteresis,
            "vertical_command": float(s.vertical_command),
            "switchings": float(s.switchings),
            "speed_estimate": self._u_hat,
            "range_rate": self.range_rate(),
            "heave_rate": self._zdot,
            "trouble": float(s.trouble),
        }

    # -- internals ---------------------------------------------------------------------------

    def _speed_for_thrust(self, thrust: float) -> float:
        """m/s at which the surge drag C u^2 + D u equals ``thrust``."""
        c, d = self._cx, self._dx
        if c <= 0.0:
            return thrust / d if d > 0.0 else math.inf
        return (-d + math.sqrt(d * d + 4.0 * c * thrust)) / (2.0 * c)

    def _surge_thrust(self, speed: float) -> float:
        """N, the stern thrust that balances the surge drag at ``speed`` (open loop)."""
        return min(self._cx * speed * abs(speed) + self._dx * speed, self._surge_limit)

    def _advance_model(self, t: float) -> float:
        """Dead-reckon surge: prop lag, then m du/dt = T - C u|u| - D u (the vehicle file).

        Returns:
            s, the time since the previous sample (0 at the first).
        """
        if self._t_last is None:
            self._t_last = t
            return 0.0
        dt = t - self._t_last
        self._t_last = t
        if dt <= 0.0:
            return 0.0
        target = float(self._demand[0])
        self._thrust_x += (target - self._thrust_x) * (1.0 - math.exp(-dt / self._prop_tau))
        u = self._u_hat
        drag = self._cx * u * abs(u) + self._dx * u
        self._u_hat = u + dt * (self._thrust_x - drag) / self._mass_x
        self._x_hat += dt * 0.5 * (u + self._u_hat)
        return dt

    def _at(self, t: float) -> tuple[float, float]:
        """(sonar depth, x) at ``t``, linear between the samples around it."""
        hist = self._history
        for k in range(len(hist) - 1, 0, -1):
            t0, z0, x0 = hist[k - 1]
            t1, z1, x1 = hist[k]
            if t >= t1:
                return z1, x1
            if t >= t0:
                s = 0.0 if t1 == t0 else (t - t0) / (t1 - t0)
                return z0 + s * (z1 - z0), x0 + s * (x1 - x0)
        return hist[0][1], hist[0][2]

    def _on_sweep_ping(self, echo: SonarEcho, pitch: float, now: float) -> None:
        self._sweep_count += 1
        if echo.valid and echo.trusted and echo.range > 0.0:
            depth, x = self._at(echo.t)
            self._pings.append(_Ping(echo.t, echo.angle + pitch, echo.range, depth, x))
        # ping j was taken at MOTOR7 index j (the command after j pings): j = N/2 is the bottom
        if (self._sweep_count - 1) % self._n_sweep == self._n_sweep // 2:
            self._fit(now)

    def _fit(self, now: float) -> None:
        """TANG at the bottom of the sweep: the period's echoes in the frame of now."""
        oldest = now - self.config.sweep.period - 1e-9
        pings = [p for p in self._pings if p.t >= oldest]
        if not pings:
            return
        depth_now, x_now = self._history[-1][1], self._history[-1][2]
        e = np.array([p.elevation for p in pings])
        r = np.array([p.range for p in pings])
        # X forward, Y up from the sonar now: moved by the change of x and of depth since.
        x = r * np.cos(e) - (x_now - np.array([p.x for p in pings]))
        y = r * np.sin(e) + (depth_now - np.array([p.depth for p in pings]))
        fit = fit_line(x, y)
        if fit is None:
            return
        self.fit = fit
        self.fits += 1
        self._last_fit_t = now
        if self.wanted_range is None:  # no set point yet: hold the clearance it has now
            held = fit.clearance / math.sin(self.config.grazing)
            self.wanted_range = min(max(held, self.track_spec.min_range * 2.0), self._trusted)
        wanted = self.wanted_range
        offset = clearance_normal_offset(wanted * math.sin(self.config.grazing))
        if self.config.aim_offset == "fitted":
            offset = fit.normal_offset
        aim = track_angle(fit.slope, offset, wanted)
        self.aim = min(max(aim.angle, -math.pi), math.pi / 2.0)
        grazing = max(self.config.grazing, 1e-3)
        self.servo.set_band(
            *choose_band(fit, grazing, self.track_spec.resolution, self.config.band)
        )

    def _on_track_ping(self, echo: SonarEcho) -> None:
        self._last_track = echo
        if echo.valid:
            self._last_valid_track_t = echo.t
        if self.wanted_range is None:
            return
        # Beyond the trusted range, or no echo within reach: the bottom is farther than wanted.
        # An echo from inside the minimum range: far too close (go up).
        far = max(self.servo.dead_zone, self._trusted - self.wanted_range)
        if not echo.trusted:
            # No range to come to rest on: the relay alone, on "farther" or "too close".
            self.manoeuvre.abort()
            self._error_est = None
            close = not echo.valid and echo.range <= self.track_spec.min_range
            self.servo.update(-far if close else far)
            return
        now_error = echo.range - self.wanted_range
        self._ping_error = (echo.t, now_error)
        if not self.config.predict_stop:
            self.servo.update(now_error)  # the report's relay, on the range alone
            return
        if self.manoeuvre.phase is Phase.REST:
            # The relay starts a correction on the range at which full thrust would stop the
            # motion; the manoeuvre then brings the vehicle to rest (rest_manoeuvre).
            state = self.servo.decide(now_error + self._stopping_error())
            if state != 0:
                self._error_est = now_error
                self.manoeuvre.start(state)

    def _carry_error(self, t: float, dt: float) -> None:
        """Carry the range error to ``t``: from a new ping, else on by the motion since."""
        slope, gain = self._rest_line()
        rate = -gain * (self._w - self._rest_speed(slope))  # m/s of range error
        if self._ping_error is not None:
            t_ping, error = self._ping_error
            self._ping_error = None
            self._error_est = error + rate * max(t - t_ping, 0.0)
        elif self._error_est is not None:
            self._error_est += rate * dt

    def _rest_line(self) -> tuple[float, float]:
        """(slope rad, gain): the bottom line rest is relative to, and d(range)/d(depth).

        A fitted slope within what one sweep resolves (the range quantum over the sweep's
        footprint, 0.5 deg for ALVIN) or within three standard errors counts as level: the
        fits of a level bottom scatter by up to ~0.3 deg, which times the speed would be a
        vertical speed to chase of ~3e-3 m/s, thirty times the manoeuvre's tolerance.
        """
        fit = self.fit
        slope = 0.0
        if fit is not None and abs(fit.slope) > max(3.0 * fit.slope_error, self._level_slope):
            slope = fit.slope
        return slope, math.cos(slope) / math.sin(self.config.grazing)

    def _rest_speed(self, slope: float) -> float:
        """m/s (NED), the vertical speed that keeps the clearance to the line: -u tan(alpha)."""
        return -self._u_hat * math.tan(slope)

    def range_rate(self) -> float:
        """m/s, the track range's rate from the vehicle's motion against the fitted line.

        The clearance d to a line of slope alpha changes at ``-u sin(alpha) + v_up cos(alpha)``
        (u forward, v_up = -dz/dt, the measured depth's rate); a beam at the fixed grazing angle
        beta to the line reads ``d / sin(beta)``.
        """
        slope = 0.0 if self.fit is None else self.fit.slope
        d_rate = -self._u_hat * math.sin(slope) - self._zdot * math.cos(slope)
        return d_rate / math.sin(self.config.grazing)

    def _stopping_error(self) -> float:
        """m, how much further the range runs while full thrust stops the relative motion.

        ``r' |r'| / (2 a_r) + r' tau``: a_r is the props' deceleration (F / m, drag ignored: it
        only helps) seen along the beam (divided by sin(beta)), tau the props' lag. The relay
        then switches on the range at which the motion would stop, the time-optimal switching
        curve of a double integrator, instead of on the range now: without it the nearly
        undamped heave (quadratic drag only) keeps a +-2 m limit cycle going on a level bottom
        after every ramp (measured). Off (0) with ``predict_stop: false``.
        """
        if not self.config.predict_stop:
            return 0.0
        rate = self.range_rate()
        return rate * abs(rate) / (2.0 * self._decel_range) + rate * self._heave_tau

    def _set_trouble(self, reason: str) -> None:
        if not self.trouble:
            self.trouble = True
            self.trouble_reason = reason

    def _check_trouble(self, t: float) -> None:
        c = self.config
        if self._last_valid_track_t is not None and t - self._last_valid_track_t > c.sonar_timeout:
            self._set_trouble(f"track sonar invalid for more than {c.sonar_timeout:g} s")
        if self._last_fit_t is not None and t - self._last_fit_t > c.sonar_timeout:
            self._set_trouble(
                f"no slope fit (trusted sweep echoes) for more than {c.sonar_timeout:g} s"
            )
        echo = self._last_track
        if echo is not None and echo.trusted and self.wanted_range is not None:
            limit = c.range_margin * self.wanted_range
            if echo.range < limit:
                self._set_trouble(f"track range {echo.range:.2f} m below the margin {limit:.2f} m")
        if self.fit is not None and self.fit.clearance < c.clearance_margin:
            self._set_trouble(
                f"clearance {self.fit.clearance:.2f} m below the margin {c.clearance_margin:g} m"
            )
