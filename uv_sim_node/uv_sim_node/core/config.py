"""Validated reading of fields from YAML-loaded mappings.

Every reader takes the dotted ``field`` path so that an error names exactly what is wrong, and
the ``source`` (file name) so the user knows where. Readers return plain Python/numpy values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uv_sim_node.core.errors import MISSING, ConfigError
from uv_sim_node.core.types import FloatArray

# libyaml's loader when PyYAML was built with it (10x faster on a vehicle file; same results).
_SAFE_LOADER: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def load_yaml_mapping(path: Path, *, what: str) -> dict[str, Any]:
    """Read a YAML file that must hold a mapping.

    Args:
        path: the file.
        what: what kind of file it is, for the error message ("vehicle file").

    Raises:
        ConfigError: unreadable file, bad YAML, or not a mapping.
    """
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(what, f"cannot read {path}: {exc.strerror}", MISSING) from None
    except UnicodeDecodeError:
        raise ConfigError(what, f"{path} is not UTF-8 text", MISSING) from None
    try:
        data = yaml.load(text, Loader=_SAFE_LOADER)  # a safe loader: plain data only
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(what, f"{path} is not valid YAML{at}", MISSING) from None
    except (ValueError, RecursionError) as exc:
        # The constructors raise these, not YAMLError: an integer of more than 4300 digits
        # (Python's int-to-str limit), a timestamp such as 2001-13-45; a nesting deeper than
        # the recursion limit without libyaml (which refuses more than 1000 levels itself).
        why = str(exc).split(":")[0] or type(exc).__name__
        raise ConfigError(what, f"{path} is not valid YAML ({why})", MISSING) from None
    if not isinstance(data, dict):
        raise ConfigError(what, f"{path} must hold a mapping of fields", type(data).__name__)
    return data


def reject_unknown(
    data: Mapping[str, Any], allowed: Sequence[str], field: str, source: str
) -> None:
    """Refuse keys that are not in ``allowed`` (a typo must not be silently ignored)."""
    for key in data:
        if key not in allowed:
            # An empty key, or one with spaces or a newline, quoted: the message must show it.
            plain = isinstance(key, str) and key.isprintable() and key.strip() == key != ""
            shown = key if plain else repr(key)
            name = f"{field}.{shown}" if field else shown
            raise ConfigError(
                name, f"unknown field; allowed: {', '.join(allowed)}", MISSING, source=source
            )


def get_mapping(
    data: Mapping[str, Any], key: str, field: str, source: str, *, default: Any = MISSING
) -> dict[str, Any]:
    """Read a nested mapping ``data[key]``; ``default`` if absent (an error when no default)."""
    name = f"{field}.{key}" if field else key
    if key not in data or data[key] is None:
        if default is MISSING:
            raise ConfigError(name, "is required", MISSING, source=source)
        return dict(default)
    value = data[key]
    if not isinstance(value, dict):
        raise ConfigError(name, "must be a mapping", value, source=source)
    return value


def to_float(
    value: Any,
    field: str,
    source: str,
    *,
    minimum: float | None = None,
    strict_minimum: bool = False,
    maximum: float | None = None,
) -> float:
    """Convert to a finite float and check the bounds.

    Args:
        value: the YAML value (or parameter); a bool is not a number here.
        field: its dotted path, for the error.
        source: the file or parameter set it came from, for the error.
        minimum: lower bound; with ``strict_minimum`` the value must be greater than it.
        strict_minimum: the value must be greater than ``minimum``, not only equal.
        maximum: inclusive upper bound.

    Raises:
        ConfigError: not a number, not finite, or out of the bounds.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ConfigError(field, "must be a number", value, source=source)
    try:
        out = float(value)
    except OverflowError:  # an integer beyond float64 (YAML ints are unbounded)
        raise ConfigError(field, "must be finite", value, source=source) from None
    if not math.isfinite(out):
        raise ConfigError(field, "must be finite", value, source=source)
    if minimum is not None:
        if strict_minimum and out <= minimum:
            raise ConfigError(field, f"must be > {minimum:g}", value, source=source)
        if not strict_minimum and out < minimum:
            raise ConfigError(field, f"must be >= {minimum:g}", value, source=source)
    if maximum is not None and out > maximum:
        raise ConfigError(field, f"must be <= {maximum:g}", value, source=source)
    return out


def get_float(
    data: Mapping[str, Any],
    key: str,
    field: str,
    source: str,
    *,
    default: Any = MISSING,
    minimum: float | None = None,
    strict_minimum: bool = False,
    maximum: float | None = None,
) -> float:
    """Read ``data[key]`` as a bounded finite float (``default`` if absent and given)."""
    name = f"{field}.{key}" if field else key
    if key not in data:
        if default is MISSING:
            raise ConfigError(name, "is required", MISSING, source=source)
        return float(default)
    return to_float(
        data[key], name, source, minimum=minimum, strict_minimum=strict_minimum, maximum=maximum
    )


def get_int(
    data: Mapping[str, Any],
    key: str,
    field: str,
    source: str,
    *,
    default: Any = MISSING,
    minimum: int | None = None,
) -> int:
    """Read ``data[key]`` as an integer, optionally >= ``minimum`` (``default`` if absent).

    Booleans and floats are refused, also integral ones such as ``3.0``: a count or a seed
    written as a float is more likely a mistake than a choice.

    Raises:
        ConfigError: absent without a default, not an integer, or below ``minimum``.
    """
    name = f"{field}.{key}" if field else key
    if key not in data:
        if default is MISSING:
            raise ConfigError(name, "is required", MISSING, source=source)
        return int(default)
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ConfigError(name, "must be an integer", value, source=source)
    if minimum is not None and value < minimum:
        raise ConfigError(name, f"must be >= {minimum}", value, source=source)
    return int(value)


def to_vector(value: Any, field: str, source: str, length: int | None = None) -> FloatArray:
    """Convert a list of numbers to a finite float array of the given length."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ConfigError(field, "must be a list of numbers", value, source=source)
    if length is not None and len(value) != length:
        raise ConfigError(field, f"must have {length} numbers", value, source=source)
    return np.array(
        [to_float(v, f"{field}[{i}]", source) for i, v in enumerate(value)], dtype=np.float64
    )


def get_vector(
    data: Mapping[str, Any],
    key: str,
    field: str,
    source: str,
    length: int,
    *,
    default: Any = MISSING,
) -> FloatArray:
    """Read ``data[key]`` as a finite float vector of ``length`` (``default`` if absent)."""
    name = f"{field}.{key}" if field else key
    if key not in data:
        if default is MISSING:
            raise ConfigError(name, "is required", MISSING, source=source)
        return np.array(default, dtype=np.float64)
    return to_vector(data[key], name, source, length)


def get_str(
    data: Mapping[str, Any],
    key: str,
    field: str,
    source: str,
    *,
    default: Any = MISSING,
    choices: Sequence[str] | None = None,
) -> str:
    """Read ``data[key]`` as a string, optionally one of ``choices``."""
    name = f"{field}.{key}" if field else key
    if key not in data:
        if default is MISSING:
            raise ConfigError(name, "is required", MISSING, source=source)
        return str(default)
    value = data[key]
    if not isinstance(value, str):
        raise ConfigError(name, "must be a string", value, source=source)
    if choices is not None and value not in choices:
        raise ConfigError(name, f"must be one of {', '.join(choices)}", value, source=source)
    return value
