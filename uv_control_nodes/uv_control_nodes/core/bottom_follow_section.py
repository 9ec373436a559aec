"""The ``control`` section of mode ``bottom_follow``: its fields, their limits, its reading.

:class:`BottomFollowConfig` is the validated section. Every limit of the bottom follower's
tuning is checked in one place, :func:`check_limits` (the config's ``__post_init__``), with the
error a user sees for a bad scenario file: :class:`~uv_sim_node.core.errors.ConfigError`,
naming the section's field and the value (``control.distance: must be > 0 (got -1.0)``),
whether the config comes from a file, a node's parameters or code.

:func:`parse_control` reads the section: its keys and structure, the types, the units (degrees
to radians) and the defaults, the fields every mode shares through
:mod:`~uv_control_nodes.core.control_section` (sample time, pole groups, flags, sensor noise,
set point rows), and leaves the limits to the config, adding the file to the message. What
belongs to another concept keeps that concept's check: a pole group (each value > 0) and the
sensor noise (>= 0) and the set point times (increasing) are checked by the shared reader, the
terrain classifier's ``hysteresis`` where it is read here (within the limits of
:class:`~uv_control_nodes.core.terrain_class.ClassifierConfig`). So a file's structure and
types are refused first, then its limits.

No rclpy: pure Python.

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 6.2 (the operator sets the distance to keep
    and the speed along the path, and may change both while it runs); docs/bottom_follow.md
    (the control section); docs/scenario_file.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uv_control_nodes.core import control_section as section
from uv_control_nodes.core.design import PoleSpec
from uv_control_nodes.core.terrain_class import ClassifierConfig
from uv_sim_node.core.config import get_float, get_int, get_mapping, reject_unknown, to_float
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.types import FloatArray

__all__ = ["BottomFollowConfig", "check_limits", "parse_control"]


# ------------------------------------------------------------------------------------------
# The validated section


@dataclass(frozen=True)
class BottomFollowConfig:
    """The validated ``control`` section of mode ``bottom_follow`` (see :func:`parse_control`).

    Its limits are checked here, once, whoever builds it (:func:`parse_control`, a node's
    ``dataclasses.replace``, code): see :func:`check_limits`.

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
            (``bottom_map.BottomMap._extended``).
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

    Raises:
        ConfigError: a field out of its limits (:func:`check_limits`).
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
        check_limits(self)


_BOUNDS: tuple[tuple[str, str, bool, float | None], ...] = (
    # (attribute, the field named in the message, > 0 rather than >= 0, maximum), in the
    # section's order (the first bad field is the one named).
    ("hull_half_length", "control.hull.half_length", False, None),
    ("hull_half_height", "control.hull.half_height", False, None),
    ("sonar_timeout", "control.trouble.sonar_timeout", True, None),
    ("clearance_margin", "control.trouble.clearance_margin", False, 1.0),
    ("redesign_threshold", "control.redesign_threshold", True, None),
    ("lead", "control.lead", True, None),
    ("memory", "control.memory", True, None),
    ("window", "control.window", True, None),
    ("gap", "control.gap", True, None),
    ("extend", "control.extend", False, None),
    ("slope_time", "control.slope_time", True, None),
    ("speed_floor", "speed_floor", True, None),
    ("fix_period", "fix_period", True, None),
)
"""The limits of the tuning's plain numbers: each >= 0 (or > 0), some at most a maximum."""


def check_limits(config: BottomFollowConfig) -> None:
    """Every limit of the bottom follower's tuning (the fields of :class:`BottomFollowConfig`).

    Each field is named as in the scenario's section (``control.trouble.sonar_timeout``,
    ``control.setpoints[2][1]``); the fields a file does not set (``max_distance``,
    ``max_tilt``, ``fix_period`` ...) by their own name. A NaN ``distance``, ``depth`` or
    ``yaw`` (and a set point's depth or yaw) means "the one at the start" (or "keep") and passes.

    Raises:
        ConfigError: the first field out of its limits, with its value (no file: the caller
            that read one adds it, as :func:`parse_control` does).
    """
    c = config
    for name in ("max_distance", "max_speed"):
        to_float(getattr(c, name), name, "", minimum=0.0, strict_minimum=True)
    h = to_float(c.sample_time, "control.sample_time", "", minimum=0.0, strict_minimum=True)
    section.check_sample_time(h)
    if not _is_nan(c.distance):
        to_float(
            c.distance,
            "control.distance",
            "",
            minimum=0.0,
            strict_minimum=True,
            maximum=c.max_distance,
        )
    to_float(c.speed, "control.speed", "", minimum=0.0, maximum=c.max_speed)
    if not _is_nan(c.depth):
        to_float(c.depth, "control.depth", "", minimum=0.0)
    if not _is_nan(c.yaw):
        to_float(c.yaw, "yaw", "")
    for i, rate in enumerate(c.observer_rates):
        to_float(rate, f"control.observer_rates[{i}]", "", minimum=0.0, strict_minimum=True)
    for name, shown, strict, maximum in _BOUNDS:
        to_float(getattr(c, name), shown, "", minimum=0.0, strict_minimum=strict, maximum=maximum)
    tilt = to_float(c.max_tilt, "max_tilt", "", minimum=0.0, strict_minimum=True)
    if tilt >= math.pi / 2:
        raise ConfigError("max_tilt", "must be < pi/2 rad", tilt)
    _check_setpoints(c)


def _check_setpoints(c: BottomFollowConfig) -> None:
    """The set point rows' limits, each named as the file's row (the time is column 0)."""
    rows = np.asarray(c.setpoints, dtype=float)
    times = np.asarray(c.setpoint_times, dtype=float)
    if rows.ndim != 2 or rows.shape[1] != 4 or times.shape != (rows.shape[0],):
        raise ConfigError("setpoints", "must be (k, 4) rows for k setpoint_times", rows.shape)
    for i, (dist, speed, depth, yaw) in enumerate(rows.tolist()):
        row = f"control.setpoints[{i}]"
        to_float(dist, f"{row}[1]", "", minimum=0.0, strict_minimum=True, maximum=c.max_distance)
        to_float(speed, f"{row}[2]", "", minimum=0.0, maximum=c.max_speed)
        if not _is_nan(depth):
            to_float(depth, f"{row}[3]", "", minimum=0.0)
        if not _is_nan(yaw):
            to_float(yaw, f"{row}[4]", "")


def _is_nan(value: Any) -> bool:
    return isinstance(value, float) and math.isnan(value)


# ------------------------------------------------------------------------------------------
# The section's reading


_KEYS = (
    "mode",
    "sample_time",
    "distance",
    "speed",
    "depth",
    "yaw_deg",
    "poles",
    "redesign",
    "redesign_threshold",
    "observer_rates",
    "lead",
    "memory",
    "window",
    "gap",
    "extend",
    "slope_time",
    "hull",
    "hysteresis",
    "trouble",
    "noise",
    "setpoints",
)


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
        ConfigError: the first bad field, named ``control.<field>``, with its value: the
            section's structure and types first, then the limits (:func:`check_limits`).
    """
    f = "control"
    reject_unknown(data, _KEYS, f, source)
    d = BottomFollowConfig()

    def num(key: str, default: float) -> float:
        return get_float(data, key, f, source, default=default)

    sample_time = num("sample_time", d.sample_time)
    # Absent: hold the clearance seen at the first echo; speed 0, hover at the distance until
    # a set point (a mode change never jumps).
    distance = num("distance", math.nan) if "distance" in data else math.nan
    speed = num("speed", 0.0)
    depth = num("depth", math.nan) if "depth" in data else math.nan
    yaw = math.radians(get_float(data, "yaw_deg", f, source)) if "yaw_deg" in data else math.nan
    poles = get_mapping(data, "poles", f, source, default={})
    reject_unknown(poles, ("x", "z"), "control.poles", source)
    poles_x = section.pole_spec(poles, "x", d.poles_x, source)
    poles_z = section.pole_spec(poles, "z", d.poles_z, source)
    redesign = section.flag(data, "redesign", d.redesign, source)
    rates_raw = data.get("observer_rates", list(d.observer_rates))
    listed = not isinstance(rates_raw, (str, bytes)) and isinstance(rates_raw, (list, tuple))
    if not listed or len(rates_raw) != 3:
        raise ConfigError("control.observer_rates", "must be 3 numbers", rates_raw, source=source)
    rates = [to_float(v, f"control.observer_rates[{i}]", source) for i, v in enumerate(rates_raw)]
    hull = get_mapping(data, "hull", f, source, default={})
    reject_unknown(hull, ("half_length", "half_height"), "control.hull", source)
    hull_l = get_float(hull, "half_length", "control.hull", source, default=0.0)
    hull_h = get_float(hull, "half_height", "control.hull", source, default=0.0)
    classifier = _classifier(data, source)
    trouble = get_mapping(data, "trouble", f, source, default={})
    reject_unknown(trouble, ("sonar_timeout", "clearance_margin"), "control.trouble", source)
    sonar_timeout = get_float(
        trouble, "sonar_timeout", "control.trouble", source, default=d.sonar_timeout
    )
    margin = get_float(
        trouble, "clearance_margin", "control.trouble", source, default=d.clearance_margin
    )
    euler_noise, rates_noise = section.sensor_noise(data, source)
    times, values = _setpoints(data.get("setpoints", []), source)
    try:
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
            extend=num("extend", d.extend),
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
    except ConfigError as exc:  # a limit (check_limits): the same message, with the file
        raise ConfigError(exc.field, exc.problem, exc.value, source=source) from None


def _classifier(data: Mapping[str, Any], source: str) -> ClassifierConfig:
    """``control.hysteresis``: the terrain classifier's tuning, within its limits."""
    h_field = "control.hysteresis"
    hyst = get_mapping(data, "hysteresis", "control", source, default={})
    reject_unknown(hyst, ("margin_fraction", "margin", "confirm", "stale_after"), h_field, source)
    c = ClassifierConfig()
    return ClassifierConfig(
        margin_fraction=get_float(
            hyst,
            "margin_fraction",
            h_field,
            source,
            default=c.margin_fraction,
            minimum=0.0,
            maximum=0.9,
        ),
        margin=get_float(hyst, "margin", h_field, source, default=c.margin, minimum=0.0),
        confirm=get_int(hyst, "confirm", h_field, source, default=c.confirm, minimum=1),
        stale_after=get_float(
            hyst,
            "stale_after",
            h_field,
            source,
            default=c.stale_after,
            minimum=0.0,
            strict_minimum=True,
        ),
    )


def _setpoints(rows: Any, source: str) -> tuple[FloatArray, FloatArray]:
    """Read ``control.setpoints``: the times (s) and the set points, one row each.

    The rows are [t, distance, speed] or [t, distance, speed, depth, yaw_deg]; the set points are
    [distance m, speed m/s, depth m, yaw rad] (NaN depth and yaw for a short row). Their limits:
    :func:`check_limits`.
    """

    def values(row: Sequence[Any], f: str) -> list[float]:
        dist = to_float(row[1], f"{f}[1]", source)
        speed = to_float(row[2], f"{f}[2]", source)
        depth, yaw = math.nan, math.nan
        if len(row) == 5:
            depth = to_float(row[3], f"{f}[3]", source)
            yaw = math.radians(to_float(row[4], f"{f}[4]", source))
        return [dist, speed, depth, yaw]

    return section.setpoint_rows(
        rows,
        (3, 5),
        4,
        values,
        source,
        list_words="t, distance, speed",
        row_words="[t, distance, speed] or [t, distance, speed, depth, yaw_deg]",
    )
