#!/usr/bin/env bash
# Run an ensemble study (docs/ensemble.md): one batch run per row, on a local Dask cluster by
# default, into OUT/table.parquet, with a summary on stdout and pictures in OUT/.
#   scripts/ensemble.sh STUDY [--samples N] [--out DIR] [--workers K] [--scheduler ADDRESS] [--csv]
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
uv_ensure_set_up
exec python -m uv_control_nodes.tools.ensemble "$@"
