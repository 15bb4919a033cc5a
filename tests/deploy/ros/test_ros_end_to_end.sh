#!/usr/bin/env bash
# End to end: the trained actor (tests/data/actor.bin, see tests/data/README.md) drives the
# simulated P3DX fleet from scattered starts into the formation, through the launch file that
# starts the four deploy nodes and the fleet. A rosbag of every pose and command is recorded and
# checked afterwards: mean formation error <= 0.15 m within 40 s of the first pose (and still at
# the end of the recording), no two axle centres closer than 0.4 m, every command within the
# gate's limits.
source "$(dirname "$0")/ros_test_lib.sh"
ros_env_setup
trap ros_cleanup EXIT
ros_start_master 30

ACTOR=${ACTOR:-$TEST_DATA/actor.bin}
DURATION=${DURATION:-25}
[ -f "$ACTOR" ] || fail "no trained actor at $ACTOR"

topics=()
for k in 1 2 3 4; do topics+=(/robot$k/RosAria/cmd_vel /robot$k/RosAria/pose); done
start_bg rosbag rosbag record --duration=$DURATION -O "$WORK/run.bag" "${topics[@]}"
extra=()
[ -n "${INITIAL_POSES:-}" ] && extra+=(initial_poses:="$INITIAL_POSES")
# The gate's limits (the launch file's defaults unless overridden, for experiments).
V_MAX=${V_MAX:-0.7} OMEGA_MAX=${OMEGA_MAX:-1.0} ACCEL_MAX=${ACCEL_MAX:-1.0} ALPHA_MAX=${ALPHA_MAX:-2.0}
extra+=(v_max:=$V_MAX omega_max:=$OMEGA_MAX accel_max:=$ACCEL_MAX alpha_max:=$ALPHA_MAX)
[ -n "${EXTRA_LAUNCH_ARGS:-}" ] && read -r -a more <<< "$EXTRA_LAUNCH_ARGS" && extra+=("${more[@]}")
extra+=(noise_xy:=${NOISE_XY:-0.0} noise_theta:=${NOISE_THETA:-0.0} latency:=${LATENCY:-0.0})
start_bg roslaunch roslaunch "$LAUNCH_DIR/deploy_sim.launch" checkpoint:="$ACTOR" "${extra[@]}" < /dev/null
LAUNCH_PID=$LAST_PID

wait_bag "$WORK/run.bag" $((DURATION + 40))
kill -TERM "$LAUNCH_PID"
rc=0; wait "$LAUNCH_PID" || rc=$?
echo "roslaunch stopped (rc $rc)"

/usr/bin/python3 "$CHECK_BAG" commands "$WORK/run.bag" --v-max $V_MAX --omega-max $OMEGA_MAX \
  --accel-max $ACCEL_MAX --alpha-max $ALPHA_MAX --period 0.1
/usr/bin/python3 "$CHECK_BAG" formation "$WORK/run.bag" --max-error 0.15 --within 40 \
  --min-distance 0.4 --offsets "1.5,1.5;-1.5,1.5;1.5,-1.5;-1.5,-1.5" --hand-offset 0.6 \
  --reference 0,0,0
echo PASS
