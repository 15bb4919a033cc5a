# Shared helpers of the ROS tests (sourced). Each test gets its own master on a free loopback
# port, its own ROS_HOME, and an EXIT trap that stops everything it started, even on failure.
# From ros-notes §3 (verified on Debian 12's ROS 1): python tools ignore SIGINT when started
# from a non-interactive script, so they are stopped with SIGTERM; C++ nodes get SIGINT/SIGTERM.
set -euo pipefail

: "${DEPLOY_PKG_DIR:?set by ctest to the ros_package/formation_deploy build dir}"
export PATH="/usr/bin:$PATH"  # the ROS CLIs are Debian's python3 scripts
STARTED_PIDS=()
ROS_MASTER_PID=

ros_env_setup() {
  export ROS_PORT=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
  export ROS_MASTER_URI=http://127.0.0.1:${ROS_PORT} ROS_IP=127.0.0.1
  unset ROS_HOSTNAME
  export ROS_HOME=$(mktemp -d /tmp/formation_rostest.XXXXXX)
  export ROS_LOG_DIR=$ROS_HOME/log PYTHONUNBUFFERED=1
  export ROS_PACKAGE_PATH=$(dirname "$DEPLOY_PKG_DIR")
  WORK=$ROS_HOME
}

ros_master_pid() {
  /usr/bin/python3 -c 'import os,sys,xmlrpc.client as x
try:
  c,_,p=x.ServerProxy(os.environ["ROS_MASTER_URI"]).getPid("/probe"); print(p); sys.exit(0 if c==1 else 1)
except Exception: sys.exit(1)' 2>/dev/null
}

# Waits until *our* rosmaster answers (a foreign master on the port is an error).
ros_start_master() {
  local deadline=$(( $(date +%s) + ${1:-30} )) pid
  rosmaster --core -p "$ROS_PORT" > "$ROS_HOME/rosmaster.out" 2>&1 &
  ROS_MASTER_PID=$!
  while :; do
    if pid=$(ros_master_pid); then
      [ "$pid" = "$ROS_MASTER_PID" ] && return 0
      echo "FAIL: another master answers on port $ROS_PORT" >&2; return 2
    fi
    kill -0 "$ROS_MASTER_PID" 2>/dev/null || { echo "FAIL: rosmaster died" >&2; cat "$ROS_HOME/rosmaster.out" >&2; return 1; }
    [ "$(date +%s)" -ge "$deadline" ] && { echo "FAIL: rosmaster not ready" >&2; return 1; }
    sleep 0.1
  done
}

# start_bg NAME CMD...: runs CMD in the background, output in $WORK/NAME.log; sets LAST_PID.
start_bg() {
  local name=$1; shift
  "$@" > "$WORK/$name.log" 2>&1 &
  LAST_PID=$!
  STARTED_PIDS+=("$LAST_PID")
}

# wait_topic TOPIC TIMEOUT: until TOPIC has a publisher.
wait_topic() {
  local d=$(( $(date +%s) + ${2:-30} ))
  until rostopic list 2>/dev/null | grep -qx "$1"; do
    [ "$(date +%s)" -ge "$d" ] && { echo "FAIL: topic $1 never appeared" >&2; return 1; }
    sleep 0.2
  done
}

# wait_file_closed BAG TIMEOUT: rosbag record renames NAME.bag.active to NAME.bag when done.
wait_bag() {
  local d=$(( $(date +%s) + ${2:-30} ))
  while [ ! -f "$1" ] || [ -f "$1.active" ]; do
    [ "$(date +%s)" -ge "$d" ] && { echo "FAIL: bag $1 not closed" >&2; return 1; }
    sleep 0.2
  done
}

ros_cleanup() {
  local rc=$?
  set +e
  for pid in "${STARTED_PIDS[@]}"; do kill -TERM "$pid" 2>/dev/null; done
  for pid in "${STARTED_PIDS[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
  done
  if [ -n "$ROS_MASTER_PID" ]; then
    kill -TERM "$ROS_MASTER_PID" 2>/dev/null; wait "$ROS_MASTER_PID" 2>/dev/null
  fi
  if [ "$rc" != 0 ]; then
    echo "---- test failed (rc $rc); logs in $WORK:" >&2
    for f in "$WORK"/*.log; do [ -f "$f" ] && { echo "== $f" >&2; tail -n 15 "$f" >&2; }; done
  elif [ -n "${WORK:-}" ]; then
    rm -rf "$WORK"
  fi
  exit "$rc"
}

fail() { echo "FAIL: $*" >&2; exit 1; }

# expect_error NAME "message" ARGS...: the node $node exits with code 2 and prints the message.
expect_error() {
  local name=$1 message=$2; shift 2
  local rc=0
  timeout -k 5 40 "$node" __ns:=robot1 __name:="node_$name" "$@" > "$WORK/$name.log" 2>&1 || rc=$?
  [ "$rc" = 2 ] || fail "$name: exit code $rc, expected 2 ($(tail -n 3 "$WORK/$name.log"))"
  grep -qF -- "$message" "$WORK/$name.log" || fail "$name: no '$message' in: $(cat "$WORK/$name.log")"
  echo "ok: $name: $(grep -F -- "$message" "$WORK/$name.log" | grep 'error:' | head -n 1)"
}
