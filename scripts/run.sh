#!/usr/bin/env bash
# Run a scenario through the whole node graph, one process per node, as `ros2 run` would.
#
#   scripts/run.sh [SCENARIO] [--bag DIR | --record] [--pictures] [--realtime-factor X]
#                  [--duration S] [--out DIR]
#
# SCENARIO is a shipped name (uv_sim_node/uv_sim_node/data/scenarios/NAME.yaml) or a file; the
# default is "default". The simulator stops at the scenario's duration; every node is then
# stopped with SIGINT (Ctrl-C or SIGTERM to this script does the same). Exit code: 0 when every
# node ended cleanly (after Ctrl-C too), 1 when a node died or stopped early, 2 for a bad
# scenario or argument (a --duration or --realtime-factor the simulator refuses included).
# --bag DIR records every topic into the rosbag2 (MCAP) bag DIR, --record into OUT/bag
# (docs/bags.md); the recorder stops last, after every other node, and its summary ends the run.
# --pictures (needs --bag or --record) then makes the figures and the two-view display from
# the bag into OUT/pictures and names them in the summary (docs/pictures.md).
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/_common.sh"

usage() { sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; }

scenario="default" bag="" record=0 rtf="" duration="" out=""
positional=0 pictures=0
# An option's value, or exit 2 naming the option (`${2:?}` would exit 1).
value() { if [ $# -lt 3 ] || [ -z "$3" ]; then uv_log "error: $1 needs $2"; exit 2; fi; }
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --bag) value "$1" "a directory" "${2:-}"; bag="$2"; record=1; shift 2 ;;
    --record) record=1; shift ;;
    --pictures) pictures=1; shift ;;
    --realtime-factor) value "$1" "a number" "${2:-}"; rtf="$2"; shift 2 ;;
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

summary="$("$(uv_exe uv_sim_node batch)" --check "$scenario")" || exit 2
field() { python -c "import json,sys; print(json.load(sys.stdin)['$1'])" <<<"$summary"; }
name="$(field name)"; source_file="$(field source)"
[ -n "$rtf" ] || rtf="$(field realtime_factor)"
[ -n "$duration" ] || duration="$(field duration)"
control="$(field control)"
# The surface side (docs/supervision.md): the supervisor is the one writer of
# /surface/body_command; every source publishes on /surface/<source>/body_command. Open loop:
# command_player plays the schedule as the manual source (no teleop). Closed loop: teleop is
# the manual source and the scenario's mode has its controller, one line per mode:
surface=""
case "$control" in
  "") ;;
  orientation) surface="orientation_controller" ;;
  position) surface="position_controller" ;;
  alvin_autopilot) surface="alvin_autopilot" ;;
  bottom_follow) surface="bottom_follower" ;;
  *)
    # No node for this mode in the graph yet: running this scenario here would silently run
    # it open loop.
    uv_log "error: scenario $name is closed loop (control mode '$control'); its controller node"
    uv_log "  is not in the graph yet: run it in-process with scripts/batch.sh $scenario --csv OUT"
    exit 2 ;;
esac

out="${out:-$UV_ROOT/runs/$name-$(date +%Y%m%d-%H%M%S)}"
mkdir -p "$out/logs"
if [ "$record" -eq 1 ] && [ -z "$bag" ]; then bag="$out/bag"; fi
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
  local i
  for i in "${!pids[@]}"; do
    [ "${pids[$i]}" = "$rec_pid" ] || kill -INT "${pids[$i]}" 2>/dev/null || true
  done
  # The bag recorder stops last, once the others are gone, so that it has seen everything.
  if [ -n "$rec_pid" ]; then
    for _ in $(seq 50); do
      local others=0
      for i in "${!pids[@]}"; do
        [ "${pids[$i]}" = "$rec_pid" ] || { kill -0 "${pids[$i]}" 2>/dev/null && others=1; }
      done
      [ "$others" -eq 0 ] && break
      sleep 0.1
    done
    kill -INT "$rec_pid" 2>/dev/null || true
  fi
  for _ in $(seq 50); do
    local alive=0
    for i in "${!pids[@]}"; do kill -0 "${pids[$i]}" 2>/dev/null && alive=1; done
    [ "$alive" -eq 0 ] && return 0
    sleep 0.1
  done
  for i in "${!pids[@]}"; do
    if kill -0 "${pids[$i]}" 2>/dev/null; then
      uv_log "${names[$i]} did not stop in 5 s after SIGINT: killing it (its stack is in its log)"
      # Every node dumps its threads' stacks to its log on SIGUSR1 (nodes/common.run_node).
      kill -USR1 "${pids[$i]}" 2>/dev/null || true
      sleep 0.3
      kill -KILL "${pids[$i]}" 2>/dev/null || true
    fi
  done
}
trap 'uv_log "interrupted: stopping the graph"; stop_all' INT TERM

ros_args=(--ros-args -p "scenario:=$source_file")
sim_args=(-p "realtime_factor:=$rtf" -p "duration:=$duration")
uv_log "scenario $name ($source_file): ${duration} s at ${rtf}x real time; logs in $out/logs"
start_node uv_sim_node link "${ros_args[@]}" -p use_sim_time:=true
start_node uv_control_nodes thruster_interpreter "${ros_args[@]}" -p use_sim_time:=true
clock_nodes=2  # the sim-time nodes the simulator waits for: link, interpreter, and these
start_node uv_control_nodes supervisor "${ros_args[@]}" -p use_sim_time:=true \
  -p "mode:=${control:-manual}" -p owner:=scenario -p wait_for_source:=teleop
if [ -n "$surface" ]; then
  start_node uv_control_nodes teleop "${ros_args[@]}" -p use_sim_time:=true
  # The controller's output on its own topic, which the supervisor forwards.
  start_node uv_control_nodes "$surface" "${ros_args[@]}" -p use_sim_time:=true \
    -r "/surface/body_command:=/surface/$control/body_command"
  clock_nodes=$((clock_nodes + 3))
else
  start_node uv_control_nodes command_player "${ros_args[@]}" -p use_sim_time:=true \
    -r /surface/body_command:=/surface/teleop/body_command
  clock_nodes=$((clock_nodes + 2))
fi
# The bag recorder, just before the simulator: it is told every node of the graph and makes
# its ready subscription, which the simulator waits for, once they are all there and it
# listens to every topic they publish (bag_record's nodes, settle_time; /rosout is latched,
# so the start-up logs are in the bag too).
# The ship's fix goes from the simulator straight to the surface: its listeners (the
# supervisor, the position controller, the recorder) must be matched before t = 0 too, or the
# supervisor may hear no fix for the first seconds and fall back (seen: "no position_fix for
# 3.06 s" at 3x real time).
fix_nodes=1
[ "$control" = position ] && fix_nodes=2
wait_rec=""
if [ -n "$bag" ]; then
  fix_nodes=$((fix_nodes + 1))
  graph_nodes="$(printf "'%s', " "${names[@]}")'simulator'"
  start_node uv_sim_node bag_record --ros-args -p "path:=$bag" -p "nodes:=[$graph_nodes]"
  rec_pid="${pids[-1]}"; wait_rec=", '/bag_recorder/ready=1'"
  uv_log "recording every topic into $bag"
fi
# The simulator holds the world at t = 0 until the nodes above listen to its clock and the
# first thruster command has come back through the link and the interpreter (the controller
# answers the sensors the simulator publishes, through the link, while it holds t = 0).
start_node uv_sim_node simulator "${ros_args[@]}" "${sim_args[@]}" \
  -p "wait_for_subscribers:=['/clock=$clock_nodes', '/surface/position_fix=$fix_nodes'$wait_rec]" \
  -p wait_for_command:=true
sim_pid="${pids[-1]}"

# Wait for the simulator to finish its scenario, or for any node to die.
died=""
while [ "$stopping" -eq 0 ]; do
  if ! kill -0 "$sim_pid" 2>/dev/null; then break; fi
  for i in "${!pids[@]}"; do
    # The simulator ending is the end of the run (checked above), not a death: skip it here,
    # or its exit between the two checks would be misread as one.
    [ "${pids[$i]}" = "$sim_pid" ] && continue
    if ! kill -0 "${pids[$i]}" 2>/dev/null; then died="${names[$i]}"; break 2; fi
  done
  sleep 0.2
done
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
    # 3 s alarm (nodes/common.run_node, TEARDOWN_HUNG); its work, a bag too, was done.
    uv_log "warning: ${names[$i]} stopped, but its DDS teardown hung and was cut off after 3 s"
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
