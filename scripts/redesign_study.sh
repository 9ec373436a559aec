#!/usr/bin/env bash
# Online redesign vs the fixed design (the report's central claim, ch. 4): the same attitude
# steps from several operating points, measured on the nonlinear simulation, against the design.
#
#   scripts/redesign_study.sh
#
# Prints a table (overshoot and 2 % settling time: design, online redesign, fixed design, with
# errors in %). Exit code 0 when online redesign keeps every point within 15 % of the design.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
uv_ensure_set_up
exec python -m uv_control_nodes.tools.redesign_study "$@"
