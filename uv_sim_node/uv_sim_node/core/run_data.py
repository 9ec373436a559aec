"""A recorded run as plain arrays: from a batch CSV or from a rosbag2 (MCAP) bag of the graph.

Both sources give the same :class:`RunData`: the ground-truth trajectory (``t``, ``states`` as
the batch runner's ``[x y z phi theta psi u v w p q r]``, SI, NED, rad) and, when the source
has them, the thrust per thruster, the controllers' set points, the supervisor's mode timeline,
the sonar readings, the altitude and the bottom-follow clearance. Pictures
(``uv_sim_node.tools.plot``, ``uv_sim_node.tools.two_view``) are drawn from it.

CSV (``scripts/batch.sh NAME --csv OUT``): the header must hold ``t`` and the 12 state columns
(``CSV_COLUMNS``); any further numeric column is read by name (see :data:`CSV_CONVENTIONS` and
``docs/pictures.md``): ``thrust_<name>`` (N), ``sp_roll``/``sp_pitch``/``sp_yaw`` (rad),
``sp_x``/``sp_y``/``sp_z`` (m), ``sp_<i>`` (another mode's set point), ``demand_X`` ...
``demand_N`` (N, N m), ``altitude`` and ``clearance`` (m), ``sonar_<name>`` (m) with
``sonar_angle_<name>`` (rad), or a controller's ``<name>_range`` with ``<name>_angle`` (and
``<name>_valid``); every other column (a controller's logged values) lands in ``extra``.

Bag: the topics of ``docs/supervision.md`` and the README's topic table; message time is the
header stamp (sim time), not the recording time.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uv_sim_node.core.errors import MISSING, ConfigError
from uv_sim_node.core.stamps import stamp_s
from uv_sim_node.core.types import FloatArray

STATE_COLUMNS = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
"""The state columns of a batch CSV after ``t`` (uv_sim_node.core.batch.CSV_COLUMNS)."""

ORIENTATION_AXES = ("roll", "pitch", "yaw")
POSITION_AXES = ("x", "y", "z")

CSV_CONVENTIONS: Mapping[str, str] = {
    "thrust_<name>": "N, actual thrust of thruster <name> (a thrust plot)",
    "sp_roll, sp_pitch, sp_yaw": "rad, orientation set point (also sp_phi, sp_theta, sp_psi)",
    "sp_x, sp_y, sp_z": "m, NED position set point",
    "sp_<i>": "another control mode's set point, component i (SI)",
    "demand_X ... demand_N": "N, N m, the controller's body demand",
    "altitude": "m, distance to the bottom straight below",
    "clearance": "m, the controller's clearance to the bottom",
    "sonar_<name>": "m, sonar range (NaN or > max_range: no echo)",
    "sonar_angle_<name>": "rad, that sonar's beam elevation, nose-up",
    "<name>_range, <name>_angle [, <name>_valid]": "a steered sonar as a controller logs it",
}
"""Extra batch-CSV columns this reader understands, and their units."""

_SP_ALIASES = {"phi": "roll", "theta": "pitch", "psi": "yaw"}

TOPIC_STATE = "/sim/state"
TOPIC_ORIENTATION = "/surface/orientation/status"
TOPIC_POSITION = "/surface/position/status"
TOPIC_THRUSTER = "/vehicle/thruster_command"
TOPIC_SUPERVISOR = "/surface/supervisor/status"
TOPIC_BOTTOM_FOLLOW = "/surface/bottom_follow/status"
TOPIC_BODY_COMMAND = "/surface/body_command"

WRENCH_AXES = ("X", "Y", "Z", "K", "M", "N")


@dataclass(frozen=True)
class Series:
    """Samples of a few named channels over time.

    Args:
        t: s, (k,) sim time, non-decreasing.
        values: (k, m) one column per name (NaN where a sample lacks the channel).
        names: m channel names.
    """

    t: FloatArray
    values: FloatArray
    names: tuple[str, ...]

    def column(self, name: str) -> FloatArray:
        """The (k,) samples of one channel.

        Raises:
            KeyError: no channel of that name.
        """
        return self.values[:, self.names.index(name)]

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class ModeChange:
    """The supervisor entered ``mode`` at ``t`` (s); ``reason``: the fallback reason, if any."""

    t: float
    mode: str
    reason: str = ""


@dataclass(frozen=True)
class RunData:
    """One run.

    Args:
        source: the file or bag directory it was read from.
        kind: ``csv`` or ``bag``.
        t: s, (n,) sim time of the ground-truth samples.
        states: (n, 12) [x y z phi theta psi u v w p q r], m, rad, m/s, rad/s (NED, body FRD).
        thrust: actual thrust per thruster, N (channels: thruster names), or None.
        thrust_command: the interpreter's commanded thrust, N, or None.
        setpoints: per controller (``orientation``: roll/pitch/yaw rad; ``position``: x/y/z m;
            ``bottom_follow``: distance m, speed m/s; ``setpoint``: another mode's
            components ``0``, ``1`` ... from a CSV), the set point in use over time.
        demand: the body wrench demanded of the thrusters (channels X Y Z K M N; N, N m), or
            None.
        modes: the supervisor's mode changes, oldest first (the first is the initial mode).
        sonars: per sonar name, channels ``range`` (m), ``valid`` (0/1) and ``angle`` (rad,
            nose-up; NaN when the source does not say).
        altitude: m, distance to the bottom straight below (VehicleState.altitude), or None.
        clearance: m, the bottom-follow controller's clearance, or None.
        extra: CSV columns without a known meaning, each as a one-channel series.
        end_time: s, the last sim time any message or row carries.
    """

    source: str
    kind: str
    t: FloatArray
    states: FloatArray
    thrust: Series | None = None
    thrust_command: Series | None = None
    setpoints: Mapping[str, Series] = field(default_factory=dict)
    demand: Series | None = None
    modes: tuple[ModeChange, ...] = ()
    sonars: Mapping[str, Series] = field(default_factory=dict)
    altitude: Series | None = None
    clearance: Series | None = None
    extra: Mapping[str, Series] = field(default_factory=dict)
    end_time: float = 0.0

    def mode_spans(self) -> list[tuple[float, float, str]]:
        """(start s, end s, mode) per stretch of one mode, the last ending at ``end_time``."""
        spans: list[tuple[float, float, str]] = []
        for i, change in enumerate(self.modes):
            end = self.modes[i + 1].t if i + 1 < len(self.modes) else self.end_time
            spans.append((change.t, max(end, change.t), change.mode))
        return spans

    def state_at(self, t: float) -> FloatArray:
        """(12,) the state linearly interpolated at ``t`` (s), held at the ends."""
        return np.array([np.interp(t, self.t, self.states[:, j]) for j in range(12)])


# --------------------------------------------------------------------------------------------
# Entry point
# --------------------------------------------------------------------------------------------


def load_run(path: str | Path) -> RunData:
    """Read a batch CSV (a file) or a rosbag2 bag (a directory, or its ``.mcap`` file).

    Raises:
        ConfigError: missing path, unknown kind, or a bad file (naming the field and value).
    """
    p = Path(path)
    if p.is_dir() or p.suffix == ".mcap":
        return load_bag(p.parent if p.suffix == ".mcap" else p)
    if not p.exists():
        raise ConfigError("run", "no such file or bag directory", str(p))
    return load_csv(p)


# --------------------------------------------------------------------------------------------
# CSV
# --------------------------------------------------------------------------------------------


def load_csv(path: str | Path) -> RunData:
    """Read a batch CSV (header ``t,x,y,z,phi,theta,psi,u,v,w,p,q,r`` and optional columns).

    Raises:
        ConfigError: unreadable file, a missing state column, a non-numeric cell (naming the
            row and column), or no rows.
    """
    p = Path(path)
    source = str(p)
    try:
        with p.open(newline="", encoding="utf-8") as stream:
            first = stream.readline()
            body = stream.read()
    except OSError as exc:
        raise ConfigError("csv", f"cannot read: {exc.strerror}", source) from None
    except UnicodeDecodeError:
        raise ConfigError("csv", "not UTF-8 text", source) from None
    if not first.strip():
        raise ConfigError("header", "the file is empty", MISSING, source=source)
    header = [h.strip() for h in next(csv.reader([first]))]
    for name in ("t", *STATE_COLUMNS):
        if name not in header:
            raise ConfigError("header", f"missing column {name!r}", ",".join(header), source=source)
    if len(set(header)) != len(header):
        raise ConfigError("header", "repeated column name", ",".join(header), source=source)
    if not body.strip():
        raise ConfigError("rows", "no data rows", MISSING, source=source)
    table = _numeric_table(body, header, source)
    col = {name: table[:, i] for i, name in enumerate(header)}
    t = col["t"]
    if np.any(np.diff(t) < 0.0):
        i = int(np.argmax(np.diff(t) < 0.0)) + 1
        raise ConfigError(f"row {i + 2}.t", "time goes backwards", float(t[i]), source=source)
    states = np.column_stack([col[name] for name in STATE_COLUMNS])
    return _from_columns(source, t, states, col)


def _numeric_table(body: str, header: Sequence[str], source: str) -> FloatArray:
    """The rows of a CSV ``body`` as floats, by numpy's C parser (10x faster on a long run).

    On any failure the cell-by-cell reading names the row and the column (of ``header``, in
    ``source``).
    """
    try:
        table = np.loadtxt(
            io.StringIO(body), delimiter=",", dtype=np.float64, ndmin=2, comments=None
        )
    except ValueError:
        table = None
    if table is not None and table.shape[1] == len(header):
        return np.asarray(table, dtype=np.float64)
    rows = list(csv.reader(io.StringIO(body)))
    out = np.empty((len(rows), len(header)))
    for i, row in enumerate(rows):
        if len(row) != len(header):
            raise ConfigError(
                f"row {i + 2}",
                f"has {len(row)} cells, the header {len(header)}",
                MISSING,
                source=source,
            )
        for j, cell in enumerate(row):
            try:
                out[i, j] = float(cell)
            except ValueError:
                raise ConfigError(
                    f"row {i + 2}.{header[j]}", "must be a number", cell, source=source
                ) from None
    return out


def _from_columns(
    source: str, t: FloatArray, states: FloatArray, col: Mapping[str, FloatArray]
) -> RunData:
    known = {"t", *STATE_COLUMNS}
    thrust_names = [c for c in col if c.startswith("thrust_")]
    known.update(thrust_names)
    setpoints: dict[str, Series] = {}
    for group, axes in (("orientation", ORIENTATION_AXES), ("position", POSITION_AXES)):
        found: dict[str, FloatArray] = {}
        for c in col:
            if not c.startswith("sp_"):
                continue
            axis = _SP_ALIASES.get(c[3:], c[3:])
            if axis in axes:
                found[axis] = col[c]
                known.add(c)
        if found:
            values = np.column_stack([found.get(a, np.full(len(t), np.nan)) for a in axes])
            setpoints[group] = Series(t, values, axes)
    generic = sorted(
        (c for c in col if c.startswith("sp_") and c[3:].isdigit()), key=lambda c: int(c[3:])
    )
    if generic:
        setpoints["setpoint"] = Series(
            t, np.column_stack([col[c] for c in generic]), tuple(c[3:] for c in generic)
        )
        known.update(generic)
    demand = None
    if any(f"demand_{a}" in col for a in WRENCH_AXES):
        demand = Series(
            t,
            np.column_stack([col.get(f"demand_{a}", np.full(len(t), np.nan)) for a in WRENCH_AXES]),
            WRENCH_AXES,
        )
        known.update(f"demand_{a}" for a in WRENCH_AXES)
    sonars: dict[str, Series] = {}
    for c in col:
        if c.startswith("sonar_") and not c.startswith("sonar_angle_"):
            name = c[len("sonar_") :]
            rng = col[c]
            angle = col.get(f"sonar_angle_{name}", np.full(len(t), np.nan))
            valid = np.isfinite(rng).astype(np.float64)
            sonars[name] = Series(t, np.column_stack([rng, valid, angle]), SONAR_CHANNELS)
            known.update({c, f"sonar_angle_{name}"})
    for c in col:
        # A controller's log of a sonar it steers: <name>_range and <name>_angle (ALVIN's
        # autopilot logs track_range, track_angle, track_valid). Kept in extra as well.
        name = c[: -len("_range")]
        if c.endswith("_range") and f"{name}_angle" in col and name and name not in sonars:
            rng = col[c]
            valid = col.get(f"{name}_valid", np.isfinite(rng).astype(np.float64))
            values = np.column_stack([rng, valid, col[f"{name}_angle"]])
            sonars[name] = Series(t, values, SONAR_CHANNELS)
    single = {
        name: Series(t, col[name][:, None], (name,))
        for name in ("altitude", "clearance")
        if name in col
    }
    known.update(single)
    return RunData(
        source=source,
        kind="csv",
        t=t,
        states=states,
        thrust=(
            Series(
                t,
                np.column_stack([col[c] for c in thrust_names]),
                tuple(c[len("thrust_") :] for c in thrust_names),
            )
            if thrust_names
            else None
        ),
        setpoints=setpoints,
        demand=demand,
        sonars=sonars,
        altitude=single.get("altitude"),
        clearance=single.get("clearance"),
        extra={c: Series(t, col[c][:, None], (c,)) for c in col if c not in known},
        end_time=float(t[-1]),
    )


SONAR_CHANNELS = ("range", "valid", "angle")


# --------------------------------------------------------------------------------------------
# Bags
# --------------------------------------------------------------------------------------------


def stamp_seconds(header: Any) -> float:
    """s, a std_msgs/Header's stamp."""
    return stamp_s(header.stamp)


def load_bag(path: str | Path) -> RunData:
    """Read a rosbag2 bag recorded from the graph.

    Needs ``/sim/state``; every other topic is optional. Sonars: the vehicle side's readings
    (``/vehicle/sonar/<n>``, ``/vehicle/sonar_ping/<n>``) when recorded, else the surface
    side's (after the link).

    Raises:
        ConfigError: not a readable bag, or no ``/sim/state`` messages.
    """
    # Imported here: rosbags takes ~0.3 s to load and a CSV never needs it.
    from rosbags.rosbag2 import Reader  # noqa: PLC0415
    from rosbags.rosbag2.errors import ReaderError  # noqa: PLC0415

    from uv_sim_node.core.bags import BagError, ensure_type, typestore  # noqa: PLC0415

    p = Path(path)
    source = str(p)
    if not (p / "metadata.yaml").is_file():
        raise ConfigError(
            "bag",
            "no metadata.yaml (a killed recording? `bag_info --recover DIR` rebuilds it)",
            source,
        )
    store = typestore()
    messages: dict[str, list[tuple[int, Any]]] = {}
    try:
        with Reader(p) as reader:
            wanted = [
                c for c in reader.connections if _wanted(c.topic) and ensure_type(store, c.msgtype)
            ]
            types = {c.id: c.msgtype for c in wanted}
            for conn, timestamp, raw in reader.messages(connections=wanted):
                msg = store.deserialize_cdr(raw, types[conn.id])
                messages.setdefault(conn.topic, []).append((timestamp, msg))
    except (ReaderError, BagError, OSError) as exc:
        raise ConfigError("bag", f"cannot read: {exc}", source) from None
    return run_from_messages(source, messages)


def _wanted(topic: str) -> bool:
    return topic in {
        TOPIC_STATE,
        TOPIC_ORIENTATION,
        TOPIC_POSITION,
        TOPIC_THRUSTER,
        TOPIC_SUPERVISOR,
        TOPIC_BOTTOM_FOLLOW,
        TOPIC_BODY_COMMAND,
    } or topic.startswith(
        ("/vehicle/sonar/", "/vehicle/sonar_ping/", "/surface/sonar/", "/surface/sonar_ping/")
    )


def run_from_messages(source: str, messages: Mapping[str, Sequence[tuple[int, Any]]]) -> RunData:
    """Build a :class:`RunData` from deserialised messages per topic.

    Args:
        source: for messages.
        messages: topic -> [(recording time ns, message)], in recording order.

    Raises:
        ConfigError: no ``/sim/state`` messages.
    """
    states_msgs = _by_stamp(messages.get(TOPIC_STATE, ()))
    if not states_msgs:
        raise ConfigError(TOPIC_STATE, "no messages in the bag", MISSING, source=source)
    t = np.array([s for s, _ in states_msgs])
    states = np.array(
        [[*m.position, *m.euler, *m.velocity] for _, m in states_msgs], dtype=np.float64
    )
    command_msgs = _by_stamp(messages.get(TOPIC_THRUSTER, ()))
    names = tuple(str(n) for n in command_msgs[0][1].name) if command_msgs else ()
    thrust = _vector_series(
        [(s, np.asarray(m.thrust, dtype=np.float64)) for s, m in states_msgs], names
    )
    thrust_command = _vector_series(
        [(s, np.asarray(m.thrust, dtype=np.float64)) for s, m in command_msgs], names
    )
    altitude = Series(t, np.array([[float(m.altitude)] for _, m in states_msgs]), ("altitude",))
    setpoints: dict[str, Series] = {}
    for group, topic, axes in (
        ("orientation", TOPIC_ORIENTATION, ORIENTATION_AXES),
        ("position", TOPIC_POSITION, POSITION_AXES),
    ):
        series = _setpoint_series(_by_stamp(messages.get(topic, ())), axes)
        if series is not None:
            setpoints[group] = series
    follow = _by_stamp(messages.get(TOPIC_BOTTOM_FOLLOW, ()))
    clearance = None
    if follow:
        ft = np.array([s for s, _ in follow])
        clearance = Series(ft, np.array([[float(m.clearance)] for _, m in follow]), ("clearance",))
        setpoints["bottom_follow"] = Series(
            ft,
            np.array([[float(m.distance_setpoint), float(m.speed_setpoint)] for _, m in follow]),
            ("distance", "speed"),
        )
    commands = _by_stamp(messages.get(TOPIC_BODY_COMMAND, ()))
    demand = None
    if commands:
        demand = Series(
            np.array([s for s, _ in commands]),
            np.array([_wrench(m.wrench) for _, m in commands]),
            WRENCH_AXES,
        )
    end_time = max(
        (s for msgs in messages.values() for s, _ in _by_stamp(msgs)), default=float(t[-1])
    )
    return RunData(
        source=source,
        kind="bag",
        t=t,
        states=states,
        thrust=thrust,
        thrust_command=thrust_command,
        setpoints=setpoints,
        demand=demand,
        modes=_mode_changes(_by_stamp(messages.get(TOPIC_SUPERVISOR, ()))),
        sonars=_sonars(messages),
        altitude=altitude,
        clearance=clearance,
        end_time=float(end_time),
    )


def _wrench(w: Any) -> list[float]:
    f, m = w.force, w.torque
    return [float(f.x), float(f.y), float(f.z), float(m.x), float(m.y), float(m.z)]


def _by_stamp(msgs: Iterable[tuple[int, Any]]) -> list[tuple[float, Any]]:
    """(header stamp s, message), sorted by stamp (stable: recording order among equals)."""
    out = [(stamp_seconds(m.header) if hasattr(m, "header") else 1e-9 * ts, m) for ts, m in msgs]
    out.sort(key=lambda pair: pair[0])
    return out


def _vector_series(
    samples: Sequence[tuple[float, FloatArray]], names: tuple[str, ...]
) -> Series | None:
    """Samples of a variable-length float array; names from the first message that has them."""
    width = max((len(v) for _, v in samples), default=0)
    if width == 0:
        return None
    values = np.full((len(samples), width), np.nan)
    for i, (_, v) in enumerate(samples):
        values[i, : len(v)] = v
    if len(names) != width:
        names = tuple(f"thruster_{j}" for j in range(width))
    return Series(np.array([s for s, _ in samples]), values, names)


def _setpoint_series(msgs: Sequence[tuple[float, Any]], axes: tuple[str, ...]) -> Series | None:
    """A ControllerStatus's set point per axis name (NaN for an axis it does not control)."""
    if not msgs:
        return None
    values = np.full((len(msgs), len(axes)), np.nan)
    for i, (_, m) in enumerate(msgs):
        for axis, value in zip(m.active_axes, m.setpoint, strict=False):
            if str(axis) in axes:
                values[i, axes.index(str(axis))] = float(value)
    return Series(np.array([s for s, _ in msgs]), values, axes)


def _mode_changes(msgs: Sequence[tuple[float, Any]]) -> tuple[ModeChange, ...]:
    """The supervisor status's mode, one entry per change (the status is latched and repeats)."""
    out: list[ModeChange] = []
    for s, m in msgs:
        mode = str(m.mode)
        if out and out[-1].mode == mode:
            continue
        reason = str(m.last_fallback_reason) if out else ""
        # The reason belongs to this change only when the fallback happened now.
        if reason and not math.isclose(float(m.last_fallback_time), s, abs_tol=1.0):
            reason = ""
        out.append(ModeChange(t=s, mode=mode, reason=reason))
    return tuple(out)


def _sonars(messages: Mapping[str, Sequence[tuple[int, Any]]]) -> dict[str, Series]:
    out: dict[str, Series] = {}
    for side in ("/vehicle", "/surface"):
        for topic in sorted(messages):
            for kind in ("sonar", "sonar_ping"):
                prefix = f"{side}/{kind}/"
                if not topic.startswith(prefix):
                    continue
                name = topic[len(prefix) :]
                if name in out:
                    continue
                msgs = _by_stamp(messages[topic])
                if not msgs:
                    continue
                rows = [_sonar_row(m, kind) for _, m in msgs]
                out[name] = Series(np.array([s for s, _ in msgs]), np.array(rows), SONAR_CHANNELS)
    return out


def _sonar_row(m: Any, kind: str) -> tuple[float, float, float]:
    if kind == "sonar_ping":  # uv_msgs/SonarPing
        return float(m.range), float(bool(m.valid)), float(m.angle)
    # sensor_msgs/Range: +Inf (or outside [min, max]) is no echo; the angle is not carried.
    value = float(m.range)
    valid = math.isfinite(value) and float(m.min_range) <= value <= float(m.max_range)
    return value, float(valid), math.nan
