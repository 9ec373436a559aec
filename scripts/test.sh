#!/usr/bin/env bash
# Set up if needed, then lint (ruff), type-check (mypy) and run the whole test suite (pytest).
#   scripts/test.sh [PYTEST ARGS...]     e.g. scripts/test.sh -m "not ros" -n 2
# Without arguments: the in-process tests on every core, then the graph tests.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
uv_ensure_set_up
cd "$UV_ROOT"
uv_log "ruff"
ruff check .
ruff format --check .
uv_log "mypy"
mypy uv_sim_node/uv_sim_node uv_control_nodes/uv_control_nodes
if [ "$#" -gt 0 ]; then
  uv_log "pytest $*"
  exec python -m pytest "$@"
fi
# The in-process tests on every core (pytest-xdist): they share nothing but files in their own
# tmp_path. The graph tests one at a time: each starts a graph of processes of its own, and the
# realtime ones measure wall time.
workers=$(nproc)
uv_log "pytest: in-process tests on $workers workers"
python -m pytest -m "not ros" -n "$workers"
uv_log "pytest: graph tests (real processes over DDS)"
exec python -m pytest -m ros
