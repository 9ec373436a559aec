#!/usr/bin/env bash
# Run a scenario in-process with no DDS (open or closed loop), or describe a vehicle
# (see `scripts/batch.sh --help`).
#   scripts/batch.sh SCENARIO --csv OUT.csv
#   scripts/batch.sh --describe-vehicle rcv150
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
uv_ensure_set_up
exec "$(uv_exe uv_control_nodes batch)" "$@"
