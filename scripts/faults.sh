#!/usr/bin/env bash
# The fault campaign (issue 14; docs/reliability.md): every fault of the table injected into the
# graph in turn, each judged against its expected reaction, and the table at the end.
#   scripts/faults.sh [--profile ci|full] [--only GLOB] [--out DIR] [--list]
# Network faults split the graph over network namespaces (root, nftables: as two_hosts.sh).
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
uv_ensure_set_up
cd "$UV_ROOT"
exec python -m uv_control_nodes.nodes.fault_campaign "$@"
