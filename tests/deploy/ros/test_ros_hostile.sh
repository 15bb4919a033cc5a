#!/usr/bin/env bash
# Hostile traffic, with four deploy nodes and the simulated fleet on a real master. A seeded
# fuzzing publisher (hostile_publisher.py; HOSTILE_SEED=S reruns seed S) is robot 1's odometry
# relay and a second publisher on robot 2's formation/state. Between good data it sends NaN, inf
# and huge poses, bad quaternions, out-of-order, repeated, stale and future stamps, wrong frames,
# formation/state of the wrong length, version and robot index or with NaN and huge values, and
# 1 kHz floods of good and of bad messages. A rosbag of every robot's cmd_vel then shows:
#  - each bad message is followed by a zero: of the first two commands recorded after it was sent,
#    one is zero (the first may have been computed before the message arrived), within two control
#    periods plus a margin; the robot moves again once good data is back;
#  - a bad flood holds the robots it concerns at zero, a good one does not stop them, and neither
#    starves the control loop; every command keeps to the gate's limits;
#  - no node crashes (each process lives through every phase and exits 0 on SIGTERM);
#  - robot 3's node SIGKILLed and restarted: its peers send only zeros while it is away (peer
#    timeout) and every robot moves again after it rejoins.
source "$(dirname "$0")/ros_test_lib.sh"
ros_env_setup
trap ros_cleanup EXIT
ros_start_master 30

SEED=${HOSTILE_SEED:-$(( ($(date +%s%N) / 1000) % 1000000 ))}
echo "hostile: seed $SEED (HOSTILE_SEED=$SEED reruns this sequence)"
RATE=10
PERIOD=0.1
# Pose and peer timeouts of 1 s: a loaded machine stalls every process for up to half a second
# at times, and a robot that stops on stale data then is right, but not what the phases test.
TIMEOUT=1.0
MARGIN=${MARGIN:-0.15}  # bag and scheduling delay on a loaded machine
VICTIM=3
AWAY=3
"$WRITE_TEST_ACTOR" "$WORK/actor.bin" 4 7

start_bg rosbag rosbag record -O "$WORK/hostile.bag" /robot{1,2,3,4}/RosAria/cmd_vel
ROSBAG_PID=$LAST_PID

# start_node K LOGNAME: robot K's deploy node; robot 1 reads its odometry from the relay. Its
# stdout is line-buffered so that the log can be watched while it runs.
start_node() {
  local k=$1 remap=()
  [ "$k" = 1 ] && remap=(RosAria/pose:=hostile/pose)
  start_bg "$2" stdbuf -oL "$DEPLOY_PKG_DIR/deploy_node" __ns:=robot$k __name:=deploy "${remap[@]}" \
    _checkpoint:="$WORK/actor.bin" _robot:=$k _robots:=4 _rate:=$RATE _pose_timeout:=$TIMEOUT \
    _peer_timeout:=$TIMEOUT _odom_frame:=robot$k/odom
  eval "DEPLOY_PID_$k=$LAST_PID"
}
for k in 1 2 3 4; do start_node $k deploy$k; done
start_bg fleet "$DEPLOY_PKG_DIR/p3dx_fleet_node" \
  _initial_poses:="-2.5,2.0,0.3, 2.2,2.6,-2.0, -1.8,-2.4,1.2, 2.7,-1.9,2.8"
start_bg hostile /usr/bin/python3 "$(dirname "$0")/hostile_publisher.py" --seed "$SEED" \
  --robots 4 --pose-robot 1 --state-robot 2 --frame robot1/odom --log "$WORK/hostile.json"
HOSTILE_PID=$LAST_PID

deadline=$(( $(date +%s) + 180 ))
until [ -f "$WORK/hostile.json" ]; do
  kill -0 "$HOSTILE_PID" 2>/dev/null || fail "hostile_publisher.py exited before its phases were done"
  [ "$(date +%s)" -ge "$deadline" ] && fail "hostile_publisher.py did not finish its phases in 180 s"
  sleep 0.5
done
for k in 1 2 3 4; do
  pid_var=DEPLOY_PID_$k
  kill -0 "${!pid_var}" 2>/dev/null || fail "robot$k's node died during the hostile phases"
done
echo "ok: all four nodes alive after every hostile phase"

# Robot 3 killed without a chance to send a last zero, then restarted under the same name.
victim_var=DEPLOY_PID_$VICTIM
kill -KILL "${!victim_var}"
KILLED_AT=$(date +%s.%N)
wait "${!victim_var}" 2>/dev/null || true
sleep $AWAY
start_node $VICTIM deploy${VICTIM}_restarted
RESTARTED_AT=$(date +%s.%N)
deadline=$(( $(date +%s) + 30 ))
until grep -q "robot$VICTIM: running" "$WORK/deploy${VICTIM}_restarted.log"; do
  kill -0 "$LAST_PID" 2>/dev/null || fail "robot$VICTIM's restarted node exited"
  [ "$(date +%s)" -ge "$deadline" ] && fail "robot$VICTIM's restarted node never ran"
  sleep 0.2
done
sleep 2

# rosbag's python wrapper passes SIGINT on to the recorder, which closes the bag (SIGTERM would not).
kill -INT "$ROSBAG_PID"
wait_bag "$WORK/hostile.bag" 30
/usr/bin/python3 "$CHECK_BAG" faults "$WORK/hostile.bag" --log "$WORK/hostile.json" \
  --period $PERIOD --margin "$MARGIN" --recover 1.0 --min-flood-rate 500 --max-gap 0.6
/usr/bin/python3 "$CHECK_BAG" rejoin "$WORK/hostile.bag" --robot $VICTIM --killed-at "$KILLED_AT" \
  --restarted-at "$RESTARTED_AT" --timeout $TIMEOUT --period $PERIOD --margin "$MARGIN" --within 20
/usr/bin/python3 "$CHECK_BAG" commands "$WORK/hostile.bag" | grep -v '^ok: robot'

for k in 1 2 3 4; do
  pid_var=DEPLOY_PID_$k
  kill -TERM "${!pid_var}"
  rc=0; wait "${!pid_var}" || rc=$?
  [ "$rc" = 0 ] || fail "robot$k's node exited with $rc on SIGTERM"
done
echo "ok: every node exited with code 0 on SIGTERM"
echo PASS
