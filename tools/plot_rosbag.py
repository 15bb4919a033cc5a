#!/usr/bin/python3
"""The paper's figures from a rosbag of a deploy run (the figures of tools/plot_run.py).

  plot_rosbag.py BAG --out DIR [--offsets "x,y;..."] [--hand-offset D] [--reference x,y,theta]

BAG holds /robotK/RosAria/pose (nav_msgs/Odometry) of every robot K = 1..N (docs/deploy.md: how
to record it). Writes DIR/trajectories.png (hand-point paths with heading arrows, Fig. 7),
DIR/velocities.png (x and y velocities of the axle centres, Figs. 4-6: the odometry's v along
the heading) and DIR/formation_error.png (||h_i - p_i^d|| over time against the slots of the
static reference). The slots are not in the bag: --offsets (N of them), --hand-offset and
--reference default to the end-to-end test's formation (tests/data/actor.bin). Time is from the
first stamp at which every robot has a pose.

Uses Debian's python3-rosbag and python3-matplotlib (run with /usr/bin/python3).
"""
import argparse
import math
import os
import sys

import rosbag

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from deploy_bag import (DEFAULT_HAND_OFFSET, DEFAULT_OFFSETS, DEFAULT_REFERENCE,  # noqa: E402
                        complete_pose_sets, desired_positions, hand_point, parse_offsets,
                        parse_reference, poses, velocities)
from plot_run import draw_trajectory_figures  # noqa: E402


def error(message):
    print("plot_rosbag.py: " + message, file=sys.stderr)
    return 1


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bag")
    p.add_argument("--out", required=True, help="directory for the figures")
    p.add_argument("--offsets", default=DEFAULT_OFFSETS, help="slot offsets f_i, 'x,y;x,y;...'")
    p.add_argument("--hand-offset", type=float, default=DEFAULT_HAND_OFFSET, help="d [m]")
    p.add_argument("--reference", default=DEFAULT_REFERENCE, help="static reference 'x,y,theta'")
    a = p.parse_args()
    try:
        offsets = parse_offsets(a.offsets)
        reference = parse_reference(a.reference)
    except ValueError as e:
        return error(str(e))
    if not 0.0 <= a.hand_offset <= 5.0:
        return error("--hand-offset %g is outside the valid range [0, 5] m" % a.hand_offset)
    try:
        with rosbag.Bag(a.bag) as bag:
            pose_lists = poses(bag)
            twist_lists = velocities(bag)
    except (OSError, rosbag.ROSBagException) as e:
        return error("%s: %s" % (a.bag, e))
    n = len(offsets)
    if sorted(pose_lists) != list(range(1, n + 1)):
        return error("%s: poses of robots %s, but --offsets gives %d robots (valid: robots 1..%d)"
                     % (a.bag, sorted(pose_lists) or "none", n, n))
    stamps, by_stamp = complete_pose_sets(pose_lists, n)
    if len(stamps) < 2:
        return error("%s: %d stamps with a pose of every robot (at least 2 needed)" % (a.bag, len(stamps)))
    t0 = stamps[0]
    desired = desired_positions(offsets, reference)

    robots = {}
    for s in stamps:
        for i in range(n):
            x, y, theta = by_stamp[s][i + 1]
            hx, hy = hand_point(x, y, theta, a.hand_offset)
            robots.setdefault(i, []).append({
                "t": s - t0, "x": x, "y": y, "theta": theta, "hand_x": hx, "hand_y": hy,
                "desired_x": desired[i][0], "desired_y": desired[i][1],
                "error": math.hypot(hx - desired[i][0], hy - desired[i][1])})
    # The odometry's own speed along the heading: differences of noisy poses would swamp it.
    series = {}
    for k, seq in twist_lists.items():
        kept = [e for e in seq if e[0] >= t0]
        series[k - 1] = ([e[0] - t0 for e in kept], [e[1] for e in kept], [e[2] for e in kept])
    caption = os.path.basename(a.bag)
    draw_trajectory_figures(robots, series, a.out, caption)
    print("plot_rosbag.py: %d robots, %.1f s, final mean error %.3f m: %s/{trajectories,velocities,"
          "formation_error}.png" % (n, stamps[-1] - t0,
                                    sum(rows[-1]["error"] for rows in robots.values()) / n, a.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
