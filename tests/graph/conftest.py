"""Fixtures of the graph tests (real processes over DDS)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.graph.harness import Graph, graph_fixture


@pytest.fixture
def graph(tmp_path: Path) -> Iterator[Graph]:
    """An isolated graph; every process is stopped and must exit with code 0."""
    yield from graph_fixture(tmp_path)
