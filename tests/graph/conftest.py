"""Fixtures of the graph tests (real processes over DDS)."""

from __future__ import annotations

import signal
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.graph.harness import Graph, graph_fixture

# A test run started as a background job of a non-interactive shell (`... &` in a script, a CI
# step) inherits SIGINT ignored, and an ignored signal stays ignored across exec: every node
# and run.sh the tests start would then shrug off the SIGINT that the stop tests send (bash
# cannot even trap a signal ignored on entry). With a handler here, children start with the
# default again.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture
def graph(tmp_path: Path) -> Iterator[Graph]:
    """An isolated graph; every process is stopped and must exit with code 0."""
    yield from graph_fixture(tmp_path)
