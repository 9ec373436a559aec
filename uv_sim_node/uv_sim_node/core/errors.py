"""Error classes of the simulator cores.

Every error a user can cause with a file, a parameter or an argument of a public core function
is a :class:`ConfigError` that names the field and the offending value; the command-line shells
turn it into one line and exit code 2. Every other error class of both packages' cores derives
from :class:`UvError` too (``DesignError``, ``AllocationError``, ``TangError``, ...), and from
``ValueError`` when it reports a bad input, so one ``except UvError`` in a shell catches them.
"""

from __future__ import annotations

from typing import Any


class UvError(Exception):
    """Base class of all errors raised by the uv cores."""


class ConfigError(UvError, ValueError):
    """A vehicle, terrain or scenario file, a parameter or a function's argument is bad.

    Args:
        field: dotted path of the field, e.g. ``thrusters[1].time_constant``.
        problem: what is wrong, e.g. ``must be > 0``.
        value: the offending value (omitted from the message when ``_MISSING``).
        source: the file or parameter set the field came from, if known.
    """

    def __init__(self, field: str, problem: str, value: Any = None, *, source: str = "") -> None:
        # A field named after a file's key may hold a newline or a control character: quoted,
        # so that the message stays one line.
        self.field = field if field.isprintable() else repr(field)
        self.problem = problem
        self.value = value
        self.source = source
        where = f"{source}: " if source else ""
        shown = "" if value is _MISSING else f" (got {value!r})"
        super().__init__(f"{where}{self.field}: {problem}{shown}")


class ModelError(UvError):
    """The model cannot be evaluated at this state (e.g. pitch at +-90 deg makes T singular)."""


class _Missing:
    def __repr__(self) -> str:
        return "<missing>"


_MISSING: Any = _Missing()
MISSING: Any = _MISSING
