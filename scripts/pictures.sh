#!/usr/bin/env bash
# The pictures of a run: the report's figures (plot) and the two-view ALVIN display (two_view).
#
#   scripts/pictures.sh RUN [--scenario S] [--out DIR] [--no-two-view] [TWO_VIEW OPTIONS ...]
#
# RUN is a batch CSV (scripts/batch.sh NAME --csv OUT) or a bag directory (scripts/run.sh NAME
# --bag DIR). --scenario gives the terrain and the vehicle (needed for the profile, the
# clearance and the two-view display; a bag does not carry its scenario). The figures go to
# OUT/plots/*.png, the display's frames and GIF to OUT/two_view/ (OUT defaults to RUN's name
# with _pictures). Further options (--every S, --stride N, --fps F, --max-frames N, --no-png,
# --mp4) go to two_view. Every written file is printed, one per line. Exit code: 0, or the
# first failing tool's (2: a bad argument or file).
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/_common.sh"

usage() { sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; }

run="" scenario="" out="" two=1
declare -a tv_args=()
value() { if [ $# -lt 3 ] || [ -z "$3" ]; then uv_log "error: $1 needs $2"; exit 2; fi; }
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --scenario) value "$1" "a scenario" "${2:-}"; scenario="$2"; shift 2 ;;
    --out) value "$1" "a directory" "${2:-}"; out="$2"; shift 2 ;;
    --no-two-view) two=0; shift ;;
    --every|--stride|--fps|--max-frames) value "$1" "a number" "${2:-}"; tv_args+=("$1" "$2"); shift 2 ;;
    --no-png|--no-gif|--mp4|--quiet) tv_args+=("$1"); shift ;;
    -*) uv_log "error: unknown option $1"; usage >&2; exit 2 ;;
    *) if [ -n "$run" ]; then uv_log "error: one run only (got $1)"; exit 2; fi
       run="$1"; shift ;;
  esac
done
if [ -z "$run" ]; then uv_log "error: RUN (a batch CSV or a bag directory) is required"; exit 2; fi

uv_ensure_set_up
if [ -z "$out" ]; then
  base="${run%/}"; out="${base%.csv}_pictures"
fi
declare -a ctx=()
[ -n "$scenario" ] && ctx=(--scenario "$scenario")

"$(uv_exe uv_sim_node plot)" "$run" "${ctx[@]}" --out "$out/plots"
if [ "$two" -eq 1 ]; then
  if [ -z "$scenario" ]; then
    uv_log "note: no --scenario: the two-view display (it needs the vehicle and terrain) is skipped"
  else
    "$(uv_exe uv_sim_node two_view)" "$run" "${ctx[@]}" --out "$out/two_view" "${tv_args[@]}"
  fi
fi
