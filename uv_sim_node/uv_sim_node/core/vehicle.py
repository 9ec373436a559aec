"""Vehicle parameters (DESIGN §4): the data a vehicle file resolves to, in SI units.

Frames: body FRD (x forward, y starboard, z down), origin at the geometric centre / centre of
buoyancy. All vectors here are in that frame.

CONTRACT (shared by dynamics, thrusters, allocation, sonar): the dataclass fields below are the
interface other modules code against. The loader (``load_vehicle``) reads a vehicle file (YAML,
format in ``docs/vehicle_file.md``), checks every field and raises :class:`ConfigError` naming the
field and the value.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uv_sim_node.core.config import (
    get_float,
    get_str,
    get_vector,
    load_yaml_mapping,
    reject_unknown,
    to_vector,
)
from uv_sim_node.core.errors import MISSING, ConfigError
from uv_sim_node.core.types import FloatArray

STANDARD_GRAVITY = 9.80665  # m/s^2

VEHICLE_DIR = Path(__file__).resolve().parent.parent / "data" / "vehicles"
"""Where the shipped vehicle files live (inside the package, so it works installed too)."""

UNIT_TOLERANCE = 1e-3
"""|norm - 1| allowed for a direction or axis in a file (it is then normalised exactly)."""


@dataclass(frozen=True)
class SteeringSpec:
    """A rate-limited steering angle that turns a thruster's direction about a body axis.

    Args:
        axis: unit vector, body FRD, the thrust direction rotates about (right-hand rule).
        max_angle: rad, |angle| limit.
        max_rate: rad/s, slew-rate limit (ALVIN stern: 10 deg/s).
        time_constant: s, first-order lag of the steering motor before the rate limit (0.2 s).
    """

    axis: tuple[float, float, float]
    max_angle: float
    max_rate: float
    time_constant: float


@dataclass(frozen=True)
class ThrusterSpec:
    """One actuator.

    A real thruster has ``position`` and ``direction``; its unit wrench is
    ``[d, r x d]``. An idealised moment/force actuator (the report's MDL6) gives ``unit_wrench``
    directly. ``unit_wrench`` is always filled by the loader (6 numbers, body FRD, per newton of
    thrust at zero steering angle).

    Args:
        name: unique within the vehicle.
        position: m, body FRD (zeros for an idealised actuator).
        direction: unit vector, body FRD, of positive thrust at zero steering. For an idealised
            actuator it is the unit force (or, for a pure moment, the unit moment axis) of its
            ``unit_wrench``, for information only.
        unit_wrench: [X, Y, Z, K, M, N] per unit thrust at zero steering (N or N*m per N).
        max_forward: N (or N*m for a moment actuator), thrust at full positive command, > 0.
        max_reverse: N, magnitude of thrust at full negative command, >= 0.
        time_constant: s, first-order lag K1/(T s + 1) of the motor (report ch. 4.6), > 0.
        steering: optional rate-limited steering (ALVIN stern propeller).
        ideal: True for an idealised actuator given by ``unit_wrench`` (no position/direction).
    """

    name: str
    position: tuple[float, float, float]
    direction: tuple[float, float, float]
    unit_wrench: tuple[float, float, float, float, float, float]
    max_forward: float
    max_reverse: float
    time_constant: float
    steering: SteeringSpec | None = None
    ideal: bool = False


@dataclass(frozen=True)
class SonarSpec:
    """A sonar beam mounted on the body.

    Args:
        name: unique within the vehicle (RCV-150: ``A``, ``B``, ``C``, ``D``).
        position: m, body FRD.
        pitch: rad, beam elevation in the body x-z plane, positive nose-up
            (0 = straight ahead, -pi/2 = straight down, pi = straight back). For a steerable
            sonar, the angle before the first command (commands are absolute, same convention).
        max_range: m; beyond it the reading is invalid (sensor_msgs/Range semantics).
        min_range: m.
        rate: Hz, ping rate.
        field_of_view: rad, full cone angle (reported only; beams are rays).
        steerable: True when the beam angle is commanded (ALVIN sonars).
        trusted_range: m; readings beyond it are flagged untrusted (ALVIN: 40 ft), <= max_range.
        resolution: m, range quantum of a reading (ALVIN: 0.1 m); 0 = not quantised.
    """

    name: str
    position: tuple[float, float, float]
    pitch: float
    max_range: float
    min_range: float
    rate: float
    field_of_view: float
    steerable: bool = False
    trusted_range: float | None = None
    resolution: float = 0.0


@dataclass(frozen=True)
class VehicleParams:
    """Resolved SI parameters of one vehicle (DESIGN §3-4).

    Args:
        name: the vehicle's name (``rcv150``).
        mass: kg, dry mass including entrained water (the report has no added mass).
        buoyancy: N, B.
        r_g: m, centre of gravity, body FRD.
        r_b: m, centre of buoyancy, body FRD (origin by default).
        inertia: kg m^2, 3x3 about the body origin.
        drag_quadratic: 6 coefficients C_i of C_i |nu_r,i| nu_r,i (N/(m/s)^2, N m/(rad/s)^2),
            used when nu_r,i >= 0.
        drag_linear: 6 coefficients of the linear damping term (N/(m/s), N m/(rad/s)).
        added_mass: 6, diagonal added mass (kg, kg m^2); zero if none.
        thrusters: the actuators, in allocation order.
        sonars: the sonar beams.
        gravity: m/s^2.
        description: free text (source, derivations).
        drag_quadratic_reverse: 6 coefficients used when nu_r,i < 0 (ALVIN: up 0.33 vs down
            0.26); None means the same as ``drag_quadratic``.
        source: the file the parameters were read from ("" when built in code).
        drag_speed_coupled: translational quadratic drag as C_i |V_r| u_r,i (|V_r| the
            water-relative speed, as the report's MDL6) instead of C_i |u_r,i| u_r,i.
        dimensions: m, the hull's (length, width, height) for drawing and clearance, or None
            when the file gives none (MDL6 is an idealised body).
    """

    name: str
    mass: float
    buoyancy: float
    r_g: FloatArray
    r_b: FloatArray
    inertia: FloatArray
    drag_quadratic: FloatArray
    drag_linear: FloatArray
    added_mass: FloatArray
    thrusters: tuple[ThrusterSpec, ...]
    sonars: tuple[SonarSpec, ...] = ()
    gravity: float = STANDARD_GRAVITY
    description: str = ""
    extra: dict[str, object] = field(default_factory=dict)
    drag_quadratic_reverse: FloatArray | None = None
    source: str = ""
    drag_speed_coupled: bool = False
    dimensions: tuple[float, float, float] | None = None

    @property
    def weight(self) -> float:
        """W = m g, N."""
        return self.mass * self.gravity

    @property
    def drag_quadratic_negative(self) -> FloatArray:
        """The 6 quadratic coefficients that apply when nu_r,i < 0."""
        if self.drag_quadratic_reverse is None:
            return self.drag_quadratic
        return self.drag_quadratic_reverse

    def allocation_matrix(self) -> FloatArray:
        """B (6 x n): column j is thruster j's unit wrench at zero steering."""
        return np.array([t.unit_wrench for t in self.thrusters], dtype=np.float64).T.copy()


# --------------------------------------------------------------------------------------------
# Loading and validation
# --------------------------------------------------------------------------------------------

_TOP_FIELDS = (
    "name",
    "description",
    "dimensions",
    "mass",
    "buoyancy",
    "gravity",
    "r_g",
    "r_b",
    "inertia",
    "inertia_about",
    "drag_quadratic",
    "drag_quadratic_reverse",
    "drag_speed_coupled",
    "drag_linear",
    "added_mass",
    "thrusters",
    "sonars",
)
_THRUSTER_FIELDS = (
    "name",
    "position",
    "direction",
    "unit_wrench",
    "max_forward",
    "max_reverse",
    "time_constant",
    "steering",
)
_STEERING_FIELDS = ("axis", "max_angle", "max_rate", "time_constant")
_SONAR_FIELDS = (
    "name",
    "position",
    "pitch",
    "max_range",
    "min_range",
    "rate",
    "field_of_view",
    "steerable",
    "trusted_range",
    "resolution",
)


def shipped_vehicles() -> list[str]:
    """Names of the vehicle files that ship with the package (``mdl6``, ``rcv150``, ...)."""
    return sorted(p.stem for p in VEHICLE_DIR.glob("*.yaml"))


def resolve_vehicle_path(name_or_path: str | Path) -> Path:
    """Turn a shipped vehicle name or a file path into a path.

    A :class:`Path`, or a string containing ``/`` or ending in ``.yaml``/``.yml``, is a path;
    any other string is the name of a shipped vehicle.

    Raises:
        ConfigError: an unknown vehicle name (the message lists the shipped names).
    """
    if isinstance(name_or_path, Path):
        return name_or_path
    text = str(name_or_path)
    if "/" in text or text.endswith((".yaml", ".yml")):
        return Path(text)
    candidate = VEHICLE_DIR / f"{text}.yaml"
    if not candidate.is_file():
        shipped = ", ".join(shipped_vehicles()) or "(none)"
        raise ConfigError("vehicle", f"unknown vehicle name; shipped vehicles: {shipped}", text)
    return candidate


def load_vehicle(name_or_path: str | Path) -> VehicleParams:
    """Read and validate a vehicle file.

    Args:
        name_or_path: a shipped name (``"rcv150"``) or a path to a YAML vehicle file.

    Returns:
        The resolved SI parameters; arrays are read-only.

    Raises:
        ConfigError: unreadable file, bad YAML, or any missing, mistyped, out-of-range or
            unknown field; the message names the field, the value and the file.

    References:
        DESIGN §4; docs/vehicle_file.md (the format).
    """
    path = resolve_vehicle_path(name_or_path)
    try:
        data = load_yaml_mapping(path, what="vehicle file")
    except ConfigError as exc:
        raise ConfigError(exc.field, exc.problem, exc.value, source=str(path)) from None
    return parse_vehicle(data, source=str(path))


def parse_vehicle(data: Mapping[str, Any], *, source: str = "") -> VehicleParams:
    """Validate an already-loaded vehicle mapping (the body of :func:`load_vehicle`).

    Raises:
        ConfigError: as :func:`load_vehicle`.
    """
    reject_unknown(data, _TOP_FIELDS, "", source)
    name = _get_name(data, "name", "", source)
    description = get_str(data, "description", "", source, default="")
    gravity = get_float(
        data, "gravity", "", source, default=STANDARD_GRAVITY, minimum=0.0, strict_minimum=True
    )
    mass = get_float(data, "mass", "", source, minimum=0.0, strict_minimum=True)
    if not math.isfinite(mass * gravity):  # the weight, in every model and in describe
        raise ConfigError("mass", f"times gravity {gravity:g} overflows", mass, source=source)
    buoyancy = get_float(data, "buoyancy", "", source, minimum=0.0)
    r_g = get_vector(data, "r_g", "", source, 3, default=(0.0, 0.0, 0.0))
    r_b = get_vector(data, "r_b", "", source, 3, default=(0.0, 0.0, 0.0))
    about = get_str(data, "inertia_about", "", source, default="origin", choices=("origin", "cg"))
    inertia = _get_inertia(data, mass, r_g, about, source)
    drag_q = _get_nonnegative_6(data, "drag_quadratic", source, required=True)
    drag_q_rev = (
        _get_nonnegative_6(data, "drag_quadratic_reverse", source, required=True)
        if "drag_quadratic_reverse" in data
        else None
    )
    coupled = _get_bool(data, "drag_speed_coupled", "", source, default=False)
    drag_l = _get_nonnegative_6(data, "drag_linear", source, required=False)
    added = _get_nonnegative_6(data, "added_mass", source, required=False)
    thrusters = _get_list(data, "thrusters", source, required=True)
    sonars = _get_list(data, "sonars", source, required=False)
    thruster_specs = tuple(
        _parse_thruster(t, f"thrusters[{i}]", source) for i, t in enumerate(thrusters)
    )
    sonar_specs = tuple(_parse_sonar(s, f"sonars[{i}]", source) for i, s in enumerate(sonars))
    _check_unique([t.name for t in thruster_specs], "thrusters", source)
    _check_unique([s.name for s in sonar_specs], "sonars", source)
    dimensions = None
    if "dimensions" in data:
        size = get_vector(data, "dimensions", "", source, 3)
        for i, value in enumerate(size):
            if value <= 0.0:
                raise ConfigError(f"dimensions[{i}]", "must be > 0 m", float(value), source=source)
        dimensions = (float(size[0]), float(size[1]), float(size[2]))
    return VehicleParams(
        name=name,
        mass=mass,
        buoyancy=buoyancy,
        r_g=_frozen(r_g),
        r_b=_frozen(r_b),
        inertia=_frozen(inertia),
        drag_quadratic=_frozen(drag_q),
        drag_linear=_frozen(drag_l),
        added_mass=_frozen(added),
        thrusters=thruster_specs,
        sonars=sonar_specs,
        gravity=gravity,
        description=description,
        drag_quadratic_reverse=None if drag_q_rev is None else _frozen(drag_q_rev),
        source=source,
        drag_speed_coupled=coupled,
        dimensions=dimensions,
    )


def describe_vehicle(p: VehicleParams) -> dict[str, Any]:
    """A JSON-able summary of the resolved parameters (SI, body FRD), for logs and docs.

    Keys: name, source, mass (kg), weight (N), buoyancy (N), net_buoyancy (N, B - W, positive
    up), gravity, r_g, r_b (m), inertia (3x3 kg m^2 about the origin), inertia_cg (about the CG),
    drag_quadratic, drag_quadratic_reverse, drag_linear, added_mass (6 each), thrusters and
    sonars (lists of dicts), allocation_matrix (6 x n).
    """
    s_g = _skew(p.r_g)
    inertia_cg = p.inertia + p.mass * (s_g @ s_g)
    return {
        "name": p.name,
        "source": p.source,
        "dimensions": None if p.dimensions is None else list(p.dimensions),
        "mass": p.mass,
        "weight": p.weight,
        "buoyancy": p.buoyancy,
        "net_buoyancy": p.buoyancy - p.weight,
        "gravity": p.gravity,
        "r_g": p.r_g.tolist(),
        "r_b": p.r_b.tolist(),
        "inertia": p.inertia.tolist(),
        "inertia_cg": inertia_cg.tolist(),
        "drag_quadratic": p.drag_quadratic.tolist(),
        "drag_quadratic_reverse": p.drag_quadratic_negative.tolist(),
        "drag_speed_coupled": p.drag_speed_coupled,
        "drag_linear": p.drag_linear.tolist(),
        "added_mass": p.added_mass.tolist(),
        "thrusters": [_describe_thruster(t) for t in p.thrusters],
        "sonars": [_describe_sonar(s) for s in p.sonars],
        "allocation_matrix": p.allocation_matrix().tolist(),
    }


# --------------------------------------------------------------------------------------------
# Field readers
# --------------------------------------------------------------------------------------------


def _frozen(a: FloatArray) -> FloatArray:
    out = np.array(a, dtype=np.float64)
    out.flags.writeable = False  # the dataclass is frozen; its arrays should be too
    return out


def _skew(a: FloatArray) -> FloatArray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _join(field_path: str, key: str) -> str:
    return f"{field_path}.{key}" if field_path else key


def _get_name(data: Mapping[str, Any], key: str, field_path: str, source: str) -> str:
    name = get_str(data, key, field_path, source)
    if not name.strip():
        raise ConfigError(_join(field_path, key), "must not be empty", name, source=source)
    return name


def _get_bool(
    data: Mapping[str, Any], key: str, field_path: str, source: str, *, default: bool
) -> bool:
    if key not in data:
        return default
    value = data[key]
    if not isinstance(value, bool):
        raise ConfigError(_join(field_path, key), "must be true or false", value, source=source)
    return value


def _get_list(data: Mapping[str, Any], key: str, source: str, *, required: bool) -> list[Any]:
    if key not in data or data[key] is None:
        if required:
            raise ConfigError(key, "is required (a list)", MISSING, source=source)
        return []
    value = data[key]
    if not isinstance(value, list):
        raise ConfigError(key, "must be a list", value, source=source)
    return value


def _get_nonnegative_6(
    data: Mapping[str, Any], key: str, source: str, *, required: bool
) -> FloatArray:
    default: Any = MISSING if required else (0.0,) * 6
    vec = get_vector(data, key, "", source, 6, default=default)
    for i, v in enumerate(vec):
        if v < 0.0:
            raise ConfigError(
                f"{key}[{i}]",
                "must be >= 0 (drag and added mass dissipate or add inertia, never the reverse)",
                float(v),
                source=source,
            )
    return vec


def _get_unit(data: Mapping[str, Any], key: str, field_path: str, source: str) -> FloatArray:
    name = _join(field_path, key)
    vec = get_vector(data, key, field_path, source, 3)
    with np.errstate(over="ignore"):  # 1e308 components: the norm is inf, refused below
        norm = float(np.linalg.norm(vec))
    if abs(norm - 1.0) > UNIT_TOLERANCE:
        raise ConfigError(
            name,
            f"must be a unit vector (norm {norm:.6g}, allowed 1 +- {UNIT_TOLERANCE:g})",
            vec.tolist(),
            source=source,
        )
    return vec / norm


def _get_inertia(
    data: Mapping[str, Any], mass: float, r_g: FloatArray, about: str, source: str
) -> FloatArray:
    """Inertia about the origin (parallel-axis theorem when the file gives it about the CG)."""
    if "inertia" not in data:
        raise ConfigError("inertia", "is required", MISSING, source=source)
    raw = data["inertia"]
    if isinstance(raw, list) and len(raw) == 3 and all(isinstance(r, list) for r in raw):
        rows = [to_vector(r, f"inertia[{i}]", source, 3) for i, r in enumerate(raw)]
        matrix = np.array(rows)
        if not np.allclose(matrix, matrix.T, rtol=1e-9, atol=1e-9):
            raise ConfigError("inertia", "must be symmetric", raw, source=source)
    else:
        diag = to_vector(raw, "inertia", source, 3)
        matrix = np.diag(diag)
    s_g = _skew(r_g)
    # I_o = I_cg - m S(r_g)^2 (Fossen 2011, eq. 3.37); S^2 is negative semi-definite.
    with np.errstate(over="ignore", invalid="ignore"):
        if about == "cg":
            matrix = matrix - mass * (s_g @ s_g)
        inertia_cg = matrix + mass * (s_g @ s_g)
    if not (np.isfinite(matrix).all() and np.isfinite(inertia_cg).all()):
        # eigvalsh would fail (LinAlgError) or answer NaN on an overflowed matrix.
        raise ConfigError(
            "inertia",
            "is not finite with this mass and r_g (m |r_g|^2 overflows)",
            raw,
            source=source,
        )
    if np.min(np.linalg.eigvalsh(inertia_cg)) <= 0.0:
        raise ConfigError(
            "inertia",
            "the inertia about the centre of gravity must be positive "
            "definite (check values, r_g and inertia_about)",
            raw,
            source=source,
        )
    return matrix


def _parse_steering(data: Any, field_path: str, source: str) -> SteeringSpec:
    if not isinstance(data, dict):
        raise ConfigError(field_path, "must be a mapping", data, source=source)
    reject_unknown(data, _STEERING_FIELDS, field_path, source)
    axis = _get_unit(data, "axis", field_path, source)
    max_angle = get_float(
        data, "max_angle", field_path, source, minimum=0.0, strict_minimum=True, maximum=math.pi
    )
    max_rate = get_float(data, "max_rate", field_path, source, minimum=0.0, strict_minimum=True)
    tau = get_float(data, "time_constant", field_path, source, minimum=0.0, strict_minimum=True)
    return SteeringSpec(
        axis=_tuple3(axis), max_angle=max_angle, max_rate=max_rate, time_constant=tau
    )


def _parse_thruster(data: Any, field_path: str, source: str) -> ThrusterSpec:
    if not isinstance(data, dict):
        raise ConfigError(field_path, "must be a mapping", data, source=source)
    reject_unknown(data, _THRUSTER_FIELDS, field_path, source)
    name = _get_name(data, "name", field_path, source)
    has_dir, has_wrench = "direction" in data, "unit_wrench" in data
    if has_dir == has_wrench:
        raise ConfigError(
            _join(field_path, "direction"),
            "give exactly one of direction (a real "
            "thruster) or unit_wrench (an idealised actuator)",
            MISSING,
            source=source,
        )
    max_forward = get_float(
        data, "max_forward", field_path, source, minimum=0.0, strict_minimum=True
    )
    max_reverse = get_float(
        data, "max_reverse", field_path, source, default=max_forward, minimum=0.0
    )
    tau = get_float(data, "time_constant", field_path, source, minimum=0.0, strict_minimum=True)
    if has_dir:
        position = get_vector(data, "position", field_path, source, 3)
        direction = _get_unit(data, "direction", field_path, source)
        wrench = np.concatenate([direction, np.cross(position, direction)])
    else:
        position = get_vector(data, "position", field_path, source, 3, default=(0.0, 0.0, 0.0))
        wrench = get_vector(data, "unit_wrench", field_path, source, 6)
        if not np.any(wrench):
            raise ConfigError(
                _join(field_path, "unit_wrench"),
                "must not be all zeros",
                wrench.tolist(),
                source=source,
            )
        part = wrench[:3] if np.any(wrench[:3]) else wrench[3:]
        with np.errstate(over="ignore", under="ignore"):
            norm = float(np.linalg.norm(part))
        if not (math.isfinite(norm) and norm > 0.0):  # 1e-320 squares to 0, 1e200 to inf
            raise ConfigError(
                _join(field_path, "unit_wrench"),
                "cannot be normalised (its norm under- or overflows)",
                wrench.tolist(),
                source=source,
            )
        direction = part / norm
    steering = None
    if data.get("steering") is not None:
        if has_wrench:
            raise ConfigError(
                _join(field_path, "steering"),
                "only a thruster with a direction can be steered",
                data["steering"],
                source=source,
            )
        steering = _parse_steering(data["steering"], _join(field_path, "steering"), source)
    return ThrusterSpec(
        name=name,
        position=_tuple3(position),
        direction=_tuple3(direction),
        # + 0.0 turns the -0.0 that cross products leave into 0.0 (cosmetic, in describe()).
        unit_wrench=(
            float(wrench[0]) + 0.0,
            float(wrench[1]) + 0.0,
            float(wrench[2]) + 0.0,
            float(wrench[3]) + 0.0,
            float(wrench[4]) + 0.0,
            float(wrench[5]) + 0.0,
        ),
        max_forward=max_forward,
        max_reverse=max_reverse,
        time_constant=tau,
        steering=steering,
        ideal=has_wrench,
    )


def _parse_sonar(data: Any, field_path: str, source: str) -> SonarSpec:
    if not isinstance(data, dict):
        raise ConfigError(field_path, "must be a mapping", data, source=source)
    reject_unknown(data, _SONAR_FIELDS, field_path, source)
    name = _get_name(data, "name", field_path, source)
    position = get_vector(data, "position", field_path, source, 3)
    pitch = get_float(
        data, "pitch", field_path, source, minimum=-2.0 * math.pi, maximum=2.0 * math.pi
    )
    max_range = get_float(data, "max_range", field_path, source, minimum=0.0, strict_minimum=True)
    min_range = get_float(data, "min_range", field_path, source, default=0.0, minimum=0.0)
    if min_range >= max_range:
        raise ConfigError(
            _join(field_path, "min_range"),
            f"must be < max_range ({max_range:g})",
            min_range,
            source=source,
        )
    rate = get_float(data, "rate", field_path, source, minimum=0.0, strict_minimum=True)
    fov = get_float(
        data, "field_of_view", field_path, source, default=0.0, minimum=0.0, maximum=math.pi
    )
    steerable = _get_bool(data, "steerable", field_path, source, default=False)
    trusted: float | None = None
    if data.get("trusted_range") is not None:
        trusted = get_float(
            data,
            "trusted_range",
            field_path,
            source,
            minimum=0.0,
            strict_minimum=True,
            maximum=max_range,
        )
    resolution = get_float(data, "resolution", field_path, source, default=0.0, minimum=0.0)
    return SonarSpec(
        name=name,
        position=_tuple3(position),
        pitch=pitch,
        max_range=max_range,
        min_range=min_range,
        rate=rate,
        field_of_view=fov,
        steerable=steerable,
        trusted_range=trusted,
        resolution=resolution,
    )


def _check_unique(names: Sequence[str], field_path: str, source: str) -> None:
    seen: set[str] = set()
    for i, name in enumerate(names):
        if name in seen:
            raise ConfigError(f"{field_path}[{i}].name", "duplicate name", name, source=source)
        seen.add(name)


def _tuple3(a: FloatArray) -> tuple[float, float, float]:
    return (float(a[0]), float(a[1]), float(a[2]))


def _describe_thruster(t: ThrusterSpec) -> dict[str, Any]:
    steering = None
    if t.steering is not None:
        steering = {
            "axis": list(t.steering.axis),
            "max_angle": t.steering.max_angle,
            "max_rate": t.steering.max_rate,
            "time_constant": t.steering.time_constant,
        }
    return {
        "name": t.name,
        "ideal": t.ideal,
        "position": list(t.position),
        "direction": list(t.direction),
        "unit_wrench": list(t.unit_wrench),
        "max_forward": t.max_forward,
        "max_reverse": t.max_reverse,
        "time_constant": t.time_constant,
        "steering": steering,
    }


def _describe_sonar(s: SonarSpec) -> dict[str, Any]:
    return {
        "name": s.name,
        "position": list(s.position),
        "pitch": s.pitch,
        "max_range": s.max_range,
        "min_range": s.min_range,
        "rate": s.rate,
        "field_of_view": s.field_of_view,
        "steerable": s.steerable,
        "trusted_range": s.trusted_range,
        "resolution": s.resolution,
    }
