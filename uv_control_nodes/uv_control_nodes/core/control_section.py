"""Readers of the fields every controller mode's ``control`` section shares.

The modes (``orientation`` and ``position`` in :mod:`~uv_control_nodes.core.closed_loop`,
``bottom_follow`` and ``alvin_autopilot`` in their own modules) each validate their whole
section; the fields they have in common are read here, so that a field means the same and is
refused with the same one-line :class:`~uv_sim_node.core.errors.ConfigError` in every mode:

* ``sample_time`` (s, at least :data:`~uv_control_nodes.core.design.MIN_SAMPLE_TIME`):
  :func:`sample_time`;
* a pole group ``{wn, zeta, p3, observer_speedup}``: :func:`pole_spec`;
* a boolean such as ``redesign``: :func:`flag`;
* ``noise: {euler_deg, rates_deg_s}`` (standard deviations): :func:`sensor_noise`;
* ``setpoints: [[t, ...], ...]`` (times from 0, increasing strictly): :func:`setpoint_rows`.

No rclpy: pure Python.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import Any

import numpy as np

from uv_control_nodes.core.design import MIN_SAMPLE_TIME, PoleSpec
from uv_sim_node.core.config import get_float, get_mapping, reject_unknown, to_float
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.types import FloatArray

__all__ = [
    "POLE_KEYS",
    "check_sample_time",
    "flag",
    "pole_spec",
    "pole_values",
    "sample_time",
    "sensor_noise",
    "setpoint_rows",
]

SECTION = "control"
POLE_KEYS = ("wn", "zeta", "p3", "observer_speedup")
"""The fields of a pole group, in the order of :class:`~uv_control_nodes.core.design.PoleSpec`."""

RowValues = Callable[[Sequence[Any], str], Sequence[float]]
"""Reads one set point row (its length already checked) given its field name
(``control.setpoints[i]``); returns the row's values in SI, the time left out."""


def check_sample_time(value: float, source: str = "") -> float:
    """``value`` itself when it is at least 30 ms (the report's SMALL SAMPLE TIME rule).

    Raises:
        ConfigError: ``control.sample_time: must be >= 0.03 s (SMALL SAMPLE TIME, the
            report's rule) (got ...)``.
    """
    if value < MIN_SAMPLE_TIME:
        raise ConfigError(
            f"{SECTION}.sample_time",
            f"must be >= {MIN_SAMPLE_TIME} s (SMALL SAMPLE TIME, the report's rule)",
            value,
            source=source,
        )
    return value


def sample_time(
    data: Mapping[str, Any], default: float, source: str = "", *, positive: bool = False
) -> float:
    """``control.sample_time`` (s; ``default`` when absent), at least 30 ms.

    Args:
        data: the ``control`` section.
        default: s, the mode's default.
        source: the file, for the message.
        positive: refuse a value <= 0 first with the number reader's ``must be > 0`` (the
            bottom follower's reading); otherwise any number below 30 ms gets the SMALL SAMPLE
            TIME message.

    Raises:
        ConfigError: not a number, or below 30 ms (see :func:`check_sample_time`).
    """
    if positive:
        value = get_float(
            data, "sample_time", SECTION, source, default=default, minimum=0.0, strict_minimum=True
        )
    else:
        value = get_float(data, "sample_time", SECTION, source, default=default)
    return check_sample_time(value, source)


def pole_values(
    group: Mapping[str, Any], defaults: PoleSpec, field: str, source: str = ""
) -> dict[str, float]:
    """The ``{wn, zeta, p3, observer_speedup}`` of a pole group, each > 0.

    Args:
        group: the group's mapping.
        defaults: the values of the fields absent.
        field: the group's dotted name, for the messages (``control.poles.x``).
        source: the file, for the message.

    Returns:
        The four values by name, the keyword arguments of a
        :class:`~uv_control_nodes.core.design.PoleSpec`.

    Raises:
        ConfigError: an unknown key, or a value that is not a number > 0.
    """
    reject_unknown(group, POLE_KEYS, field, source)
    return {
        name: get_float(
            group,
            name,
            field,
            source,
            default=getattr(defaults, name),
            minimum=0.0,
            strict_minimum=True,
        )
        for name in POLE_KEYS
    }


def pole_spec(data: Mapping[str, Any], key: str, default: PoleSpec, source: str = "") -> PoleSpec:
    """The pole group ``control.poles.<key>`` (``default`` for the fields absent).

    Args:
        data: the ``control.poles`` mapping.
        key: the group (``horizontal``, ``x``, ...).
        default: the group's defaults.
        source: the file, for the message.

    Raises:
        ConfigError: the group is not a mapping, has an unknown key or a value not > 0.
    """
    group = get_mapping(data, key, f"{SECTION}.poles", source, default={})
    return PoleSpec(**pole_values(group, default, f"{SECTION}.poles.{key}", source))


def flag(data: Mapping[str, Any], key: str, default: bool, source: str = "") -> bool:
    """The boolean ``control.<key>`` (``default`` when absent).

    Raises:
        ConfigError: ``control.<key>: must be true or false (got ...)`` for anything but a
            YAML boolean (``1`` and ``"yes"`` are refused).
    """
    value = data.get(key, default)
    if not isinstance(value, bool):
        raise ConfigError(f"{SECTION}.{key}", "must be true or false", value, source=source)
    return value


def sensor_noise(data: Mapping[str, Any], source: str = "") -> tuple[float, float]:
    """``control.noise``: the sensors' noise standard deviations, in radians.

    ``noise: {euler_deg: 0.0, rates_deg_s: 0.0}`` (deg and deg/s, each >= 0, default 0).

    Returns:
        (attitude noise rad, rate noise rad/s).

    Raises:
        ConfigError: ``noise`` not a mapping, an unknown key or a negative value.
    """
    field = f"{SECTION}.noise"
    noise = get_mapping(data, "noise", SECTION, source, default={})
    reject_unknown(noise, ("euler_deg", "rates_deg_s"), field, source)
    euler = get_float(noise, "euler_deg", field, source, default=0.0, minimum=0.0)
    rates = get_float(noise, "rates_deg_s", field, source, default=0.0, minimum=0.0)
    return math.radians(euler), math.radians(rates)


def setpoint_rows(
    rows: Any,
    widths: Collection[int],
    columns: int,
    values: RowValues,
    source: str = "",
    *,
    list_words: str,
    row_words: str,
) -> tuple[FloatArray, FloatArray]:
    """``control.setpoints``: rows ``[t, ...]``, each held from t to the next row's t.

    The rows are read in order, each whole (its time, then its values) before the next, so
    the first bad field of the list is the one named.

    Args:
        rows: the section's ``setpoints`` (None or absent: no rows).
        widths: the row lengths accepted, the time included (``(4,)``, ``(3, 5)``).
        columns: how many values ``values`` returns a row (the values' width).
        values: reads a row's values (see :data:`RowValues`).
        source: the file, for the message.
        list_words: the row named in the message for a list that is not a list:
            ``must be a list of [<list_words>] rows``.
        row_words: what a row of the wrong shape is told: ``must be <row_words>``.

    Returns:
        (times (k,) s, values (k, columns)).

    Raises:
        ConfigError: the list or a row of the wrong shape, a time < 0 or not after the
            previous one (``control.setpoints[1][0]: times must increase strictly (previous
            2 s) (got 1.0)``), or what ``values`` refuses.
    """
    field = f"{SECTION}.setpoints"
    if rows is None:
        rows = []
    if isinstance(rows, (str, bytes)) or not isinstance(rows, (list, tuple)):
        raise ConfigError(field, f"must be a list of [{list_words}] rows", rows, source=source)
    times: list[float] = []
    table: list[list[float]] = []
    for i, row in enumerate(rows):
        name = f"{field}[{i}]"
        if isinstance(row, (str, bytes)) or not isinstance(row, (list, tuple)):
            raise ConfigError(name, f"must be {row_words}", row, source=source)
        if len(row) not in widths:
            raise ConfigError(name, f"must be {row_words}", row, source=source)
        t = to_float(row[0], f"{name}[0]", source, minimum=0.0)
        if times and t <= times[-1]:
            raise ConfigError(
                f"{name}[0]",
                f"times must increase strictly (previous {times[-1]:g} s)",
                row[0],
                source=source,
            )
        v = [float(x) for x in values(row, name)]
        times.append(t)
        table.append(v)
    return np.array(times, dtype=float), np.array(table, dtype=float).reshape(-1, columns)
