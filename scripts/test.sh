#!/usr/bin/env bash
# Set up if needed, then lint (ruff), type-check (mypy) and run the whole test suite (pytest).
#   scripts/test.sh [PYTEST ARGS...]     e.g. scripts/test.sh -m "not ros"
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
uv_ensure_set_up
cd "$UV_ROOT"
uv_log "ruff"
ruff check .
ruff format --check .
uv_log "mypy"
mypy uv_sim_node/uv_sim_node uv_control_nodes/uv_control_nodes
uv_log "pytest"
exec python -m pytest "$@"
