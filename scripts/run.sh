#!/usr/bin/env bash
# Run a scenario through the whole node graph, one process per node, as `ros2 run` would.
#
#   scripts/run.sh [SCENARIO] [--pacing realtime|sync] [--realtime-factor X] [--duration S]
#                  [--bag DIR | --record] [--pictures] [--out DIR] [--view [--view-port N]]
#
# SCENARIO is a shipped name (uv_sim_node/uv_sim_node/data/scenarios/NAME.yaml) or a file; the
# default is "default". --pacing realtime (the scenario's default unless it says otherwise)
# follows the wall clock and slips when the machine stalls; sync waits for every node of the
# closed loop at each sample and gives the batch answer under any load (docs/sync.md), with
# --realtime-factor as a ceiling (0: as fast as the graph goes). The simulator stops at the
# scenario's duration; every node is then stopped with SIGINT (Ctrl-C or SIGTERM to this
# script does the same). Exit code: 0 when every node ended cleanly (after Ctrl-C too), 1 when
# a node died or stopped early, 2 for a bad scenario or argument. --bag DIR records every
# topic into the rosbag2 (MCAP) bag DIR, --record into OUT/bag (docs/bags.md); the recorder
# stops last. --pictures (needs --bag or --record) then makes the figures and the two-view
# display from the bag into OUT/pictures (docs/pictures.md). While it runs, one line shows the
# sim time, the speed, the mode and the slip (realtime) or the slowest participant (sync): in
# place on a terminal, at every tenth of the run in a log or a pipe. --view also starts
# foxglove_view: connect the Foxglove app to ws://localhost:8765 (--view-port N) to watch the
# run live (docs/foxglove.md); it only listens and is never waited for.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/_common.sh"

usage() { sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; }

# --two-hosts: the same graph as two computers in network namespaces, with the network's own
# options (--loss, --rate, --partition, ...): scripts/two_hosts.sh, README "Two computers".
for arg in "$@"; do
  if [ "$arg" = "--two-hosts" ]; then
    rest=(); for a in "$@"; do [ "$a" = "--two-hosts" ] || rest+=("$a"); done
    exec bash "$UV_ROOT/scripts/two_hosts.sh" "${rest[@]}"
  fi
done

scenario="default" bag="" record=0 rtf="" duration="" out="" pacing=""
positional=0 pictures=0 view_port=""
# An option's value, or exit 2 naming the option (`${2:?}` would exit 1).
value() { if [ $# -lt 3 ] || [ -z "$3" ]; then uv_log "error: $1 needs $2"; exit 2; fi; }
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --bag) value "$1" "a directory" "${2:-}"; bag="$2"; record=1; shift 2 ;;
    --record) record=1; shift ;;
    --pictures) pictures=1; shift ;;
    --view) view_port="${view_port:-8765}"; shift ;;
    --view-port) value "$1" "a port number" "${2:-}"; view_port="$2"; shift 2 ;;
    --realtime-factor) value "$1" "a number" "${2:-}"; rtf="$2"; shift 2 ;;
    --pacing) value "$1" "realtime or sync" "${2:-}"; pacing="$2"; shift 2 ;;
    --duration) value "$1" "seconds" "${2:-}"; duration="$2"; shift 2 ;;
    --out) value "$1" "a directory" "${2:-}"; out="$2"; shift 2 ;;
    -*) uv_log "error: unknown option $1"; usage >&2; exit 2 ;;
    *) if [ "$positional" -eq 1 ]; then uv_log "error: one scenario only (got $1)"; exit 2; fi
       scenario="$1"; positional=1; shift ;;
  esac
done

uv_ensure_set_up
if [ -n "$bag" ] && [ -e "$bag" ]; then
  uv_log "error: --bag $bag exists already; a bag is never overwritten"; exit 2
fi
if [ "$pictures" -eq 1 ] && [ "$record" -eq 0 ]; then
  uv_log "error: --pictures needs --bag DIR or --record (the pictures are made from the bag)"
  exit 2
fi

# The graph's description lives in one place, uv_control_nodes.core.graph_plan: which nodes,
# their parameters and remappings, what the simulator waits for, who takes part in sync rounds.
# It also checks the scenario and the options (exit 2, one line naming it).
plan_args=("$scenario" --runs "$UV_ROOT/runs")
[ -n "$pacing" ] && plan_args+=(--pacing "$pacing")
[ -n "$rtf" ] && plan_args+=(--realtime-factor "$rtf")
[ -n "$duration" ] && plan_args+=(--duration "$duration")
[ -n "$out" ] && plan_args+=(--out "$out")
[ -n "$bag" ] && plan_args+=(--bag "$bag")
[ "$record" -eq 1 ] && plan_args+=(--record)
[ -n "$view_port" ] && plan_args+=(--view-port "$view_port")
plan="$(python -m uv_control_nodes.tools.graph_plan "${plan_args[@]}" 2> >(sed 's/^/[run.sh] /' >&2))" \
  || exit 2
IFS=$'\t' read -r name source_file control pacing rtf duration out bag <<<"$(head -n 1 <<<"$plan")"
[ "$control" = "-" ] && control=""
[ "$bag" = "-" ] && bag=""
mkdir -p "$out/logs"
progress="$out/logs/progress"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export RCUTILS_LOGGING_BUFFERED_STREAM=0

# Start a node as `ros2 run PKG EXE ARGS` where the ROS 2 command line exists, else the same
# installed executable directly.
declare -a pids=() names=()
start_node() {
  local pkg="$1" exe="$2"; shift 2
  if command -v ros2 >/dev/null 2>&1; then
    ros2 run "$pkg" "$exe" "$@" >"$out/logs/$exe.log" 2>&1 &
  else
    "$(uv_exe "$pkg" "$exe")" "$@" >"$out/logs/$exe.log" 2>&1 &
  fi
  pids+=("$!"); names+=("$exe")
}

stopping=0 rec_pid=""
stop_all() {
  stopping=1
  uv_stop_nodes
}
trap 'uv_log "interrupted: stopping the graph"; stop_all' INT TERM

uv_log "scenario $name ($source_file): ${duration} s, $pacing pacing at $(
  [ "$rtf" = "0.0" ] && echo "as fast as the graph goes" || echo "${rtf}x real time"); logs in $out/logs"
sim_pid=""
while IFS=$'\t' read -r -a words; do
  [ "${#words[@]}" -ge 2 ] || continue
  [ "${words[1]}" = "bag_record" ] && uv_log "recording every topic into $bag"
  [ "${words[1]}" = "foxglove_view" ] && uv_log "live view: open ws://localhost:$view_port in the Foxglove app (layout: docs/foxglove_layout.json)"
  start_node "${words[@]}"
  [ "${words[1]}" = "bag_record" ] && rec_pid="${pids[-1]}"
  [ "${words[1]}" = "simulator" ] && sim_pid="${pids[-1]}"
done < <(tail -n +2 <<<"$plan")

# The simulator's progress (FRACTION<TAB>LINE): in place on a terminal, else every tenth.
shown_tenth=-1 tty=0
[ -t 2 ] && tty=1
show_progress() {
  local fraction line tenth
  [ -f "$progress" ] || return 0
  IFS=$'\t' read -r fraction line <"$progress" 2>/dev/null || return 0
  [ -n "$line" ] || return 0
  if [ "$tty" -eq 1 ]; then
    printf '\r\033[K[run.sh] %s' "$line" >&2
  else
    tenth=$(awk -v f="$fraction" 'BEGIN { printf "%d", f * 10 + 1e-9 }')
    if [ "$tenth" -gt "$shown_tenth" ]; then shown_tenth=$tenth; uv_log "$line"; fi
  fi
}

# Wait for the simulator to finish its scenario, or for any node to die.
died=""
while [ "$stopping" -eq 0 ]; do
  show_progress
  if ! kill -0 "$sim_pid" 2>/dev/null; then break; fi
  for i in "${!pids[@]}"; do
    # The simulator ending is the end of the run (checked above), not a death: skip it here,
    # or its exit between the two checks would be misread as one.
    [ "${pids[$i]}" = "$sim_pid" ] && continue
    if ! kill -0 "${pids[$i]}" 2>/dev/null; then died="${names[$i]}"; break 2; fi
  done
  sleep 0.2
done
show_progress
[ "$tty" -eq 1 ] && [ -f "$progress" ] && printf '\n' >&2
[ -n "$died" ] && uv_log "error: ${died} stopped unexpectedly; stopping the graph"
stop_all

# A node that stopped before the end is a failed run even if it exited with code 0; a node
# that refused its parameters (code 2: --duration, --realtime-factor) is a bad argument.
status=0
[ -n "$died" ] && status=1
for i in "${!pids[@]}"; do
  code=0; wait "${pids[$i]}" 2>/dev/null || code=$?
  if [ "$code" -eq 142 ]; then
    # 128 + SIGALRM: the node had stopped cleanly and the middleware's teardown hung past its
    # 1 s alarm (nodes/shell.run_node, TEARDOWN_HUNG); its work, a bag too, was done.
    uv_log "warning: ${names[$i]} stopped, but its DDS teardown hung and was cut off after 1 s"
    code=0
  fi
  if [ "$code" -ne 0 ]; then
    uv_log "error: ${names[$i]} exited with code $code (log: $out/logs/${names[$i]}.log)"
    tail -n 5 "$out/logs/${names[$i]}.log" | sed 's/^/    /' >&2
    if [ "$code" -eq 2 ] && [ "$status" -ne 1 ]; then status=2; else status=1; fi
  fi
done
grep -h "scenario finished\|final" "$out/logs/simulator.log" 2>/dev/null | sed 's/^/  /' >&2 || true
if [ -n "$bag" ]; then
  uv_log "bag: $bag"
  "$(uv_exe uv_sim_node bag_info)" "$bag" 2>&1 | sed 's/^/  /' >&2 || status=1
fi
if [ "$pictures" -eq 1 ] && [ -f "$bag/metadata.yaml" ]; then
  # The run's pictures from its bag (docs/pictures.md); a failure here is reported but the
  # exit code stays the graph's.
  pics="$out/pictures"
  if files="$(bash "$UV_ROOT/scripts/pictures.sh" "$bag" --scenario "$source_file" \
      --out "$pics" --quiet 2>"$out/logs/pictures.log")"; then
    frames="$(grep -c '/frame_[0-9]*\.png$' <<<"$files" || true)"
    uv_log "pictures in $pics:"
    grep '/plots/' <<<"$files" | sed "s|^$pics/||" | tr '\n' ' ' | sed 's/^/  /; s/ $/\n/' >&2
    grep '\.gif$' <<<"$files" | sed "s|^$pics/|  |; s|\$| ($frames frames: two_view/frame_*.png)|" >&2
  else
    uv_log "pictures: failed (log: $out/logs/pictures.log)"
    tail -n 3 "$out/logs/pictures.log" | sed 's/^/    /' >&2
  fi
fi
if [ "$status" -eq 0 ]; then
  uv_log "done: every node stopped cleanly; logs in $out/logs"
fi
exit "$status"
