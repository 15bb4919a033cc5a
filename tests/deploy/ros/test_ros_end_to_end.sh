#!/usr/bin/env bash
# End to end: the trained actor (tests/data/actor.bin, a `formation train` output; see
# tests/data/README.md) drives the simulated P3DX fleet into the formation through the launch
# file that starts the four deploy nodes and the fleet, with pose noise 0.01 m / 0.01 rad and
# 50 ms pose latency. One episode per seeded random start whose straight paths to the slots cross
# (crossing_starts.py SEED); the fleet and the nodes are restarted for each. A rosbag of every
# pose and command is recorded per episode and checked afterwards: mean formation error <= the
# bar within 20 s of the first pose and at the end (the mean over the last 5 s), no two axle
# centres closer than 0.4 m, every command within the gate's limits. Every episode runs; the
# test fails if any of them fails, after a summary line per start. The first start's bag is also
# drawn by tools/plot_rosbag.py (the paper's figures): three PNGs, each showing the 4 robots.
source "$(dirname "$0")/ros_test_lib.sh"
ros_env_setup
trap ros_cleanup EXIT
ros_start_master 30

# The bar on the mean hand-point formation error (m) and the time by which it must hold (s):
# issue 13's robot-ready bar; docs/deploy.md gives the measured figures.
MAX_ERROR=0.05
WITHIN=20
ACTOR=${ACTOR:-$TEST_DATA/actor.bin}
SEEDS=${SEEDS:-1 2 3 4 5}
DURATION=${DURATION:-25}
[ -f "$ACTOR" ] || fail "no trained actor at $ACTOR"
echo "actor $ACTOR ($(sha256sum "$ACTOR" | cut -c1-16)...), bar $MAX_ERROR m, starts: $SEEDS"

topics=()
for k in 1 2 3 4; do topics+=(/robot$k/RosAria/cmd_vel /robot$k/RosAria/pose); done
# The gate's limits (the launch file's defaults unless overridden, for experiments).
V_MAX=${V_MAX:-0.7} OMEGA_MAX=${OMEGA_MAX:-1.0} ACCEL_MAX=${ACCEL_MAX:-1.0} ALPHA_MAX=${ALPHA_MAX:-2.0}
common=(checkpoint:="$ACTOR" v_max:=$V_MAX omega_max:=$OMEGA_MAX accel_max:=$ACCEL_MAX
        alpha_max:=$ALPHA_MAX noise_xy:=${NOISE_XY:-0.01} noise_theta:=${NOISE_THETA:-0.01}
        latency:=${LATENCY:-0.05})
[ -n "${EXTRA_LAUNCH_ARGS:-}" ] && read -r -a more <<< "$EXTRA_LAUNCH_ARGS" && common+=("${more[@]}")

# episode SEED: one run from crossing start SEED; prints its checks and a "summary:" line.
episode() {
  local seed=$1 poses bag rc=0
  echo "---- start $seed"
  poses=$(/usr/bin/python3 "$(dirname "$CHECK_BAG")/crossing_starts.py" "$seed") || return 1
  echo "initial_poses $poses"
  bag=$WORK/start$seed.bag
  start_bg rosbag$seed rosbag record --duration=$DURATION -O "$bag" "${topics[@]}"
  start_bg roslaunch$seed roslaunch "$LAUNCH_DIR/deploy_sim.launch" "${common[@]}" \
    initial_poses:="$poses" noise_seed:=$seed < /dev/null
  local launch_pid=$LAST_PID
  wait_bag "$bag" $((DURATION + 40)) || rc=1
  kill -TERM "$launch_pid" 2>/dev/null || true
  wait "$launch_pid" || true
  [ "$rc" = 0 ] || return 1
  /usr/bin/python3 "$CHECK_BAG" commands "$bag" --v-max $V_MAX --omega-max $OMEGA_MAX \
    --accel-max $ACCEL_MAX --alpha-max $ALPHA_MAX --period 0.1 | grep -v '^ok: robot' || return 1
  /usr/bin/python3 "$CHECK_BAG" formation "$bag" --max-error $MAX_ERROR --within $WITHIN \
    --final-window 5 --min-distance 0.4 --offsets "1.5,1.5;-1.5,1.5;1.5,-1.5;-1.5,-1.5" \
    --hand-offset 0.6 --reference 0,0,0
}

summary=()
failed=()
for seed in $SEEDS; do
  # In this shell (not a subshell), so the EXIT trap knows every process the episode started.
  episode "$seed" > "$WORK/episode$seed.out" 2>&1 && verdict=pass || { verdict=FAIL; failed+=("$seed"); }
  cat "$WORK/episode$seed.out"
  line=$(grep '^summary:' "$WORK/episode$seed.out" | sed 's/^summary: //') || line="no formation figures"
  summary+=("start $seed: $verdict: $line")
done

# figures SEED: plot_rosbag.py draws start SEED's bag; every robot is drawn in each PNG.
figures() {
  local out=$WORK/figures$1
  /usr/bin/python3 "$PLOT_ROSBAG" "$WORK/start$1.bag" --out "$out" \
    --offsets "1.5,1.5;-1.5,1.5;1.5,-1.5;-1.5,-1.5" --hand-offset 0.6 --reference 0,0,0 || return 1
  /usr/bin/python3 "$(dirname "$CHECK_BAG")/check_figures.py" \
    "$out"/trajectories.png "$out"/velocities.png "$out"/formation_error.png
}
read -r first _ <<< "$SEEDS"
echo "---- figures of start $first"
figures "$first" && figures_ok=1 || figures_ok=0

echo "---- summary (bar $MAX_ERROR m, final = mean error over the last 5 s of ${DURATION} s)"
printf '%s\n' "${summary[@]}"
printf '%s\n' "${summary[@]}" | awk '/final/ { for (i = 1; i <= NF; ++i) if ($i == "final") {
  e = $(i + 1); s += e; n += 1; if (e > w) w = e } }
  END { if (n) printf "final error over %d starts: mean %.3f m, worst %.3f m\n", n, s / n, w }'
[ ${#failed[@]} = 0 ] || fail "starts ${failed[*]} failed"
[ "$figures_ok" = 1 ] || fail "the figures of start $first failed"
echo PASS
