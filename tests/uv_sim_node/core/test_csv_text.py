"""Tests of the compiled CSV formatter against Python's own ``f"{v:.9g}"`` and ``csv.writer``."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uv_sim_node.core.batch import CSV_COLUMNS, BatchResult, run_open_loop, write_csv
from uv_sim_node.core.csv_text import format_rows
from uv_sim_node.core.scenario import load_scenario, scenario_from_mapping


def _python(table: np.ndarray) -> bytes:
    """The reference: csv.writer of Python's formatting, as write_csv did before."""
    stream = io.StringIO(newline="")
    csv.writer(stream).writerows([f"{v:.9g}" for v in row] for row in table)
    return stream.getvalue().encode("utf-8")


def _old_write_csv(result: BatchResult, path: Path) -> None:
    """write_csv as it was before the compiled formatter (the byte-for-byte reference)."""
    with path.open("w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow([*CSV_COLUMNS, *result.columns])
        extra = [np.asarray(v, dtype=np.float64) for v in result.columns.values()]
        table = np.column_stack([result.t, result.states, *extra])
        writer.writerows([f"{v:.9g}" for v in row] for row in table)


EDGES = [
    0.0, -0.0, math.nan, -math.nan, math.inf, -math.inf, 1.0, 10.0, 0.1, 0.5, 1.5, 2.5,
    1e9, 999999999.5, 999999999.4, 999999999.6, 99999999.95, 123456789.5, 1.23456789e8,
    1e-4, 9.9999999995e-5, 1e-5, 0.00012345678949999, 1234567.85, 1e22, 1e30, 1e31, 1e300,
    1e-36, 1e-37, 5e-324, 1e-320, 2.2250738585072014e-308, 1.7976931348623157e308,
    0.0001, 0.00009999999995, 12345.678949999999, 0.30000000000000004,
]  # fmt: skip


def test_edge_values_are_written_as_python_writes_them() -> None:
    """Zeros of both signs, NaN of both signs ('nan'), infinities, ties, the switches between
    fixed and exponent style, powers of ten, subnormals, the largest float."""
    values = np.array(EDGES + [-v for v in EDGES])
    table = values.reshape(-1, 2)
    assert format_rows(table) == _python(table)


@pytest.mark.parametrize("seed", [0, 1])
def test_random_bit_patterns_and_scales_are_written_as_python_writes_them(seed: int) -> None:
    """Every float64 pattern (NaNs, subnormals, huge), numbers of every decade, 9-digit ties."""
    rng = np.random.default_rng(seed)
    tables = [
        rng.integers(0, 2**64, size=(40000, 5), dtype=np.uint64).view(np.float64),
        rng.normal(size=(20000, 6)) * 10.0 ** rng.integers(-300, 300, size=(20000, 6)),
        (rng.integers(10**8, 10**9, size=(20000, 3)) + 0.5)
        * 10.0 ** rng.integers(-20, 20, size=(20000, 3)),
        rng.integers(-(10**12), 10**12, size=(5000, 4)).astype(np.float64),
    ]
    for table in tables:
        assert format_rows(table) == _python(table)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=12))
def test_any_row_is_written_as_python_writes_it(row: list[float]) -> None:
    """Hypothesis' floats (it tries the boundaries: tiny, huge, ties, signed zeros)."""
    table = np.array([row])
    assert format_rows(table) == _python(table)


def test_more_rows_than_a_block_and_an_empty_table() -> None:
    """Blocks of rows are joined in order; no rows are no bytes."""
    table = np.arange(40000 * 3, dtype=np.float64).reshape(-1, 3) / 7.0
    assert format_rows(table) == _python(table)
    assert format_rows(np.empty((0, 4))) == b""


@pytest.mark.parametrize("name", ["surge_open_loop", "terrain"])
def test_write_csv_writes_the_bytes_of_the_python_writer(name: str, tmp_path: Path) -> None:
    """A shipped run, and a run over a terrain that ends past its end (NaN altitude) and is
    longer than write_csv's blocks: the file is byte for byte what the csv.writer of Python's
    strings wrote."""
    if name == "terrain":
        alvin = load_scenario("alvin_flat")
        scenario = scenario_from_mapping(
            {"vehicle": alvin.vehicle, "terrain": alvin.terrain, "duration": 200.0, "dt": 0.01,
             "initial": {"position": [-1e4, 0.0, 20.0]},
             "inputs": {"body_wrench": [[0.0, 300.0, 0, 0, 0, 0, 40.0]]}},
            source="test",
        )  # fmt: skip
    else:
        scenario = load_scenario(name)
    result = run_open_loop(scenario)
    if name == "terrain":
        assert np.isnan(result.columns["altitude"]).any()
        assert len(result.t) > 16384
    write_csv(result, tmp_path / "new.csv")
    _old_write_csv(result, tmp_path / "old.csv")
    assert (tmp_path / "new.csv").read_bytes() == (tmp_path / "old.csv").read_bytes()
