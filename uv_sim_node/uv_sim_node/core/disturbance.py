"""External wrenches over time: piecewise-constant schedules such as a manipulator's reaction.

A schedule is a list of rows ``[t, X, Y, Z, K, M, N]`` (s; N; N m), sorted by strictly
increasing t, the first t >= 0. Each row's wrench holds from its t until the next row's t; the
last one holds for ever; before the first row the wrench is zero. An empty schedule is zero at
all times. The wrench is about the body origin and expressed either in body FRD or in NED axes
(``frame``); ``at_body`` gives it in body axes in both cases.

References: report ch. 4.5 and Fig. 4.7 (disturbance rejection: the manipulator's reaction on
the body, the MDL6 program's "length of the dist, amp"), ch. 3 (tau on p. 31); DESIGN §3.
"""

from __future__ import annotations

import bisect
import dataclasses
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from uv_sim_node.core.config import get_str, reject_unknown, to_float
from uv_sim_node.core.errors import MISSING, ConfigError
from uv_sim_node.core.types import FloatArray

Wrench = tuple[float, float, float, float, float, float]
"""[X, Y, Z, K, M, N]: force (N) and moment about the body origin (N m)."""

_ROW_LENGTH = 7


class WrenchFrame(Enum):
    """The axes a schedule's wrenches are expressed in."""

    BODY = "body"
    NED = "ned"


@dataclass(frozen=True)
class WrenchSchedule:
    """A piecewise-constant wrench over time.

    Args:
        times: s, strictly increasing, the first >= 0 (empty: zero at all times).
        wrenches: one [X, Y, Z, K, M, N] per time (N, N m), held until the next time.
        frame: the axes of the wrenches (body FRD or NED), about the body origin.

    Raises:
        ConfigError: unsorted or negative times, non-finite values, or mismatched lengths.
    """

    times: tuple[float, ...] = ()
    wrenches: tuple[Wrench, ...] = ()
    frame: WrenchFrame = WrenchFrame.BODY
    _t: list[float] = dataclasses.field(init=False, repr=False, compare=False)
    _w: FloatArray = dataclasses.field(init=False, repr=False, compare=False)
    _t_array: FloatArray = dataclasses.field(init=False, repr=False, compare=False)
    _zero: bool = dataclasses.field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.times) != len(self.wrenches):
            raise ConfigError(
                "wrenches", f"must have one wrench per time ({len(self.times)})", len(self.wrenches)
            )
        t = [float(v) for v in self.times]
        if t and t[0] < 0.0:
            raise ConfigError("times[0]", "the first time must be >= 0 s", t[0])
        if any(b <= a for a, b in itertools.pairwise(t)) or not all(map(math.isfinite, t)):
            raise ConfigError("times", "must be finite and strictly increasing (s)", t)
        w = np.zeros((len(t) + 1, 6), dtype=np.float64)  # row 0: the zero before the first
        if t:
            w[1:] = np.array(self.wrenches, dtype=np.float64).reshape(len(t), 6)
        if not np.all(np.isfinite(w)):
            i = int(np.flatnonzero(~np.isfinite(w).all(axis=1))[0]) - 1  # w's row 0 is the zero
            raise ConfigError(f"wrenches[{i}]", "must be finite (N, N m)", self.wrenches[i])
        w.setflags(write=False)
        object.__setattr__(self, "_t", t)  # frozen: derived lookup tables, set once
        object.__setattr__(self, "_w", w)
        t_array = np.array(t, dtype=np.float64)  # per_step's search table
        t_array.setflags(write=False)
        object.__setattr__(self, "_t_array", t_array)
        object.__setattr__(self, "_zero", not bool(np.any(w)))

    @classmethod
    def from_rows(
        cls, rows: Sequence[Sequence[float]], frame: WrenchFrame = WrenchFrame.BODY
    ) -> WrenchSchedule:
        """Build from rows [t, X, Y, Z, K, M, N]."""
        times = tuple(float(r[0]) for r in rows)
        wrenches = tuple(_wrench(r[1:]) for r in rows)
        return cls(times, wrenches, frame)

    @property
    def is_zero(self) -> bool:
        """True when the wrench is zero at all times."""
        return self._zero

    def at(self, t: float) -> FloatArray:
        """The wrench at time t.

        Args:
            t: s.

        Returns:
            (6,) [X, Y, Z, K, M, N] in the schedule's frame (N, N m); zero before the first row.
        """
        row: FloatArray = self._w[bisect.bisect_right(self._t, t)]
        return row.copy()

    def per_step(self, n: int, dt: float, start: int = 0) -> FloatArray:
        """The wrench at t_k = k dt for k = start..start+n-1, all at once.

        Args:
            n: >= 0, number of steps.
            dt: s, > 0.
            start: >= 0, index of the first step (so that a run in chunks costs O(n) each).

        Returns:
            (n, 6), row i equal to ``at((start + i) * dt)``.

        Raises:
            ConfigError: ``n`` or ``start`` < 0, or ``dt`` not finite and > 0.
        """
        for name, value in (("n", n), ("start", start)):
            if value < 0:
                raise ConfigError(name, "must be >= 0", value)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ConfigError("dt", "must be finite and > 0 s", dt)
        t_k = np.arange(start, start + n, dtype=np.float64) * dt
        index = np.searchsorted(self._t_array, t_k, side="right")
        return self._w[index]

    def at_body(self, t: float, euler: FloatArray) -> FloatArray:
        """The wrench at time t in body FRD axes (rotated from NED if the frame is NED).

        Args:
            t: s.
            euler: (3,) rad, attitude [phi, theta, psi] (zyx); unused for a body schedule.

        Returns:
            (6,) [X, Y, Z, K, M, N], body FRD, about the body origin.
        """
        w = self.at(t)
        if self.frame is WrenchFrame.BODY:
            return w
        # Imported here: kinematics compiles with numba, which reading a scenario (every node
        # does) should not have to load (~0.45 s of a node's start).
        from uv_sim_node.core.kinematics import rotation_matrix  # noqa: PLC0415

        r_t = rotation_matrix(euler).T  # NED -> body for both the force and the moment
        return np.concatenate([r_t @ w[:3], r_t @ w[3:]])


def _wrench(values: Sequence[float]) -> Wrench:
    v = [float(x) for x in values]
    if len(v) != 6:
        raise ConfigError("wrench", "must be [X, Y, Z, K, M, N] (6 numbers)", v)
    return (v[0], v[1], v[2], v[3], v[4], v[5])


def manipulator_pulse(
    start: float, duration: float, wrench: Sequence[float], *, frame: WrenchFrame = WrenchFrame.BODY
) -> WrenchSchedule:
    """A rectangular pulse: ``wrench`` from ``start`` for ``duration``, zero before and after.

    The report's disturbance-rejection run (Fig. 4.7) applies the manipulator arm's reaction
    as such a pulse; its MDL6 program asks for "the length of the dist, amp".

    Args:
        start: s, >= 0.
        duration: s, > 0.
        wrench: [X, Y, Z, K, M, N] (N, N m) during the pulse.
        frame: the axes of ``wrench``.

    Returns:
        The two-row schedule.

    Raises:
        ConfigError: ``start`` < 0, ``duration`` not > 0 (or not finite), not 6 components.

    References: report ch. 4.5, Fig. 4.7.
    """
    if not (math.isfinite(start) and start >= 0.0):
        raise ConfigError("start", "must be finite and >= 0 s", start)
    if not (math.isfinite(duration) and duration > 0.0):
        raise ConfigError("duration", "must be finite and > 0 s", duration)
    return WrenchSchedule((start, start + duration), (_wrench(wrench), (0.0,) * 6), frame)


def wrench_schedule_from_rows(rows: Any, field: str, source: str) -> WrenchSchedule:
    """Read a scenario wrench schedule.

    Two forms: a list of rows ``[[t, X, Y, Z, K, M, N], ...]`` (body frame), or a mapping
    ``{frame: body | ned, rows: [...]}``. An empty list (or None) is the zero schedule.

    Args:
        rows: the YAML value.
        field: its dotted path (``inputs.disturbance``), for error messages.
        source: the file it came from.

    Raises:
        ConfigError: bad form, a row of the wrong length, a non-number or non-finite value,
            a negative first time, or times not strictly increasing; naming ``field[i]``.
    """
    frame = WrenchFrame.BODY
    if rows is None:
        return WrenchSchedule()
    if isinstance(rows, Mapping):
        reject_unknown(rows, ("frame", "rows"), field, source)
        frame = WrenchFrame(
            get_str(
                rows, "frame", field, source, default="body", choices=[f.value for f in WrenchFrame]
            )
        )
        if "rows" not in rows:
            raise ConfigError(f"{field}.rows", "is required", MISSING, source=source)
        field = f"{field}.rows"
        rows = rows["rows"] if rows["rows"] is not None else []
    if isinstance(rows, (str, bytes)) or not isinstance(rows, Sequence):
        raise ConfigError(
            field, "must be a list of [t, X, Y, Z, K, M, N] rows", rows, source=source
        )
    times: list[float] = []
    wrenches: list[Wrench] = []
    for i, row in enumerate(rows):
        name = f"{field}[{i}]"
        if (
            isinstance(row, (str, bytes))
            or not isinstance(row, Sequence)
            or len(row) != _ROW_LENGTH
        ):
            raise ConfigError(name, "must be [t, X, Y, Z, K, M, N] (s, N, N m)", row, source=source)
        values = [to_float(v, f"{name}[{j}]", source) for j, v in enumerate(row)]
        if i == 0 and values[0] < 0.0:
            raise ConfigError(f"{name}[0]", "the first time must be >= 0 s", row[0], source=source)
        if times and values[0] <= times[-1]:
            raise ConfigError(
                f"{name}[0]",
                f"times must increase strictly (previous {times[-1]:g} s)",
                row[0],
                source=source,
            )
        times.append(values[0])
        wrenches.append(_wrench(values[1:]))
    return WrenchSchedule(tuple(times), tuple(wrenches), frame)
