#!/usr/bin/env bash
# Benchmarks (not tests): physics and batch speed per vehicle as multiples of real time, and the
# graph's command latency with the machine's one-way DDS latency for scale.
# With --view only the Foxglove view's figures (scene updates/s and its CPU at 10x).
#   scripts/bench.sh [--quick] [--view]
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
uv_ensure_set_up
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-77}"
exec python "$UV_ROOT/scripts/bench.py" "$@"
