#!/usr/bin/env bash
# A deploy node with a checkpoint for another robot count, a robot index out of range, or a bad
# parameter exits at start (non-zero) with one clear line naming the problem.
source "$(dirname "$0")/ros_test_lib.sh"
ros_env_setup
trap ros_cleanup EXIT
ros_start_master 30

"$WRITE_TEST_ACTOR" "$WORK/three.bin" 3 1
"$WRITE_TEST_ACTOR" "$WORK/four.bin" 4 1
node="$DEPLOY_PKG_DIR/deploy_node"

expect_error robot_count "trained for 3 robots, but this fleet has 4" \
  _checkpoint:="$WORK/three.bin" _robot:=1 _robots:=4
expect_error robot_index "robot 5 (1-based) is outside the valid range 1..4" \
  _checkpoint:="$WORK/four.bin" _robot:=5 _robots:=4
expect_error no_checkpoint "parameter ~checkpoint is required" _robot:=1
expect_error missing_file "$WORK/none.bin" _checkpoint:="$WORK/none.bin" _robot:=1
expect_error bad_rate "parameter ~rate = 1 is outside the valid range [2, 100]" \
  _checkpoint:="$WORK/four.bin" _robot:=1 _rate:=1.0
expect_error bad_type "parameter ~v_max = fast is not a number" \
  _checkpoint:="$WORK/four.bin" _robot:=1 _v_max:=fast
expect_error bad_neighbour "neighbours: robot 1 (1-based) is not a valid neighbour of robot 1" \
  _checkpoint:="$WORK/four.bin" _robot:=1 _neighbours:=1,2
expect_error bad_origin "parameter ~odom_origin has 2 values" \
  _checkpoint:="$WORK/four.bin" _robot:=1 _odom_origin:=1.0,2.0
echo PASS
