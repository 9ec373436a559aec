#!/usr/bin/env bash
# Set up everything on a fresh machine: a venv with the pinned ROS 2 Jazzy wheels, colcon and
# the Python dependencies, then a colcon build of uv_msgs, uv_sim_node and uv_control_nodes in
# ros_ws/. Idempotent: with nothing changed a second run only checks a digest.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/_common.sh"

# One set-up at a time on a checkout: two colcon builds in one workspace corrupt it (two test
# runs, or a test run and a run.sh, may both find the stamp stale).
exec 9>"$UV_ROOT/.setup-lock"
flock 9
if uv_is_set_up; then
  uv_log "already set up (venv $UV_VENV, build $UV_WS/install)"
  exit 0
fi

find_python() {
  local candidate
  for candidate in python3.11 python3; do
    if command -v "$candidate" >/dev/null &&
      "$candidate" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then
      command -v "$candidate"
      return 0
    fi
  done
  return 1
}

PYTHON="$(find_python)" || {
  uv_log "error: Python 3.11 is required (the ROS 2 Jazzy wheels are cp311); none found"
  exit 1
}

if [ ! -x "$UV_VENV/bin/python" ]; then
  uv_log "creating venv $UV_VENV with $PYTHON"
  "$PYTHON" -m venv "$UV_VENV"
fi

# Debian packages some tests use; the graph needs none of them, and one that cannot be installed
# only makes its tests skip: tmux runs the console's display in a real terminal
# (tests/graph/test_console_graph.py), nftables makes two_hosts.sh's loss and partitions
# (tests/graph/test_two_hosts.py), chromium opens the Foxglove view from a real browser
# (tests/graph/test_foxglove_browser.py). One apt-get, in the background while pip works.
declare -A apt_package=([tmux]=tmux [nft]=nftables [chromium]=chromium)
apt_missing=()
for cmd in tmux nft chromium; do
  command -v "$cmd" >/dev/null || apt_missing+=("${apt_package[$cmd]}")
done
apt_pid=""
if [ "${#apt_missing[@]}" -gt 0 ]; then
  as_root=""
  [ "$(id -u)" -eq 0 ] || as_root="sudo -n"
  uv_log "installing ${apt_missing[*]} (apt-get${as_root:+ with $as_root}, beside pip) for the tests that use them"
  (
    command -v apt-get >/dev/null && $as_root apt-get update -qq &&
      $as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        "${apt_missing[@]}"
  ) >"$UV_VENV/.apt.log" 2>&1 &
  apt_pid=$!
fi

lock_digest="$(sha256sum "$UV_ROOT/requirements.lock" | cut -d' ' -f1)"
if [ "$(cat "$UV_VENV/.lock-digest" 2>/dev/null)" != "$lock_digest" ]; then
  uv_log "installing pinned packages (requirements.lock; ~40 s on a fresh machine)"
  "$UV_VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
    -r "$UV_ROOT/requirements.lock"
  printf '%s\n' "$lock_digest" > "$UV_VENV/.lock-digest"
fi

# The wheels' exported CMake files name the wheel build machine's Python and numpy include
# folders; CMake refuses imported targets with missing include paths, so point them here.
py_include="$("$UV_VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
np_include="$("$UV_VENV/bin/python" -c 'import numpy; print(numpy.get_include())')"
{ grep -rlE '/opt/python/cp311-cp311' "$UV_VENV/share" --include='*.cmake' 2>/dev/null || true; } |
  while IFS= read -r file; do
    sed -i \
      -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$np_include#g" \
      -e "s#/opt/python/cp311-cp311/include/python3.11#$py_include#g" "$file"
  done
if grep -rqE '/opt/python/cp311-cp311' "$UV_VENV/share" --include='*.cmake' 2>/dev/null; then
  uv_log "error: wheel CMake files still name /opt/python/cp311-cp311 after the rewrite"
  exit 1
fi

uv_log "building the workspace (colcon, ~15 s)"
(
  # shellcheck disable=SC1091
  . "$UV_VENV/bin/activate"
  export AMENT_PREFIX_PATH="$UV_VENV" CMAKE_PREFIX_PATH="$UV_VENV" COLCON_HOME="$UV_WS/.colcon"
  mkdir -p "$UV_WS" && cd "$UV_WS"
  # A tree built in the other install mode cannot be switched in place: start clean then.
  if [ -d install/uv_sim_node ] &&
    ! compgen -G 'install/uv_sim_node/lib/python3.11/site-packages/*.egg-link' >/dev/null; then
    rm -rf build install log
  fi
  colcon --log-base log build --symlink-install \
    --base-paths "$UV_ROOT/uv_msgs" "$UV_ROOT/uv_sim_node" "$UV_ROOT/uv_control_nodes" \
    --event-handlers console_start_end+ \
    --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$UV_VENV/bin/python" \
    >"$UV_WS/build.log" 2>&1 || {
      tail -n 40 "$UV_WS/build.log" >&2
      uv_log "error: colcon build failed (full log: $UV_WS/build.log)"
      exit 1
    }
)

if [ -n "$apt_pid" ]; then
  wait "$apt_pid" || true
  for cmd in tmux nft chromium; do
    command -v "$cmd" >/dev/null || uv_log "warning: $cmd is missing and could not be installed" \
      "(needs apt-get as root or password-less sudo; $UV_VENV/.apt.log): the tests that use it skip"
  done
fi

uv_log "compiling the physics kernels into numba's cache (~5 s)"
(
  uv_activate
  # Cold, the first node to step the world would spend ~3.5 s compiling them, and the graph
  # around it would starve (see uv_sim_node.core.simulation.warm_up).
  python -c "from uv_sim_node.core.simulation import warm_up; warm_up()"
) || { uv_log "error: the physics kernels did not compile"; exit 1; }

uv_inputs_digest > "$UV_STAMP"
uv_log "set up: venv $UV_VENV, workspace $UV_WS/install"
