#!/usr/bin/env bash
# formation_viz, the rviz markers' node: bad parameters stop it with exit code 2 and one line
# naming them. Then deploy_sim.launch with viz:=true (the trained tests/data/actor.bin, a frame
# and trail length of the test's own, robot 2's odometry dropped after DROP_AFTER s) and a rosbag
# of /formation/markers and the topics it draws from, which check_markers.py checks: markers
# arrive in the configured frame; bodies are the robots' poses, hand points d ahead of them;
# estimates are the broadcasts, slots at the checkpoint's offsets from them; trails grow to their
# bound and fade; robot 2's body disappears after the viz node's timeout. A second formation_viz
# with per-robot odometry origins draws each body at its origin-moved pose. The launch files start
# formation_viz with viz:=true or rviz:=true, and rviz only with rviz:=true (rviz itself is not
# needed: roslaunch --nodes lists the nodes without starting them).
source "$(dirname "$0")/ros_test_lib.sh"
ros_env_setup
trap ros_cleanup EXIT
ros_start_master 30

ACTOR=$TEST_DATA/actor.bin
DURATION=${DURATION:-12}
DROP_AFTER=${DROP_AFTER:-6}
FRAME=formation_test_world
TRAIL_LENGTH=20
node="$DEPLOY_PKG_DIR/formation_viz_node"
[ -x "$node" ] || fail "no formation_viz_node in $DEPLOY_PKG_DIR (visualization_msgs missing?)"
[ -f "$ACTOR" ] || fail "no trained actor at $ACTOR"
/usr/bin/python3 -c 'import rosbag, visualization_msgs.msg' || fail "python3-rosbag or python3-visualization-msgs missing"

expect_error no_checkpoint "parameter ~checkpoint is required" _rate:=10.0
expect_error missing_file "$WORK/none.bin" _checkpoint:="$WORK/none.bin"
expect_error bad_rate "parameter ~rate = 0.5 is outside the valid range [1, 100]" \
  _checkpoint:="$ACTOR" _rate:=0.5
expect_error bad_trail "parameter ~trail_length = 1 is outside the valid range [2, 100000]" \
  _checkpoint:="$ACTOR" _trail_length:=1
expect_error bad_frame "parameter ~frame_id = 3 is not a string" _checkpoint:="$ACTOR" _frame_id:=3
expect_error bad_origins "parameter ~odom_origins has 3 values; it needs 12" \
  _checkpoint:="$ACTOR" _odom_origins:=1.0,2.0,3.0

# The launch arguments: formation_viz only with viz:=true or rviz:=true, rviz only with the latter.
nodes() { roslaunch --nodes "$LAUNCH_DIR/deploy_sim.launch" checkpoint:="$ACTOR" "$@" | tr '\n' ' '; }
for args in "" viz:=true rviz:=true; do
  listed=$(nodes $args)
  want_viz=0 want_rviz=0
  [ -n "$args" ] && want_viz=1
  [ "$args" = rviz:=true ] && want_rviz=1
  has_viz=0 has_rviz=0
  [[ " $listed" == *" /formation_viz "* ]] && has_viz=1
  [[ " $listed" == *" /rviz "* ]] && has_rviz=1
  [ "$has_viz$has_rviz" = "$want_viz$want_rviz" ] ||
    fail "deploy_sim.launch ${args:-(default)}: nodes $listed"
  echo "ok: deploy_sim.launch ${args:-(default)}: formation_viz $has_viz, rviz $has_rviz"
done

# A second viewer of the same fleet, as if the odometry frames lay elsewhere in the world (as a
# list of per-robot lists, the form deploy_robots.launch gives).
ORIGINS="1.0,2.0,0.5;0.0,0.0,0.0;-1.0,0.5,3.0;0.0,0.0,0.0"
rosparam set /viz_shifted/odom_origins "[[1.0, 2.0, 0.5], [0.0, 0.0, 0.0], [-1.0, 0.5, 3.0], [0.0, 0.0, 0.0]]"

topics=(/formation/markers /viz_shifted/markers)
for k in 1 2 3 4; do topics+=(/robot$k/RosAria/pose /robot$k/formation/state); done
bag=$WORK/viz.bag
start_bg rosbag rosbag record --duration=$DURATION -O "$bag" "${topics[@]}"
start_bg roslaunch roslaunch "$LAUNCH_DIR/deploy_sim.launch" checkpoint:="$ACTOR" viz:=true \
  viz_frame:=$FRAME trail_length:=$TRAIL_LENGTH drop_robot:=2 drop_after:=$DROP_AFTER < /dev/null
launch_pid=$LAST_PID
start_bg viz_shifted "$node" __name:=viz_shifted formation/markers:=/viz_shifted/markers \
  _checkpoint:="$ACTOR" _frame_id:=$FRAME _trail_length:=$TRAIL_LENGTH
wait_bag "$bag" $((DURATION + 40))
kill -TERM "$launch_pid" 2>/dev/null || true
wait "$launch_pid" || true
check=(/usr/bin/python3 "$(dirname "$0")/check_markers.py" "$bag" --frame $FRAME --robots 4
       --offsets "1.5,1.5;-1.5,1.5;1.5,-1.5;-1.5,-1.5" --hand-offset 0.6
       --trail-length $TRAIL_LENGTH --trail-spacing 0.02 --timeout 1.0 --dropped 2)
"${check[@]}"
"${check[@]}" --topic /viz_shifted/markers --origins "$ORIGINS"
echo PASS
