#!/usr/bin/env bash
# Run a scenario's graph as two computers: the vehicle's and the surface's, each in its own
# Linux network namespace with its own address, DDS discovering across the veths between them.
#
#   scripts/two_hosts.sh [SCENARIO] [--pacing realtime|sync] [--realtime-factor X] [--duration S]
#                        [--record | --bag DIR] [--out DIR]
#                        [--loss PCT] [--rate KBIT] [--delay MS [--jitter MS]]
#                        [--partition START:SECONDS] [--netns-prefix P] [--subnet A.B.C]
#
# The graph is run.sh's (uv_control_nodes.core.graph_plan). PREFIX-vehicle (10.77.0.1) runs
# the thruster interpreter and the link, PREFIX-surface (10.77.0.2) the supervisor, teleop or
# the command player and the mode's controller, PREFIX-world (10.77.0.3, the bridge between
# them) the simulator (the sea, the vehicle's hull and sensors, both computers' clock), the bag
# recorder and nothing else. Discovery: ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, Fast DDS's
# multicast over the bridge. The tether (vehicle <-> surface) can be made bad: --loss PCT of
# UDP each way (nf_tables), --rate KBIT each way (tc htb), --partition START:SECONDS (all
# dropped from sim time START for SECONDS), --delay/--jitter (tc netem, only where the kernel
# has it: otherwise said and skipped; propagation delay is the link node's). Needs root; it
# installs nftables with apt-get when --loss or --partition needs it. The namespaces and rules
# are removed on exit, Ctrl-C or failure. Exit codes: 0 clean, 1 a node failed or
# the network could not be made, 2 a bad argument or a machine that cannot do it, 130 after
# Ctrl-C or SIGTERM (the graph stopped and the network removed all the same).
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/_common.sh"

usage() { sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//'; }

scenario="default" positional=0
declare -a plan_opts=() net_opts=() imp_opts=()
partition="" needs_nft=0
value() { if [ $# -lt 3 ] || [ -z "$3" ]; then uv_log "error: $1 needs $2"; exit 2; fi; }
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --record) plan_opts+=(--record); shift ;;
    --bag|--out|--pacing|--realtime-factor|--duration)
      value "$1" "a value" "${2:-}"; plan_opts+=("$1" "$2"); shift 2 ;;
    --loss) value "$1" "a percentage" "${2:-}"; imp_opts+=("$1" "$2"); needs_nft=1; shift 2 ;;
    --rate|--delay|--jitter) value "$1" "a number" "${2:-}"; imp_opts+=("$1" "$2"); shift 2 ;;
    --partition) value "$1" "START:SECONDS" "${2:-}"; partition="$2"; needs_nft=1; shift 2 ;;
    --netns-prefix|--subnet) value "$1" "a value" "${2:-}"; net_opts+=("$1" "$2"); shift 2 ;;
    -*) uv_log "error: unknown option $1"; usage >&2; exit 2 ;;
    *) if [ "$positional" -eq 1 ]; then uv_log "error: one scenario only (got $1)"; exit 2; fi
       scenario="$1"; positional=1; shift ;;
  esac
done

# What the machine must give: root, network namespaces, and nft for loss or a partition.
if [ "$(id -u)" -ne 0 ]; then
  uv_log "error: needs root (network namespaces, tc, nft); run it as root"; exit 2
fi
if ! ip netns list >/dev/null 2>&1; then
  uv_log "error: 'ip netns' does not work here (iproute2 with network namespaces is needed)"; exit 2
fi
if [ "$needs_nft" -eq 1 ] && ! command -v nft >/dev/null 2>&1; then
  uv_log "nft is missing: installing Debian's nftables with apt-get"
  if ! { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq nftables; } \
      >/dev/null 2>&1 || ! command -v nft >/dev/null 2>&1; then
    uv_log "error: --loss and --partition need nft (apt-get install nftables failed)"; exit 2
  fi
fi

uv_ensure_set_up
tool() { python -m uv_control_nodes.tools.two_hosts "$@"; }
[ -n "$partition" ] && imp_opts+=(--partition "$partition")
plan="$(tool plan "$scenario" "${plan_opts[@]}" "${net_opts[@]}" "${imp_opts[@]}" --runs "$UV_ROOT/runs" \
  2> >(sed -u 's/^/[two_hosts.sh] /' >&2))" || exit 2
IFS=$'\t' read -r name source_file _control pacing rtf duration out bag impaired <<<"$(head -n 1 <<<"$plan")"
[ "$bag" = "-" ] && bag=""
if [ -n "$bag" ] && [ -e "$bag" ]; then
  uv_log "error: --bag $bag exists already; a bag is never overwritten"; exit 2
fi
prefix="uv"
for i in "${!net_opts[@]}"; do
  [ "${net_opts[$i]}" = "--netns-prefix" ] && prefix="${net_opts[$((i + 1))]}"
done
if ip netns list | grep -q "^$prefix-"; then
  uv_log "error: namespaces $prefix-* exist already (another run? 'ip netns delete' them or use --netns-prefix)"
  exit 2
fi
mkdir -p "$out/logs"
progress="$out/logs/progress"
export RCUTILS_LOGGING_BUFFERED_STREAM=0

declare -a pids=() names=()
stopping=0 rec_pid="" watch_pid="" net_up=0
stop_nodes() {
  stopping=1
  uv_stop_nodes
}
# Whatever ends the script (the end, Ctrl-C, a failure), the nodes stop and the network goes.
cleanup() {
  local code=$?
  trap - EXIT INT TERM
  [ "$stopping" -eq 0 ] && [ "${#pids[@]}" -gt 0 ] && stop_nodes
  if [ -n "$watch_pid" ]; then kill -TERM "$watch_pid" 2>/dev/null || true; wait "$watch_pid" 2>/dev/null || true; fi
  if [ "$net_up" -eq 1 ]; then   # what crossed the network, before it goes
    local side
    for side in vehicle surface; do
      ip -n "$prefix-$side" -s link show tether0 2>/dev/null | awk -v s="$side" \
        '/RX:/ { getline; rx = $1 } /TX:/ { getline; tx = $1 }
         END { if (rx != "") printf "[two_hosts.sh] tether: %s sent %d bytes, received %d\n", s, tx, rx }' >&2
    done
  fi
  if [ "$net_up" -eq 1 ] || ip netns list | grep -q "^$prefix-"; then
    if tool down "${net_opts[@]}"; then
      uv_log "network removed: no namespace $prefix-* is left"
    else
      code=1
    fi
  fi
  exit "$code"
}
trap cleanup EXIT
trap 'uv_log "interrupted: stopping the graph"; exit 130' INT TERM

net_up=1
tool up "${net_opts[@]}" "${imp_opts[@]}" --profiles "$out/logs" 2> >(sed -u 's/^\[two_hosts\] /[two_hosts.sh] /' >&2) || exit 1

uv_log "scenario $name ($source_file): ${duration} s, $pacing pacing at $([ "$rtf" = "0.0" ] && echo "as fast as the graph goes" || echo "${rtf}x real time"); tether: $impaired; logs in $out/logs"
sim_pid=""
t0=$(date +%s.%N)
while IFS=$'\t' read -r -a words; do
  [ "${#words[@]}" -ge 3 ] || continue
  ns="${words[0]}" pkg="${words[1]}" exe="${words[2]}"
  [ "$exe" = "bag_record" ] && uv_log "recording every topic into $bag (in $ns)"
  # Discovery over the subnet (Fast DDS's multicast), each side's DDS on its own address only.
  ip netns exec "$ns" env ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET \
    FASTRTPS_DEFAULT_PROFILES_FILE="$out/logs/fastdds_${ns#"$prefix"-}.xml" "$(uv_exe "$pkg" "$exe")" "${words[@]:3}" >"$out/logs/$exe.log" 2>&1 &
  pids+=("$!"); names+=("$exe")
  [ "$exe" = "bag_record" ] && rec_pid="${pids[-1]}"
  [ "$exe" = "simulator" ] && sim_pid="${pids[-1]}"
done < <(tail -n +2 <<<"$plan")
if [ -n "$partition" ]; then
  # A simple command (not the function), so that $! is the watcher itself.
  python -m uv_control_nodes.tools.two_hosts partition-watch "${net_opts[@]}" --progress "$progress" \
    --partition "$partition" 2> >(sed -u 's/^\[two_hosts\] /[two_hosts.sh] /' >&2) &
  watch_pid=$!
fi

# Wait for the world to start (discovery across the namespaces), then for its end.
shown_tenth=-1 started=0
died=""
while [ "$stopping" -eq 0 ]; do
  if [ "$started" -eq 0 ] && [ -s "$progress" ]; then
    started=1
    uv_log "the world started $(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }') s after the first node (discovery across the namespaces)"
  fi
  if [ -f "$progress" ]; then
    IFS=$'\t' read -r fraction line <"$progress" 2>/dev/null || true
    if [ -n "${line:-}" ]; then
      tenth=$(awk -v f="$fraction" 'BEGIN { printf "%d", f * 10 + 1e-9 }')
      if [ "$tenth" -gt "$shown_tenth" ]; then shown_tenth=$tenth; uv_log "$line"; fi
    fi
  fi
  if ! kill -0 "$sim_pid" 2>/dev/null; then break; fi
  for i in "${!pids[@]}"; do
    [ "${pids[$i]}" = "$sim_pid" ] && continue
    if ! kill -0 "${pids[$i]}" 2>/dev/null; then died="${names[$i]}"; break 2; fi
  done
  sleep 0.2
done
[ -n "$died" ] && uv_log "error: ${died} stopped unexpectedly; stopping the graph"
stop_nodes
uv_log "the graph ran $(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }') s of wall time"

status=0
[ -n "$died" ] && status=1
for i in "${!pids[@]}"; do
  code=0; wait "${pids[$i]}" 2>/dev/null || code=$?
  if [ "$code" -eq 142 ]; then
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
grep -h "link lost\|watchdog" "$out/logs/supervisor.log" "$out/logs/thruster_interpreter.log" \
  2>/dev/null | sed 's/^/  /' >&2 || true
if [ -n "$bag" ] && [ -f "$bag/metadata.yaml" ]; then
  uv_log "bag: $bag"
  "$(uv_exe uv_sim_node bag_info)" "$bag" 2>&1 | sed 's/^/  /' >&2 || status=1
fi
[ "$status" -eq 0 ] && uv_log "done: every node stopped cleanly; logs in $out/logs"
exit "$status"
