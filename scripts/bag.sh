#!/usr/bin/env bash
# Bags (rosbag2, MCAP) from the command line; docs/bags.md.
#
#   scripts/bag.sh info BAG [--json] [--recover OUT]
#   scripts/bag.sh record DIR [--topics /a,/b*] [--exclude /c,...]      (until Ctrl-C)
#   scripts/bag.sh play BAG [--rate X] [--topics /a,/b] [--remap /a:=/x,...] [--no-clock]
#                           [--wait-for-answer TOPIC]
#   scripts/bag.sh foxglove BAG OUT.mcap --scenario S [--scene-period S]
#
# info prints the summary (exit 1 for a missing, unfinished or corrupt bag); record records
# every topic of the graph on this ROS_DOMAIN_ID; play publishes the bag (and /clock from it)
# paced on the wall clock; foxglove writes the bag with the live view's scene and transforms
# into one MCAP file for the Foxglove app (docs/foxglove.md). Exit code 2
# for a bad argument.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/_common.sh"

usage() { sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; }
# "a,b" -> "['a', 'b']" (a ROS string-array parameter)
as_list() { local IFS=','; local out="" x; for x in $1; do out+="'$x', "; done; echo "[${out%, }]"; }
value() { if [ $# -lt 3 ] || [ -z "$3" ]; then uv_log "error: $1 needs $2"; exit 2; fi; }

[ $# -ge 1 ] || { usage >&2; exit 2; }
verb="$1"; shift
case "$verb" in
  -h|--help) usage; exit 0 ;;
  info|record|play|foxglove) ;;
  *) uv_log "error: unknown command $verb (info, record, play, foxglove)"; exit 2 ;;
esac
[ $# -ge 1 ] || { uv_log "error: $verb needs a bag directory"; exit 2; }
bag="$1"; shift
uv_ensure_set_up
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"

if [ "$verb" = info ]; then
  exec "$(uv_exe uv_sim_node bag_info)" "$bag" "$@"
fi
if [ "$verb" = foxglove ]; then
  exec "$(uv_exe uv_sim_node foxglove_export)" "$bag" "$@"
fi

params=()
while [ $# -gt 0 ]; do
  case "$1" in
    --topics) value "$1" "a list" "${2:-}"; params+=(-p "topics:=$(as_list "$2")"); shift 2 ;;
    --exclude) value "$1" "a list" "${2:-}"; params+=(-p "exclude:=$(as_list "$2")"); shift 2 ;;
    --rate) [ "$verb" = play ] || { uv_log "error: --rate is for play"; exit 2; }
      value "$1" "a number" "${2:-}"; params+=(-p "rate:=$2"); shift 2 ;;
    --remap) [ "$verb" = play ] || { uv_log "error: --remap is for play"; exit 2; }
      value "$1" "a list" "${2:-}"; params+=(-p "remap:=$(as_list "$2")"); shift 2 ;;
    --no-clock) params+=(-p clock:=false); shift ;;
    --wait-for-answer) [ "$verb" = play ] || { uv_log "error: $1 is for play"; exit 2; }
      value "$1" "a topic" "${2:-}"; params+=(-p "wait_for_answer:=$2"); shift 2 ;;
    *) uv_log "error: unknown option $1"; usage >&2; exit 2 ;;
  esac
done

if [ "$verb" = record ]; then
  exec "$(uv_exe uv_sim_node bag_record)" --ros-args -p "path:=$bag" "${params[@]}"
fi
exec "$(uv_exe uv_sim_node bag_play)" --ros-args -p "bag:=$bag" "${params[@]}"
