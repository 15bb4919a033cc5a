#!/usr/bin/env bash
# Watchdog and shutdown, with four deploy nodes and the simulated fleet on a real master:
#  - the fleet stops publishing robot 2's pose after DROP_AFTER s: robot 2's node publishes zero
#    within one control period past its pose timeout, and only zero afterwards;
#  - robot 1's node gets SIGTERM and robot 3's SIGINT: each publishes a zero Twist before it
#    exits (exit code 0); robot 4, their neighbour, stops once their data is stale.
# Any well-formed actor will do here (a seeded random one): the test is about the safety paths.
source "$(dirname "$0")/ros_test_lib.sh"
ros_env_setup
trap ros_cleanup EXIT
ros_start_master 30

DROP_AFTER=7
TIMEOUT=0.5
RATE=10
"$WRITE_TEST_ACTOR" "$WORK/actor.bin" 4 7

topics=()
for k in 1 2 3 4; do topics+=(/robot$k/RosAria/cmd_vel /robot$k/RosAria/pose); done
start_bg rosbag rosbag record --duration=13 -O "$WORK/watchdog.bag" "${topics[@]}"

for k in 1 2 3 4; do
  start_bg deploy$k "$DEPLOY_PKG_DIR/deploy_node" __ns:=robot$k __name:=deploy \
    _checkpoint:="$WORK/actor.bin" _robot:=$k _robots:=4 _rate:=$RATE _pose_timeout:=$TIMEOUT \
    _odom_frame:=robot$k/odom
  eval "DEPLOY_PID_$k=$LAST_PID"
done
# The fleet starts last: its clock (and so the drop) starts with it.
start_bg fleet "$DEPLOY_PKG_DIR/p3dx_fleet_node" \
  _initial_poses:="-2.5,2.0,0.3, 2.2,2.6,-2.0, -1.8,-2.4,1.2, 2.7,-1.9,2.8" \
  _drop_robot:=2 _drop_after:=$DROP_AFTER
FLEET_START=$(date +%s.%N)

# Shutdown: robot 1 by SIGTERM and robot 3 by SIGINT, after the drop has been seen.
sleep_until() { local now; now=$(date +%s.%N); sleep "$(/usr/bin/python3 -c "print(max(0.0, $FLEET_START + $1 - $now))")"; }
sleep_until $((DROP_AFTER + 2))
kill -TERM "$DEPLOY_PID_1"
kill -INT "$DEPLOY_PID_3"
for k in 1 3; do
  pid_var=DEPLOY_PID_$k
  rc=0; wait "${!pid_var}" || rc=$?
  [ "$rc" = 0 ] || fail "robot$k's node exited with $rc after the signal"
  grep -q "stopped, zero command sent" "$WORK/deploy$k.log" || fail "robot$k's node did not log its final zero"
done
echo "ok: robot1 (SIGTERM) and robot3 (SIGINT) exited with code 0 after sending zero"

wait_bag "$WORK/watchdog.bag" 40
/usr/bin/python3 "$CHECK_BAG" watchdog "$WORK/watchdog.bag" --robot 2 --timeout $TIMEOUT \
  --period 0.1 --margin 0.1
/usr/bin/python3 "$CHECK_BAG" shutdown "$WORK/watchdog.bag" --robot 1
/usr/bin/python3 "$CHECK_BAG" shutdown "$WORK/watchdog.bag" --robot 3
# Robot 4's ring neighbours are robots 3 and 1, both stopped: its peer data goes stale.
/usr/bin/python3 "$CHECK_BAG" peer "$WORK/watchdog.bag" --robot 4 --peer 1 --timeout 0.5 \
  --period 0.1 --margin 0.1
/usr/bin/python3 "$CHECK_BAG" commands "$WORK/watchdog.bag"
echo PASS
