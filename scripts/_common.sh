# Shared by the scripts: paths and the environment of the built workspace. Source, don't run.
# shellcheck shell=bash
UV_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
UV_VENV="${UV_VENV:-$UV_ROOT/.venv}"
UV_WS="$UV_ROOT/ros_ws"
UV_STAMP="$UV_ROOT/.setup-stamp"

uv_log() { printf '[%s] %s\n' "$(basename "$0")" "$*" >&2; }

# The digest of everything that set-up turns into the venv and the colcon build; a matching
# stamp means set-up has nothing to do.
uv_inputs_digest() {
  (
    cd "$UV_ROOT" &&
      { cat requirements.lock scripts/setup.sh scripts/_common.sh
        find uv_msgs uv_sim_node uv_control_nodes \
          \( -name package.xml -o -name setup.py -o -name setup.cfg -o -name CMakeLists.txt \
             -o -name '*.msg' -o -name '*.srv' -o -path '*/resource/*' \) -type f -print0 | sort -z | xargs -0 cat
      } | sha256sum | cut -d' ' -f1
  )
}

uv_is_set_up() {
  [ -f "$UV_STAMP" ] && [ -x "$UV_VENV/bin/python" ] && [ -f "$UV_WS/install/setup.sh" ] &&
    [ "$(cat "$UV_STAMP")" = "$(uv_inputs_digest)" ]
}

# Activate the venv and the colcon overlay (what `source install/setup.bash` does on a ROS box).
uv_activate() {
  # shellcheck disable=SC1091
  . "$UV_VENV/bin/activate"
  export AMENT_PREFIX_PATH="$UV_VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export CMAKE_PREFIX_PATH="$UV_VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
  export COLCON_HOME="$UV_WS/.colcon"
  if [ -f "$UV_WS/install/setup.sh" ]; then
    # colcon's setup.sh reads COLCON_CURRENT_PREFIX and fails on unset variables under `set -u`.
    set +u
    COLCON_CURRENT_PREFIX="$UV_WS/install" . "$UV_WS/install/setup.sh"
    set -u
  fi
  export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
  export PYTHONUNBUFFERED=1
}

# Make sure set-up has been done (cheap when it has).
uv_ensure_set_up() {
  if ! uv_is_set_up; then
    bash "$UV_ROOT/scripts/setup.sh"
  fi
  uv_activate
}

# Run an installed executable the way `ros2 run PKG EXE` does (there is no ros2cli here).
uv_exe() {
  local pkg="$1" exe="$2"
  printf '%s\n' "$UV_WS/install/$pkg/lib/$pkg/$exe"
}

# Stop a graph's processes (run.sh, two_hosts.sh): SIGINT to all but the bag recorder, then the
# recorder once the others are gone, and a stack dump and a kill for any still up after 5 s.
# Reads the caller's arrays pids and names and its rec_pid ("" without a recorder).
uv_stop_nodes() {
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
      # Every node dumps its threads' stacks to its log on SIGUSR1 (nodes/shell.run_node).
      kill -USR1 "${pids[$i]}" 2>/dev/null || true
      sleep 0.3
      kill -KILL "${pids[$i]}" 2>/dev/null || true
    fi
  done
}
