#!/usr/bin/env bash
# The operator's console of the graph on $ROS_DOMAIN_ID (see `scripts/console.sh --help`,
# docs/console.md):
#   scripts/console.sh status                      live display (Ctrl-C quits)
#   scripts/console.sh mode orientation            ask the supervisor for a mode
#   scripts/console.sh set orientation 0 0 45      a set point (deg; position in m)
#   scripts/console.sh nodes | topics              what is running, with message rates
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
uv_ensure_set_up
exec "$(uv_exe uv_control_nodes console)" "$@"
