"""Strategies and checks shared by the fuzz tests: junk values, mutations of a valid file's
tree, and the invariant every loader must keep (load, or a named project error)."""

from __future__ import annotations

import copy
import dataclasses
import math
import os
from collections.abc import Callable, Mapping
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from hypothesis import settings
from hypothesis import strategies as st

from uv_sim_node.core.errors import ConfigError, UvError

DEEP = os.environ.get("HYPOTHESIS_PROFILE", "ci") == "deep"


def budget(examples: int) -> settings:
    """This test's ``max_examples``: half of ``examples`` in the ``ci`` profile (CI's 20 minutes
    are nearly full), 20 times ``examples`` in ``deep``."""
    return settings(max_examples=examples * 20 if DEEP else max(10, examples // 2))


SPECIAL_NUMBERS: list[Any] = [
    math.nan,
    math.inf,
    -math.inf,
    1e30,
    -1e30,
    1e308,
    -1e308,
    5e-324,
    -0.0,
    0.0,
    -1.0,
    -1e-9,
    1e-300,
    2**31,
    2**32,
    2**63,
    2**64,
    -(2**63) - 1,
    10**400,
    -(10**400),
]
"""NaN, infinities, float64's extremes, the integer types' edges, integers no float holds."""

SPECIAL_TEXT = ["", " ", "nan", ".inf", "1e30", "true", "~", "null", "rcv150", "flat", "\t", "é"]


def numbers() -> st.SearchStrategy[Any]:
    """Any number a YAML file can hold, the awkward ones often."""
    return st.one_of(
        st.sampled_from(SPECIAL_NUMBERS),
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(),
    )


def scalars() -> st.SearchStrategy[Any]:
    """A YAML scalar: a number, a bool, null or a string."""
    return st.one_of(
        numbers(),
        st.booleans(),
        st.none(),
        st.sampled_from(SPECIAL_TEXT),
        st.text(max_size=8),
    )


def keys() -> st.SearchStrategy[Any]:
    """A mapping key: a short string most of the time, else an int, a bool or null."""
    return st.one_of(st.text(max_size=6), st.integers(-3, 3), st.booleans(), st.none())


def junk() -> st.SearchStrategy[Any]:
    """Any YAML value: scalars, lists and mappings of them, nested a few levels."""
    return st.recursive(
        scalars(),
        lambda inner: st.one_of(
            st.lists(inner, max_size=4), st.dictionaries(keys(), inner, max_size=3)
        ),
        max_leaves=10,
    )


@st.composite
def deep_nesting(draw: st.DrawFn) -> Any:
    """A list or a mapping nested up to 100 levels (deeper: ``deep_text``)."""
    depth = draw(st.integers(1, 100))
    leaf = draw(scalars())
    kind = draw(st.sampled_from(["list", "dict"]))
    out: Any = leaf
    for _ in range(depth):
        out = [out] if kind == "list" else {"k": out}
    return out


def values() -> st.SearchStrategy[Any]:
    """What a mutation writes in place of a field."""
    return st.one_of(scalars(), junk(), deep_nesting())


Path_ = tuple[Any, ...]


def _paths(node: Any, prefix: Path_ = ()) -> list[Path_]:
    """Every path (keys and indices) into a tree of dicts and lists, the root excluded."""
    out: list[Path_] = []
    if isinstance(node, dict):
        items: list[tuple[Any, Any]] = list(node.items())
    elif isinstance(node, list):
        items = list(enumerate(node))
    else:
        return out
    for key, child in items:
        out.append((*prefix, key))
        out.extend(_paths(child, (*prefix, key)))
    return out


def _parent(tree: Any, path: Path_) -> Any:
    node = tree
    for key in path[:-1]:
        node = node[key]
    return node


UNKNOWN_KEYS = ["colour", "Mass", "mass ", "thruster", "extra", "", "name\n", 0, None]


@st.composite
def mutated(draw: st.DrawFn, trees: Mapping[str, Any], max_mutations: int = 3) -> Any:
    """One of ``trees`` (valid files, parsed) with 1 to ``max_mutations`` fields mutated.

    A mutation picks a field anywhere in the tree and replaces it with junk (NaN, Inf, 1e30,
    huge integers, wrong types, nested junk), negates or scales a number, deletes it, empties
    it, makes a list too short or too long, or adds an unknown key beside it.
    """
    name = draw(st.sampled_from(sorted(trees)))
    tree = copy.deepcopy(trees[name])
    for _ in range(draw(st.integers(1, max_mutations))):
        paths = _paths(tree)
        op = draw(
            st.sampled_from(
                ["replace", "number", "number", "delete", "empty", "length", "unknown", "wrap"]
            )
        )
        if not paths:
            tree[draw(st.sampled_from(UNKNOWN_KEYS))] = draw(values())
            continue
        path = paths[draw(st.integers(0, len(paths) - 1))]
        parent = _parent(tree, path)
        key = path[-1]
        old = parent[key]
        if op == "replace":
            parent[key] = draw(values())
        elif op == "number":
            if isinstance(old, (int, float)) and not isinstance(old, bool):
                how = draw(st.sampled_from(["neg", "big", "tiny", "special"]))
                if how == "neg":
                    parent[key] = -old if old else -1.0
                elif how == "big":
                    parent[key] = old * 10**30 if isinstance(old, int) else old * 1e30 or 1e30
                elif how == "tiny":
                    parent[key] = old * 1e-30 if isinstance(old, float) else old
                else:
                    parent[key] = draw(st.sampled_from(SPECIAL_NUMBERS))
            else:
                parent[key] = draw(numbers())
        elif op == "delete":
            del parent[key]
        elif op == "empty":
            parent[key] = draw(st.sampled_from([[], {}, "", None]))
        elif op == "length":
            if isinstance(old, list) and old and draw(st.booleans()):
                parent[key] = old[: draw(st.integers(0, len(old) - 1))]
            elif isinstance(old, list):
                parent[key] = old + draw(st.lists(scalars(), min_size=1, max_size=3))
            else:
                parent[key] = [old] * draw(st.integers(0, 7))
        elif op == "unknown":
            target = parent if isinstance(parent, dict) else tree
            target[draw(st.sampled_from(UNKNOWN_KEYS))] = draw(values())
        else:  # wrap
            parent[key] = draw(st.sampled_from([[old], {"value": old}]))
    return tree


def dump(tree: Any) -> str:
    """The tree as a YAML file's text."""
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml's: 10x faster
    return yaml.dump(tree, Dumper=dumper, sort_keys=False, allow_unicode=True, width=1000)


@st.composite
def corrupted_bytes(draw: st.DrawFn, texts: Mapping[str, str]) -> bytes:
    """A valid file's bytes with a few bytes inserted, overwritten or cut (non-UTF-8 often)."""
    raw = bytearray(texts[draw(st.sampled_from(sorted(texts)))].encode("utf-8"))
    for _ in range(draw(st.integers(1, 3))):
        at = draw(st.integers(0, len(raw)))
        junk_bytes = draw(
            st.one_of(
                st.binary(min_size=1, max_size=6),
                st.sampled_from(
                    [b"\xff", b"\xc3", b"\x00", b"\xed\xa0\x80", b"\t", b": [", b"&a *a"]
                ),
            )
        )
        how = draw(st.sampled_from(["insert", "overwrite", "cut"]))
        if how == "insert":
            raw[at:at] = junk_bytes
        elif how == "overwrite":
            raw[at : at + len(junk_bytes)] = junk_bytes
        else:
            del raw[at : at + draw(st.integers(1, 40))]
    return bytes(raw)


@st.composite
def deep_text(draw: st.DrawFn) -> str:
    """A mapping whose value is nested 1 to 5000 levels deep, as flow or block YAML."""
    depth = draw(st.integers(1, 5000))
    key = draw(st.sampled_from(["mass", "points", "duration", "axes", "vary"]))
    style = draw(st.sampled_from(["flow_list", "flow_map", "block_map"]))
    if style == "flow_list":
        return f"{key}: " + "[" * depth + "1" + "]" * depth + "\n"
    if style == "flow_map":
        return f"{key}: " + "{a: " * depth + "1" + "}" * depth + "\n"
    return (
        f"{key}:\n"
        + "".join(" " * (i + 1) + "a:\n" for i in range(depth))
        + " " * (depth + 1)
        + "1\n"
    )


def not_a_mapping() -> st.SearchStrategy[str]:
    """YAML text whose document is not a mapping (or is no valid YAML at all)."""
    return st.one_of(
        st.lists(junk(), max_size=3).map(dump),
        scalars().map(dump),
        st.sampled_from(
            [
                "",
                "---\n",
                "- a\n- b\n",
                "[",
                "{",
                ": x",
                "--- 1\n--- 2\n",
                "!!python/object:os.system {}\n",
                "a: &x [*x]\n",
                "\ufeff",
                "%YAML 9.9\n---\n{}",
            ]
        ),
    )


def check_error(exc: BaseException) -> None:
    """The project's error, one line, naming its field (a ConfigError's ``field`` is in it)."""
    assert isinstance(exc, UvError), f"{type(exc).__name__} escaped: {exc}"
    message = str(exc)
    assert message
    assert "\n" not in message, f"not one line: {message!r}"
    if isinstance(exc, ConfigError):
        assert exc.field, f"no field named: {message}"
        assert exc.field in message, f"field {exc.field!r} not in {message!r}"


def load_or_error(load: Callable[[], Any]) -> Any:
    """``load()``'s result, or None after checking that it raised a named project error."""
    try:
        return load()
    except UvError as exc:
        check_error(exc)
        return None


def assert_finite(
    value: Any, where: str = "result", *, allow_inf: frozenset[str] = frozenset()
) -> None:
    """Every number in a loaded object (dataclasses, arrays, containers) is finite.

    ``allow_inf`` names attributes that may hold +-inf on purpose (an unlimited bit rate).
    """
    if isinstance(value, bool) or value is None or isinstance(value, (str, Enum, Path)):
        return
    if isinstance(value, (int, np.integer)):
        return
    if isinstance(value, (float, np.floating)):
        assert not math.isnan(value), f"{where} is NaN"
        if where.rsplit(".", 1)[-1] not in allow_inf:
            assert math.isfinite(value), f"{where} = {value!r}"
        return
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f":
            assert np.isfinite(value).all(), f"{where} has non-finite values: {value}"
        return
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            assert_finite(getattr(value, f.name), f"{where}.{f.name}", allow_inf=allow_inf)
        return
    if isinstance(value, Mapping):
        for k, v in value.items():
            assert_finite(v, f"{where}[{k!r}]", allow_inf=allow_inf)
        return
    if isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            assert_finite(v, f"{where}[{i}]", allow_inf=allow_inf)
